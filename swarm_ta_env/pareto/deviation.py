"""Before training, the analytic answer: one robot leaving a consensus (issue 26, item 3).

Pure mathematics on a scenario's f and g (SPEC section 3): no simulation, no agents. Units:
genomes and fitness values are dimensionless; a **total** is a sum over the N robots (the units of
the metric F and of F*(w)); a robot's reward Pi_n and its change are per robot.

Model. Robot n's reward is Pi_n = (1 - w) f(x_n) + w g(xbar_n), xbar_n = the mean genome of the
k_n robots within range of n (n included). The rewards' team objective is G = sum_m Pi_m; the
paper's metric is F = (1 - w) sum_n f(x_n) + w N g(true swarm mean). The reward modes pay
individual Pi_n, team T = G / N (the same for every robot), difference D_n = G - G_{-n}.

One-robot change. Robot n moves from x to x' (Delta = x' - x). Every robot m that hears n (n
included) has its local mean moved by Delta / k_m; no other mean moves. Hence
(:func:`one_robot_change`)::

    Delta Pi_n = (1 - w) [f(x') - f(x)] + w [g(xbar_n + Delta / k_n) - g(xbar_n)]
    Delta G    = (1 - w) [f(x') - f(x)] + w sum_{m hears n} [g(xbar_m + Delta / k_m) - g(xbar_m)]
    Delta T    = Delta G / N
    Delta D_n  = Delta G            (G_{-n} does not contain x_n: difference rewards are factored)

Neighbourhood models (:data:`MODELS`):

* ``"well-mixed"``: every robot hears every other (k = N), every local mean is the swarm mean m,
  so G = F and Delta G = Delta F = (1 - w) Delta f + w N [g(m + Delta / N) - g(m)].
* ``"local"``: k robots in range, n included (a real number: an expected count, by default
  :func:`expected_in_range` = 1 + (N - 1) pi r^2 / A, 4.73 for the paper's world). Mean field:
  every local mean equals the swarm mean m, and the deviator shifts its own and its k - 1
  neighbours' means by Delta / k: Delta G = (1 - w) Delta f + w k [g(m + Delta / k) - g(m)]. At a
  consensus every local mean IS x_c, so this is exact on any graph where each robot has k robots
  in range; at a split it is the mean-field approximation. The metric's own change Delta F (true
  mean) is the well-mixed formula in both models; the team and difference rewards of the local
  model follow Delta G, not Delta F.

Per (scenario, w, model) :func:`deviation_cell` reports the consensus x_c = argmax_x (1 - w) f(x)
+ w g(x) and its total N c(x_c); whether no one-robot step of size <= delta raises G; the best
one-robot jump x'* over [0, 1] and what each reward pays for it; the best two-group split K at a,
N - K at b (the metric's optimum among two-genome allocations, checked against the exact front's
F*(w)); whether a robot gains Pi_n by leaving that split for another genome (a move of at least
delta; smaller gains are reported apart as tuning); and the best two-group Nash equilibrium
of the individual-reward game (no robot gains Pi_n by any unilateral move). Under team and
difference rewards a robot's unilateral gain is Delta G / N or Delta G, so the team optimum is
stable by construction (reported as a numerical check, since the two-group split may not be the
optimum over all allocations, and the local model's G is not F). The formulas and searches live
in :mod:`swarm_ta_env.pareto.unilateral` (re-exported here); ``swarm-ta deviation`` prints the
table.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from swarm_ta_env.config import WorldConfig, check_choice, check_range, density_side_m
from swarm_ta_env.pareto import EXACT_MAX_N, limit_best_total, pareto_front
from swarm_ta_env.pareto.unilateral import (
    GAIN_TOL,
    SEARCH_POINTS,
    Allocation,
    Move,
    RewardChange,
    allocation,
    argmax_1d,
    best_moves,
    best_split,
    consensus_point,
    individual_equilibria,
    mean_field_change,
    one_robot_change,
)
from swarm_ta_env.scenarios import Scenario, make_scenario, scenario_names

__all__ = [
    "DEFAULT_DELTA",
    "DEFAULT_WS",
    "GAIN_TOL",
    "MODELS",
    "Allocation",
    "DeviationResult",
    "Move",
    "RewardChange",
    "allocation",
    "best_moves",
    "best_split",
    "consensus_point",
    "default_scenarios",
    "deviation_cell",
    "deviation_table",
    "expected_in_range",
    "individual_equilibria",
    "markdown_table",
    "mean_field_change",
    "one_robot_change",
]

MODELS = ("well-mixed", "local")
DEFAULT_WS = (0.0, 0.2, 0.5, 0.8, 1.0)   # the paper's cells 0.2, 0.5, 0.8 and both ends
DEFAULT_DELTA = 0.05                     # small-step radius, genome units


def default_scenarios() -> list[str]:
    """The built-in noise-free scenarios (a ``_noisy`` twin has the same f and g, so the same
    analytic answer)."""
    return [n for n in scenario_names() if not n.endswith("_noisy")]


def expected_in_range(n_robots: int = 20, comm_range_m: float | None = None,
                      arena_side_m: float | None = None) -> float:
    """Robots within communication range of a robot, itself included, at a uniform density:
    k = 1 + (N - 1) min(1, pi r^2 / A), A = side^2 (borders ignored; counting them gives ~4.0
    instead of 4.73 for the paper's world). Defaults: r = ``WorldConfig.comm_range_m`` (0.5 m)
    and the side that keeps the paper's density, 2 sqrt(N / 20) m (2 m at N = 20)."""
    check_range("n_robots", n_robots, 1, integer=True)
    r = WorldConfig.comm_range_m if comm_range_m is None else comm_range_m
    side = density_side_m(int(n_robots)) if arena_side_m is None else arena_side_m
    check_range("comm_range_m", r, 0)
    check_range("arena_side_m", side, 0, lo_open=True)
    return 1.0 + (int(n_robots) - 1) * min(1.0, math.pi * r * r / (side * side))


@dataclass(frozen=True)
class DeviationResult:
    """The analytic answer for one (scenario, w, model); totals are sums over the N robots.

    Attributes:
        scenario, w, model, n_robots: the cell; ``k`` robots in range of a robot, itself
            included (N when well-mixed); ``delta`` the small-step radius (genome units).
        consensus_genome, consensus_total: x_c and N ((1 - w) f(x_c) + w g(x_c)).
        small_step_gain: max Delta G over |x' - x_c| <= delta (>= 0); ``small_step_optimum`` is
            True when it is <= GAIN_TOL (consensus walled in for small steps).
        min_gaining_step: the smallest |x' - x_c| with Delta G > GAIN_TOL (None: no move gains),
            the width of the wall; ``barrier_depth`` the largest loss -Delta G (a total, >= 0) on
            the way from x_c to that genome, its height.
        best_jump: x'* = argmax over [0, 1] of Delta G; ``jump_gain`` Delta G(x'*) (the rewards'
            team objective), ``jump_metric_gain`` Delta F(x'*) (the metric, true mean).
        paid_individual, paid_team, paid_difference: Delta Pi_n, Delta G / N, Delta D_n = Delta G
            for that jump.
        consensus_individual_gain, consensus_individual_move: the best Delta Pi_n of one robot
            leaving the consensus, and where it goes.
        split: the best two-group allocation of F (well-mixed; the same in both models);
            ``exact_optimum`` F*(w) of the exact front (lower bound, within ``exact_error``
            above), ``exact_allocation`` its genome groups ("" beyond EXACT_MAX_N robots).
        split_individual_gain, split_individual_move: the best Delta Pi_n of one robot leaving
            the split for another genome (|x' - x_n| >= delta), (from, to);
            ``split_stable_individual`` when it is <= GAIN_TOL. ``split_individual_tuning``: the
            best Delta Pi_n of any move, small ones included (> 0: the individual game's nearby
            equilibrium, if any, has slightly different genomes; see ``nash``).
        split_team_gain: the best Delta G of one robot leaving the split (team and difference
            rewards pay Delta G / N and Delta G); ``split_stable_team`` when it is <= GAIN_TOL.
        nash: the individual-reward Nash equilibria with at most two genomes, best total first.
        verdict: one line, which learner can be expected to find the split.
    """

    scenario: str
    w: float
    model: str
    n_robots: int
    k: float
    delta: float
    consensus_genome: float
    consensus_total: float
    small_step_gain: float
    small_step_optimum: bool
    min_gaining_step: float | None
    barrier_depth: float
    best_jump: float
    jump_gain: float
    jump_metric_gain: float
    paid_individual: float
    paid_team: float
    paid_difference: float
    consensus_individual_gain: float
    consensus_individual_move: float
    split: Allocation
    exact_optimum: float
    exact_error: float
    exact_allocation: str
    split_individual_gain: float
    split_individual_move: tuple[float, float]
    split_stable_individual: bool
    split_individual_tuning: float
    split_team_gain: float
    split_stable_team: bool
    nash: tuple[Allocation, ...]
    verdict: str

    @property
    def split_gain(self) -> float:
        """Split total minus consensus total (>= 0)."""
        return self.split.total - self.consensus_total

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able dict (the split and equilibria as dicts)."""
        return asdict(self)


def deviation_cell(scenario: str | Scenario, w: float, model: str = "well-mixed", n_robots: int = 20,
                   k_local: float | None = None, delta: float = DEFAULT_DELTA) -> DeviationResult:
    """The analytic answer for one cell (see the module docstring and :class:`DeviationResult`).

    Args:
        scenario: a built-in name or your own :class:`Scenario`.
        w: weight of the global objective, in [0, 1].
        model: ``"well-mixed"`` (k = N) or ``"local"`` (k = ``k_local``).
        n_robots: N >= 2.
        k_local: robots in range of a robot, itself included, in [1, N]; default
            :func:`expected_in_range` (N) (4.73 for the paper's world).
        delta: small-step radius in genome units, in (0, 1].
    """
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    check_range("n_robots", n_robots, 2, integer=True)
    check_choice("model", model, MODELS)
    check_range("delta", delta, 0, 1, lo_open=True)
    n = int(n_robots)
    split = best_split(scen, w, n)
    return _cell(scen, float(w), model, n, _model_k(model, n, k_local), float(delta), split,
                 _exact_optimum(scen, w, n))


def deviation_table(scenarios: Sequence[str | Scenario] | None = None, ws: Sequence[float] = DEFAULT_WS,
                    n_robots: int = 20, k_local: float | None = None,
                    delta: float = DEFAULT_DELTA) -> list[DeviationResult]:
    """:func:`deviation_cell` for every scenario (default :func:`default_scenarios`), w and
    model, in that order; the split and F*(w) are computed once per (scenario, w)."""
    check_range("n_robots", n_robots, 2, integer=True)
    check_range("delta", delta, 0, 1, lo_open=True)
    n = int(n_robots)
    scens = [make_scenario(s) for s in (default_scenarios() if scenarios is None else scenarios)]
    ws = [float(v) for v in ws]
    if not scens or not ws:
        raise ValueError("deviation_table needs at least one scenario and one w")
    for v in ws:
        check_range("w", v, 0, 1)
    ks = {m: _model_k(m, n, k_local) for m in MODELS}
    rows = []
    for scen in scens:
        for v in ws:
            split, exact = best_split(scen, v, n), _exact_optimum(scen, v, n)
            rows += [_cell(scen, v, m, n, ks[m], float(delta), split, exact) for m in MODELS]
    return rows


def _model_k(model: str, n: int, k_local: float | None) -> float:
    check_choice("model", model, MODELS)
    if model == "well-mixed":
        return float(n)
    k = expected_in_range(n) if k_local is None else k_local
    check_range("k_local", k, 1, n)
    return float(k)


def _exact_optimum(scen: Scenario, w: float, n: int) -> tuple[float, float, str]:
    """(F*(w), its error bound, the optimum's genome groups): the exact front up to
    ``EXACT_MAX_N`` robots (a lower bound of the true F*, within the error above); beyond, N
    phi(w) of the large-N limit (an upper bound), with no allocation."""
    if n > EXACT_MAX_N:
        return float(n * limit_best_total(scen, w)), 0.0, ""
    front = pareto_front(scen, n)
    genomes = front.genomes[front.argbest(w)] if front.genomes is not None else np.array([])
    xs, cs = np.unique(np.round(genomes, 6), return_counts=True)
    label = "+".join(f"{c}@{x:.3f}" for c, x in zip(cs, xs, strict=True))
    return float(front.best_total(w)), float(front.best_total_error(w)), label


def _cell(scen: Scenario, w: float, model: str, n: int, k: float, delta: float, split: Allocation,
          exact: tuple[float, float, str]) -> DeviationResult:
    x_c, c_val = consensus_point(scen, w)

    def change(x_to: np.ndarray, mean: float = x_c, kk: float = k) -> RewardChange:
        return mean_field_change(scen, w, x_c, x_to, mean, kk, n)

    _, small = argmax_1d(lambda v: change(v).team_objective, max(0.0, x_c - delta),
                          min(1.0, x_c + delta), points=2001)
    x_star, jump = argmax_1d(lambda v: change(v).team_objective, 0.0, 1.0)
    if jump <= GAIN_TOL:
        x_star, jump = x_c, 0.0
    xs = np.linspace(0.0, 1.0, SEARCH_POINTS)
    d_g = change(xs).team_objective
    gaining = np.abs(xs - x_c)[d_g > GAIN_TOL]
    barrier = 0.0
    if gaining.size:  # the deepest loss on the way from x_c to the nearest gaining genome
        near = xs[d_g > GAIN_TOL][int(np.argmin(gaining))]
        between = (min(x_c, near) <= xs) & (xs <= max(x_c, near))
        barrier = max(0.0, -float(np.min(d_g[between], initial=0.0)))
    paid = change(np.array(x_star))
    x_ind, ind_gain = argmax_1d(lambda v: change(v).own, 0.0, 1.0)
    any_own, split_team = best_moves(scen, w, split, k)
    split_own, _ = best_moves(scen, w, split, k, team=False, min_step=delta)
    result = DeviationResult(
        scenario=scen.name, w=w, model=model, n_robots=n, k=k, delta=delta,
        consensus_genome=x_c, consensus_total=n * c_val,
        small_step_gain=max(0.0, small), small_step_optimum=small <= GAIN_TOL,
        min_gaining_step=float(gaining.min()) if gaining.size else None, barrier_depth=barrier,
        best_jump=x_star, jump_gain=float(paid.team_objective),
        jump_metric_gain=float(change(np.array(x_star), kk=float(n)).team_objective),
        paid_individual=float(paid.own), paid_team=float(paid.team), paid_difference=float(paid.difference),
        consensus_individual_gain=max(0.0, ind_gain), consensus_individual_move=x_ind,
        split=split, exact_optimum=exact[0], exact_error=exact[1], exact_allocation=exact[2],
        split_individual_gain=max(0.0, split_own.gain),
        split_individual_move=(split_own.x_from, split_own.x_to),
        split_stable_individual=split_own.gain <= GAIN_TOL, split_individual_tuning=max(0.0, any_own.gain),
        split_team_gain=max(0.0, split_team.gain), split_stable_team=split_team.gain <= GAIN_TOL,
        nash=tuple(individual_equilibria(scen, w, n, k)), verdict="")
    return replace(result, verdict=_verdict(result))


def _verdict(r: DeviationResult) -> str:
    """One line: the consensus's wall, the jump and its payments, who can find and hold the split."""
    nash = r.nash[0] if r.nash else None
    rest = "no Nash allocation with <= 2 genomes found" if nash is None else (
        f"individual rewards rest at {nash.label()} ({nash.total:.2f})")
    if r.split_gain <= GAIN_TOL:
        text = (f"one genome is optimal (x_c = {r.consensus_genome:.3f}): team and difference rewards "
                "need only reach it")
        if r.consensus_individual_gain > GAIN_TOL:
            text += (f"; individual rewards pay {r.consensus_individual_gain:+.2g} to leave it for "
                     f"{r.consensus_individual_move:.2f}; {rest}")
        return text
    if r.small_step_optimum and r.min_gaining_step is not None:
        wall = (f"consensus walled in for steps <= {r.delta:g} (wall {r.min_gaining_step:.2f} wide, "
                f"{r.barrier_depth:.2g} deep in G)")
    elif r.small_step_optimum:
        wall = f"consensus walled in for steps <= {r.delta:g}"
    else:
        wall = f"consensus not walled in (a step <= {r.delta:g} gains {r.small_step_gain:+.2g} in G)"
    if r.jump_gain <= GAIN_TOL:
        text = (f"{wall}; no one-robot move raises G, so team and difference rewards pay nothing for "
                f"leaving, yet the split gains {r.split_gain:+.2f}: only several robots moving at once "
                "reach it")
        if r.consensus_individual_gain > GAIN_TOL:
            text += (f"; individual rewards pay {r.consensus_individual_gain:+.2g} to leave for "
                     f"{r.consensus_individual_move:.2f}; {rest}")
        return text
    jump = (f"a one-robot jump to {r.best_jump:.2f} gains {r.jump_gain:+.2f} in G: difference pays "
            f"{r.paid_difference:+.2f}, team {r.paid_team:+.3f}, individual {r.paid_individual:+.2f}")
    hold = ("difference and team rewards hold the split (team with 1/N of the signal)" if r.split_stable_team
            else f"G is not at rest at the split ({r.split_team_gain:+.2g})")
    if r.split_stable_individual:
        indiv = "no robot gains Pi_n by switching genome: individual rewards hold it too" + (
            f" (up to small genome shifts, {r.split_individual_tuning:+.2g}; {rest})"
            if r.split_individual_tuning > GAIN_TOL else "")
    else:
        a, b = r.split_individual_move
        indiv = (f"individual rewards do not ({r.split_individual_gain:+.2g} for a robot {a:.2f} -> "
                 f"{b:.2f}); {rest}")
    return f"{wall}; {jump}; {hold}; {indiv}"


def markdown_table(rows: Sequence[DeviationResult]) -> str:
    """A compact markdown table of :func:`deviation_table` rows (totals summed over the robots;
    payments: individual and team per robot, difference a total)."""
    header = ["scenario", "w", "model (k)", "x_c", "consensus total", "walled in (steps <= delta)",
              "best jump x'*", "Delta G", "paid: individual / team / difference",
              "optimal split = total (F*)", "split stable, individual", "best individual Nash split",
              "verdict"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        walled = "yes" if r.small_step_optimum else f"no ({r.small_step_gain:+.2g})"
        d_g = f"{r.jump_gain:+.2f}"
        if abs(r.jump_metric_gain - r.jump_gain) > 5e-3:
            d_g += f" (F {r.jump_metric_gain:+.2f})"
        split = "consensus" if len(r.split.counts) == 1 else r.split.label()
        a, b = r.split_individual_move
        if not r.split_stable_individual:
            stable = f"no ({r.split_individual_gain:+.2g}: {a:.2f} -> {b:.2f})"
        else:
            stable = "yes" + (f" (tuning {r.split_individual_tuning:+.2g})"
                              if r.split_individual_tuning > GAIN_TOL else "")
        nash = f"{r.nash[0].label()} = {r.nash[0].total:.2f}" if r.nash else "none found"
        jumps = r.jump_gain > GAIN_TOL
        paid = f"{r.paid_individual:+.3f} / {r.paid_team:+.3f} / {r.paid_difference:+.2f}" if jumps else "-"
        cells = [r.scenario, f"{r.w:g}", f"{r.model} ({r.k:.2f})", f"{r.consensus_genome:.3f}",
                 f"{r.consensus_total:.2f}", walled, f"{r.best_jump:.3f}" if jumps else "none",
                 d_g if jumps else "0", paid,
                 f"{split} = {r.split.total:.2f} ({r.exact_optimum:.2f})", stable, nash, r.verdict]
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(lines)
