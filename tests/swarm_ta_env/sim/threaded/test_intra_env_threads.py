"""Parallelism inside one environment (issue 12, :mod:`swarm_ta_env.sim.threaded.parallel`) changes no
result: a batch of one large swarm split over the threads gives the serial kernels' run bit for
bit, whatever the thread count, tick by tick and fused, and it matches the reference simulator.

Worlds: N = 2,000 in a 3 m arena (about 170 robots in range: dense messaging, full inboxes,
obstacle turns between robots) and at the paper's density; every array of the engine's state is
compared after every tick (except ``buf``, the gather scratch: the parallel path gathers into
per-thread buffers, so what is left in it is not part of the state)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from agents.base import LoopView
from agents.loop import run_episodes
from agents.registry import make_policy
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import batch_kernels as BK
from swarm_ta_env.sim.engine import INTRA_ENV_MIN_ROBOTS, SwarmEngine
from swarm_ta_env.sim.state import SCRATCH_FIELDS
from swarm_ta_env.sim.threaded.limit import thread_limit
from tests.swarm_ta_env.sim.test_engine import AGREEMENT_CASES, SEEDS, run_agreement

WORLDS = {
    "dense": WorldConfig(n_robots=2000, arena_side_m=3.0, duration_s=0.3),
    "paper_density": WorldConfig.at_density(2000, duration_s=0.5),
}

pytestmark = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                reason="numba was started with a single thread")


def _state_arrays(engine: SwarmEngine) -> dict[str, np.ndarray]:
    return {k: np.array(a, copy=True) for k, a in engine.state._asdict().items() if k not in SCRATCH_FIELDS}


def _assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray], where: str) -> None:
    assert a.keys() == b.keys()
    for field in a:
        assert np.array_equal(a[field], b[field], equal_nan=True), f"{field} differs {where}"


def _engine_run(world: WorldConfig, threads: int,
                scenario: str = "scenario2_noisy") -> list[dict[str, np.ndarray]]:
    with thread_limit(threads, torch_threads=None):
        engine = SwarmEngine(world, scenario, 0.5, 1, intra_env_min_robots=2000)
        assert engine.intra_env == (threads > 1)  # N = 2,000 takes the parallel path on 2 threads
        policy = make_policy("biobjective_ee")
        engine.reset([7])
        policy.reset(1, world.n_robots, [7])
        view = LoopView.from_engine(engine)
        shots = [_state_arrays(engine)]
        while not engine.done:
            engine.begin_tick()
            engine.end_tick(*policy.act(view))
            shots.append(_state_arrays(engine))
        return shots


@pytest.mark.parametrize("name", list(WORLDS))
def test_tick_by_tick_state_is_identical_on_one_and_two_threads(name):
    one, two = _engine_run(WORLDS[name], 1), _engine_run(WORLDS[name], 2)
    assert len(one) == len(two) == WORLDS[name].n_ticks + 1
    for k, (a, b) in enumerate(zip(one, two, strict=True)):
        _assert_same(a, b, f"at tick {k}")
    # the runs must really evolve: positions and genomes change over the episode
    moved = [f for f in one[0] if not np.array_equal(one[0][f], one[-1][f])]
    assert "robots" in moved and "inbox_msg" in moved
    if name == "dense":  # about 170 robots in range: inboxes of hundreds of slots
        assert WORLDS[name].resolved_inbox_capacity > 300


def _fused_state(world: WorldConfig, algorithm: str, scenario: str, n_threads: int | None) -> dict:
    """A whole fused run of one environment: serially (``n_threads=None``), or through the
    parallel kernel with ``n_threads`` stripes and chunks (more than the machine's cores is
    allowed: the split must not matter)."""
    engine = SwarmEngine(world, scenario, 0.5, 1, record_series=True)
    policy = make_policy(algorithm)
    engine.reset([11])
    policy.reset(1, world.n_robots, [11])
    rec = policy.compiled()
    if n_threads is None:
        BK.run_batch(engine._all, rec, engine.n_ticks, engine._out, *engine.state.arrays())
    else:
        BK.run_one_par(0, rec, engine.n_ticks, engine._out, n_threads, 0, *engine.state.arrays())
    return {**_state_arrays(engine), "policy_state": policy.state.copy(), "policy_rng": policy.rng.copy()}


SMALL = WorldConfig(n_robots=500, arena_side_m=2.5, duration_s=0.4)
FUSED_CASES = {
    "dense_noisy": (WORLDS["dense"], "scenario2_noisy"),
    "paper_density": (WORLDS["paper_density"], "scenario2"),
    "small_inbox": (SMALL.replace(n_robots=600, arena_side_m=2.0, inbox_capacity=4), "scenario1"),
    "snapshot": (SMALL.replace(message_model="snapshot"), "scenario2"),
    "sync": (SMALL.replace(control="sync"), "scenario3_1_noisy"),
}


@pytest.mark.parametrize("case", list(FUSED_CASES))
@pytest.mark.parametrize("algorithm", ["biobjective_ee", "affinity_ee", "static"])
def test_fused_parallel_kernel_equals_serial_for_any_split(case, algorithm):
    world, scenario = FUSED_CASES[case]
    serial = _fused_state(world, algorithm, scenario, None)
    with thread_limit(2, torch_threads=None):
        for n in (1, 2, 3, 5):  # stripes / chunks: 1 is the serial order, 5 > cores
            _assert_same(serial, _fused_state(world, algorithm, scenario, n), f"with {n} stripes")
    assert serial["metrics"][0, 10] > 0  # control loops fired (layout.MT_LOOPS)


def test_small_inbox_case_drops_messages():
    """The small-inbox case must really overflow, or its agreement would not test the drop rule."""
    world, scenario = FUSED_CASES["small_inbox"]
    res = run_episodes("biobjective_ee", scenario, 0.5, [11], world, optimality_gap=False)
    assert res.metrics["messages_dropped"][0] > 0


@pytest.mark.parametrize("name", list(WORLDS))
def test_fused_run_is_identical_on_one_and_two_threads(name):
    world = WORLDS[name]
    out = []
    for threads in (1, 2):
        with thread_limit(threads, torch_threads=None):
            out.append(run_episodes("biobjective_ee", "scenario2_noisy", 0.5, [3], world,
                                    record_series=True, final_genomes=True, optimality_gap=False))
    a, b = out
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k
    assert np.array_equal(a.series, b.series) and np.array_equal(a.final_genomes, b.final_genomes)


@pytest.mark.parametrize("case", list(AGREEMENT_CASES))
def test_parallel_path_matches_reference_exactly(case):
    """Every agreement case of test_engine, one environment on the parallel path (forced at
    these small N), compared field by field with the reference simulator at every tick."""
    world, scenario = AGREEMENT_CASES[case]
    with thread_limit(2, torch_threads=None):
        engine, _ = run_agreement(world, scenario, 0.5, seeds=[SEEDS[0]], intra_env_min_robots=0)
        assert engine.intra_env


def test_when_one_environment_splits_over_the_threads():
    big = WorldConfig(n_robots=INTRA_ENV_MIN_ROBOTS, duration_s=0.1)
    with thread_limit(2, torch_threads=None):
        assert SwarmEngine(big, "scenario1", 0.5, 1).intra_env  # at the default threshold
        assert not SwarmEngine(big.replace(n_robots=INTRA_ENV_MIN_ROBOTS - 1), "scenario1", 0.5,
                               1).intra_env  # below it
        assert not SwarmEngine(big, "scenario1", 0.5, 2).intra_env  # a batch: envs in parallel
        assert not SwarmEngine(big, "scenario1", 0.5, 1,
                               intra_env_min_robots=INTRA_ENV_MIN_ROBOTS + 1).intra_env
        assert SwarmEngine(WorldConfig(n_robots=20), "scenario1", 0.5, 1,
                           intra_env_min_robots=0).intra_env
    with thread_limit(1, torch_threads=None):
        assert not SwarmEngine(big, "scenario1", 0.5, 1).intra_env
    with pytest.raises(ValueError, match="intra_env_min_robots"):
        SwarmEngine(big, "scenario1", 0.5, 1, intra_env_min_robots=-1)


def test_run_names_an_unregistered_policy_on_both_paths():
    """A policy class nobody registered is refused by name before any kernel is typed, on the
    batch path and on the one-large-swarm path alike; registered ones run."""
    world = WorldConfig(n_robots=50, duration_s=0.05)
    bi = make_policy("biobjective_ee")
    with thread_limit(2, torch_threads=None):
        for n_envs, min_robots in ((2, 2000), (1, 0)):
            engine = SwarmEngine(world, "scenario1", 0.5, n_envs, intra_env_min_robots=min_robots)
            assert engine.intra_env == (n_envs == 1)
            engine.reset(list(range(n_envs)))
            with pytest.raises(TypeError, match="tuple is not a registered compiled policy"):
                engine.run((np.zeros(3),))
            bi.reset(n_envs, world.n_robots, list(range(n_envs)))
            engine.run(bi.compiled())
            assert engine.tick == engine.n_ticks
