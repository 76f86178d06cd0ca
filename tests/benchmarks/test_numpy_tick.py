"""benchmarks/throughput/numpy_tick.py: the plain numpy tick follows the tick's rules (checked
against brute force over every pair of robots), so the fused / numpy ratio compares like with
like. Never speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.throughput.numpy_tick import Grid, NumpySwarm, measure_numpy_tick, mixture
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.scenarios import make_scenario


def _swarm(n: int = 300, ticks: int = 50, seed: int = 1) -> NumpySwarm:
    s = NumpySwarm(WorldConfig.at_density(n), "scenario2", 0.5, seed=seed)
    for _ in range(ticks):
        s.tick()
    return s


def test_grid_candidates_cover_every_robot_in_range_exactly_once() -> None:
    rng = np.random.default_rng(0)
    x, y = rng.random(400) * 6.0, rng.random(400) * 6.0
    grid = Grid(x, y, 0.5, 12)
    q = np.arange(0, 400, 7)
    seg, j = grid.candidates(q)
    for a, i in enumerate(q):
        cand = j[seg == a]
        assert len(set(cand.tolist())) == cand.size  # no robot twice
        near = np.flatnonzero((x - x[i]) ** 2 + (y - y[i]) ** 2 <= 0.5**2)
        assert set(near.tolist()) <= set(cand.tolist())  # everyone in range is a candidate
    assert grid.candidates(np.zeros(0, np.int64))[0].size == 0


def test_local_mean_and_obstacles_equal_brute_force_over_all_pairs() -> None:
    s = _swarm()
    wd = s.world
    q = np.arange(0, s.x.size, 3)
    xbar, k = s.local_mean(q)
    for a, i in enumerate(q):
        d2 = (s.x - s.x[i]) ** 2 + (s.y - s.y[i]) ** 2
        near = d2 <= wd.comm_range_m**2
        assert k[a] == near.sum() and xbar[a] == pytest.approx(s.genome[near].mean())
    s.gx, s.gy = s.x.copy(), s.y.copy()
    hx, hy = np.cos(s.heading[q]), np.sin(s.heading[q])
    hit = s.obstacle(q, hx, hy)
    cosa = math.cos(math.radians(wd.sense_half_angle_deg))
    for a, i in enumerate(q):
        px, py = s.x[i] + wd.sense_range_m * hx[a], s.y[i] + wd.sense_range_m * hy[a]
        wall = not (0 <= px <= wd.arena_side_m and 0 <= py <= wd.arena_side_m)
        dx, dy = s.x - s.x[i], s.y - s.y[i]
        d = np.hypot(dx, dy)
        seen = (d > 0) & (d <= wd.sense_range_m) & (dx * hx[a] + dy * hy[a] >= cosa * d)
        assert hit[a] == (wall or bool(seen.any()))


def test_ticks_keep_robots_in_the_arena_fire_loops_at_the_async_rate_and_record_f() -> None:
    s = _swarm(2000, ticks=300)
    side = s.world.arena_side_m
    assert (s.x >= 0).all() and (s.x <= side).all() and (s.y >= 0).all() and (s.y <= side).all()
    assert s.ticks == 300
    fired, g0 = 0, s.genome.copy()
    for _ in range(100):
        s.tick()
        fired += int(s.fires.sum())
    # Exp(0.1 s) loops at dt = 0.01 s: about 10% of the robots fire per tick
    assert fired / (100 * 2000) == pytest.approx(0.1, rel=0.1)
    scen = make_scenario("scenario2")
    L = mixture(scen.f.table, s.genome).sum()
    G = 2000 * mixture(scen.g.table, np.array([s.genome.mean()]))[0]
    assert s.L == pytest.approx(L) and s.G == pytest.approx(G)
    assert s.F == pytest.approx(0.5 * L + 0.5 * G)
    # the static policy never moves a genome, and a firing robot's broadcast is its state
    assert np.array_equal(s.genome, g0) and (s.last[s.fires, 0] == s.genome[s.fires]).all()


def test_numpy_row_counts_robot_ticks() -> None:
    r = measure_numpy_tick(50, seconds=0.0, min_ticks=4)
    assert r["ticks"] == 4 and r["robot_ticks"] == 200 and r["unit"] == "robot-ticks/s"
    assert r["rate"] == pytest.approx(200 / r["wall_s"])
