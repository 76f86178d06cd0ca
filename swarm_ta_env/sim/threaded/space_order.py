"""Robots in space order for ONE large swarm (issue 24,
:func:`swarm_ta_env.sim.threaded.pipeline.run_ticks_par`): inside a run the motion fields are
stored in cell order, so the per-robot passes over them (motion steps, grid update, positions
in cell order) read memory in sequence instead of one robot's scattered neighbours after
another (LAMMPS ``atom_modify sort``, HOOMD-blue's periodic sort).

Slots: robot ``i``'s motion fields live in slot ``slot_of[i]``, slot ``s`` holds robot
``robot_of[s]``. The motion fields are :data:`MOTION_FIELDS` (positions, heading, motion state
and timer, turning direction, the ``ahead`` flag, cos / sin of the heading, ``safe_until``);
everything else (the clock and ``fires``, genome and message fields, the inbox, the policy's
state, the grid's ``items`` / ``cell_of``, which hold robot numbers) stays in robot-index order.
A re-sort (every ``sort_every_ticks`` ticks) makes the slots the grid's cell order (index order
inside a cell) again. The grid keeps ``slot_items[t] = slot_of[items[t]]`` beside ``items``, so
a motion step (which runs over slots) excludes itself by slot
(:func:`swarm_ta_env.sim.kernels.obstacle_ahead` compares ``items[t] == i``: it is given the slot
list), and ``slot_cell[s]``, the cell of slot ``s`` as the grid holds it.

Bit-identity: every value is computed with the same arithmetic from the same inputs, and every
pass whose order matters walks robots in index order: the motion draws (through ``slot_of``),
the clocks, the measurement (a sender's position through ``slot_of``; the grid and its gather
return robot numbers, ascending), the grid update (its movers are merged by (cell, robot)).

Storage between runs: the motion rows are permuted into slot order on entering a run and back
into index order on leaving it (:func:`enter_space_order`, :func:`leave_space_order`), so
everything Python sees (``SwarmEngine.positions``, the PettingZoo / TorchRL observations, the
state that ``benchmarks.throughput.ab`` compares) is in index order; a policy may not read the
motion fields (:func:`swarm_ta_env.sim.ticks.register_policy`), so none sees the slot order.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from swarm_ta_env.sim.grid import cell_if_due, cell_index, count_sort_cells, merge_movers
from swarm_ta_env.sim.kernels import NO_DRAW, motion_arrays, motion_draw
from swarm_ta_env.sim.state import Grid, Params, Robots

MOTION_FIELDS = ("pos_x", "pos_y", "heading", "motion", "motion_timer", "turn_dir", "ahead",
                 "head_cos", "head_sin", "safe_until")
"""The :class:`swarm_ta_env.sim.state.Robots` fields stored in slot order inside a run."""

SORT_EVERY_TICKS = 100
"""Ticks between two re-sorts by default (a robot crosses a 0.5 m cell every ~390 ticks at the
paper's speed, so the order decays slowly; a re-sort is a nearly sequential pass over the
motion fields). Measured at N = 200,000 (``benchmarks.throughput.ab``, time new / old, 100
ticks): 0.90 with K = 20, 0.89 with K = 100 (50 ticks), 0.89 with K = 400: flat."""

SPACE_ORDER_MIN_ROBOTS = 100_000
"""By default a run keeps robots in space order from this many robots on. Measured with
``benchmarks.throughput.ab`` (time space / index order, a loaded 2-core Zen 3 with 32 MiB L3):
0.96 at N = 100,000 (twice; index order against itself: 0.97), 0.89 at 200,000, 0.66 at
1,000,000. Below it the robots' block (160 B a robot) fits in the last-level cache."""

SPACE_ORDER_MIN_RUN_TICKS = 16
"""A run of fewer ticks stays in index order: entering and leaving the space order (two
scattered gathers of the motion fields) cost about one index-ordered tick at N = 1,000,000,
and the order saves about a third of a tick per tick there."""


N_MOTION = len(MOTION_FIELDS)


