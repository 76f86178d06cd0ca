"""The one observation / state encoding of the multi-agent envs, shared by the PettingZoo env
(:mod:`swarm_ta_env.envs.swarm_task_allocation`) and the native TorchRL env
(:mod:`swarm_ta_env.torchrl`), so that the two can never drift apart.

Everything here reads only :class:`~swarm_ta_env.sim.engine.SwarmEngine`'s public views.

Observation of robot n, ``D = 6 + 5 S`` values (S = ``obs_slots``, default N - 1):

=====  ===============================================================================
index  value
=====  ===============================================================================
0      own genome x_n in [0, 1]
1      own Pi_n measured at its last loop (0.0 before its first loop)
2      own message sign y_n in {-1, +1}
3      own message rho_n
4      acting: 1.0 if the robot's loop fires at this tick, else 0.0
5      M, messages (distinct senders) in the inbox, in [0, N - 1]
6+5s   slot s < S: (x_m, Pi_m, y_m, rho_m, valid) of the s-th sender in order of first
       arrival; all zero when s >= M or s >= the engine's inbox capacity
=====  ===============================================================================

Global state, ``S_state = 9 N`` values, robot-major: entries ``9 n .. 9 n + 8`` are robot n's
(x_n, Pi_n, y_n, rho_n, acting, pos_x / side, pos_y / side, cos heading, sin heading).

Bounds (:func:`observation_bounds`, :func:`state_bounds`) are finite wherever the scenario's
f and g are :class:`~swarm_ta_env.scenarios.GaussianMixture` (every built-in scenario): Pi lies
in [(1 - w) f_lo + w g_lo - 8.5 sigma, (1 - w) f_hi + w g_hi + 8.5 sigma], widened to include 0
(the value before a robot's first loop), with f_lo .. f_hi the exact range of f on [0, 1] (a
dense grid plus the mixture's Lipschitz bound). The 8.5 sigma noise bound is not a
probabilistic choice: the engine draws its normals as Phi^-1(u) with u = (k + 1/2) 2^-53
(:func:`swarm_ta_env.sim.rng.uniform_open`), so every finite draw lies in [-8.30, 8.13] sigma. (One
word in 2^53, k = 2^53 - 1, rounds to u = 1.0 and gives +inf: an engine matter, outside any
bound.) For callable f or g the Pi bounds are infinite.
rho lies in [-rho_bound, rho_bound], the bound of the rho action (raw: ``rho_limit``,
normalized: ``rho_scale``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from swarm_ta_env.scenarios import GaussianMixture, Scenario
from swarm_ta_env.sim import layout as L

OWN_FIELDS = ("x", "pi", "y", "rho", "acting", "n_neighbours")
SLOT_FIELDS = ("x", "pi", "y", "rho", "valid")
STATE_FIELDS = ("x", "pi", "y", "rho", "acting", "pos_x", "pos_y", "cos_heading", "sin_heading")
N_OWN = len(OWN_FIELDS)
N_SLOT = len(SLOT_FIELDS)
N_STATE = len(STATE_FIELDS)
NOISE_BOUND_SIGMAS = 8.5  # finite engine normals lie in [-8.30, 8.13] sigma (module docstring)
_GRID = 4097


def observation_size(n_robots: int, obs_slots: int | None = None) -> int:
    """Length of one robot's flat observation: 6 + 5 obs_slots (default obs_slots = N - 1)."""
    slots = n_robots - 1 if obs_slots is None else obs_slots
    return N_OWN + N_SLOT * slots


def state_size(n_robots: int) -> int:
    """Length of the global state: 9 N."""
    return N_STATE * n_robots


# ---------------------------------------------------------------------------- kernels
@njit(cache=True)
def encode_observations_env(x: np.ndarray, pi: np.ndarray, y: np.ndarray, rho: np.ndarray,
                            fires: np.ndarray, count: np.ndarray, msgs: np.ndarray,
                            n_slots: int, out: np.ndarray) -> None:
    """Write the observations of one environment's N robots into ``out`` [N, D] (float32 or
    float64) from the engine views (``msgs`` float64[N, C, 4]); slots >= M, or >= ``n_slots``,
    are zero. A plain copy (a cast to float32 for float32 ``out``)."""
    n, d = out.shape
    n_obs_slots = (d - N_OWN) // N_SLOT
    for i in range(n):
        row = out[i]
        row[0] = x[i]
        row[1] = pi[i]
        row[2] = y[i]
        row[3] = rho[i]
        row[4] = 1.0 if fires[i] else 0.0
        m = count[i]
        row[5] = m
        for s in range(n_obs_slots):
            base = N_OWN + N_SLOT * s
            if s < m and s < n_slots:
                for f in range(4):
                    row[base + f] = msgs[i, s, f]
                row[base + 4] = 1.0
            else:
                for f in range(N_SLOT):
                    row[base + f] = 0.0


@njit(cache=True, parallel=True)
def encode_observations_batch(x, pi, y, rho, fires, count, msgs, n_slots, out):
    """:func:`encode_observations_env` over a batch: arrays [B, N, ...], ``out`` [B, N, D]."""
    for b in prange(out.shape[0]):
        encode_observations_env(x[b], pi[b], y[b], rho[b], fires[b], count[b], msgs[b], n_slots,
                                out[b])


