"""Tests of the PettingZoo adapter swarm_task_allocation_v0 (swarm_ta_env/envs/swarm_task_allocation.py)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

from swarm_ta_env import SwarmEngine, WorldConfig
from swarm_ta_env import swarm_task_allocation_v0 as stav0
from swarm_ta_env.envs.swarm_task_allocation import observation_size

SMALL = {"n_robots": 8, "duration_s": 0.5}
# the pre-issue-10 spaces and actions: exact float64 copies, raw [x, y, rho] (these tests check
# the engine semantics; the float32 / normalized defaults are tested in test_..._contract.py)
RAW64 = {"dtype": np.float64, "action_mode": "raw"}


def make(**kwargs):
    return stav0.parallel_env(**{**SMALL, **RAW64, **kwargs})


def random_actions(env, rng):
    a = rng.uniform([0.0, -1.0, -5.0], [1.0, 1.0, 5.0], size=(len(env.agents), 3))
    return dict(zip(env.agents, a, strict=True))


def stack(obs, agents):
    return np.stack([obs[a] for a in agents])


# ---------------------------------------------------------------- PettingZoo checkers
def test_parallel_api_test_passes_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(make(n_robots=6, duration_s=0.3), num_cycles=100)
    assert [str(w.message) for w in caught] == []


def test_aec_api_test_passes():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        api_test(stav0.env(n_robots=5, duration_s=0.2), num_cycles=50)
    assert [str(w.message) for w in caught] == []  # finite bounds: no complaint left


def test_parallel_seed_test_passes():
    parallel_seed_test(lambda: make(n_robots=6, duration_s=0.3), num_cycles=50)


def test_metadata_agents_and_cached_spaces():
    env = make(n_robots=5, rho_limit=7.0)
    assert env.metadata == {"name": "swarm_task_allocation_v0", "render_modes": ["human", "rgb_array"],
                            "render_fps": 10, "is_parallelizable": True}
    assert env.possible_agents == [f"robot_{i}" for i in range(5)]
    obs_space, act_space = env.observation_space("robot_2"), env.action_space("robot_2")
    assert obs_space is env.observation_space("robot_2") and act_space is env.action_space("robot_2")
    assert obs_space.shape == (6 + 5 * 4,) and obs_space.dtype == np.float64
    # scenario1, w = 0.5, no noise: Pi = (f + g) / 2 with f, g in (0, 1] -> [0, 1] (+ padding)
    assert obs_space.low[[0, 2, 3, 4, 5]].tolist() == [0, -1, -7, 0, 0]
    assert obs_space.high[[0, 2, 3, 4, 5]].tolist() == [1, 1, 7, 1, 4]
    assert obs_space.low[1] == pytest.approx(0.0, abs=1e-3) and obs_space.low[1] <= 0.0
    assert obs_space.high[1] == pytest.approx(1.0, abs=1e-3) and obs_space.high[1] >= 1.0
    assert obs_space.low[6:11].tolist() == obs_space.low[[0, 1, 2, 3, 4]].tolist()
    assert act_space.shape == (3,) and act_space.dtype == np.float64
    assert act_space.low.tolist() == [0, -1, -7] and act_space.high.tolist() == [1, 1, 7]


# ---------------------------------------------------------------- determinism
def run_trajectory(seed, steps=200, **kwargs):
    env = make(duration_s=3.0, **kwargs)
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(123)
    frames = [(stack(obs, env.agents), None, infos)]
    for _ in range(steps):
        obs, rew, _, _, infos = env.step(random_actions(env, rng))
        frames.append((stack(obs, env.possible_agents), rew, infos))
    return frames


@pytest.mark.parametrize("kwargs", [{}, {"scenario": "scenario2_noisy", "message_model": "snapshot"}])
def test_same_seed_is_bit_identical_for_200_steps(kwargs):
    a, b = run_trajectory(5, **kwargs), run_trajectory(5, **kwargs)
    for (oa, ra, ia), (ob, rb, ib) in zip(a, b, strict=True):
        assert np.array_equal(oa, ob)
        assert ra == rb and ia == ib
    c = run_trajectory(6, steps=5, **kwargs)
    assert not np.array_equal(a[0][0], c[0][0])


def test_reset_without_seed_draws_fresh_seeds_and_bad_seeds_raise():
    env = make()
    o1, _ = env.reset()
    s1 = env.last_seed
    o2, _ = env.reset()
    assert s1 != env.last_seed and 0 <= s1 < 2**63
    assert not np.array_equal(o1["robot_0"], o2["robot_0"])
    o3, _ = env.reset(seed=np.int64(s1))
    assert np.array_equal(o1["robot_0"], o3["robot_0"])
    for bad in (-1, 1.5, "3"):
        with pytest.raises(ValueError, match="seed"):
            env.reset(seed=bad)


# ---------------------------------------------------------------- adapter fidelity
def copy_best_policy(x, pi, y, rho, acting, msgs, valid):
    """Copy the best neighbour's genome if better, else step down 0.01; flip y; rho += 0.5."""
    pim = np.where(valid, msgs[:, :, 1], -np.inf)
    best = np.argmax(pim, axis=1) if msgs.shape[1] else np.zeros(len(x), dtype=int)
    has_better = valid.any(axis=1) & (pim.max(axis=1, initial=-np.inf) > pi)
    best_x = msgs[np.arange(len(x)), best, 0] if msgs.shape[1] else x
    new_x = np.where(has_better, best_x, np.clip(x - 0.01, 0.0, 1.0))
    new_x = np.where(acting, new_x, 0.987)  # ignored for non-acting robots
    return new_x, -y, rho + 0.5


