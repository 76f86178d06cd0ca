"""One environment gives the same run bit for bit on 1 and 2 numba threads (issue 12: the
parallelism inside one environment must not change any result), at N = 2,000 in a small arena
(about 170 robots in range: dense messaging, full inboxes, obstacle turns between robots) and
at the paper's density. Every array of the engine's state is compared after every tick."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from agents.base import LoopView
from agents.loop import run_episodes
from agents.registry import make_policy
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.engine import SwarmEngine

WORLDS = {
    "dense": WorldConfig(n_robots=2000, arena_side_m=3.0, duration_s=0.3),
    "paper_density": WorldConfig.at_density(2000, duration_s=0.5),
}

pytestmark = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                reason="numba was started with a single thread")


def _state_arrays(engine: SwarmEngine) -> dict[str, np.ndarray]:
    state = engine.state
    items = state._asdict().items() if hasattr(state, "_asdict") else vars(state).items()
    return {k: np.array(a, copy=True) for k, a in items if isinstance(a, np.ndarray)}


def _engine_run(world: WorldConfig, threads: int) -> list[dict[str, np.ndarray]]:
    old = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        engine = SwarmEngine(world, "scenario2_noisy", 0.5, 1)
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
    finally:
        numba.set_num_threads(old)


@pytest.mark.parametrize("name", list(WORLDS))
def test_tick_by_tick_state_is_identical_on_one_and_two_threads(name):
    one, two = _engine_run(WORLDS[name], 1), _engine_run(WORLDS[name], 2)
    assert len(one) == len(two) == WORLDS[name].n_ticks + 1
    for k, (a, b) in enumerate(zip(one, two, strict=True)):
        for field in a:
            assert np.array_equal(a[field], b[field], equal_nan=True), f"{field} differs at tick {k}"
    # the runs must really evolve: positions and genomes change over the episode
    moved = [f for f in one[0] if not np.array_equal(one[0][f], one[-1][f])]
    assert moved, "nothing changed during the episode"
    if name == "dense":  # about 170 robots in range: inboxes of hundreds of slots
        assert WORLDS[name].resolved_inbox_capacity > 300


@pytest.mark.parametrize("name", list(WORLDS))
def test_fused_run_is_identical_on_one_and_two_threads(name):
    world = WORLDS[name]
    out = []
    old = numba.get_num_threads()
    try:
        for threads in (1, 2):
            numba.set_num_threads(threads)
            out.append(run_episodes("biobjective_ee", "scenario2_noisy", 0.5, [3], world,
                                    record_series=True, final_genomes=True, optimality_gap=False))
    finally:
        numba.set_num_threads(old)
    a, b = out
    for k in a.metrics:
        assert np.array_equal(a.metrics[k], b.metrics[k], equal_nan=True), k
    assert np.array_equal(a.series, b.series) and np.array_equal(a.final_genomes, b.final_genomes)
