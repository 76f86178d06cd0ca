"""The compiled dynamics: ONE implementation of SPEC sections 1-2, per environment.

Each ``*_env`` function advances one environment (its slices of the packed arrays of
:mod:`swarm_ta_env.layout`); the neighbour grid lives in :mod:`swarm_ta_env.grid`, the
measurement and messages in :mod:`swarm_ta_env.comms`, and :mod:`swarm_ta_env.batch_kernels`
runs them over a batch (``prange`` over environments, which share nothing). Everything else
(the engine class, the PettingZoo env, the SB3 adapter, the fused rule-based runner) calls these.

Order of one tick (tick k takes the world from t = k dt to (k + 1) dt):
  1. motion: every robot's obstacle flag is computed from the start-of-tick positions (and,
     for a robot whose turn ends this tick, its post-rotation heading); then, robot by robot
     in index order, FORWARD robots either start a turn (on an obstacle or an expired timer;
     they do not move that tick) or move speed * dt and are clamped into the arena; TURN
     robots rotate, and when their timer ends either go FORWARD (nothing ahead) or draw a
     fresh turn timer, keeping their turning direction.
  2. the neighbour grid is rebuilt from the new positions;
  3. clocks: async countdowns lose dt; a robot whose countdown is <= 0 fires (at most once)
     and adds one Exp(loop_mean) draw; sync robots fire when k % period_ticks == 0;
  4. each firing robot, in index order, measures Pi_n from the current genomes of the robots
     within range (itself included; the local mean is summed in index order) and broadcasts
     (x_n, Pi_n, y_n, rho_n) to the others in range, whose inboxes keep the latest message per
     sender in order of first arrival ("inbox"); or ("snapshot") after all broadcasts each
     firing robot's inbox is filled with the last broadcast of every robot now in range;
  5. (outside this module) the policy chooses new (x, y, rho) for the firing robots;
  6. apply: the firing robots adopt them and clear their inboxes; L, G, F are recorded.

Engine random draws, one 64-bit word each, in this order: at reset, per robot in index
order, x, y position, heading, genome, y sign, FORWARD timer, and (async) clock; per tick,
motion draws in robot order (turn start: direction then duration; turn end: the FORWARD
timer or a fresh turn duration), then one clock draw per firing robot, then per firing robot
two noise draws (f then g) when noise_std > 0.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from swarm_ta_env import layout as L
from swarm_ta_env.comms import broadcast_env, measure_broadcast_env, measure_env
from swarm_ta_env.grid import build_grid, gather
from swarm_ta_env.rng import exponential, uniform_open
from swarm_ta_env.scenarios import mixture_value

__all__ = ["apply_env", "begin_tick_env", "broadcast_env", "build_grid", "clocks_env", "gather",
           "measure_broadcast_env", "measure_env", "motion_env", "obstacle_ahead", "record_env",
           "reset_env", "start_env"]


@njit(cache=True)
def reset_env(R: np.ndarray, P: np.ndarray, rng: np.ndarray) -> None:
    """Initial state: uniform positions, headings and genomes (U(init_genome_low,
    init_genome_high), by default U(0, 1)), y uniform on {-1, +1}."""
    side = P[L.P_SIDE]
    n = R.shape[1]
    R[:, :] = 0.0
    for i in range(n):
        R[L.POS_X, i] = side * uniform_open(rng)
        R[L.POS_Y, i] = side * uniform_open(rng)
        R[L.HEADING, i] = 2.0 * math.pi * uniform_open(rng)
        R[L.GENOME, i] = P[L.P_INIT_LO] + (P[L.P_INIT_HI] - P[L.P_INIT_LO]) * uniform_open(rng)
        R[L.MSG_Y, i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
        R[L.MOTION, i] = L.FORWARD
        R[L.MOTION_TIMER, i] = exponential(rng, P[L.P_FWD_MEAN])
        R[L.TURN_DIR, i] = 1.0
        R[L.HEAD_COS, i] = math.cos(R[L.HEADING, i])
        R[L.HEAD_SIN, i] = math.sin(R[L.HEADING, i])
        R[L.SAFE_UNTIL, i] = -1.0
        if P[L.P_SYNC] == 0.0:
            R[L.CLOCK, i] = exponential(rng, P[L.P_LOOP_MEAN])


@njit(cache=True)
def start_env(R: np.ndarray, P: np.ndarray, rng: np.ndarray, cell_start: np.ndarray,
              cell_items: np.ndarray, cell_of: np.ndarray, inbox_n: np.ndarray,
              has_bcast: np.ndarray, metrics: np.ndarray, ftab: np.ndarray, compiled: bool) -> None:
    """A new episode for one environment: initial robots (:func:`reset_env`), the grid, empty
    inboxes, zeroed metrics, and (compiled landscapes) the f(x_n) cache."""
    reset_env(R, P, rng)
    build_grid(R, P, cell_start, cell_items, cell_of)
    inbox_n[:] = 0
    has_bcast[:] = False
    metrics[:] = 0.0
    if compiled:
        for i in range(R.shape[1]):
            R[L.F_CACHE, i] = mixture_value(ftab, R[L.GENOME, i])


@njit(cache=True)
def obstacle_ahead(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                   i: int, hx: float, hy: float, tick: int) -> bool:
    """True if the point sense_range ahead (unit heading (hx, hy)) lies outside the arena, or
    another robot's centre is within sense_range (and not at distance 0) and within the
    sensing half-angle.

    The neighbour scan is skipped while ``tick < R[SAFE_UNTIL, i]``: each scan records the
    nearest distance d of any robot in the 3 x 3 cell block (capped at the cell width, beyond
    which nobody can be) and, since two robots close in by at most 2 speed dt per tick, no
    robot can be within sense_range for the next (d - r) / (2 speed dt) ticks. The result is
    identical to scanning every tick (tested against the reference simulator)."""
    side = P[L.P_SIDE]
    r = P[L.P_SENSE_R]
    xi = R[L.POS_X, i]
    yi = R[L.POS_Y, i]
    px = xi + r * hx
    py = yi + r * hy
    if px < 0.0 or px > side or py < 0.0 or py > side:
        return True
    if tick < R[L.SAFE_UNTIL, i]:
        return False
    cw = P[L.P_CELL_W]
    ncx = int(P[L.P_NCX])
    cx = min(int(xi / cw), ncx - 1)
    cy = min(int(yi / cw), ncx - 1)
    r2 = r * r
    cosa = P[L.P_SENSE_COS]
    dmin2 = cw * cw
    hit = False
    for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
        for gy in range(max(cy - 1, 0), min(cy + 2, ncx)):
            c = gx * ncx + gy
            for t in range(cell_start[c], cell_start[c + 1]):
                j = cell_items[t]
                if j == i:
                    continue
                dx = R[L.POS_X, j] - xi
                dy = R[L.POS_Y, j] - yi
                d2 = dx * dx + dy * dy
                if d2 < dmin2:
                    dmin2 = d2
                if d2 > 0.0 and d2 <= r2 and dx * hx + dy * hy >= cosa * math.sqrt(d2):
                    hit = True
    R[L.SAFE_UNTIL, i] = tick + (math.sqrt(dmin2) - r - 1e-9) / (2.0 * P[L.P_SPEED] * P[L.P_DT])
    return hit


@njit(cache=True)
def motion_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
               rng: np.ndarray, tick: int) -> None:
    """Step 1 of a tick: the random-walk state machine of every robot (cos / sin of the
    heading are cached in HEAD_COS / HEAD_SIN and refreshed when a turn ends)."""
    n = R.shape[1]
    dt = P[L.P_DT]
    step = P[L.P_SPEED] * dt
    dturn = P[L.P_OMEGA] * dt
    side = P[L.P_SIDE]
    for i in range(n):
        if R[L.MOTION, i] == L.FORWARD:
            ahead = obstacle_ahead(R, P, cell_start, cell_items, i, R[L.HEAD_COS, i],
                                   R[L.HEAD_SIN, i], tick)
            R[L.AHEAD, i] = 1.0 if ahead else 0.0
        elif R[L.MOTION_TIMER, i] - dt <= 0.0:
            h = R[L.HEADING, i] + R[L.TURN_DIR, i] * dturn
            ahead = obstacle_ahead(R, P, cell_start, cell_items, i, math.cos(h), math.sin(h), tick)
            R[L.AHEAD, i] = 1.0 if ahead else 0.0
        else:
            R[L.AHEAD, i] = 0.0
    for i in range(n):
        if R[L.MOTION, i] == L.FORWARD:
            if R[L.AHEAD, i] != 0.0 or R[L.MOTION_TIMER, i] <= 0.0:
                R[L.MOTION, i] = L.TURN
                R[L.TURN_DIR, i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
                R[L.MOTION_TIMER, i] = P[L.P_TURN_MAX] * uniform_open(rng)
            else:
                R[L.POS_X, i] = min(max(R[L.POS_X, i] + step * R[L.HEAD_COS, i], 0.0), side)
                R[L.POS_Y, i] = min(max(R[L.POS_Y, i] + step * R[L.HEAD_SIN, i], 0.0), side)
                R[L.MOTION_TIMER, i] -= dt
        else:
            R[L.HEADING, i] += R[L.TURN_DIR, i] * dturn
            R[L.MOTION_TIMER, i] -= dt
            if R[L.MOTION_TIMER, i] <= 0.0:
                if R[L.AHEAD, i] == 0.0:
                    R[L.MOTION, i] = L.FORWARD
                    R[L.MOTION_TIMER, i] = exponential(rng, P[L.P_FWD_MEAN])
                    R[L.HEAD_COS, i] = math.cos(R[L.HEADING, i])
                    R[L.HEAD_SIN, i] = math.sin(R[L.HEADING, i])
                else:
                    R[L.MOTION_TIMER, i] = P[L.P_TURN_MAX] * uniform_open(rng)


@njit(cache=True)
def clocks_env(R: np.ndarray, P: np.ndarray, tick: int, fires: np.ndarray, rng: np.ndarray) -> int:
    """Step 3: which robots' control loops fire this tick; returns how many."""
    n = R.shape[1]
    count = 0
    if P[L.P_SYNC] != 0.0:
        now = (tick % int(P[L.P_PERIOD_TICKS])) == 0
        for i in range(n):
            fires[i] = now
        return n if now else 0
    dt = P[L.P_DT]
    mean = P[L.P_LOOP_MEAN]
    for i in range(n):
        R[L.CLOCK, i] -= dt
        if R[L.CLOCK, i] <= 0.0:
            fires[i] = True
            R[L.CLOCK, i] += exponential(rng, mean)
            count += 1
        else:
            fires[i] = False
    return count


