"""The compiled dynamics: ONE implementation of SPEC sections 1-2, per environment.

Each ``*_env`` function advances one environment (its slices of the packed arrays of
:mod:`swarm_ta_env.layout`); the ``*_batch`` functions run them over a batch in parallel
(``prange`` over environments, which share nothing). Everything else (the engine class, the
PettingZoo env, the SB3 adapter, the fused rule-based runner) calls these.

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
from numba import njit, prange

from swarm_ta_env import layout as L
from swarm_ta_env.rng import exponential, normal, uniform_open
from swarm_ta_env.scenarios import mixture_value


@njit(cache=True)
def reset_env(R: np.ndarray, P: np.ndarray, rng: np.ndarray) -> None:
    """Initial state: uniform positions, headings and genomes, y uniform on {-1, +1}."""
    side = P[L.P_SIDE]
    n = R.shape[1]
    R[:, :] = 0.0
    for i in range(n):
        R[L.POS_X, i] = side * uniform_open(rng)
        R[L.POS_Y, i] = side * uniform_open(rng)
        R[L.HEADING, i] = 2.0 * math.pi * uniform_open(rng)
        R[L.GENOME, i] = uniform_open(rng)
        R[L.MSG_Y, i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
        R[L.MOTION, i] = L.FORWARD
        R[L.MOTION_TIMER, i] = exponential(rng, P[L.P_FWD_MEAN])
        R[L.TURN_DIR, i] = 1.0
        if P[L.P_SYNC] == 0.0:
            R[L.CLOCK, i] = exponential(rng, P[L.P_LOOP_MEAN])


@njit(cache=True)
def build_grid(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
               cell_of: np.ndarray) -> None:
    """Bucket robots into square cells of width >= max(comm, sense range) (counting sort;
    robots stay in index order inside a cell)."""
    n = R.shape[1]
    cw = P[L.P_CELL_W]
    ncx = int(P[L.P_NCX])
    ncell = ncx * ncx
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        cx = min(int(R[L.POS_X, i] / cw), ncx - 1)
        cy = min(int(R[L.POS_Y, i] / cw), ncx - 1)
        c = cx * ncx + cy
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    # fill (cell_start[c] runs to the end of cell c), then shift the starts back
    for i in range(n):
        c = cell_of[i]
        cell_items[cell_start[c]] = i
        cell_start[c] += 1
    for c in range(ncell, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0


@njit(cache=True)
def gather(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
           i: int, radius: float, buf: np.ndarray) -> int:
    """Write into ``buf`` the indices (ascending) of the robots whose centre is within
    ``radius`` (inclusive) of robot ``i``'s, ``i`` itself included; return their count.
    ``radius`` must not exceed the cell width."""
    cw = P[L.P_CELL_W]
    ncx = int(P[L.P_NCX])
    xi = R[L.POS_X, i]
    yi = R[L.POS_Y, i]
    cx = min(int(xi / cw), ncx - 1)
    cy = min(int(yi / cw), ncx - 1)
    r2 = radius * radius
    k = 0
    for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
        for gy in range(max(cy - 1, 0), min(cy + 2, ncx)):
            c = gx * ncx + gy
            for t in range(cell_start[c], cell_start[c + 1]):
                j = cell_items[t]
                dx = R[L.POS_X, j] - xi
                dy = R[L.POS_Y, j] - yi
                if dx * dx + dy * dy <= r2:
                    buf[k] = j
                    k += 1
    for a in range(1, k):  # insertion sort: lists are short
        v = buf[a]
        b = a - 1
        while b >= 0 and buf[b] > v:
            buf[b + 1] = buf[b]
            b -= 1
        buf[b + 1] = v
    return k


@njit(cache=True)
def obstacle_ahead(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                   i: int, heading: float) -> bool:
    """True if the point sense_range ahead lies outside the arena, or another robot's centre is
    within sense_range (and not at distance 0) and within the sensing half-angle."""
    side = P[L.P_SIDE]
    r = P[L.P_SENSE_R]
    hx = math.cos(heading)
    hy = math.sin(heading)
    xi = R[L.POS_X, i]
    yi = R[L.POS_Y, i]
    px = xi + r * hx
    py = yi + r * hy
    if px < 0.0 or px > side or py < 0.0 or py > side:
        return True
    cw = P[L.P_CELL_W]
    ncx = int(P[L.P_NCX])
    cx = min(int(xi / cw), ncx - 1)
    cy = min(int(yi / cw), ncx - 1)
    r2 = r * r
    cosa = P[L.P_SENSE_COS]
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
                if d2 > 0.0 and d2 <= r2 and dx * hx + dy * hy >= cosa * math.sqrt(d2):
                    return True
    return False


@njit(cache=True)
def motion_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
               rng: np.ndarray) -> None:
    """Step 1 of a tick: the random-walk state machine of every robot."""
    n = R.shape[1]
    dt = P[L.P_DT]
    step = P[L.P_SPEED] * dt
    dturn = P[L.P_OMEGA] * dt
    side = P[L.P_SIDE]
    for i in range(n):
        if R[L.MOTION, i] == L.FORWARD:
            R[L.AHEAD, i] = 1.0 if obstacle_ahead(R, P, cell_start, cell_items, i, R[L.HEADING, i]) else 0.0
        elif R[L.MOTION_TIMER, i] - dt <= 0.0:
            h = R[L.HEADING, i] + R[L.TURN_DIR, i] * dturn
            R[L.AHEAD, i] = 1.0 if obstacle_ahead(R, P, cell_start, cell_items, i, h) else 0.0
        else:
            R[L.AHEAD, i] = 0.0
    for i in range(n):
        if R[L.MOTION, i] == L.FORWARD:
            if R[L.AHEAD, i] != 0.0 or R[L.MOTION_TIMER, i] <= 0.0:
                R[L.MOTION, i] = L.TURN
                R[L.TURN_DIR, i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
                R[L.MOTION_TIMER, i] = P[L.P_TURN_MAX] * uniform_open(rng)
            else:
                h = R[L.HEADING, i]
                R[L.POS_X, i] = min(max(R[L.POS_X, i] + step * math.cos(h), 0.0), side)
                R[L.POS_Y, i] = min(max(R[L.POS_Y, i] + step * math.sin(h), 0.0), side)
                R[L.MOTION_TIMER, i] -= dt
        else:
            R[L.HEADING, i] += R[L.TURN_DIR, i] * dturn
            R[L.MOTION_TIMER, i] -= dt
            if R[L.MOTION_TIMER, i] <= 0.0:
                if R[L.AHEAD, i] == 0.0:
                    R[L.MOTION, i] = L.FORWARD
                    R[L.MOTION_TIMER, i] = exponential(rng, P[L.P_FWD_MEAN])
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
def measure_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                fires: np.ndarray, ftab: np.ndarray, gtab: np.ndarray, compiled: bool,
                rng: np.ndarray, buf: np.ndarray) -> None:
    """Step 4a: local mean genome, noise draws and (compiled landscapes) Pi of firing robots."""
    n = R.shape[1]
    noise = P[L.P_NOISE]
    w = P[L.P_W]
    for i in range(n):
        if not fires[i]:
            continue
        k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
        s = 0.0
        for a in range(k):
            s += R[L.GENOME, buf[a]]
        xbar = s / k
        R[L.XBAR_LOCAL, i] = xbar
        R[L.N_IN_RANGE, i] = k
        if noise > 0.0:
            R[L.NOISE_F, i] = normal(rng, 0.0, noise)
            R[L.NOISE_G, i] = normal(rng, 0.0, noise)
        if compiled:
            fv = mixture_value(ftab, R[L.GENOME, i]) + R[L.NOISE_F, i]
            gv = mixture_value(gtab, xbar) + R[L.NOISE_G, i]
            R[L.PI, i] = (1.0 - w) * fv + w * gv


@njit(cache=True)
def broadcast_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                  fires: np.ndarray, inbox_n: np.ndarray, inbox_src: np.ndarray,
                  inbox_msg: np.ndarray, last_bcast: np.ndarray, has_bcast: np.ndarray,
                  buf: np.ndarray) -> int:
    """Step 4b: broadcasts of the firing robots into the inboxes; returns messages dropped."""
    n = R.shape[1]
    cap = inbox_src.shape[1]
    dropped = 0
    snapshot = P[L.P_SNAPSHOT] != 0.0
    for i in range(n):
        if not fires[i]:
            continue
        last_bcast[i, L.M_X] = R[L.GENOME, i]
        last_bcast[i, L.M_PI] = R[L.PI, i]
        last_bcast[i, L.M_Y] = R[L.MSG_Y, i]
        last_bcast[i, L.M_RHO] = R[L.MSG_RHO, i]
        has_bcast[i] = True
        if snapshot:
            continue
        k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
        for a in range(k):
            j = buf[a]
            if j == i:
                continue
            m = inbox_n[j]
            slot = m
            for s in range(m):
                if inbox_src[j, s] == i:
                    slot = s
                    break
            if slot == m:
                if m >= cap:
                    dropped += 1
                    continue
                inbox_n[j] = m + 1
                inbox_src[j, slot] = i
            for f in range(L.N_MSG):
                inbox_msg[j, slot, f] = last_bcast[i, f]
    if snapshot:
        for i in range(n):
            if not fires[i]:
                continue
            k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
            m = 0
            for a in range(k):
                j = buf[a]
                if j == i or not has_bcast[j]:
                    continue
                if m >= cap:
                    dropped += 1
                    continue
                inbox_src[i, m] = j
                for f in range(L.N_MSG):
                    inbox_msg[i, m, f] = last_bcast[j, f]
                m += 1
            inbox_n[i] = m
    return dropped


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
    motion_env(R, P, cell_start, cell_items, rng)
    build_grid(R, P, cell_start, cell_items, cell_of)
    metrics[L.MT_LOOPS] += clocks_env(R, P, tick, fires, rng)
    measure_env(R, P, cell_start, cell_items, fires, ftab, gtab, compiled, rng, buf)
    if compiled:
        metrics[L.MT_OVERFLOW] += broadcast_env(R, P, cell_start, cell_items, fires, inbox_n,
                                                inbox_src, inbox_msg, last_bcast, has_bcast, buf)


# ---------------------------------------------------------------- batched entry points


@njit(cache=True, parallel=True)
def reset_batch(robots, P, rng, cell_start, cell_items, cell_of, inbox_n, has_bcast, metrics,
                ftab, compiled):
    for b in prange(robots.shape[0]):
        reset_env(robots[b], P, rng[b])
        build_grid(robots[b], P, cell_start[b], cell_items[b], cell_of[b])
        inbox_n[b, :] = 0
        has_bcast[b, :] = False
        metrics[b, :] = 0.0
        if compiled:
            for i in range(robots.shape[2]):
                robots[b, L.F_CACHE, i] = mixture_value(ftab, robots[b, L.GENOME, i])


@njit(cache=True, parallel=True)
def begin_tick_batch(robots, P, tick, fires, rng, cell_start, cell_items, cell_of, inbox_n,
                     inbox_src, inbox_msg, last_bcast, has_bcast, buf, ftab, gtab, compiled,
                     metrics):
    for b in prange(robots.shape[0]):
        begin_tick_env(robots[b], P, tick, fires[b], rng[b], cell_start[b], cell_items[b],
                       cell_of[b], inbox_n[b], inbox_src[b], inbox_msg[b], last_bcast[b],
                       has_bcast[b], buf[b], ftab, gtab, compiled, metrics[b])


@njit(cache=True, parallel=True)
def broadcast_batch(robots, P, fires, cell_start, cell_items, inbox_n, inbox_src, inbox_msg,
                    last_bcast, has_bcast, buf, metrics):
    for b in prange(robots.shape[0]):
        metrics[b, L.MT_OVERFLOW] += broadcast_env(robots[b], P, cell_start[b], cell_items[b],
                                                   fires[b], inbox_n[b], inbox_src[b],
                                                   inbox_msg[b], last_bcast[b], has_bcast[b], buf[b])


@njit(cache=True, parallel=True)
def apply_batch(robots, fires, new_x, new_y, new_rho, inbox_n, ftab, compiled):
    for b in prange(robots.shape[0]):
        apply_env(robots[b], fires[b], new_x[b], new_y[b], new_rho[b], inbox_n[b], ftab, compiled)


@njit(cache=True, parallel=True)
def record_batch(robots, P, gtab, compiled, g_values, col, metrics, series, traj):
    for b in prange(robots.shape[0]):
        record_env(robots[b], P, gtab, compiled, g_values[b], col, metrics[b], series[b], traj[b])


# Serial twins for a batch of one (the PettingZoo env, animations): a parallel launch wakes
# every worker thread each call, which costs more than a tick of one environment.


@njit(cache=True)
def reset_one(robots, P, rng, cell_start, cell_items, cell_of, inbox_n, has_bcast, metrics, ftab,
              compiled):
    reset_env(robots[0], P, rng[0])
    build_grid(robots[0], P, cell_start[0], cell_items[0], cell_of[0])
    inbox_n[0, :] = 0
    has_bcast[0, :] = False
    metrics[0, :] = 0.0
    if compiled:
        for i in range(robots.shape[2]):
            robots[0, L.F_CACHE, i] = mixture_value(ftab, robots[0, L.GENOME, i])


@njit(cache=True)
def begin_tick_one(robots, P, tick, fires, rng, cell_start, cell_items, cell_of, inbox_n,
                   inbox_src, inbox_msg, last_bcast, has_bcast, buf, ftab, gtab, compiled, metrics):
    begin_tick_env(robots[0], P, tick, fires[0], rng[0], cell_start[0], cell_items[0], cell_of[0],
                   inbox_n[0], inbox_src[0], inbox_msg[0], last_bcast[0], has_bcast[0], buf[0],
                   ftab, gtab, compiled, metrics[0])


@njit(cache=True)
def broadcast_one(robots, P, fires, cell_start, cell_items, inbox_n, inbox_src, inbox_msg,
                  last_bcast, has_bcast, buf, metrics):
    metrics[0, L.MT_OVERFLOW] += broadcast_env(robots[0], P, cell_start[0], cell_items[0], fires[0],
                                               inbox_n[0], inbox_src[0], inbox_msg[0],
                                               last_bcast[0], has_bcast[0], buf[0])


@njit(cache=True)
def apply_one(robots, fires, new_x, new_y, new_rho, inbox_n, ftab, compiled):
    apply_env(robots[0], fires[0], new_x[0], new_y[0], new_rho[0], inbox_n[0], ftab, compiled)


@njit(cache=True)
def record_one(robots, P, gtab, compiled, g_values, col, metrics, series, traj):
    record_env(robots[0], P, gtab, compiled, g_values[0], col, metrics[0], series[0], traj[0])
