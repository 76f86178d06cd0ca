"""Robots in space order (issue 24, :mod:`swarm_ta_env.sim.threaded.space_order`) change no result:
a run of one large swarm whose motion fields are kept in cell order, re-sorted every K ticks,
ends in the index-ordered run's state bit for bit (every array of the engine's state, the
records, the policy's state), on one thread and on two, across many re-sorts, partial resets
and stepwise ticks between runs; and everything a caller sees stays in robot-index order."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from agents.base import LoopView
from agents.registry import make_policy
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.envs.encoding import encode_observations, encode_state, observation_size, state_size
from swarm_ta_env.sim import batch_kernels as BK
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import cell_index
from swarm_ta_env.sim.state import SCRATCH_FIELDS, Grid, params_of, robots_of
from swarm_ta_env.sim.threaded.limit import thread_limit
from swarm_ta_env.sim.threaded.space_order import (
    N_MOTION,
    SORT_EVERY_TICKS,
    SPACE_ORDER_MIN_ROBOTS,
    enter_space_order,
    leave_space_order,
)

WORLDS = {
    "dense": WorldConfig.at_density(2000, reference_side_m=0.3, duration_s=0.6),  # 222 / m^2
    "paper_density": WorldConfig.at_density(2000, duration_s=0.6),
    "n20000": WorldConfig.at_density(20_000, duration_s=0.3),
}


def _snapshot(engine: SwarmEngine, policy) -> dict[str, np.ndarray]:
    out = {k: np.array(a, copy=True) for k, a in engine.state._asdict().items()
           if k not in SCRATCH_FIELDS}
    out["policy_state"] = policy.state.copy()
    out["policy_rng"] = policy.rng.copy()
    return out


def _assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray], where: str) -> None:
    assert a.keys() == b.keys()
    for field in a:
        assert np.array_equal(a[field], b[field], equal_nan=True), f"{field} differs {where}"


def _scripted_run(world: WorldConfig, sort_every: int, n_threads: int,
                  scenario: str = "scenario2_noisy") -> list[dict[str, np.ndarray]]:
    """Runs in pieces through the one-large-swarm kernel with ``n_threads`` stripes, a partial
    reset in the middle and stepwise ticks between runs; a snapshot after every piece."""
    engine = SwarmEngine(world, scenario, 0.5, 1, record_series=True, record_genomes=True,
                         intra_env_min_robots=0, sort_every_ticks=sort_every)
    policy = make_policy("biobjective_ee")
    engine.reset([13])
    policy.reset(1, world.n_robots, [13])
    rec = policy.compiled()
    shots = []
    third = engine.n_ticks // 3

    def run(until: int) -> None:
        BK.run_one_par(0, rec, until, engine._out, n_threads, engine.sort_every_ticks,
                       *engine.state.arrays())
        engine._tick = max(engine._tick, until)
        shots.append(_snapshot(engine, policy))

    run(third)
    view = LoopView.from_engine(engine)
    for _ in range(3):  # stepwise ticks (index order) between two runs
        engine.begin_tick()
        engine.end_tick(*policy.act(view))
    shots.append(_snapshot(engine, policy))
    run(2 * third)
    engine.reset([21], envs=[0])  # partial reset: a new episode from tick 0 ...
    policy.reset(1, world.n_robots, [21])
    run(third + 5)  # ... run on its own clock
    run(engine.n_ticks)
    return shots


@pytest.mark.parametrize("name", list(WORLDS))
@pytest.mark.parametrize("n_threads", [1, 2])
def test_space_ordered_runs_equal_index_ordered_runs(name, n_threads):
    world = WORLDS[name]
    with thread_limit(n_threads, torch_threads=None):
        ref = _scripted_run(world, 0, n_threads)
        for k in (1, 7):  # a re-sort every tick, and every 7 ticks
            for q, (a, b) in enumerate(zip(ref, _scripted_run(world, k, n_threads), strict=True)):
                _assert_same(a, b, f"after piece {q} with a re-sort every {k} ticks")
    moved = [f for f in ref[0] if not np.array_equal(ref[0][f], ref[-1][f])]
    assert "robots" in moved and "inbox_msg" in moved and "traj" in moved
    assert ref[-1]["metrics"][0, L.MT_LOOPS] > 0


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                    reason="numba was started with a single thread")
@pytest.mark.parametrize("name", ["dense", "paper_density"])
def test_engine_run_with_space_order_on_two_threads(name):
    """Through SwarmEngine.run itself (the threaded path forced at N = 2,000), several
    ``until`` pieces, each re-sorting a few times."""
    world = WORLDS[name]
    out = []
    with thread_limit(2, torch_threads=None):
        for k in (0, 3):
            engine = SwarmEngine(world, "scenario1", 0.5, 1, record_series=True,
                                 intra_env_min_robots=0, sort_every_ticks=k)
            assert engine.intra_env
            policy = make_policy("affinity_ee")
            engine.reset([4])
            policy.reset(1, world.n_robots, [4])
            for until in (10, 11, 40, engine.n_ticks):
                engine.run(policy.compiled(), until)
            out.append((_snapshot(engine, policy), engine.episode_metrics()))
    (a, ma), (b, mb) = out
    _assert_same(a, b, "with a re-sort every 3 ticks")
    for metric in ma:
        assert np.array_equal(ma[metric], mb[metric], equal_nan=True), metric


def _fast_world(n: int, speed: float) -> WorldConfig:
    return WorldConfig.at_density(n, duration_s=1.0).replace(speed_m_s=speed)


@pytest.mark.parametrize("speed, sort_every", [(1.0, 1000), (6.0, 20)])
def test_everything_a_caller_sees_stays_in_robot_index_order(speed, sort_every):
    """Robots cross many cells between re-sorts (1 m/s with no re-sort after the first, or
    6 m/s: more than N / 16 robots change cell every tick, the grid's rebuild path). Every
    view, observation, state vector, record and metric equals the index-ordered run's."""
    world = _fast_world(2000, speed)
    seen = []
    with thread_limit(2, torch_threads=None):
        for k in (0, sort_every):
            engine = SwarmEngine(world, "scenario2_noisy", 0.5, 1, record_series=True,
                                 record_genomes=True, intra_env_min_robots=0, sort_every_ticks=k)
            policy = make_policy("biobjective_ee")
            engine.reset([8])
            policy.reset(1, world.n_robots, [8])
            cells0 = engine.state.cell_of[0].copy()
            rec = policy.compiled()
            BK.run_one_par(0, rec, 80, engine._out, 2, k, *engine.state.arrays())
            engine._tick = 80
            crossed = np.mean(engine.state.cell_of[0] != cells0)
            fires = engine.begin_tick()  # a stepwise tick after the run, as the envs take them
            n = world.n_robots
            obs = encode_observations(engine, fires, n - 1, np.zeros((1, n, observation_size(n))))
            st = encode_state(engine, fires, world.arena_side_m, np.zeros((1, state_size(n))))
            engine.end_tick(*policy.act(LoopView.from_engine(engine)))
            views = {"positions": engine.positions, "headings": engine.headings.copy(),
                     "genomes": engine.genomes.copy(), "pi": engine.pi.copy(),
                     "msg_y": engine.msg_y.copy(), "msg_rho": engine.msg_rho.copy(),
                     "n_in_range": engine.n_in_range.copy(),
                     "inbox_count": engine.inbox_count.copy(),
                     "inbox_messages": engine.inbox_messages.copy(),
                     "inbox_senders": engine.inbox_senders.copy(), "obs": obs.copy(),
                     "state": st.copy(), "series": engine.state.series.copy(),
                     "traj": engine.state.traj.copy(), "policy_state": policy.state.copy(),
                     **{f"metric_{m}": v for m, v in engine.episode_metrics().items()}}
            seen.append((views, crossed))
    (a, crossed), (b, _) = seen
    assert crossed > 0.5  # most robots are no longer in the cell they started in
    _assert_same(a, b, f"at {speed} m/s with a re-sort every {sort_every} ticks")


def test_slots_are_the_grid_cell_order_and_leaving_restores_index_order():
    world = WorldConfig.at_density(3000, duration_s=0.1)
    engine = SwarmEngine(world, "scenario1", 0.5, 1)
    engine.reset([2])
    s = engine.state
    block = s.robots[0]
    before = block.copy()
    r = robots_of.py_func(block)
    g = Grid(s.cell_start[0], s.cell_items[0], s.cell_of[0], s.buf[0], s.cell_x[0], s.cell_y[0])
    n = world.n_robots
    slot_of, robot_of, slot_items, slot_cell = (np.empty(n, dtype=np.int32) for _ in range(4))
    stay = np.full(n, 7, dtype=np.int32)  # horizons of slots that are about to be renumbered
    enter_space_order(r, g, slot_of, robot_of, slot_items, slot_cell, np.empty((N_MOTION, n)), 2,
                      stay)
    assert not stay.any()  # cleared: the next grid update looks at every slot
    p = params_of.py_func(s.params[0])
    cells = np.array([cell_index.py_func(p, x, y) for x, y in zip(block[L.POS_X], block[L.POS_Y],
                                                                 strict=True)])
    assert np.all(np.diff(cells) >= 0) and np.array_equal(cells, slot_cell)  # cell order
    assert np.array_equal(robot_of, s.cell_items[0]) and np.array_equal(slot_of[robot_of], np.arange(n))
    assert np.array_equal(block[L.POS_X], before[L.POS_X][robot_of])
    assert np.array_equal(block[L.GENOME], before[L.GENOME])  # genome fields stay in index order
    assert np.array_equal(block[L.CLOCK], before[L.CLOCK])
    assert not np.array_equal(block, before)
    leave_space_order(r, slot_of, np.empty((N_MOTION, n)), 2)
    assert np.array_equal(block, before)


def test_default_sort_interval_follows_the_swarm_size():
    small = SwarmEngine(WorldConfig.at_density(2000, duration_s=0.1), "scenario1", 0.5, 1)
    assert small.sort_every_ticks == 0
    big = WorldConfig.at_density(SPACE_ORDER_MIN_ROBOTS, duration_s=0.01, inbox_capacity=2)
    assert SwarmEngine(big, "scenario1", 0.5, 1).sort_every_ticks == SORT_EVERY_TICKS
    assert SwarmEngine(big, "scenario1", 0.5, 1, sort_every_ticks=0).sort_every_ticks == 0
    with pytest.raises(ValueError, match="sort_every_ticks"):
        SwarmEngine(big, "scenario1", 0.5, 1, sort_every_ticks=-1)
