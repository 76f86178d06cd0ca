"""The grid update of the parallel tick (:func:`swarm_ta_env.sim.grid.update_grid`) gives the
arrays of a full rebuild (:func:`swarm_ta_env.sim.grid.build_grid`) bit for bit, for hand-made
moves: none, one robot, robots into and out of the same cells, into empty cells and the last
cell, and so many that it falls back to the rebuild."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import copy_positions, update_grid
from swarm_ta_env.sim.state import BatchArrays, env_of, params_of
from tests.grid_kernels import GRID, build_env0


@njit(_nrt=False)
def _update(arrays, movers, old_cells, cells, items2, stay):
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    update_grid(s.robots, params_of(st.params[0]), s.grid, movers, old_cells, cells, items2,
                stay, 0)
    copy_positions(s.robots, s.grid, 0, s.grid.items.shape[0])


def _moved_engine(n: int, side: float, seed: int = 5) -> SwarmEngine:
    engine = SwarmEngine(WorldConfig(n_robots=n, arena_side_m=side), "scenario1", 0.5)
    engine.reset([seed])  # reset builds the grid for the start positions
    return engine


def _check(engine: SwarmEngine, move) -> int:
    """Apply ``move`` to the positions, then compare update_grid with build_grid; return the
    number of robots that changed cell."""
    st = engine.state
    before = st.cell_of[0].copy()
    move(st.robots[0, L.POS_X], st.robots[0, L.POS_Y])
    n = engine.n_robots
    scratch = (np.zeros(n, np.int32), np.zeros(n, np.int32), np.zeros(2 * n, np.int32),
               np.zeros(n, np.int32), np.zeros(n, np.int32))  # zero horizons: every robot looked at
    _update(st.arrays(), *scratch)
    got = {k: getattr(st, k).copy() for k in GRID}
    build_env0(st.arrays())
    for k in GRID:
        assert np.array_equal(got[k], getattr(st, k)), f"{k} differs from a full rebuild"
    return int(np.sum(before != st.cell_of[0]))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_update_equals_rebuild_for_hand_made_moves(seed):
    rng = np.random.default_rng(seed)
    engine = _moved_engine(400, 5.0, seed)  # 10 x 10 cells of 0.5 m
    side = engine.world.arena_side_m
    assert _check(engine, lambda x, y: None) == 0
    # one robot jumps across the arena
    assert _check(engine, lambda x, y: (x.__setitem__(7, side - 0.01), y.__setitem__(7, 0.01))) == 1

    def swap_cells(x, y):  # robots 3 and 250 trade places: each cell loses one, gains one
        x[3], x[250] = x[250], x[3]
        y[3], y[250] = y[250], y[3]
    assert _check(engine, swap_cells) in (0, 2)

    def into_corner(x, y):  # several robots into the last cell (and out of theirs)
        for i in (0, 50, 51, 399):
            x[i], y[i] = side, side
    assert _check(engine, into_corner) >= 1

    def small_steps(x, y):  # a tick's worth of motion for everybody (few cross a cell)
        x[:] = np.clip(x + rng.normal(0, 0.02, x.size), 0, side)
        y[:] = np.clip(y + rng.normal(0, 0.02, y.size), 0, side)
    for _ in range(5):
        _check(engine, small_steps)

    def scatter(x, y):  # most robots change cell: the update falls back to a rebuild
        x[:] = rng.uniform(0, side, x.size)
        y[:] = rng.uniform(0, side, y.size)
    assert _check(engine, scatter) > 400 // 16


def test_update_with_empty_cells_and_one_cell():
    engine = _moved_engine(30, 10.0)  # 400 cells for 30 robots: most are empty
    _check(engine, lambda x, y: (x.__setitem__(0, 9.99), y.__setitem__(0, 9.99)))
    one = SwarmEngine(WorldConfig(n_robots=12, arena_side_m=0.4), "scenario1", 0.5)  # one cell
    one.reset([2])
    assert _check(one, lambda x, y: x.__setitem__(3, 0.0)) == 0
