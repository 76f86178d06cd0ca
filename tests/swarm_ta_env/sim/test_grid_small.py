"""The serial tick's grid shortcuts give the full kernels' results bit for bit:
:func:`swarm_ta_env.sim.grid.refresh_grid` the arrays of a rebuild
(:func:`swarm_ta_env.sim.grid.build_grid`) whether or not robots changed cell, and
:func:`swarm_ta_env.sim.grid.gather_scan` (small swarms) the robots of
:func:`swarm_ta_env.sim.grid.gather`, in the same order, including a robot within range but
two cells away (the cell block, not the distance, leaves it out) and robots on cell edges and
the arena's border."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import SCAN_MAX, gather, gather_scan, refresh_grid
from swarm_ta_env.sim.state import BatchArrays, env_of, params_of
from tests.grid_kernels import GRID, build_env0


@njit(_nrt=False)
def _refresh(arrays):
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    refresh_grid(s.robots, params_of(st.params[0]), s.grid)


@njit(_nrt=False)
def _gathers(arrays, radius, grid_out, scan_out, counts):
    """Row i of grid_out / scan_out: robot i's robots in range by gather / gather_scan."""
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    p = params_of(st.params[0])
    r, g = s.robots, s.grid
    for i in range(r.pos_x.shape[0]):
        k = gather(r.pos_x, r.pos_y, g.x, g.y, p, g.start, g.items, i, radius, g.buf)
        counts[i, 0] = k
        for a in range(k):
            grid_out[i, a] = g.buf[a]
        k = gather_scan(r.pos_x, r.pos_y, g.cell_of, p, i, radius, g.buf)
        counts[i, 1] = k
        for a in range(k):
            scan_out[i, a] = g.buf[a]


def _engine(n: int, ncx: int, seed: int = 3) -> SwarmEngine:
    """n robots on ncx x ncx cells of 0.5 m (the communication range)."""
    engine = SwarmEngine(WorldConfig(n_robots=n, arena_side_m=0.5 * ncx), "scenario1", 0.5)
    engine.reset([seed])
    assert int(engine.state.params[0, 16]) == ncx  # Params.ncx
    return engine


def _compare_gathers(engine: SwarmEngine, radius: float) -> np.ndarray:
    """Assert gather_scan == gather for every robot; return the counts."""
    n = engine.n_robots
    grid_out = np.full((n, n), -1, np.int32)
    scan_out = np.full((n, n), -1, np.int32)
    counts = np.zeros((n, 2), np.int64)
    _gathers(engine.state.arrays(), radius, grid_out, scan_out, counts)
    assert np.array_equal(counts[:, 0], counts[:, 1])
    assert np.array_equal(grid_out, scan_out)
    return counts[:, 0]


@pytest.mark.parametrize(("n", "ncx"), [(1, 1), (7, 1), (20, 2), (20, 3), (20, 4), (64, 8),
                                        (SCAN_MAX, 5)])
def test_gather_scan_equals_gather(n, ncx):
    engine = _engine(n, ncx)
    side = engine.world.arena_side_m
    rng = np.random.default_rng(n + ncx)
    R = engine.state.robots[0]
    for trial in range(4):
        if trial == 1:  # on cell edges and the arena's border
            R[L.POS_X] = rng.integers(0, 2 * ncx + 1, n) * 0.25
            R[L.POS_Y] = rng.integers(0, 2 * ncx + 1, n) * 0.25
        elif trial > 1:
            R[L.POS_X] = rng.uniform(0, side, n)
            R[L.POS_Y] = rng.uniform(0, side, n)
        build_env0(engine.state.arrays())
        for radius in (0.5, 0.3, 1e-9):
            counts = _compare_gathers(engine, radius)
            assert np.all(counts >= 1)  # the robot itself


def test_in_range_but_two_cells_away_is_left_out():
    engine = _engine(3, 4)
    R = engine.state.robots[0]
    below = np.nextafter(0.5, 0.0)  # cell 0, 0.5 + half an ulp from 1.0: the distance rounds
    R[L.POS_X] = [below, 1.0, 0.75]  # to 0.5 exactly, but x = 1.0 is in cell 2
    R[L.POS_Y] = [0.1, 0.1, 0.1]
    build_env0(engine.state.arrays())
    assert (R[L.POS_X, 1] - R[L.POS_X, 0]) ** 2 <= 0.25
    assert list(engine.state.cell_of[0]) == [0, 8, 4]
    counts = _compare_gathers(engine, 0.5)
    assert list(counts) == [2, 2, 3]  # 0 does not see 1, nor 1 see 0


def _grid(engine: SwarmEngine) -> dict[str, np.ndarray]:
    return {k: getattr(engine.state, k)[0].copy() for k in GRID}


@pytest.mark.parametrize(("n", "ncx"), [(20, 4), (200, 12), (12, 1)])
def test_refresh_equals_rebuild(n, ncx):
    engine = _engine(n, ncx)
    side = engine.world.arena_side_m
    rng = np.random.default_rng(n)
    R = engine.state.robots[0]
    moves = [lambda x, y: None,  # nobody moves
             lambda x, y: (x.__iadd__(1e-4), y.__iadd__(-1e-4)),  # a step inside the cells
             lambda x, y: x.__setitem__(0, side - x[0]),  # one robot to another cell
             lambda x, y: (x.__setitem__(slice(None), rng.uniform(0, side, n)),
                           y.__setitem__(slice(None), rng.uniform(0, side, n))),
             lambda x, y: (x.__setitem__(1, side), y.__setitem__(1, 0.0))]  # the border
    changed = []
    for move in moves:
        before = engine.state.cell_of[0].copy()
        move(R[L.POS_X], R[L.POS_Y])
        np.clip(R[L.POS_X], 0.0, side, out=R[L.POS_X])
        np.clip(R[L.POS_Y], 0.0, side, out=R[L.POS_Y])
        _refresh(engine.state.arrays())
        got = _grid(engine)
        build_env0(engine.state.arrays())
        for k, v in _grid(engine).items():
            assert np.array_equal(got[k], v), f"{k} differs from a rebuild"
        changed.append(bool(np.any(before != got["cell_of"])))
    assert changed[0] is False and changed[1] is False
    if ncx > 1:
        assert changed[3] is True