@njit(cache=True, parallel=True, _nrt=True)
def _permute_motion(r: Robots, src: np.ndarray, tmp: np.ndarray, n_chunks: int) -> None:
    """Every motion field (:data:`MOTION_FIELDS`) permuted, ``f[t] = f[src[t]]`` (``src`` a
    permutation; ``tmp`` float64[N_MOTION, N] scratch): one gather of all the fields, then one
    copy back (a robot's ten fields are ten cache lines, fetched side by side)."""
    n = src.shape[0]
    px, py, hd, mo, tm, td = r.pos_x, r.pos_y, r.heading, r.motion, r.motion_timer, r.turn_dir
    ah, hc, hs, su = r.ahead, r.head_cos, r.head_sin, r.safe_until
    for c in prange(n_chunks):
        for t in range((c * n) // n_chunks, ((c + 1) * n) // n_chunks):
            j = src[t]
            tmp[0, t] = px[j]
            tmp[1, t] = py[j]
            tmp[2, t] = hd[j]
            tmp[3, t] = mo[j]
            tmp[4, t] = tm[j]
            tmp[5, t] = td[j]
            tmp[6, t] = ah[j]
            tmp[7, t] = hc[j]
            tmp[8, t] = hs[j]
            tmp[9, t] = su[j]
    for c in prange(n_chunks):
        for t in range((c * n) // n_chunks, ((c + 1) * n) // n_chunks):
            px[t] = tmp[0, t]
            py[t] = tmp[1, t]
            hd[t] = tmp[2, t]
            mo[t] = tmp[3, t]
            tm[t] = tmp[4, t]
            td[t] = tmp[5, t]
            ah[t] = tmp[6, t]
            hc[t] = tmp[7, t]
            hs[t] = tmp[8, t]
            su[t] = tmp[9, t]


@njit(cache=True, _nrt=False)
def _slots_from_grid(g: Grid, slot_of: np.ndarray, robot_of: np.ndarray, slot_items: np.ndarray,
                     slot_cell: np.ndarray) -> None:
    """Slots = the grid's cell order: ``robot_of = items``, its inverse ``slot_of``, the
    identity ``slot_items`` and each slot's cell."""
    start, items = g.start, g.items
    for c in range(start.shape[0] - 1):
        for t in range(start[c], start[c + 1]):
            i = items[t]
            robot_of[t] = i
            slot_of[i] = t
            slot_items[t] = t
            slot_cell[t] = c


@njit(cache=True, _nrt=True)
def resort(r: Robots, g: Grid, slot_of: np.ndarray, robot_of: np.ndarray, slot_items: np.ndarray,
           slot_cell: np.ndarray, tmp: np.ndarray, n_chunks: int, stay: np.ndarray) -> None:
    """Re-sort the slots into the grid's current cell order (the grid and ``slot_items`` must
    be current: after :func:`copy_positions_slots`). The slots' cell horizons ``stay``
    (:func:`update_grid_slots`) are cleared: the next grid update looks at every slot."""
    _permute_motion(r, slot_items, tmp, n_chunks)
    _slots_from_grid(g, slot_of, robot_of, slot_items, slot_cell)
    stay[:] = 0


@njit(cache=True, _nrt=True)
def enter_space_order(r: Robots, g: Grid, slot_of: np.ndarray, robot_of: np.ndarray,
                      slot_items: np.ndarray, slot_cell: np.ndarray, tmp: np.ndarray,
                      n_chunks: int, stay: np.ndarray) -> None:
    """Motion fields from index order into the grid's cell order (the grid must be a
    consistent one: ``items`` and ``cell_of`` of one build; any such grid will do). (``ahead``
    too, though every motion step writes it before reading it.)"""
    items = g.items
    for t in range(items.shape[0]):  # index order = slots numbered by robot
        slot_items[t] = items[t]
    resort(r, g, slot_of, robot_of, slot_items, slot_cell, tmp, n_chunks, stay)


@njit(cache=True, _nrt=True)
def leave_space_order(r: Robots, slot_of: np.ndarray, tmp: np.ndarray, n_chunks: int) -> None:
    """Motion fields from slot order back into index order."""
    _permute_motion(r, slot_of, tmp, n_chunks)


@njit(cache=True, _nrt=False)
def mark_draws(need: np.ndarray, robot_of: np.ndarray, need_robot: np.ndarray, lo: int,
               hi: int) -> None:
    """The draws that the motion steps of slots lo .. hi - 1 left (``need``, per slot) into
    ``need_robot`` (per robot; zero elsewhere): only the ~1 % of robots that draw are written,
    so the draws can then walk the robots in index order over a sequential byte array."""
    for s in range(lo, hi):
        code = need[s]
        if code != NO_DRAW:
            need_robot[robot_of[s]] = code


@njit(cache=True, _nrt=False)
def motion_draws_slots(r: Robots, p: Params, g: Grid, rng: np.ndarray, need_robot: np.ndarray,
                       slot_of: np.ndarray) -> None:
    """The draws the motion steps left (``need_robot``, per robot: :func:`mark_draws`), robot by
    robot in index order (:func:`swarm_ta_env.sim.threaded.parallel.motion_draws_all`, each
    robot's fields in its slot); clears ``need_robot``."""
    ra, _ = motion_arrays(r, g)
    for i in range(need_robot.shape[0]):
        code = need_robot[i]
        if code != NO_DRAW:
            need_robot[i] = NO_DRAW
            motion_draw(ra, p, rng, slot_of[i], code)


@njit(cache=True, _nrt=False)
def rebuild_grid_slots(r: Robots, p: Params, g: Grid, slot_of: np.ndarray, robot_of: np.ndarray,
                       slot_items: np.ndarray, slot_cell: np.ndarray) -> None:
    """:func:`swarm_ta_env.sim.grid.build_grid` from positions in slot order, and
    ``slot_items``, without the positions in cell order (:func:`copy_positions_slots`)."""
    px, py, cell_of, items = r.pos_x, r.pos_y, g.cell_of, g.items
    for s in range(px.shape[0]):
        c = cell_index(p, px[s], py[s])
        slot_cell[s] = c
        cell_of[robot_of[s]] = c
    count_sort_cells(cell_of, g.start, items, p.ncx * p.ncx)
    for t in range(items.shape[0]):
        slot_items[t] = slot_of[items[t]]


@njit(cache=True, _nrt=False)
def update_grid_slots(r: Robots, p: Params, g: Grid, slot_of: np.ndarray, robot_of: np.ndarray,
                      slot_items: np.ndarray, slot_cell: np.ndarray, movers: np.ndarray,
                      old_cells: np.ndarray, cells: np.ndarray, items2: np.ndarray,
                      slots2: np.ndarray, stay: np.ndarray, tick: int) -> None:
    """:func:`swarm_ta_env.sim.grid.update_grid` from positions in slot order: the same
    ``start``, ``items`` and ``cell_of``, bit for bit, and ``slot_items`` kept beside ``items``
    (``slots2``: int32[N] scratch). The movers are found slot by slot and put in (new cell,
    robot) order before the merge (found in slot order they are nearly in cell order already,
    so the insertion sort is short). ``stay`` (per slot) and ``tick``: as
    :func:`~swarm_ta_env.sim.grid.update_grid`'s, so most slots are passed over without
    computing their cell."""
    px, py, cell_of = r.pos_x, r.pos_y, g.cell_of
    n = px.shape[0]
    nm = 0
    for s in range(n):
        c = cell_if_due(p, px, py, stay, s, tick)
        if c >= 0 and c != slot_cell[s]:
            i = robot_of[s]
            movers[nm] = i
            old_cells[nm] = slot_cell[s]
            slot_cell[s] = c
            cell_of[i] = c
            nm += 1
    if nm > n // 16:
        count_sort_cells(cell_of, g.start, g.items, p.ncx * p.ncx)
        items = g.items
        for t in range(n):
            slot_items[t] = slot_of[items[t]]
        return
    for a in range(1, nm):  # by (new cell, robot): what merge_movers expects
        v = movers[a]
        cv = cell_of[v]
        b = a - 1
        while b >= 0 and (cell_of[movers[b]] > cv or (cell_of[movers[b]] == cv and movers[b] > v)):
            movers[b + 1] = movers[b]
            b -= 1
        movers[b + 1] = v
    if nm > 0:
        merge_movers(g.start, g.items, cell_of, movers, old_cells, cells, items2, nm,
                     p.ncx * p.ncx, slot_of, slot_items, slots2)


@njit(cache=True, _nrt=False)
def copy_positions_slots(r: Robots, g: Grid, slot_items: np.ndarray, lo: int, hi: int) -> None:
    """The grid's positions in cell order (:func:`swarm_ta_env.sim.grid.copy_positions`) from
    positions in slot order, entries lo .. hi - 1 (``slot_items``: each entry's slot)."""
    px, py, cell_x, cell_y = r.pos_x, r.pos_y, g.x, g.y
    for t in range(lo, hi):
        s = slot_items[t]
        cell_x[t] = px[s]
        cell_y[t] = py[s]
