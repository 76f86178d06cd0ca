"""The grid update's cell horizon (:func:`swarm_ta_env.sim.grid.cell_stay`): a robot passed over
until its horizon cannot have changed cell, even moving straight at its cell's nearest edge at
full speed, and the horizon is long enough to pass over most robots (the point of it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import STAY_NEVER, cell_index, cell_stay
from swarm_ta_env.sim.state import params_of


def _params(**world):
    engine = SwarmEngine(WorldConfig.at_density(2000, **world), "scenario1", 0.5)
    return params_of.py_func(engine.state.params[0])


def _worst_walk(p, x, y, ticks):
    """Cells of a robot moving along the axis and sign that reach its cell's nearest edge
    soonest, at full speed, with the engine's expression for a FORWARD step."""
    w, step = p.cell_w, p.speed * p.dt
    ix, iy = int(x / w), int(y / w)
    gaps = {(1.0, 0.0): (ix + 1) * w - x, (-1.0, 0.0): x - ix * w,
            (0.0, 1.0): (iy + 1) * w - y, (0.0, -1.0): y - iy * w}
    cx, cy = min(gaps, key=gaps.get)
    cells = []
    for _ in range(ticks):
        x = min(max(x + step * cx, 0.0), p.side)
        y = min(max(y + step * cy, 0.0), p.side)
        cells.append(cell_index.py_func(p, x, y))
    return cells


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_robot_leaves_its_cell_before_its_horizon(seed):
    p = _params()
    rng = np.random.default_rng(seed)
    w, step = p.cell_w, p.speed * p.dt
    # robots anywhere, and robots a hair's breadth from an edge, where rounding could bite
    pts = list(rng.uniform(0.0, p.side, (300, 2)))
    for _ in range(100):
        ix = int(rng.integers(1, p.ncx - 1))
        pts.append((ix * w + rng.choice([-1.0, 1.0]) * rng.uniform(0, 3) * step, rng.uniform(0, p.side)))
    tick = 1234
    for x, y in pts:
        c, stay = cell_stay.py_func(p, x, y, tick)
        assert c == cell_index.py_func(p, x, y)
        assert tick + 1 <= stay < STAY_NEVER
        walk = _worst_walk(p, x, y, stay - tick + 2)
        passed_over = walk[:stay - tick - 1]  # positions of ticks tick + 1 .. stay - 1
        assert all(cc == c for cc in passed_over), (x, y, stay - tick)


def test_horizon_passes_over_most_robots():
    # a robot at a uniform place in a 0.5 m cell lies ~0.1 m from its nearest edge: with
    # speed x dt = 1.3 mm it may be passed over for tens of ticks; at the centre for at least
    # (0.25 m - 2 steps) / step
    p = _params()
    w, step = p.cell_w, p.speed * p.dt
    _, stay = cell_stay.py_func(p, 10.5 * w, 20.5 * w, 0)
    assert stay >= math.floor(0.5 * w / step) - 2
    rng = np.random.default_rng(3)
    spans = [cell_stay.py_func(p, x, y, 0)[1] for x, y in rng.uniform(0, p.side, (500, 2))]
    assert np.mean(np.asarray(spans) > 10) > 0.8


def test_robots_that_do_not_move_are_never_looked_at_again():
    p = _params(speed_m_s=0.0)
    assert cell_stay.py_func(p, 1.0, 1.0, 5)[1] == STAY_NEVER
