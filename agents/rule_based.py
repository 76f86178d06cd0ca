"""The paper's Algorithms 1-4 (and two sanity baselines) as compiled, batched policies.

``act_env`` is the one implementation of every decision rule; it runs on one environment's
firing robots, reading their inbox, and is used both by :class:`RuleBasedPolicy.act` (any
engine loop, the PettingZoo env) and by the fused runner of :mod:`agents.loop`.

Readings fixed by SPEC section 4:
- "N(c, s^2) restricted to [a, b]" is the normal truncated to [a, b] (``mutation="truncated"``)
  or, as an option, clipped to it (``mutation="clip"``);
- affinity EE copies argmax_m Pi_m exp(-|x_n - x_m| / affinity_scale) among neighbours, when
  the raw max Pi_m beats Pi_n;
- bi-objective EE: state-0 truncation intervals are relative to the value sampled around;
  y_Mode over the inbox's y and the robot's own, a tie goes to its own y; on the first
  state-1 loop Delta_fitness = 0; lines 27-30 compare the neighbours' broadcast rho_m with the
  rho_n just computed; the candidate set uses y_n after lines 27-30 and is drawn uniformly.
Ties in an argmax go to the earliest inbox slot (order of first arrival).

Policy random draws (the policy's own stream, one word each), per firing robot in index
order: one per mutation (Alg. 1-3; Alg. 4 state 0), one per random candidate choice
(Alg. 4 state 1 with a non-empty candidate set, ``biobjective_choice="uniform"``), one per
new genome of ``random``. Other readings of the pseudo-code, for ablations, are the named
options declared in :data:`agents.rule_params.OPTION_SPECS` (the first reading of each is the
SPEC's and the default), which act_env reads as the named fields of
:class:`agents.rule_params.RuleParams`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from agents.base import LoopView, Policy
from agents.rule_params import (
    CHOICE_NEAREST,
    CHOICE_UNIFORM,
    DIST_ABS,
    DIST_SQUARED,
    OPTIONS,
    TIE_FIRST,
    TIE_OWN,
    rule_params,
    rule_params_of,
    rule_params_row,
)
from swarm_ta_env.config import check_choice, check_range
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.rng import randint, seed_states, truncated_normal, uniform_open
from swarm_ta_env.sim.threaded.cache_hints import prefetch
from swarm_ta_env.sim.ticks import register_policy

# codes of the decision rules in act_env
STATIC, RANDOM, IRW, BASELINE_EE, AFFINITY_EE, BIOBJECTIVE_EE = 0, 1, 2, 3, 4, 5


@dataclass(frozen=True)
class RuleSpec:
    """One rule-based algorithm: its ``code`` in :func:`act_env`, its default mutation std
    ``sigma_exp`` (the paper's Table 2), and whether it is one of the paper's Algorithms 1-4."""

    code: int
    sigma_exp: float
    paper: bool


# THE table of the rule-based algorithms (the registry makes a RuleBasedPolicy of each); the
# paper's four come first, in the paper's order.
RULES: dict[str, RuleSpec] = {
    "individual_random_walk": RuleSpec(IRW, 0.05, paper=True),  # Algorithm 1
    "baseline_ee": RuleSpec(BASELINE_EE, 0.02, paper=True),  # Algorithm 2
    "affinity_ee": RuleSpec(AFFINITY_EE, 0.02, paper=True),  # Algorithm 3
    "biobjective_ee": RuleSpec(BIOBJECTIVE_EE, 0.02, paper=True),  # Algorithm 4
    "random": RuleSpec(RANDOM, 0.0, paper=False),  # a fresh uniform genome every loop
    "static": RuleSpec(STATIC, 0.0, paper=False),  # genomes never change
}
CODES: dict[str, int] = {name: r.code for name, r in RULES.items()}
DEFAULT_SIGMA_EXP: dict[str, float] = {name: r.sigma_exp for name, r in RULES.items()}
PAPER_ALGORITHMS: tuple[str, ...] = tuple(name for name, r in RULES.items() if r.paper)
MUTATIONS = ("truncated", "clip")
_PREFETCH_AHEAD = 8  # firing robots; a decision reads a scattered inbox row and state
_PREFETCH_MIN_N = 4096  # below, a swarm's arrays sit in cache and the hints only cost time

# per-robot policy state ps[b, FIELD, n]
PS_XPRIME = 0  # x'_n
PS_PIPRIME = 1  # Pi'_n
PS_STATE = 2  # state_n of Alg. 4 (0 or 1)
PS_PIMEAN_PRIME = 3  # Pi'_mean of Alg. 4
N_PS = 4


@njit(cache=True, _nrt=False)
def reset_policy_state(ps: np.ndarray) -> None:
    """x' = 0, Pi' = -inf, state = 0, Pi'_mean = -inf (Alg. 1 and 4 initialisations)."""
    for i in range(ps.shape[1]):
        ps[PS_XPRIME, i] = 0.0
        ps[PS_PIPRIME, i] = -math.inf
        ps[PS_STATE, i] = 0.0
        ps[PS_PIMEAN_PRIME, i] = -math.inf


@njit(cache=True, inline="always", _nrt=False)
def _walk_centre(i: int, x: np.ndarray, pi: np.ndarray, ps: np.ndarray) -> float:
    """Alg. 1 lines 6-11 / Alg. 4 lines 12-17: keep the better of (x, x') as the centre of
    the next mutation (Pi >= Pi' stores x' = x, Pi' = Pi)."""
    if pi[i] >= ps[PS_PIPRIME, i]:
        ps[PS_XPRIME, i] = x[i]
        ps[PS_PIPRIME, i] = pi[i]
        return x[i]
    return ps[PS_XPRIME, i]


@njit(cache=True, inline="always", _nrt=False)
def _prefetch_robot(j, x, pi, y, inbox_n, inbox, ps):
    """Ask the CPU to start loading what robot j's decision reads (a hint: no value changes)."""
    for a in (x, pi, y):
        prefetch(a, j)
    prefetch(inbox_n, j), prefetch(inbox, j)
    for f in range(ps.shape[0]):
        prefetch(ps[f], j)


@njit(cache=True, _nrt=False)
def act_env(row: np.ndarray, fires: np.ndarray, x: np.ndarray, pi: np.ndarray, y: np.ndarray,
            rho: np.ndarray, inbox_n: np.ndarray, inbox: np.ndarray, ps: np.ndarray,
            rng: np.ndarray, out_x: np.ndarray, out_y: np.ndarray, out_rho: np.ndarray) -> None:
    """Decide (x, y, rho) for the firing robots of one environment (arrays over its N robots;
    ``inbox`` is float64[N, C, 4] of (x, Pi, y, rho); ``row``: the policy's settings, a row of
    :class:`agents.rule_params.RuleParams`); a robot that does not fire gets its current
    (x, y, rho)."""
    for i in range(x.shape[0]):
        out_x[i] = x[i]
        out_y[i] = y[i]
        out_rho[i] = rho[i]
    act_firing(rule_params_of(row), fires, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y,
               out_rho)


@njit(cache=True, inline="always", _nrt=False)
def act_firing(prm, fires, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho):
    """:func:`act_env` on the firing robots only (``prm``: a RuleParams): the out entries of the
    robots that do not fire are left as they were (the fused tick applies only the firing
    robots'), in the same order of draws."""
    n = x.shape[0]
    if n < _PREFETCH_MIN_N:
        for i in range(n):
            if fires[i]:
                _decide(prm, i, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho)
        return
    # robots scanned ahead for hints, firing robots hinted, firing robots decided
    ahead, hinted, done = 0, 0, 0
    for i in range(n):
        if not fires[i]:
            continue
        done += 1
        while ahead < n and hinted < done + _PREFETCH_AHEAD:  # no effect on values
            if fires[ahead]:
                _prefetch_robot(ahead, x, pi, y, inbox_n, inbox, ps)
                hinted += 1
            ahead += 1
        _decide(prm, i, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho)


@njit(cache=True, _nrt=False)
def _decide(prm, i, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho):
    """Firing robot ``i``'s new (x, y, rho) into out[i] (its current values where its rule
    keeps them)."""
    out_x[i] = x[i]
    out_y[i] = y[i]
    out_rho[i] = rho[i]
    code = prm.code
    if code == STATIC:
        return
    sigma = prm.sigma
    clip = prm.clip
    if code == RANDOM:
        out_x[i] = uniform_open(rng)
    elif code == IRW:
        c = _walk_centre(i, x, pi, ps)
        out_x[i] = truncated_normal(rng, c, sigma, 0.0, 1.0, clip)
    elif code == BASELINE_EE or code == AFFINITY_EE:
        c = x[i]
        m = inbox_n[i]
        if m > 0:
            best = 0
            for s in range(1, m):
                if inbox[i, s, L.M_PI] > inbox[i, best, L.M_PI]:
                    best = s
            if code == AFFINITY_EE:
                c = _affinity_centre(prm, prm.affinity_scale, i, x, pi, inbox, m, best)
            elif inbox[i, best, L.M_PI] > pi[i]:
                c = inbox[i, best, L.M_X]
        out_x[i] = truncated_normal(rng, c, sigma, 0.0, 1.0, clip)
    else:
        _biobjective_env(prm, i, sigma, clip, x, pi, y, inbox_n, inbox, ps, rng, out_x, out_y,
                         out_rho)


@njit(cache=True, _nrt=False)
def _affinity(dist: int, scale: float, xn: float, xm: float) -> float:
    """The affinity factor of Alg. 3 line 7 under reading ``dist`` (DIST_ABS ...)."""
    if dist == DIST_ABS:
        return math.exp(-abs(xn - xm) / scale)
    if dist == DIST_SQUARED:
        return math.exp(-((xn - xm) / scale) ** 2)
    return math.exp(-(xn + xm) / scale)


@njit(cache=True, _nrt=False)
def _affinity_centre(prm, scale, i, x, pi, inbox, m, raw_best):
    """Alg. 3 lines 6-8: the genome robot ``i`` mutates around (its own if it copies nobody)."""
    dist = prm.affinity_distance
    biased = prm.affinity_biased
    if not biased and inbox[i, raw_best, L.M_PI] <= pi[i]:
        return x[i]
    best = 0
    score = inbox[i, 0, L.M_PI] * _affinity(dist, scale, x[i], inbox[i, 0, L.M_X])
    for s in range(1, m):
        v = inbox[i, s, L.M_PI] * _affinity(dist, scale, x[i], inbox[i, s, L.M_X])
        if v > score:
            score = v
            best = s
    if biased and score <= pi[i] * _affinity(dist, scale, x[i], x[i]):
        return x[i]
    return inbox[i, best, L.M_X]


@njit(cache=True, inline="always", _nrt=False)
def _biobjective_env(prm, i, sigma, clip, x, pi, y, inbox_n, inbox, ps, rng, out_x, out_y, out_rho):
    """Algorithm 4 for firing robot ``i``."""
    yi = y[i]
    if ps[PS_STATE, i] == 0.0:
        c = _walk_centre(i, x, pi, ps)
        if yi < 0.0:
            out_x[i] = truncated_normal(rng, c, sigma, 0.0, c, clip)
        else:
            out_x[i] = truncated_normal(rng, c, sigma, c, 1.0, clip)
        ps[PS_STATE, i] = 1.0
        return
    m = inbox_n[i]
    plus = 1 if yi > 0.0 else 0
    minus = 1 - plus
    total_pi = pi[i]
    for s in range(m):
        if inbox[i, s, L.M_Y] > 0.0:
            plus += 1
        else:
            minus += 1
        total_pi += inbox[i, s, L.M_PI]
    tie = prm.mode_tie
    y_tie = yi if tie == TIE_OWN or (tie == TIE_FIRST and m == 0) else (
        (1.0 if inbox[i, 0, L.M_Y] > 0.0 else -1.0) if tie == TIE_FIRST else -1.0)
    y_mode = 1.0 if plus > minus else (-1.0 if minus > plus else y_tie)
    pi_mean = total_pi / (m + 1)
    prev = ps[PS_PIMEAN_PRIME, i]
    delta = 0.0 if prev == -math.inf else pi_mean - prev
    rho_i = delta * yi * y_mode * m
    ps[PS_PIMEAN_PRIME, i] = pi_mean
    if m > 0:
        best = 0
        for s in range(1, m):
            if inbox[i, s, L.M_RHO] > inbox[i, best, L.M_RHO]:
                best = s
        if inbox[i, best, L.M_RHO] > rho_i:
            yi = 1.0 if inbox[i, best, L.M_Y] > 0.0 else -1.0
    if not prm.biobjective_no_flip and delta < 0.0 and yi == y_mode:
        yi = -yi
    k = 0
    for s in range(m):
        xm = inbox[i, s, L.M_X]
        if (yi < 0.0 and xm < x[i]) or (yi > 0.0 and xm > x[i]):
            k += 1
    choice = prm.biobjective_choice
    if k > 0:
        ps[PS_XPRIME, i] = x[i]
        ps[PS_PIPRIME, i] = pi[i]
        pick = randint(rng, k) if choice == CHOICE_UNIFORM else -1
        best_v = math.inf
        for s in range(m):
            xm = inbox[i, s, L.M_X]
            if (yi < 0.0 and xm < x[i]) or (yi > 0.0 and xm > x[i]):
                if choice == CHOICE_UNIFORM:
                    if pick == 0:
                        out_x[i] = xm
                        break
                    pick -= 1
                else:  # nearest: smallest |x_m - x_n|; best: highest Pi_m
                    v = abs(xm - x[i]) if choice == CHOICE_NEAREST else -inbox[i, s, L.M_PI]
                    if v < best_v:
                        best_v = v
                        out_x[i] = xm
    out_y[i] = yi
    out_rho[i] = rho_i
    ps[PS_STATE, i] = 0.0


@njit(cache=True, parallel=True)
def act_batch(prm, fires, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho):
    for b in prange(x.shape[0]):
        act_env(prm, fires[b], x[b], pi[b], y[b], rho[b], inbox_n[b], inbox[b], ps[b], rng[b],
                out_x[b], out_y[b], out_rho[b])


@njit(cache=True, _nrt=False)
def act_one(prm, fires, x, pi, y, rho, inbox_n, inbox, ps, rng, out_x, out_y, out_rho):
    act_env(prm, fires[0], x[0], pi[0], y[0], rho[0], inbox_n[0], inbox[0], ps[0], rng[0],
            out_x[0], out_y[0], out_rho[0])


class RuleRecord(NamedTuple):
    """A :class:`RuleBasedPolicy` as a compiled policy of :mod:`swarm_ta_env.sim.ticks`: its
    parameters prm (a row of :class:`agents.rule_params.RuleParams`), state ps[B, N_PS, N] and
    streams rng[B, 4] (per environment: ps[b], rng[b])."""

    prm: np.ndarray
    ps: np.ndarray
    rng: np.ndarray


@njit(cache=True, _nrt=False)
def _rule_env(pol, b):
    return RuleRecord(pol.prm, pol.ps[b], pol.rng[b])


@njit(cache=True, _nrt=False)
def _rule_act(pol, s, tick, out):
    r = s.robots
    act_firing(rule_params_of(pol.prm), s.fires, r.genome, r.pi, r.msg_y, r.msg_rho,
               s.inbox.count, s.inbox.msg, pol.ps, pol.rng, out[0], out[1], out[2])


register_policy(RuleRecord, _rule_env, _rule_act)


@njit(cache=True, parallel=True)
def reset_policy_states(ps):
    """:func:`reset_policy_state` of every environment of ps[B, fields, N]."""
    for b in prange(ps.shape[0]):
        reset_policy_state(ps[b])


class RuleBasedPolicy(Policy):
    """One of the paper's algorithms (or a sanity baseline), batched and compiled.

    Args:
        name: a key of :data:`RULES`.
        sigma_exp: mutation std (genome units); default from the paper's Table 2.
        mutation: ``"truncated"`` (default) or ``"clip"``.
        affinity_scale: the genome distance scale of the affinity factor (affinity EE only);
            the paper's formula is scale 1.
        options: other readings of the pseudo-code, a key of
            :data:`agents.rule_params.OPTION_SPECS` each (e.g. ``biobjective_flip="off"``; each
            one's readings and meaning are declared there); every default is SPEC section 4's
            reading.

    ``params`` is the row of :class:`agents.rule_params.RuleParams` that :func:`act_env` reads.
    """

    def __init__(self, name: str, sigma_exp: float | None = None, mutation: str = "truncated",
                 affinity_scale: float = 1.0, **options: str) -> None:
        check_choice("algorithm", name, tuple(RULES))
        check_choice("mutation", mutation, MUTATIONS)
        sigma = DEFAULT_SIGMA_EXP[name] if sigma_exp is None else sigma_exp
        if name in ("static", "random"):
            check_range("sigma_exp", sigma, 0)
        else:
            check_range("sigma_exp", sigma, 0, lo_open=True)
        check_range("affinity_scale", affinity_scale, 0, lo_open=True)
        for key, value in options.items():
            if key not in OPTIONS:
                raise ValueError(f"unknown policy option {key!r}; known: sigma_exp, mutation, "
                                 f"affinity_scale, {', '.join(OPTIONS)}")
            check_choice(key, value, OPTIONS[key])
        self.options = {k: options.get(k, v[0]) for k, v in OPTIONS.items()}
        self.name = name
        self.sigma_exp = float(sigma)
        self.mutation = mutation
        self.affinity_scale = float(affinity_scale)
        self.params = rule_params_row(rule_params(CODES[name], self.sigma_exp, mutation == "clip",
                                                  self.affinity_scale, self.options))
        self.state = np.zeros((0, N_PS, 0))
        self.rng = np.zeros((0, 4), dtype=np.uint64)
        self._out = np.zeros((3, 0, 0))
        self._act_k = act_batch

    def reset(self, n_envs: int, n_robots: int, seeds: Sequence[int]) -> None:
        if len(seeds) != n_envs:
            raise ValueError(f"policy reset needs {n_envs} seeds, got {len(seeds)}")
        self.state = np.zeros((n_envs, N_PS, n_robots))
        reset_policy_states(self.state)
        self.rng = seed_states(seeds)[1]
        self._out = np.zeros((3, n_envs, n_robots))
        self._act_k = act_one if n_envs == 1 else act_batch  # a parallel launch costs more than one env

    def act(self, view: LoopView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """New (x, y, rho) for the firing robots; the returned arrays are the policy's own
        buffers, valid until its next ``act``."""
        shape = view.genomes.shape
        if self.state.shape[0] != shape[0] or self.state.shape[2] != shape[1]:
            raise RuntimeError(f"policy was reset for {self.state.shape[0]} x {self.state.shape[2]} "
                               f"robots, called with {shape[0]} x {shape[1]}")
        out_x, out_y, out_rho = self._out
        self._act_k(self.params, view.fires, view.genomes, view.pi, view.msg_y, view.msg_rho,
                    view.inbox_count, view.inbox_messages, self.state, self.rng, out_x, out_y,
                    out_rho)
        return out_x, out_y, out_rho

    def compiled(self) -> RuleRecord:
        """This policy as a compiled policy record for :meth:`swarm_ta_env.SwarmEngine.run`
        (views of its arrays: running it advances this policy's state; the record of the
        batch of the last :meth:`reset`)."""
        return RuleRecord(self.params, self.state, self.rng)

    def describe(self) -> dict[str, object]:
        """Parameters for results tables."""
        return {"algorithm": self.name, "sigma_exp": self.sigma_exp, "mutation": self.mutation,
                "affinity_scale": self.affinity_scale,
                **{k: v for k, v in self.options.items() if v != OPTIONS[k][0]}}
