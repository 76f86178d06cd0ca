"""Parallelism inside ONE environment, for a batch of one large swarm (issue 12): the same tick
as :mod:`swarm_ta_env.sim.kernels` / :mod:`swarm_ta_env.sim.comms`, split so that the per-robot work
runs on every numba thread while every result stays bit-identical to the serial kernels,
whatever the thread count (tested against the serial path, which is itself tested against the
reference simulator).

How each step of the tick is split (N robots, T threads):

1. motion: every robot's step in parallel (:func:`swarm_ta_env.sim.kernels.motion_step`: robot i
   writes only its own fields and sees the others at their start-of-tick positions, the
   grid's copy), except the random draws: a robot that starts or ends a turn is only marked;
   then ONE serial pass in index order makes exactly the serial kernel's draws (turn
   direction and length, FORWARD timer) from the environment's stream, in the same order.
2. the neighbour grid: serial (a counting sort; a parallel counting sort by chunks of robots
   was no faster on this machine, 0.88 against 0.77 ms at N = 100,000).
3. clocks: the countdowns in parallel; one serial pass takes the firing robots' raw words
   from the stream in index order and lists the robots (``fire_idx``); the Exp values are
   made of those words in parallel (inside step 4's parallel loop, which does not read them).
4. measurement and inbox delivery: the noise draws first, serially, per firing robot in index
   order (f then g, as the serial kernel draws them). The arena is then cut into T stripes of
   cell columns. Thread t walks the firing robots in index order; for each one whose 3 x 3
   cell block touches its stripe it gathers the robots in range (sorted, as the serial kernel
   does), computes xbar and Pi with the same arithmetic, writes the sender's own fields if the
   sender lies in its stripe, and delivers the message to the receivers in its stripe only.
   Every inbox is therefore written by one thread, sender by sender in index order, exactly
   as the serial broadcast writes it; no two threads write the same memory. The data of the
   next senders are prefetched (:mod:`swarm_ta_env.sim.threaded.cache_hints`).
5. the policy: serial (its draws come from one stream in firing order), but beside the
   motion steps of the next tick, which read nothing the policy writes and write nothing it
   reads (:func:`swarm_ta_env.sim.ticks.register_policy` says what a policy may read);
6. apply and record (L and xbar summed in index order: a parallel reduction would round
   differently) serial, beside the next tick's motion draws and grid, which inside a run is
   updated from the robots that changed cell (:func:`swarm_ta_env.sim.grid.update_grid`).

:mod:`swarm_ta_env.sim.threaded.pipeline` runs whole ticks with these steps, the next tick's work
overlapping the end of the current one.

Only the "inbox" message model with a compiled landscape runs step 4 in parallel (this
module's own implementation of that model's delivery); the other models and Python
landscapes use the serial step 4. These functions keep numba's reference counting
(they allocate their scratch), so they take whole records as arguments and never call a
function that returns views of them (see :mod:`swarm_ta_env.sim.state`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from swarm_ta_env.config import MESSAGE_MODELS
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.comms import deliver_to, local_mean, measure_broadcast_env, measure_env, measured_pi
from swarm_ta_env.sim.grid import build_grid, gather
from swarm_ta_env.sim.kernels import (
    NO_DRAW,
    motion_arrays,
    motion_draw,
    motion_plain_range,
    motion_step,
)
from swarm_ta_env.sim.rng import next_u64, normal, uniform_of_word
from swarm_ta_env.sim.state import EnvState, Grid, Landscape, Params, Robots
from swarm_ta_env.sim.threaded.cache_hints import prefetch
from swarm_ta_env.sim.threaded.space_order import N_MOTION

PARALLEL_MODEL = MESSAGE_MODELS["inbox"].code  # the message model whose step 4 runs in parallel here
_AHEAD = 16  # senders (robots) of prefetch distance (at N = 100,000: 15% off the measurement)


@njit(cache=True, inline="always", _nrt=False)
def _hint_block(c: int, ncx: int, cs: np.ndarray, ci: np.ndarray, grid_x: np.ndarray,
                grid_y: np.ndarray, runs: bool) -> None:
    """Cache hints for the gather of a robot in cell ``c``: the ``start`` entries of its
    3 x 3 block's three columns or (``runs``, once those have arrived) the first slots of the
    columns' runs of items and positions (what :func:`swarm_ta_env.sim.grid.gather` reads, in
    two dependent steps: starts, then runs)."""
    cx = c // ncx
    y0 = max(c - cx * ncx - 1, 0)
    for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
        if runs:
            first = cs[gx * ncx + y0]
            prefetch(ci, first)
            prefetch(grid_x, first)
            prefetch(grid_y, first)
        else:
            prefetch(cs, gx * ncx + y0)


@njit(cache=True, _nrt=False)
def motion_steps_range(r: Robots, p: Params, g: Grid, tick: int, need: np.ndarray,
                       rest: np.ndarray, lo: int, hi: int) -> None:
    """:func:`swarm_ta_env.sim.kernels.motion_step` of robots lo .. hi - 1 (codes into
    ``need``): the plain steps in one pass (:func:`swarm_ta_env.sim.kernels.motion_plain_range`,
    which lists the others in ``rest[lo:]``, int32 scratch), then the others."""
    ra, ga = motion_arrays(r, g)
    for i in range(lo, hi):
        need[i] = NO_DRAW
    k = motion_plain_range(ra, p, tick, lo, hi, rest)
    for a in range(lo, lo + k):
        i = rest[a]
        need[i] = motion_step(ra, p, ga, i, tick)


@njit(cache=True, _nrt=False)
def motion_draws_all(r: Robots, p: Params, g: Grid, rng: np.ndarray, need: np.ndarray) -> None:
    """The draws the steps left, in index order, from the environment's stream."""
    ra, _ = motion_arrays(r, g)
    for i in range(need.shape[0]):
        code = need[i]
        if code != NO_DRAW:
            motion_draw(ra, p, rng, i, code)