def from_obs(obs, agents, n):
    O = stack(obs, agents)
    slots = O[:, 6:].reshape(n, n - 1, 5)
    return O[:, 0], O[:, 1], O[:, 2], O[:, 3], O[:, 4] == 1.0, slots[:, :, :4], slots[:, :, 4] == 1.0


def from_engine(e):
    count = e.inbox_count[0]
    C = e.inbox_messages.shape[2]
    valid = np.arange(C)[None, :] < count[:, None]
    return (e.genomes[0].copy(), e.pi[0].copy(), e.msg_y[0].copy(), e.msg_rho[0].copy(),
            e.state.fires[0].copy(), e.inbox_messages[0].copy(), valid)


@pytest.mark.parametrize("kwargs", [
    {"scenario": "scenario1_noisy"},
    {"scenario": "scenario2", "message_model": "snapshot", "control": "sync"},
    {"scenario": "scenario3_1", "world": WorldConfig(inbox_capacity=2), "comm_range_m": 3.0},
])
def test_env_reproduces_the_engine_driven_directly(kwargs):
    n = 10
    env = stav0.parallel_env(n_robots=n, duration_s=1.0, **RAW64, **kwargs)
    engine = SwarmEngine(env.world, kwargs["scenario"], 0.5)
    obs, _ = env.reset(seed=42)
    engine.reset([42])
    engine.begin_tick()
    steps = 0
    while env.agents:
        parts = from_obs(obs, env.agents, n)
        ref = from_engine(engine)
        for got, want in zip(parts[:5], ref[:5], strict=True):
            assert np.array_equal(got, want)  # observation is an exact copy of the engine state
        x, y, rho = copy_best_policy(*parts)
        obs, *_ = env.step({a: np.array([x[i], y[i], rho[i]]) for i, a in enumerate(env.agents)})
        ex, ey, erho = copy_best_policy(*ref)
        engine.end_tick(ex[None], ey[None], erho[None])
        if not engine.done:
            engine.begin_tick()
        for view in ("genomes", "pi", "msg_y", "msg_rho", "positions"):
            assert np.array_equal(getattr(env.engine, view), getattr(engine, view))
        steps += 1
    assert steps == engine.n_ticks == 100
    got, want = env.engine.episode_metrics(), engine.episode_metrics()
    assert got.keys() == want.keys()
    for k in want:
        assert np.array_equal(got[k], want[k], equal_nan=True), k


def test_observation_slots_mirror_the_inbox_and_capacity():
    n, C = 9, 3
    env = stav0.parallel_env(n_robots=n, duration_s=1.0, comm_range_m=3.0,
                             world=WorldConfig(inbox_capacity=C), **RAW64)
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    seen_full = False
    for _ in range(30):
        e = env.engine
        for i, a in enumerate(env.agents):
            d = stav0.decode_observation(obs[a], n)
            m = int(e.inbox_count[0, i])
            assert d["n_neighbours"] == m <= C and env.observation_space(a).contains(obs[a])
            assert d["valid"].tolist() == [s < m for s in range(n - 1)]
            assert np.array_equal(d["messages"][:m], e.inbox_messages[0, i, :m])
            assert not d["messages"][m:].any() and not obs[a][6 + 5 * m:].any()
            seen_full |= m == C
        obs, *_ = env.step(random_actions(env, rng))
    assert seen_full