@njit(cache=True)
def apply_env(R: np.ndarray, fires: np.ndarray, new_x: np.ndarray, new_y: np.ndarray,
              new_rho: np.ndarray, inbox_n: np.ndarray, ftab: np.ndarray, compiled: bool) -> None:
    """Step 6a: firing robots adopt the policy's genome and message fields, clear inboxes."""
    n = R.shape[1]
    for i in range(n):
        if not fires[i]:
            continue
        R[L.GENOME, i] = new_x[i]
        R[L.MSG_Y, i] = 1.0 if new_y[i] >= 0.0 else -1.0
        R[L.MSG_RHO, i] = new_rho[i]
        inbox_n[i] = 0
        if compiled:
            R[L.F_CACHE, i] = mixture_value(ftab, new_x[i])


@njit(cache=True)
def record_env(R: np.ndarray, P: np.ndarray, gtab: np.ndarray, compiled: bool, g_value: float,
               col: int, metrics: np.ndarray, series: np.ndarray, traj: np.ndarray) -> None:
    """Step 6b: noise-free L, G, F of the true swarm at column ``col`` (0 = reset)."""
    n = R.shape[1]
    ls = 0.0
    xs = 0.0
    for i in range(n):
        ls += R[L.F_CACHE, i]
        xs += R[L.GENOME, i]
    xbar = xs / n
    gv = mixture_value(gtab, xbar) if compiled else g_value
    gs = n * gv
    w = P[L.P_W]
    fv = (1.0 - w) * ls + w * gs
    metrics[L.MT_L] = ls
    metrics[L.MT_G] = gs
    metrics[L.MT_F] = fv
    metrics[L.MT_XBAR] = xbar
    if col == 0 or fv > metrics[L.MT_PEAK_F]:
        metrics[L.MT_PEAK_F] = fv
        metrics[L.MT_PEAK_L] = ls
        metrics[L.MT_PEAK_G] = gs
        metrics[L.MT_PEAK_TICK] = col
    if col > 0:
        metrics[L.MT_SUM_F] += fv
    series[L.S_F, col] = fv
    if series.shape[0] > 1:
        series[L.S_L, col] = ls
        series[L.S_G, col] = gs
        series[L.S_XBAR, col] = xbar
    if traj.shape[0] > 0:
        for i in range(n):
            traj[col, i] = R[L.GENOME, i]


@njit(cache=True)
def begin_tick_env(R, P, tick, fires, rng, cell_start, cell_items, cell_of, inbox_n, inbox_src,
                   inbox_msg, last_bcast, has_bcast, buf, ftab, gtab, compiled, metrics) -> None:
    """Steps 1-4 of a tick for one environment (step 4b only for compiled landscapes)."""
    motion_env(R, P, cell_start, cell_items, rng, tick)
    build_grid(R, P, cell_start, cell_items, cell_of)
    metrics[L.MT_LOOPS] += clocks_env(R, P, tick, fires, rng)
    if compiled:
        metrics[L.MT_OVERFLOW] += measure_broadcast_env(R, P, cell_start, cell_items, fires, ftab,
                                                        gtab, rng, buf, inbox_n, inbox_src,
                                                        inbox_msg, last_bcast, has_bcast)
    else:
        measure_env(R, P, cell_start, cell_items, fires, ftab, gtab, compiled, rng, buf)
