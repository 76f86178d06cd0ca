"""Whole ticks of ONE large swarm on every thread (issue 12): the steps of
:mod:`swarm_ta_env.sim.threaded.parallel`, with the serial parts of a tick run beside parallel work of the
next one. In :func:`run_ticks_par` tick k + 1 starts while tick k ends::

    [policy(k) | motion steps(k + 1)]   [apply, record(k) | motion draws, grid(k + 1)]
    [positions in cell order + clock countdowns(k + 1)]   clock draws(k + 1)
    [measurement and messages + clock values(k + 1)]

Each bracket is one parallel section whose tasks touch disjoint fields and never draw from the
same stream (in the first, task 0 runs the policy and every thread claims chunks of the motion
steps, the policy's once it is done: :func:`claim_motion_steps`; the second is two tasks):
the policy reads the robots' genome and message fields, the inbox and ``fires``
(:func:`swarm_ta_env.sim.ticks.register_policy`), the motion steps write the motion fields and read
the grid's copy of the start-of-tick positions; apply and record write genomes, messages, inbox
counts and the record, the motion draws and the grid update write the motion fields, the
engine's stream and the grid. So every result equals the serial tick's, bit for bit.

With ``sort_every > 0`` (and the "inbox" message model) a run keeps the motion fields in space
order (:mod:`swarm_ta_env.sim.threaded.space_order`): the motion steps, grid update and positions
run over slots, the motion draws and everything else in robot-index order; the slots are
re-sorted into cell order every ``sort_every`` ticks (after the positions in cell order), and
the motion fields are back in index order when the run returns.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from swarm_ta_env.sim.grid import copy_positions, update_grid
from swarm_ta_env.sim.kernels import apply_env, record_env
from swarm_ta_env.sim.state import EnvState, Grid, Landscape, Params, Robots
from swarm_ta_env.sim.threaded.atomics import fetch_add
from swarm_ta_env.sim.threaded.parallel import (
    PARALLEL_MODEL,
    Scratch,
    begin_steps,
    countdown_range,
    fire_and_measure,
    make_scratch,
    motion_draws_all,
    motion_steps_range,
)
from swarm_ta_env.sim.threaded.space_order import (
    copy_positions_slots,
    enter_space_order,
    leave_space_order,
    mark_draws,
    motion_draws_slots,
    rebuild_grid_slots,
    resort,
    update_grid_slots,
)
from swarm_ta_env.sim.ticks import policy_act

CHUNK = 2048  # robots per claimed chunk of motion steps at most: ~0.1 ms of work


@njit(cache=True, _nrt=False)
def claim_motion_steps(r: Robots, p: Params, g: Grid, tick: int, w: Scratch,
                       ordered: bool) -> None:
    """Motion steps (:func:`swarm_ta_env.sim.threaded.parallel.motion_steps_range`) of the chunks of robots
    that this thread claims from ``w.claim[0]`` (chunk numbers handed out by
    :func:`swarm_ta_env.sim.threaded.atomics.fetch_add`; the caller zeroes it), until none is left: chunks
    of :data:`CHUNK` robots, or N / 16 (at least 16) when that is smaller, so a small swarm
    is still shared out. A robot's step writes only its own fields, so which thread steps
    which chunk changes no value. ``ordered``: over slots (``g`` the grid with the slots of its
    entries as items), each chunk's draws then marked per robot
    (:func:`swarm_ta_env.sim.threaded.space_order.mark_draws`)."""
    n = w.need.shape[0]
    size = min(CHUNK, max(n // 16, 16))
    while True:
        lo = fetch_add(w.claim, 0, 1) * size
        if lo >= n:
            return
        hi = min(lo + size, n)
        motion_steps_range(r, p, g, tick, w.need, w.rest, lo, hi)
        if ordered:
            mark_draws(w.need, w.robot_of, w.need_robot, lo, hi)


@njit(cache=True, _nrt=False)
def _overlap_task(t: int, pol: tuple, robots: Robots, fires: np.ndarray, rng: np.ndarray,
                  grid: Grid, inbox: tuple, metrics: np.ndarray, series: np.ndarray,
                  traj: np.ndarray, p: Params, tick: int, out: np.ndarray, w: Scratch,
                  steps: bool, mgrid: Grid, ordered: bool) -> None:
    """Task t of :func:`_decide_and_move`: 0 is the policy at tick ``tick``, then every task
    claims chunks of the next tick's motion steps until all are done (so the thread that ran
    the policy steps fewer robots, however long the policy took). (The environment comes in
    its parts: a parallel loop takes no nested records; ``mgrid`` is the grid the motion steps
    read: ``grid``, or in space order the same grid with the slots of its entries as items.)"""
    if t == 0:
        s = EnvState(robots, fires, rng, grid, inbox, metrics, series, traj)
        policy_act(pol, s, tick, out)
    if steps:
        claim_motion_steps(robots, p, mgrid, tick + 1, w, ordered)


@njit(cache=True, parallel=True, _nrt=True)
def _decide_and_move(pol: tuple, robots: Robots, fires: np.ndarray, rng: np.ndarray, grid: Grid,
                     inbox: tuple, metrics: np.ndarray, series: np.ndarray, traj: np.ndarray,
                     p: Params, tick: int, out: np.ndarray, w: Scratch, steps: bool,
                     mgrid: Grid, ordered: bool) -> None:
    """The policy of tick ``tick`` beside the next tick's motion steps (one task per thread,
    at least two: task 0 decides, then every task claims chunks of motion steps): they touch
    disjoint fields (see :func:`swarm_ta_env.sim.ticks.register_policy`), and
    neither draws from the engine's stream. (The environment comes in its parts, as
    arguments: numba's parallel loops cannot take a nested record.)"""
    w.claim[0] = 0
    for t in prange(max(w.bufs.shape[0], 2)):  # one task per thread: all claim motion steps
        _overlap_task(t, pol, robots, fires, rng, grid, inbox, metrics, series, traj, p, tick,
                      out, w, steps, mgrid, ordered)