# ---------------------------------------------------------------- rewards, actions, truncation
def test_rewards_are_pi_of_acting_robots_and_zero_otherwise():
    env = make(duration_s=1.0, scenario="scenario1_noisy")
    env.reset(seed=3)
    rng = np.random.default_rng(1)
    n_acting = n_idle = 0
    while env.agents:
        obs, rew, _, _, infos = env.step(random_actions(env, rng))
        if not env.agents:
            assert all(r == 0.0 for r in rew.values())
            break
        pi, fires = env.engine.pi[0], env.engine.state.fires[0]
        for i, a in enumerate(env.possible_agents):
            assert infos[a]["acting"] is bool(fires[i]) and (obs[a][4] == 1.0) == fires[i]
            assert infos[a]["n_neighbours"] == env.engine.inbox_count[0, i] == obs[a][5]
            assert infos[a]["n_in_range"] == int(env.engine.n_in_range[0, i])
            assert rew[a] == (pi[i] if fires[i] else 0.0)
            assert type(rew[a]) is float
        n_acting += int(fires.sum())
        n_idle += int((~fires).sum())
    assert n_acting > 0 and n_idle > 0


def test_only_acting_robots_actions_are_applied():
    a, b = make(duration_s=1.0), make(duration_s=1.0)
    obs_a, _ = a.reset(seed=9)
    b.reset(seed=9)
    rng = np.random.default_rng(2)
    while a.agents:
        acting = stack(obs_a, a.agents)[:, 4] == 1.0
        act = random_actions(a, rng)
        garbage = random_actions(b, rng)
        mixed = {ag: (act[ag] if acting[i] else garbage[ag]) for i, ag in enumerate(b.agents)}
        before = a.engine.genomes[0].copy()
        obs_a, *_ = a.step(act)
        b.step(mixed)
        x = np.array([act[ag][0] for ag in a.possible_agents])
        y = np.array([act[ag][1] for ag in a.possible_agents])
        after = stack(obs_a, a.possible_agents)
        assert np.array_equal(after[:, 0], np.where(acting, x, before))
        assert np.array_equal(after[acting, 2], np.where(y[acting] >= 0, 1.0, -1.0))
        assert np.array_equal(a.engine.state.robots, b.engine.state.robots)


@pytest.mark.parametrize(("duration_s", "dt_s"), [(0.37, 0.01), (0.3, 0.1), (0.25, 0.05)])
def test_truncation_after_round_duration_over_dt_steps(duration_s, dt_s):
    env = make(duration_s=duration_s, dt_s=dt_s, control_period_s=dt_s)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    steps = 0
    while True:
        obs, rew, term, trunc, infos = env.step(random_actions(env, rng))
        steps += 1
        if any(trunc.values()):
            break
        assert not any(term.values())
    assert steps == round(duration_s / dt_s)
    assert all(trunc.values()) and not any(term.values()) and set(trunc) == set(env.possible_agents)
    assert all(r == 0.0 for r in rew.values()) and env.agents == []
    assert all(o[4] == 0.0 for o in obs.values()) and not any(i["acting"] for i in infos.values())
    with pytest.raises(RuntimeError, match="episode ended"):
        env.step(random_actions(make(), rng))
    env.reset(seed=1)
    assert env.agents == env.possible_agents


def test_step_before_reset_raises():
    env = make()
    with pytest.raises(RuntimeError, match="reset"):
        env.step({a: np.zeros(3) for a in env.possible_agents})


def test_single_robot_world():
    env = stav0.parallel_env(n_robots=1, duration_s=0.2)
    obs, _ = env.reset(seed=0)
    assert obs["robot_0"].shape == (6,) == (observation_size(1),)
    while env.agents:
        obs, *_ = env.step({"robot_0": np.array([0.3, 1.0, 0.0])})
    assert obs["robot_0"][5] == 0.0


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(("kwargs", "name", "shown"), [
    ({"n_robots": 0}, "n_robots", "0"), ({"n_robots": 2.5}, "n_robots", "2.5"),
    ({"w": -0.1}, "w", "-0.1"), ({"w": 1.5}, "w", "1.5"),
    ({"comm_range_m": -1.0}, "comm_range_m", "-1.0"), ({"noise_std": -0.1}, "noise_std", "-0.1"),
    ({"duration_s": 0.001}, "duration_s", "0.001"), ({"dt_s": 0.0}, "dt_s", "0.0"),
    ({"dt_s": 2.0}, "dt_s", "2.0"), ({"control": "foo"}, "control", "'async', 'sync'"),
    ({"control_period_s": 0.015}, "control_period_s", "0.015"),
    ({"message_model": "foo"}, "message_model", "'inbox', 'snapshot'"),
    ({"scenario": "nope"}, "scenario", "scenario1, scenario2"),
    ({"render_mode": "ansi"}, "render_mode", "'human', 'rgb_array'"),
    ({"rho_limit": 0.0}, "rho_limit", "0.0"), ({"rho_limit": math.inf}, "rho_limit", "inf"),
    ({"clip_actions": "yes"}, "clip_actions", "'yes'"), ({"world": "x"}, "world", "str"),
])
def test_bad_arguments_raise_naming_parameter_and_value(kwargs, name, shown):
    with pytest.raises(ValueError) as info:
        make(**kwargs)
    assert name in str(info.value) and shown in str(info.value)


