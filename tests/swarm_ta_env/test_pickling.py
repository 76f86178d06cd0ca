"""Pickling the engine and the PettingZoo env (parallel and AEC) in any state: before reset,
mid-episode (also inside a tick, and after a partial reset), after the end. The compiled entry
points are looked up again on load, never pickled; an unpickled copy continues the same
episode bit for bit (the next 50 steps equal the original's)."""

from __future__ import annotations

import pickle

import cloudpickle
import numpy as np
import pytest

from swarm_ta_env import GaussianMixture, Scenario, WorldConfig
from swarm_ta_env import swarm_task_allocation_v0 as stav0
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.state import CACHE_LINE, SCRATCH_FIELDS

pytestmark = pytest.mark.usefixtures("one_numba_thread")
PICKLERS = [pytest.param(pickle, id="pickle"), pytest.param(cloudpickle, id="cloudpickle")]
STEPS = 50


def round_trip(obj, pickler):
    return pickler.loads(pickler.dumps(obj))


def engine_state(engine: SwarmEngine) -> dict[str, np.ndarray]:
    return {k: np.array(a, copy=True) for k, a in engine.state._asdict().items() if k not in SCRATCH_FIELDS}


def assert_same_engine(a: SwarmEngine, b: SwarmEngine) -> None:
    sa, sb = engine_state(a), engine_state(b)
    for k in sa:
        np.testing.assert_array_equal(sa[k], sb[k], err_msg=k)
    assert (a.tick, a.in_tick, a.done, a.seeds) == (b.tick, b.in_tick, b.done, b.seeds)


def engine_ticks(engines: list[SwarmEngine], n: int, rng: np.random.Generator) -> None:
    """``n`` ticks of every engine with the same actions (the first may end a begun tick)."""
    shape = (engines[0].n_envs, engines[0].n_robots)
    for _ in range(n):
        x, y, rho = rng.uniform(size=shape), rng.choice([-1.0, 1.0], size=shape), rng.normal(size=shape)
        for e in engines:
            if not e.in_tick:
                e.begin_tick()
            e.end_tick(x, y, rho)
        assert_same_engine(*engines)


@pytest.mark.parametrize("pickler", PICKLERS)
def test_engine_round_trips_before_reset_mid_tick_after_partial_reset_and_after_the_end(pickler):
    world = WorldConfig(n_robots=12, duration_s=0.6)  # 60 ticks
    rng = np.random.default_rng(0)
    fresh = SwarmEngine(world, "scenario2", 0.5, n_envs=3)
    a, b = fresh, round_trip(fresh, pickler)  # before reset
    for e in (a, b):
        e.reset([4, 5, 6])
    engine_ticks([a, b], 30, rng)
    a.begin_tick()  # inside a tick: the firing robots wait for their actions
    b = round_trip(a, pickler)
    assert b.in_tick and b._begin_k.entry is None  # the compiled entry is looked up again
    engine_ticks([a, b], 10, rng)
    for e in (a, b):
        e.reset([9], envs=[1])  # env 1 on its own clock from now on
    b = round_trip(a, pickler)
    engine_ticks([a, b], 30, rng)  # env 0 and 2 end at tick 60, env 1 goes on
    assert list(a.ticks) == [60, 30, 60]
    engine_ticks([a, b], 30, rng)
    assert a.done
    b = round_trip(a, pickler)  # after the end
    assert b.done and b.episode_metrics().keys() == a.episode_metrics().keys()
    np.testing.assert_array_equal(b.episode_metrics()["peak_total"], a.episode_metrics()["peak_total"])
    for e in (a, b):
        e.reset([1, 2, 3])
    engine_ticks([a, b], STEPS, rng)


@pytest.mark.parametrize("pickler", PICKLERS)
def test_unpickled_engine_arrays_start_cache_lines_again(pickler):
    e = SwarmEngine(WorldConfig(n_robots=30), "scenario1", 0.5, n_envs=2)
    e.reset([0, 1])
    b = round_trip(e, pickler)
    for name, arr in b.state._asdict().items():
        if name not in ("params", "ftab", "gtab") and arr.size:
            assert arr.ctypes.data % CACHE_LINE == 0, name
    assert all(x is y for x, y in zip(b._args, b.state.arrays(), strict=True))  # the kernels' view