@njit(cache=True, parallel=True, _nrt=True)
def _positions_and_countdown(r: Robots, g: Grid, p: Params, tick: int, fires: np.ndarray,
                             n_chunks: int, w: Scratch, ordered: bool) -> None:
    """The grid's positions in cell order (:func:`swarm_ta_env.sim.grid.copy_positions`, or
    ``ordered``: :func:`swarm_ta_env.sim.threaded.space_order.copy_positions_slots`) and the
    clocks' countdowns of tick ``tick`` (:func:`swarm_ta_env.sim.threaded.parallel.countdown_range`), in
    chunks: one parallel loop for two independent passes."""
    n = g.items.shape[0]
    for t in prange(n_chunks):
        lo = (t * n) // n_chunks
        hi = ((t + 1) * n) // n_chunks
        if ordered:
            copy_positions_slots(r, g, w.slot_items, lo, hi)
        else:
            copy_positions(r, g, lo, hi)
        countdown_range(r, p, tick, fires, lo, hi)


@njit(cache=True, _nrt=False)
def _regrid_task(t: int, robots: Robots, fires: np.ndarray, rng: np.ndarray, grid: Grid,
                 inbox: tuple, metrics: np.ndarray, series: np.ndarray, traj: np.ndarray,
                 p: Params, land: Landscape, tick: int, new_x: np.ndarray, new_y: np.ndarray,
                 new_rho: np.ndarray, w: Scratch, steps: bool, ordered: bool) -> None:
    """Task t of :func:`_record_and_regrid`: 0 applies the decisions of tick ``tick`` and
    records it; 1 makes the next tick's motion draws and updates the grid (the previous tick
    built it; ``ordered``: from the motion fields in space order)."""
    s = EnvState(robots, fires, rng, grid, inbox, metrics, series, traj)
    if t == 0:
        apply_env(s, land, new_x, new_y, new_rho)
        record_env(s, p, land, 0.0, tick + 1)
    elif steps and ordered:
        motion_draws_slots(robots, p, grid, rng, w.need_robot, w.slot_of)
        update_grid_slots(robots, p, grid, w.slot_of, w.robot_of, w.slot_items, w.slot_cell,
                          w.movers, w.old_cells, w.cells, w.items2, w.slots2, w.stay, tick + 1)
    elif steps:
        motion_draws_all(robots, p, grid, rng, w.need)
        update_grid(robots, p, grid, w.movers, w.old_cells, w.cells, w.items2, w.stay, tick + 1)