def test_world_fields_are_overridden_by_explicit_kwargs_and_noise_by_noise_std():
    base = WorldConfig(n_robots=5, comm_range_m=0.1, sense_range_m=0.2)
    env = stav0.parallel_env(world=base)
    assert (env.world.n_robots, env.world.comm_range_m, env.world.duration_s) == (5, 0.1, 60.0)
    env = stav0.parallel_env(world=base, n_robots=7, dt_s=0.02)
    assert (env.world.n_robots, env.world.comm_range_m, env.world.sense_range_m) == (7, 0.1, 0.2)
    assert env.world.dt_s == 0.02 and len(env.possible_agents) == 7
    assert stav0.parallel_env(scenario="scenario1_noisy").engine.scenario.noise_std == 0.1
    assert stav0.parallel_env(scenario="scenario1_noisy", noise_std=0.0).engine.scenario.noise_std == 0.0
    assert stav0.parallel_env().world == WorldConfig()


def good_actions(env):
    return {a: np.array([0.5, 1.0, 0.0]) for a in env.agents}


@pytest.mark.parametrize(("change", "pattern"), [
    (lambda d: d.pop("robot_3"), "action of robot_3 is missing"),
    (lambda d: d.update(robot_99=np.zeros(3)), "unknown agent 'robot_99'"),
    (lambda d: d.update(robot_2=np.zeros(2)), r"action of robot_2 must have shape \(3,\)"),
    (lambda d: d.update(robot_2=np.zeros((1, 3))), r"action of robot_2 must have shape \(3,\)"),
    (lambda d: d.update(robot_4="abc"), "action of robot_4 must be 3 numbers"),
    (lambda d: d.update(robot_1=np.array([np.nan, 0.0, 0.0])), "action of robot_1 must be finite"),
    (lambda d: d.update(robot_1=np.array([0.5, 0.0, np.inf])), "action of robot_1 must be finite"),
    (lambda d: d.update(robot_5=np.array([1.5, 0.0, 0.0])), "action of robot_5 has x = 1.5 outside"),
    (lambda d: d.update(robot_6=np.array([0.5, -2.0, 0.0])), "action of robot_6 has y = -2.0 outside"),
    (lambda d: d.update(robot_0=np.array([0.5, 0.0, 2e6])), "action of robot_0 has rho = 2000000.0"),
])
def test_bad_actions_raise_naming_the_robot(change, pattern):
    env = make()
    env.reset(seed=0)
    actions = good_actions(env)
    change(actions)
    state = env.engine.state.robots.copy()
    with pytest.raises(ValueError, match=pattern):
        env.step(actions)
    assert np.array_equal(env.engine.state.robots, state)  # nothing was applied
    with pytest.raises(ValueError, match="must be a dict"):
        env.step([np.zeros(3)] * 8)


def test_clip_actions_clips_into_the_space_but_not_non_finite_or_missing():
    env = make(clip_actions=True, rho_limit=10.0, control="sync")
    env.reset(seed=0)  # sync: every robot acts at tick 0
    actions = {a: np.array([1.7, -5.0, 1e9]) for a in env.agents}
    actions["robot_1"] = np.array([-0.2, 3.0, -1e9])
    obs, *_ = env.step(actions)
    assert obs["robot_0"][[0, 2, 3]].tolist() == [1.0, -1.0, 10.0]
    assert obs["robot_1"][[0, 2, 3]].tolist() == [0.0, 1.0, -10.0]
    bad = good_actions(env)
    bad["robot_2"] = np.array([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="robot_2 must be finite"):
        env.step(bad)
    bad = good_actions(env)
    del bad["robot_7"]
    with pytest.raises(ValueError, match="robot_7 is missing"):
        env.step(bad)


def test_decode_observation_names_the_parts_and_checks_shape():
    obs = np.arange(observation_size(3), dtype=np.float64)
    obs[4], obs[5], obs[10], obs[15] = 1.0, 1.0, 1.0, 0.0
    d = stav0.decode_observation(obs, 3)
    assert (d["x"], d["pi"], d["y"], d["rho"], d["acting"], d["n_neighbours"]) == (0, 1, 2, 3, True, 1)
    assert d["messages"].tolist() == [[6, 7, 8, 9], [11, 12, 13, 14]]
    assert d["valid"].tolist() == [True, False]
    with pytest.raises(ValueError, match=r"shape \(16,\)"):
        stav0.decode_observation(obs[:-1], 3)