@njit(cache=True, parallel=True, _nrt=True)
def motion_par(r: Robots, p: Params, g: Grid, rng: np.ndarray, tick: int, need: np.ndarray,
               rest: np.ndarray, n_chunks: int) -> None:
    """Step 1 (:func:`swarm_ta_env.sim.kernels.motion_env`): the robots' steps in ``n_chunks``
    parallel chunks, then the draws in index order; ``need`` is int8[N], ``rest`` int32[N]
    scratch."""
    n = need.shape[0]
    for t in prange(n_chunks):
        motion_steps_range(r, p, g, tick, need, rest, (t * n) // n_chunks,
                           ((t + 1) * n) // n_chunks)
    motion_draws_all(r, p, g, rng, need)


@njit(cache=True, _nrt=False)
def countdown_range(r: Robots, p: Params, tick: int, fires: np.ndarray, lo: int, hi: int) -> None:
    """Step 3 (:func:`swarm_ta_env.sim.kernels.clocks_env`) for robots lo .. hi - 1 without the
    draws: the async countdowns and ``fires`` (sync: every robot at the period's ticks)."""
    if p.sync:
        now = (tick % p.period_ticks) == 0
        for i in range(lo, hi):
            fires[i] = now
        return
    dt = p.dt
    clock = r.clock
    for i in range(lo, hi):
        clock[i] -= dt
        fires[i] = clock[i] <= 0.0


@njit(cache=True, _nrt=False)
def clock_draws(p: Params, fires: np.ndarray, rng: np.ndarray, fire_idx: np.ndarray,
                words: np.ndarray) -> int:
    """The firing robots in index order into ``fire_idx``, and (async) one raw word each from
    the stream into ``words``, in that order (the serial kernel's draws); returns how many."""
    count = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            if not p.sync:
                words[count] = next_u64(rng)
            fire_idx[count] = i
            count += 1
    return count


@njit(cache=True, _nrt=False)
def clock_values(clock: np.ndarray, p: Params, fire_idx: np.ndarray, words: np.ndarray, lo: int,
                 hi: int) -> None:
    """The Exp(loop_mean) increments of the clocks of firing robots fire_idx[lo:hi], made of
    their words exactly as :func:`swarm_ta_env.sim.rng.exponential` makes them of the stream
    (async only)."""
    if p.sync:
        return
    mean = p.loop_mean
    for a in range(lo, hi):
        clock[fire_idx[a]] += -mean * math.log(uniform_of_word(words[a]))


@njit(cache=True, parallel=True, _nrt=True)
def countdown_par(r: Robots, p: Params, tick: int, fires: np.ndarray, n_chunks: int) -> None:
    """:func:`countdown_range` of every robot, in chunks."""
    n = fires.shape[0]
    for t in prange(n_chunks):
        countdown_range(r, p, tick, fires, (t * n) // n_chunks, ((t + 1) * n) // n_chunks)


@njit(cache=True, parallel=True, _nrt=True)
def clock_values_par(r: Robots, p: Params, fire_idx: np.ndarray, words: np.ndarray, nf: int,
                     n_chunks: int) -> None:
    """:func:`clock_values` of the nf firing robots, in chunks."""
    for t in prange(n_chunks):
        clock_values(r.clock, p, fire_idx, words, (t * nf) // n_chunks, ((t + 1) * nf) // n_chunks)


@njit(cache=True, inline="always", _nrt=False)
def _deliver(i: int, receivers: np.ndarray, n: int, m: np.ndarray, count: np.ndarray,
             sender: np.ndarray, msg: np.ndarray) -> int:
    """Robot i's message ``m`` (x, Pi, y, rho) into the inboxes of ``receivers[:n]``
    (:func:`swarm_ta_env.sim.comms.deliver_to`); returns the messages dropped."""
    dropped = 0
    for q in range(n):
        dropped += deliver_to(count, sender, msg, receivers[q], i, m[0], m[1], m[2], m[3])
    return dropped


@njit(cache=True, parallel=True, _nrt=True)
def measure_broadcast_par(s: EnvState, p: Params, land: Landscape, fire_idx: np.ndarray, nf: int,
                          bufs: np.ndarray, words: np.ndarray, slot_of: np.ndarray) -> int:
    """Steps 4a + 4b (:func:`swarm_ta_env.sim.comms.measure_broadcast_env`, "inbox" model, compiled
    landscape) for the ``nf`` firing robots ``fire_idx[:nf]``, in stripes of cell columns, one
    per row of the int32[T, 3, N] scratch ``bufs``; returns the messages dropped. Each thread
    also adds the clock increments (:func:`clock_values`) of a share of the firing robots
    (``words``: their raw draws), which nothing here reads. A sender's
    messages are delivered after the next sender's gather, so that the receivers' inbox rows
    (prefetched meanwhile) are in cache when written; deliveries keep the senders' order.
    Robot i's position is at ``pos_x[slot_of[i]]`` (the motion fields in space order:
    :mod:`swarm_ta_env.sim.threaded.space_order`; the identity otherwise)."""
    r, g, box, rng = s.robots, s.grid, s.inbox, s.rng
    genome, xbar_local, n_in_range, pi = r.genome, r.xbar_local, r.n_in_range, r.pi
    noise_f, noise_g, msg_y, msg_rho = r.noise_f, r.noise_g, r.msg_y, r.msg_rho
    px, py, cs, ci, cell_of, grid_x, grid_y = (r.pos_x, r.pos_y, g.start, g.items, g.cell_of,
                                                 g.x, g.y)
    count, sender, msg, last, has_last = box.count, box.sender, box.msg, box.last, box.has_last
    clock = r.clock
    noise = p.noise
    if noise > 0.0:  # the serial kernel's draws, in its order
        for a in range(nf):
            i = fire_idx[a]
            noise_f[i] = normal(rng, 0.0, noise)
            noise_g[i] = normal(rng, 0.0, noise)
    w = p.w
    ncx = p.ncx
    comm_r = p.comm_r
    n_stripes = bufs.shape[0]
    drops = np.zeros(n_stripes, dtype=np.int64)
    for t in prange(n_stripes):
        lo = (t * ncx) // n_stripes
        hi = ((t + 1) * ncx) // n_stripes  # this thread's cell columns: lo .. hi - 1
        clock_values(clock, p, fire_idx, words, (t * nf) // n_stripes, ((t + 1) * nf) // n_stripes)
        lists = bufs[t]  # [0]: the gather; [1], [2]: receivers of the last two senders
        buf = lists[0]
        prev_msg = np.empty(L.N_MSG)
        prev = 0
        prev_n = 0
        held = 0  # senders of this stripe so far
        dropped = 0
        for a in range(nf):
            if a + 2 * _AHEAD < nf:  # senders to come: their data lie scattered in memory
                prefetch(cell_of, fire_idx[a + 2 * _AHEAD])
            if a + _AHEAD < nf:
                nxt = fire_idx[a + _AHEAD]
                cn = cell_of[nxt] // ncx
                if lo - 1 <= cn <= hi:  # one this stripe will visit
                    prefetch(px, slot_of[nxt])
                    prefetch(py, slot_of[nxt])
                    prefetch(genome, nxt)
                    prefetch(count, nxt)
                    _hint_block(cell_of[nxt], ncx, cs, ci, grid_x, grid_y, False)
            if a + _AHEAD // 2 < nf:  # nearer ones: their block's starts have arrived
                nxt = fire_idx[a + _AHEAD // 2]
                if lo - 1 <= cell_of[nxt] // ncx <= hi:
                    _hint_block(cell_of[nxt], ncx, cs, ci, grid_x, grid_y, True)
            i = fire_idx[a]
            cx = cell_of[i] // ncx
            if cx < lo - 1 or cx > hi:  # its 3 x 3 block misses the stripe
                continue
            k = gather(px, py, grid_x, grid_y, p, cs, ci, slot_of[i], comm_r, buf)  # ascending robots
            xbar = local_mean(genome, buf, k)
            pv = measured_pi(land, w, genome[i], xbar, noise_f[i], noise_g[i])
            gx, yv, rv = genome[i], msg_y[i], msg_rho[i]
            if lo <= cx < hi:  # the sender is this thread's
                xbar_local[i] = xbar
                n_in_range[i] = k
                pi[i] = pv
                last[i, L.M_X] = gx
                last[i, L.M_PI] = pv
                last[i, L.M_Y] = yv
                last[i, L.M_RHO] = rv
                has_last[i] = True
            cur = 1 + (held % 2)  # this sender's receivers in the stripe, hinted now,
            nr = 0  # delivered after the next sender's gather (in sender order all the same)
            inside = lo < cx < hi - 1  # its whole block is the stripe's: no receiver to test
            for q in range(k):
                j = buf[q]
                if j == i:
                    continue
                if not inside:
                    cj = cell_of[j] // ncx
                    if cj < lo or cj >= hi:
                        continue
                lists[cur, nr] = j
                nr += 1
                prefetch(count, j)
                prefetch(sender, j)
                prefetch(msg, j)
            if held > 0:
                dropped += _deliver(prev, lists[1 + ((held - 1) % 2)], prev_n, prev_msg, count,
                                    sender, msg)
            prev, prev_n = i, nr
            prev_msg[0] = gx
            prev_msg[1] = pv
            prev_msg[2] = yv
            prev_msg[3] = rv
            held += 1
        if held > 0:
            dropped += _deliver(prev, lists[1 + ((held - 1) % 2)], prev_n, prev_msg, count,
                                sender, msg)
        drops[t] = dropped
    return drops.sum()


class Scratch(NamedTuple):
    """Work arrays of the parallel tick (allocated once per call): ``need`` int8[N] (draws
    left by the motion steps), ``rest`` int32[N] (the robots whose step is not plain, listed
    per chunk of motion steps), ``fire_idx`` int32[N] (the firing robots, in index order),
    ``words`` uint64[N] (raw clock draws), ``bufs`` int32[T, 3, N] (per stripe: a gather buffer
    and the receivers of the last two senders), and the grid update's ``movers``,
    ``old_cells``, ``items2`` int32[N] and ``cells`` int32[2 N]
    (:func:`swarm_ta_env.sim.grid.update_grid`), and ``claim`` int64[8], the counter of the chunks
    of motion steps that the threads hand out among themselves
    (:func:`swarm_ta_env.sim.threaded.pipeline.claim_motion_steps`; element 0; the other seven keep other
    data off most of its cache line); the space order's
    (:mod:`swarm_ta_env.sim.threaded.space_order`) ``slot_of`` int32[N] (the identity until a
    run enters space order), and, only when made ``ordered`` (else empty), ``robot_of``,
    ``slot_items``, ``slot_cell``, ``slots2`` int32[N], ``need_robot`` int8[N] (zeros) and
    ``tmp`` float64[N_MOTION, N]; ``stay`` int32[N] (zeros), each robot's (or, in space order,
    slot's) first tick that the grid update must look at
    (:func:`swarm_ta_env.sim.grid.update_grid`)."""

    need: np.ndarray
    rest: np.ndarray
    fire_idx: np.ndarray
    words: np.ndarray
    bufs: np.ndarray
    movers: np.ndarray
    old_cells: np.ndarray
    cells: np.ndarray
    items2: np.ndarray
    claim: np.ndarray
    slot_of: np.ndarray
    robot_of: np.ndarray
    slot_items: np.ndarray
    slot_cell: np.ndarray
    slots2: np.ndarray
    need_robot: np.ndarray
    tmp: np.ndarray
    stay: np.ndarray


@njit(cache=True, _nrt=True)
def make_scratch(n: int, n_threads: int, ordered: bool) -> Scratch:
    """The scratch of a tick of N = ``n`` robots on ``n_threads`` stripes (``ordered``: with
    the space order's arrays)."""
    m = n if ordered else 0
    return Scratch(np.empty(n, dtype=np.int8), np.empty(n, dtype=np.int32),
                   np.empty(n, dtype=np.int32),
                   np.empty(n, dtype=np.uint64),
                   np.empty((max(n_threads, 1), 3, n), dtype=np.int32),
                   np.empty(n, dtype=np.int32), np.empty(n, dtype=np.int32),
                   np.empty(2 * n, dtype=np.int32), np.empty(n, dtype=np.int32),
                   np.zeros(8, dtype=np.int64), np.arange(n).astype(np.int32),
                   np.empty(m, dtype=np.int32), np.empty(m, dtype=np.int32),
                   np.empty(m, dtype=np.int32), np.empty(m, dtype=np.int32),
                   np.zeros(m, dtype=np.int8), np.empty((N_MOTION, m)),
                   np.zeros(n, dtype=np.int32))


@njit(cache=True, _nrt=True)
def begin_steps(s: EnvState, p: Params, land: Landscape, tick: int, w: Scratch) -> int:
    """Steps 1-4 of tick ``tick``; returns the number of firing robots."""
    motion_par(s.robots, p, s.grid, s.rng, tick, w.need, w.rest, w.bufs.shape[0])
    build_grid(s.robots, p, s.grid)
    return fire_and_measure(s, p, land, tick, w, False)


@njit(cache=True, _nrt=True)
def fire_and_measure(s: EnvState, p: Params, land: Landscape, tick: int, w: Scratch,
                     counted: bool) -> int:
    """Steps 3-4 of tick ``tick`` (``counted``: the countdowns already ran); returns the
    number of firing robots."""
    r = s.robots
    n_chunks = w.bufs.shape[0]
    if not counted:
        countdown_par(r, p, tick, s.fires, n_chunks)
    nf = clock_draws(p, s.fires, s.rng, w.fire_idx, w.words)
    s.metrics[L.MT_LOOPS] += nf
    if land.compiled and p.message_model == PARALLEL_MODEL:
        s.metrics[L.MT_OVERFLOW] += measure_broadcast_par(s, p, land, w.fire_idx, nf, w.bufs,
                                                          w.words, w.slot_of)
        return nf
    clock_values_par(r, p, w.fire_idx, w.words, nf, n_chunks)
    if land.compiled:
        s.metrics[L.MT_OVERFLOW] += measure_broadcast_env(s, p, land)
    else:
        measure_env(s, p, land)
    return nf


@njit(cache=True, _nrt=True)
def begin_tick_par(s: EnvState, p: Params, land: Landscape, tick: int, n_threads: int) -> None:
    """Steps 1-4 of tick ``tick`` (:func:`swarm_ta_env.sim.kernels.begin_tick_env`), in parallel
    (``n_threads``: numba's thread count, the number of stripes)."""
    begin_steps(s, p, land, tick, make_scratch(s.fires.shape[0], n_threads, False))