@njit(cache=True, parallel=True, _nrt=True)
def _record_and_regrid(robots: Robots, fires: np.ndarray, rng: np.ndarray, grid: Grid,
                       inbox: tuple, metrics: np.ndarray, series: np.ndarray, traj: np.ndarray,
                       p: Params, land: Landscape, tick: int, new_x: np.ndarray,
                       new_y: np.ndarray, new_rho: np.ndarray, w: Scratch,
                       steps: bool, ordered: bool) -> None:
    """Apply + record of tick ``tick`` beside the next tick's motion draws and grid (two tasks):
    the one writes genomes, messages, inbox counts and the record, the other motion fields,
    the engine's stream and the grid."""
    for t in prange(2):
        _regrid_task(t, robots, fires, rng, grid, inbox, metrics, series, traj, p, land, tick,
                     new_x, new_y, new_rho, w, steps, ordered)


@njit(cache=True, parallel=True, _nrt=True)
def _motion_slots(r: Robots, p: Params, mgrid: Grid, rng: np.ndarray, tick: int, w: Scratch,
                  n_chunks: int) -> None:
    """:func:`swarm_ta_env.sim.threaded.parallel.motion_par` over slots (``mgrid``: the grid
    with the slots of its entries as items), the draws in index order."""
    n = w.need.shape[0]
    for t in prange(n_chunks):
        lo = (t * n) // n_chunks
        hi = ((t + 1) * n) // n_chunks
        motion_steps_range(r, p, mgrid, tick, w.need, w.rest, lo, hi)
        mark_draws(w.need, w.robot_of, w.need_robot, lo, hi)
    motion_draws_slots(r, p, mgrid, rng, w.need_robot, w.slot_of)


@njit(cache=True, _nrt=True)
def _begin_ordered(s: EnvState, p: Params, land: Landscape, tick: int, w: Scratch,
                   mgrid: Grid) -> None:
    """:func:`swarm_ta_env.sim.threaded.parallel.begin_steps` with the motion fields in space
    order: steps 1-4 of tick ``tick``, the grid rebuilt whole."""
    r, g = s.robots, s.grid
    n_chunks = w.bufs.shape[0]
    _motion_slots(r, p, mgrid, s.rng, tick, w, n_chunks)
    rebuild_grid_slots(r, p, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell)
    _positions_and_countdown(r, g, p, tick, s.fires, n_chunks, w, True)
    fire_and_measure(s, p, land, tick, w, True)


@njit(cache=True, _nrt=True)
def run_ticks_par(s: EnvState, p: Params, land: Landscape, t0: int, t1: int, pol: tuple,
                  out: np.ndarray, n_threads: int, sort_every: int) -> None:
    """:func:`swarm_ta_env.sim.ticks.run_ticks` (compiled landscape) with the parallel steps, and
    the policy of tick k run beside the motion steps of tick k + 1 (which read nothing the
    policy writes, and write nothing it reads). ``sort_every`` > 0: the motion fields in space
    order during the run, re-sorted every ``sort_every`` ticks ("inbox" model only; 0: index
    order)."""
    n = s.fires.shape[0]
    ordered = sort_every > 0 and p.message_model == PARALLEL_MODEL
    w = make_scratch(n, n_threads, ordered)
    ox, oy, orho = out[0], out[1], out[2]
    if t0 >= t1:
        return
    r, g = s.robots, s.grid
    n_chunks = w.bufs.shape[0]
    mgrid = Grid(g.start, w.slot_items, g.cell_of, g.buf, g.x, g.y) if ordered else g
    if ordered:
        enter_space_order(r, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell, w.tmp, n_chunks,
                          w.stay)
        _begin_ordered(s, p, land, t0, w, mgrid)
    else:
        begin_steps(s, p, land, t0, w)
    since = 0
    for k in range(t0, t1):
        steps = k + 1 < t1
        _decide_and_move(pol, r, s.fires, s.rng, g, s.inbox, s.metrics, s.series, s.traj, p,
                         k, out, w, steps, mgrid, ordered)
        _record_and_regrid(r, s.fires, s.rng, g, s.inbox, s.metrics, s.series, s.traj, p,
                           land, k, ox, oy, orho, w, steps, ordered)
        if steps:
            _positions_and_countdown(r, g, p, k + 1, s.fires, n_chunks, w, ordered)
            since += 1
            if ordered and since >= sort_every:
                resort(r, g, w.slot_of, w.robot_of, w.slot_items, w.slot_cell, w.tmp, n_chunks, w.stay)
                since = 0
            fire_and_measure(s, p, land, k + 1, w, True)
    if ordered:
        leave_space_order(r, w.slot_of, w.tmp, n_chunks)