def test_engine_with_callable_landscapes_cloudpickles_and_continues_the_same_run():
    scen = Scenario("mine", f=GaussianMixture.of((0.2, 0.1, 1.0)), g=lambda xbar: 1.0 - (xbar - 0.3) ** 2)
    a, ref = (SwarmEngine(WorldConfig(n_robots=8), scen, 0.5, n_envs=2) for _ in range(2))
    for e in (a, ref):  # Pi computed in Python (not a compiled landscape)
        e.reset([0, 1])
    rng = np.random.default_rng(3)
    engine_ticks([a, ref], 10, rng)
    engine_ticks([a, round_trip(a, cloudpickle)], STEPS, rng)


# ---------------------------------------------------------------- PettingZoo, parallel
def assert_same_dicts(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=str(k))


def parallel_steps(envs, n: int, rng: np.random.Generator) -> None:
    """``n`` steps of both envs with the same random in-space actions, outputs compared."""
    a, b = envs
    for _ in range(n):
        acts = {ag: rng.uniform(-1.0, 1.0, 3).astype(np.float32) for ag in a.agents}
        for part_a, part_b in zip(a.step(acts), b.step(acts), strict=True):
            assert_same_dicts(part_a, part_b)  # observations, rewards, flags, infos
        if a.agents:
            np.testing.assert_array_equal(a.state(), b.state())
        assert a.agents == b.agents


@pytest.mark.parametrize("pickler", PICKLERS)
def test_parallel_env_round_trips_before_reset_mid_episode_and_after_the_end(pickler):
    rng = np.random.default_rng(1)
    env = stav0.parallel_env(n_robots=20, max_cycles=60, scenario="scenario2_noisy")
    copy = round_trip(env, pickler)  # before reset
    for e in (env, copy):
        e.reset(seed=7)
    parallel_steps((env, copy), 30, rng)
    copy = round_trip(env, pickler)  # mid-episode
    parallel_steps((env, copy), 30, rng)  # to the episode's end (60 steps)
    assert env.agents == []
    copy = round_trip(env, pickler)  # after the end
    obs_a, _ = env.reset()  # no seed: both continue the stream started by seed 7
    obs_b, _ = copy.reset()
    assert env.last_seed == copy.last_seed != 7
    np.testing.assert_array_equal(obs_a["robot_3"], obs_b["robot_3"])
    parallel_steps((env, copy), STEPS, rng)


def test_rendering_env_pickles_and_draws_again():
    env = stav0.parallel_env(n_robots=6, max_cycles=20, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    copy = round_trip(env, pickle)
    np.testing.assert_array_equal(copy.render(), frame)


# ---------------------------------------------------------------- PettingZoo, AEC
def aec_steps(envs, n_cycles: int, rng: np.random.Generator) -> None:
    a, b = envs
    for _ in range(n_cycles * len(a.possible_agents)):
        assert a.agent_selection == b.agent_selection
        la, lb = a.last(), b.last()
        np.testing.assert_array_equal(la[0], lb[0])
        assert la[1:4] == lb[1:4] and la[4] == lb[4]
        action = None if la[2] or la[3] else rng.uniform(-1.0, 1.0, 3).astype(np.float32)
        a.step(action)
        b.step(action)


@pytest.mark.parametrize("pickler", PICKLERS)
def test_aec_env_round_trips_before_reset_mid_episode_and_after_the_end(pickler):
    rng = np.random.default_rng(2)
    env = stav0.env(n_robots=5, max_cycles=60)
    copy = round_trip(env, pickler)  # before reset
    for e in (env, copy):
        e.reset(seed=3)
    aec_steps((env, copy), 20, rng)
    copy = round_trip(env, pickler)  # mid-episode, between two robots' turns
    aec_steps((env, copy), 41, rng)  # past the end: the truncated robots step with None
    assert env.agents == []
    copy = round_trip(env, pickler)  # after the end
    for e in (env, copy):
        e.reset()
    aec_steps((env, copy), STEPS, rng)