@njit(cache=True)
def encode_state_env(R: np.ndarray, fires: np.ndarray, side: float, out: np.ndarray) -> None:
    """Write one environment's global state (layout in the module docstring) into ``out``
    [9 N] from its robots' block ``R`` (float64[N_FIELDS, N], :mod:`swarm_ta_env.sim.layout`);
    ``side`` the arena side (m). The heading's cos / sin are the engine's cached ones for a
    FORWARD robot (its heading has not changed since they were computed from it, so they are
    the same bits) and computed for a turning one."""
    x, pi, y, rho = R[L.GENOME], R[L.PI], R[L.MSG_Y], R[L.MSG_RHO]
    px, py, heading, motion, hc, hs = (R[L.POS_X], R[L.POS_Y], R[L.HEADING], R[L.MOTION],
                                       R[L.HEAD_COS], R[L.HEAD_SIN])
    for i in range(x.shape[0]):
        base = N_STATE * i
        out[base] = x[i]
        out[base + 1] = pi[i]
        out[base + 2] = y[i]
        out[base + 3] = rho[i]
        out[base + 4] = 1.0 if fires[i] else 0.0
        out[base + 5] = px[i] / side
        out[base + 6] = py[i] / side
        if motion[i] == L.FORWARD:
            out[base + 7] = hc[i]
            out[base + 8] = hs[i]
        else:
            out[base + 7] = math.cos(heading[i])
            out[base + 8] = math.sin(heading[i])


@njit(cache=True, parallel=True)
def encode_state_batch(R, fires, side, out):
    """:func:`encode_state_env` over a batch: ``R`` [B, N_FIELDS, N], ``out`` [B, 9 N]."""
    for b in prange(out.shape[0]):
        encode_state_env(R[b], fires[b], side, out[b])


def encode_observations(engine, fires: np.ndarray, n_slots: int, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` [B, N, D] with every robot's observation; ``fires`` bool[B, N] is the acting
    mask (all False after the last tick). A batch of one runs the serial kernel."""
    e = engine
    if out.shape[0] == 1:
        encode_observations_env(e.genomes[0], e.pi[0], e.msg_y[0], e.msg_rho[0], fires[0],
                                e.inbox_count[0], e.inbox_messages[0], n_slots, out[0])
    else:
        encode_observations_batch(e.genomes, e.pi, e.msg_y, e.msg_rho, fires, e.inbox_count,
                                  e.inbox_messages, n_slots, out)
    return out


def encode_state(engine, fires: np.ndarray, side_m: float, out: np.ndarray) -> np.ndarray:
    """Fill ``out`` [B, 9 N] with the global state of every environment (``side_m``: the
    arena side in metres, which positions are divided by)."""
    R, side = engine.state.robots, float(side_m)
    if out.shape[0] == 1:
        encode_state_env(R[0], fires[0], side, out[0])
    else:
        encode_state_batch(R, fires, side, out)
    return out


# ---------------------------------------------------------------------------- bounds
def mixture_range(mix: GaussianMixture) -> tuple[float, float]:
    """Guaranteed (lo, hi) of a Gaussian mixture on [0, 1]: the extremes over a grid of 4097
    points, widened by L h / 2 (L the mixture's Lipschitz constant, h the grid step)."""
    grid = np.linspace(0.0, 1.0, _GRID)
    v = mix(grid)
    lipschitz = sum(abs(a) * math.sqrt(2.0 / math.e) / s for a, s in zip(mix.weights, mix.widths,
                                                                          strict=True))
    pad = lipschitz * (grid[1] - grid[0]) / 2.0 + 1e-12 * (1.0 + float(np.abs(v).max()))
    return float(v.min()) - pad, float(v.max()) + pad


def pi_bounds(scenario: Scenario, w: float) -> tuple[float, float]:
    """Bounds of a measured Pi (and of 0, its value before the first loop); infinite unless f
    and g are both Gaussian mixtures. See the module docstring for the noise term."""
    if not scenario.compiled:
        return -math.inf, math.inf
    flo, fhi = mixture_range(scenario.f)
    glo, ghi = mixture_range(scenario.g)
    noise = NOISE_BOUND_SIGMAS * scenario.noise_std
    lo = (1.0 - w) * flo + w * glo - noise
    hi = (1.0 - w) * fhi + w * ghi + noise
    return min(lo, 0.0), max(hi, 0.0)


def observation_bounds(scenario: Scenario, w: float, n_robots: int, obs_slots: int,
                       rho_bound: float) -> tuple[np.ndarray, np.ndarray]:
    """float64 (low, high) of one robot's observation (layout in the module docstring)."""
    plo, phi = pi_bounds(scenario, w)
    r = float(rho_bound)
    low = [0.0, plo, -1.0, -r, 0.0, 0.0] + [0.0, plo, -1.0, -r, 0.0] * obs_slots
    high = [1.0, phi, 1.0, r, 1.0, n_robots - 1.0] + [1.0, phi, 1.0, r, 1.0] * obs_slots
    return np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)


def state_bounds(scenario: Scenario, w: float, n_robots: int,
                 rho_bound: float) -> tuple[np.ndarray, np.ndarray]:
    """float64 (low, high) of the global state (positions are clamped into the arena)."""
    plo, phi = pi_bounds(scenario, w)
    r = float(rho_bound)
    low = np.tile([0.0, plo, -1.0, -r, 0.0, 0.0, 0.0, -1.0, -1.0], n_robots)
    high = np.tile([1.0, phi, 1.0, r, 1.0, 1.0, 1.0, 1.0, 1.0], n_robots)
    return low.astype(np.float64), high.astype(np.float64)
