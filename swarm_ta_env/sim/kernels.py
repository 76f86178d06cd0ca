"""The compiled dynamics: ONE implementation of SPEC sections 1-2, per environment.

Each ``*_env`` function advances one environment, reading its named state
(:mod:`swarm_ta_env.sim.state`: ``s`` an EnvState, ``p`` its Params, ``land`` its Landscape); the
neighbour grid lives in :mod:`swarm_ta_env.sim.grid`, the measurement and messages in
:mod:`swarm_ta_env.sim.comms`, the tick sequence with a compiled policy in
:mod:`swarm_ta_env.sim.ticks`, and :mod:`swarm_ta_env.sim.batch_kernels` runs them over a batch
(``prange`` over environments, which share nothing). Everything else (the PettingZoo env, the
SB3 adapter, the fused rule-based runner) goes through :class:`swarm_ta_env.SwarmEngine`.

Order of one tick (tick k takes the world from t = k dt to (k + 1) dt):
  1. motion: every robot's obstacle flag is computed from the start-of-tick positions (and,
     for a robot whose turn ends this tick, its post-rotation heading); then, robot by robot
     in index order, FORWARD robots either start a turn (on an obstacle or an expired timer;
     they do not move that tick) or move speed * dt and are clamped into the arena; TURN
     robots rotate, and when their timer ends either go FORWARD (nothing ahead) or draw a
     fresh turn timer, keeping their turning direction.
  2. the neighbour grid is brought up to the new positions (rebuilt when a robot changed cell);
  3. clocks: async countdowns lose dt; a robot whose countdown is <= 0 fires (at most once)
     and adds one Exp(loop_mean) draw; sync robots fire when k % period_ticks == 0;
  4. each firing robot, in index order, measures Pi_n from the current genomes of the robots
     within range (itself included; the local mean is summed in index order) and broadcasts
     (x_n, Pi_n, y_n, rho_n), delivered by the message model (one function each in
     :data:`swarm_ta_env.sim.comms.MODEL_FUNCTIONS`): "inbox", to the others in range, whose
     inboxes keep the latest message per sender in order of first arrival; or "snapshot",
     after all broadcasts each firing robot's inbox is filled with the last broadcast of every
     robot now in range;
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

from swarm_ta_env.scenarios import mixture_value
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.comms import (
    broadcast_env,
    measure_broadcast_env,
    measure_broadcast_inlined,
    measure_env,
)
from swarm_ta_env.sim.grid import build_grid, gather, refresh_grid
from swarm_ta_env.sim.rng import exponential, uniform_open
from swarm_ta_env.sim.state import EnvState, Grid, Landscape, Params, Robots

__all__ = ["apply_env", "begin_tick_env", "broadcast_env", "build_grid", "clocks_env",
           "end_tick_env", "gather", "measure_broadcast_env", "measure_env", "motion_env",
           "motion_plain_range",
           "obstacle_ahead", "record_env", "reset_env", "start_env"]


@njit(cache=True, _nrt=False)
def reset_env(r: Robots, p: Params, rng: np.ndarray) -> None:
    """Initial state: uniform positions and headings, genomes U(init_genome_low,
    init_genome_high) (by default U(0, 1)), y uniform on {-1, +1}."""
    side = p.side
    for f in r:
        f[:] = 0.0
    for i in range(r.pos_x.shape[0]):
        r.pos_x[i] = side * uniform_open(rng)
        r.pos_y[i] = side * uniform_open(rng)
        r.heading[i] = 2.0 * math.pi * uniform_open(rng)
        r.genome[i] = p.init_lo + (p.init_hi - p.init_lo) * uniform_open(rng)
        r.msg_y[i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
        r.motion[i] = L.FORWARD
        r.motion_timer[i] = exponential(rng, p.fwd_mean)
        r.turn_dir[i] = 1.0
        r.head_cos[i] = math.cos(r.heading[i])
        r.head_sin[i] = math.sin(r.heading[i])
        r.safe_until[i] = -1.0
        if not p.sync:
            r.clock[i] = exponential(rng, p.loop_mean)


@njit(cache=True, _nrt=False)
def start_env(s: EnvState, p: Params, land: Landscape) -> None:
    """A new episode for one environment: initial robots (:func:`reset_env`), the grid, empty
    inboxes, zeroed metrics, and (compiled landscapes) the f(x_n) cache."""
    r = s.robots
    reset_env(r, p, s.rng)
    build_grid(r, p, s.grid)
    s.inbox.count[:] = 0
    s.inbox.has_last[:] = False
    s.metrics[:] = 0.0
    if land.compiled:
        genome, f_cache, ftab = r.genome, r.f_cache, land.ftab
        for i in range(genome.shape[0]):
            f_cache[i] = mixture_value(ftab, genome[i])


@njit(cache=True, inline="always", _nrt=False)
def obstacle_ahead(px_all: np.ndarray, py_all: np.ndarray, cell_x: np.ndarray, cell_y: np.ndarray,
                   safe_until: np.ndarray, p: Params, cell_start: np.ndarray,
                   cell_items: np.ndarray, i: int, hx: float, hy: float, tick: int) -> bool:
    """True if the point sense_range ahead (unit heading (hx, hy)) lies outside the arena, or
    another robot's centre is within sense_range (and not at distance 0) and within the
    sensing half-angle.

    Arrays are one environment's robot positions, its grid's positions in cell order,
    safe_until and its grid (plain arrays:
    this runs per robot and tick, and a call that passes whole records costs more than the
    scan; inlined, since even these arrays cost a call of ~60 arguments). The neighbour
    scan is skipped while ``tick < safe_until[i]``: each scan records the
    nearest distance d of any robot in the 3 x 3 cell block (capped at the cell width, beyond
    which nobody can be) and, since two robots close in by at most 2 speed dt per tick, no
    robot can be within sense_range for the next (d - r) / (2 speed dt) ticks. The result is
    identical to scanning every tick (tested against the reference simulator)."""
    side = p.side
    rs = p.sense_r
    xi = px_all[i]
    yi = py_all[i]
    px = xi + rs * hx
    py = yi + rs * hy
    if px < 0.0 or px > side or py < 0.0 or py > side:
        return True
    if tick < safe_until[i]:
        return False
    cw = p.cell_w
    ncx = p.ncx
    cx = min(int(xi / cw), ncx - 1)
    cy = min(int(yi / cw), ncx - 1)
    r2 = rs * rs
    cosa = p.sense_cos
    dmin2 = cw * cw
    hit = False
    y0 = max(cy - 1, 0)
    y1 = min(cy + 2, ncx)
    for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):  # a column's three cells: one run
        for t in range(cell_start[gx * ncx + y0], cell_start[gx * ncx + y1]):
            if cell_items[t] == i:
                continue
            dx = cell_x[t] - xi
            dy = cell_y[t] - yi
            d2 = dx * dx + dy * dy
            if d2 < dmin2:
                dmin2 = d2
            if d2 > 0.0 and d2 <= r2 and dx * hx + dy * hy >= cosa * math.sqrt(d2):
                hit = True
    safe_until[i] = tick + (math.sqrt(dmin2) - rs - 1e-9) / (2.0 * p.speed * p.dt)
    return hit


# what a robot's motion step leaves to draw (see :func:`motion_step`)
NO_DRAW = 0
START_TURN = 1  # FORWARD -> TURN: turning direction, then the turn's duration
END_TURN = 2  # TURN ended with nothing ahead -> FORWARD: an Exp FORWARD timer
TURN_AGAIN = 3  # TURN ended with an obstacle ahead: a fresh turn duration


@njit(cache=True, inline="always", _nrt=False)
def motion_step(r: tuple, p: Params, g: tuple, i: int, tick: int) -> int:
    """Step 1 for robot i without its random draws: the obstacle flag from the start-of-tick
    positions (robot i's own, not yet moved, and the others' as the grid holds them), then a
    FORWARD move or a turn's rotation; returns what is left to draw (``NO_DRAW`` ...).
    Robot i writes only its own fields, so robots may run in any order or in parallel.
    ``r``, ``g``: the arrays of :func:`motion_arrays`."""
    motion, timer, ahead, heading, turn_dir, px, py, hc, hs, safe = r
    cs, ci, gx, gy = g
    dt = p.dt
    if motion[i] == L.FORWARD:
        hit = obstacle_ahead(px, py, gx, gy, safe, p, cs, ci, i, hc[i], hs[i], tick)
        ahead[i] = 1.0 if hit else 0.0
        if hit or timer[i] <= 0.0:
            return START_TURN
        step = p.speed * dt
        side = p.side
        px[i] = min(max(px[i] + step * hc[i], 0.0), side)
        py[i] = min(max(py[i] + step * hs[i], 0.0), side)
        timer[i] -= dt
        return NO_DRAW
    dturn = p.omega * dt
    if timer[i] - dt <= 0.0:  # the turn ends: look along the post-rotation heading
        h = heading[i] + turn_dir[i] * dturn
        hit = obstacle_ahead(px, py, gx, gy, safe, p, cs, ci, i, math.cos(h), math.sin(h), tick)
        ahead[i] = 1.0 if hit else 0.0
    else:
        ahead[i] = 0.0
    heading[i] += turn_dir[i] * dturn
    timer[i] -= dt
    if timer[i] <= 0.0:
        return END_TURN if ahead[i] == 0.0 else TURN_AGAIN
    return NO_DRAW


@njit(cache=True, inline="always", _nrt=False)
def motion_draw(r: tuple, p: Params, rng: np.ndarray, i: int, code: int) -> None:
    """The random draws :func:`motion_step` left for robot i (``code``), from the stream."""
    motion, timer, _, heading, turn_dir, _, _, hc, hs, _ = r
    if code == START_TURN:
        motion[i] = L.TURN
        turn_dir[i] = 1.0 if uniform_open(rng) < 0.5 else -1.0
        timer[i] = p.turn_max * uniform_open(rng)
    elif code == END_TURN:
        motion[i] = L.FORWARD
        timer[i] = exponential(rng, p.fwd_mean)
        hc[i] = math.cos(heading[i])
        hs[i] = math.sin(heading[i])
    elif code == TURN_AGAIN:
        timer[i] = p.turn_max * uniform_open(rng)


@njit(cache=True, inline="always", _nrt=False)
def motion_arrays(r: Robots, g: Grid) -> tuple:
    """The arrays of :func:`motion_step`, taken out of the records once per tick."""
    return ((r.motion, r.motion_timer, r.ahead, r.heading, r.turn_dir, r.pos_x, r.pos_y,
             r.head_cos, r.head_sin, r.safe_until), (g.start, g.items, g.x, g.y))


@njit(cache=True, _nrt=False)
def motion_plain_range(r: tuple, p: Params, tick: int, lo: int, hi: int, rest: np.ndarray) -> int:
    """The motion steps of robots lo .. hi - 1 that are certain to be plain, in one tight pass:
    a FORWARD robot whose probe point lies inside the arena, whose ``safe_until`` horizon still
    holds (no scan) and whose timer has not run out moves and counts down; a TURN robot whose
    turn does not end this tick rotates and counts down. Each writes exactly what
    :func:`motion_step` would write (the same expressions) and needs no draw. Every other robot
    (about 6 % at the paper's density: a scan, a turn's start or end) is left untouched and
    listed, in index order, in ``rest[lo:lo + k]``; returns k (they need :func:`motion_step`).

    Measured against the one-pass loop, motion phase only, in one process: 0.34-0.57 of its
    time at N = 20 to 100,000. Branch-free forms of this pass (selects, or exact arithmetic
    blends) measured slower than these two well-predicted branches."""
    motion, timer, ahead, heading, turn_dir, px, py, hc, hs, safe = r
    dt = p.dt
    side = p.side
    rs = p.sense_r
    step = p.speed * dt
    dturn = p.omega * dt
    now = float(tick)
    k = lo
    for i in range(lo, hi):
        t = timer[i]
        if motion[i] == L.FORWARD:
            x = px[i]
            y = py[i]
            cx = hc[i]
            cy = hs[i]
            qx = x + rs * cx
            qy = y + rs * cy
            if (qx >= 0.0 and qx <= side and qy >= 0.0 and qy <= side and now < safe[i]
                    and t > 0.0):
                px[i] = min(max(x + step * cx, 0.0), side)
                py[i] = min(max(y + step * cy, 0.0), side)
                timer[i] = t - dt
                ahead[i] = 0.0
                continue
        elif t - dt > 0.0:
            heading[i] += turn_dir[i] * dturn
            timer[i] = t - dt
            ahead[i] = 0.0
            continue
        rest[k] = i
        k += 1
    return k - lo


@njit(cache=True, _nrt=False)
def motion_env(r: Robots, p: Params, g: Grid, rng: np.ndarray, tick: int) -> None:
    """Step 1 of a tick: the random-walk state machine of every robot, each robot's draws right
    after its step, in index order (cos / sin of the heading are cached in head_cos / head_sin
    and refreshed when a turn ends). Obstacles are seen at the start-of-tick positions: the
    grid's copy, which the moves of this tick do not change. The plain steps run first in one
    pass (:func:`motion_plain_range`; they draw nothing), then the other robots' steps and
    draws, in index order (``g.buf`` holds their list: the grid's gather is not in use)."""
    ra, ga = motion_arrays(r, g)
    rest = g.buf
    k = motion_plain_range(ra, p, tick, 0, r.pos_x.shape[0], rest)
    for a in range(k):
        i = rest[a]
        code = motion_step(ra, p, ga, i, tick)
        if code != NO_DRAW:
            motion_draw(ra, p, rng, i, code)


@njit(cache=True, inline="always", _nrt=False)
def clocks_env(r: Robots, p: Params, tick: int, fires: np.ndarray, rng: np.ndarray) -> int:
    """Step 3: which robots' control loops fire this tick; returns how many."""
    n = r.clock.shape[0]
    count = 0
    if p.sync:
        now = (tick % p.period_ticks) == 0
        for i in range(n):
            fires[i] = now
        return n if now else 0
    dt = p.dt
    mean = p.loop_mean
    clock = r.clock
    for i in range(n):
        clock[i] -= dt
        if clock[i] <= 0.0:
            fires[i] = True
            clock[i] += exponential(rng, mean)
            count += 1
        else:
            fires[i] = False
    return count


@njit(cache=True, inline="always", _nrt=False)
def apply_env(s: EnvState, land: Landscape, new_x: np.ndarray, new_y: np.ndarray,
              new_rho: np.ndarray) -> None:
    """Step 6a: firing robots adopt the policy's genome and message fields, clear inboxes."""
    r, fires, count = s.robots, s.fires, s.inbox.count
    genome, msg_y, msg_rho, f_cache, ftab = r.genome, r.msg_y, r.msg_rho, r.f_cache, land.ftab
    compiled = land.compiled
    for i in range(fires.shape[0]):
        if not fires[i]:
            continue
        genome[i] = new_x[i]
        msg_y[i] = 1.0 if new_y[i] >= 0.0 else -1.0
        msg_rho[i] = new_rho[i]
        count[i] = 0
        if compiled:
            f_cache[i] = mixture_value(ftab, new_x[i])


@njit(cache=True, inline="always", _nrt=False)
def record_env(s: EnvState, p: Params, land: Landscape, g_value: float, col: int) -> None:
    """Step 6b: noise-free L, G, F of the true swarm at column ``col`` (0 = reset);
    ``g_value`` is g(xbar) for a landscape that is not compiled."""
    metrics, series, traj = s.metrics, s.series, s.traj
    genome, f_cache = s.robots.genome, s.robots.f_cache
    n = genome.shape[0]
    ls = 0.0
    xs = 0.0
    for i in range(n):
        ls += f_cache[i]
        xs += genome[i]
    xbar = xs / n
    gv = mixture_value(land.gtab, xbar) if land.compiled else g_value
    gs = n * gv
    w = p.w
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
            traj[col, i] = genome[i]


@njit(cache=True, _nrt=False)
def begin_tick_env(s: EnvState, p: Params, land: Landscape, tick: int) -> None:
    """Steps 1-4 of tick ``tick`` for one environment (step 4b only for compiled landscapes:
    otherwise Python computes Pi, then :func:`broadcast_env` runs). The grid, clocks and
    measurement steps are inlined here (as apply and record are in :func:`end_tick_env`):
    numba passes a record as its arrays' fields, on the stack, so a call taking ``s`` copies
    some 270 words, which at N = 20 cost as much as a step's own work."""
    r = s.robots
    motion_env(r, p, s.grid, s.rng, tick)
    refresh_grid(r, p, s.grid)
    s.metrics[L.MT_LOOPS] += clocks_env(r, p, tick, s.fires, s.rng)
    if land.compiled:
        s.metrics[L.MT_OVERFLOW] += measure_broadcast_inlined(s, p, land)
    else:
        measure_env(s, p, land)


@njit(cache=True, _nrt=False)
def end_tick_env(s: EnvState, p: Params, land: Landscape, new_x: np.ndarray, new_y: np.ndarray,
                 new_rho: np.ndarray, tick: int) -> None:
    """Step 6 of tick ``tick`` for a compiled landscape: apply, then record column tick + 1."""
    apply_env(s, land, new_x, new_y, new_rho)
    record_env(s, p, land, 0.0, tick + 1)
