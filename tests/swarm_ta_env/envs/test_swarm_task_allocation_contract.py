"""The issue-10 contract of swarm_task_allocation_v0 (swarm_ta_env/envs/swarm_task_allocation.py,
envs/contract.py, envs/encoding.py): state, seeding, dtypes, action modes, bounds, max_cycles."""

from __future__ import annotations

import math
import types
import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, max_cycles_test, parallel_api_test, parallel_seed_test, state_test

from swarm_ta_env import swarm_task_allocation_v0 as stav0
from swarm_ta_env.envs.contract import EpisodeSeeds, actions_to_raw, normalized_to_raw

SMALL = {"n_robots": 6, "duration_s": 0.3}


def make(**kwargs):
    return stav0.parallel_env(**{**SMALL, **kwargs})


def stack(obs, agents):
    return np.stack([obs[a] for a in agents])


def episode(env, seed, rng):
    """One whole episode with actions sampled from ``rng``: observations, rewards, states."""
    obs, _ = env.reset(seed=seed)
    agents = env.possible_agents
    out = [stack(obs, agents).tobytes(), env.state().tobytes()]
    while env.agents:
        A = rng.uniform(-1.0, 1.0, size=(len(agents), 3)).astype(np.float32)
        obs, rew, *_ = env.step(dict(zip(agents, A, strict=True)))
        out += [stack(obs, agents).tobytes(), np.array([rew[a] for a in agents]).tobytes(),
                env.state().tobytes()]
    return out


# ---------------------------------------------------------------- PettingZoo checkers
def test_state_test_passes_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        state_test(stav0.env(**SMALL), make(), num_cycles=20)
    assert [str(w.message) for w in caught] == []


def test_max_cycles_test_passes_and_max_cycles_sets_the_episode_length():
    max_cycles_test(types.SimpleNamespace(parallel_env=stav0.parallel_env, env=stav0.env))
    env = stav0.parallel_env(n_robots=3, max_cycles=7, dt_s=0.02)
    assert env.engine.n_ticks == 7 and env.world.duration_s == pytest.approx(0.14)
    with pytest.raises(ValueError, match=r"duration_s or max_cycles.*0\.5.*7"):
        stav0.parallel_env(max_cycles=7, duration_s=0.5)
    with pytest.raises(ValueError, match=r"max_cycles must be an integer in \[1, inf\), got 0"):
        stav0.parallel_env(max_cycles=0)


def test_default_spaces_pass_the_api_and_seed_tests_without_warnings():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        parallel_api_test(make(scenario="scenario2_noisy"), num_cycles=40)
        api_test(stav0.env(**SMALL, scenario="scenario2_noisy"), num_cycles=30)
        parallel_seed_test(lambda: make(scenario="scenario2_noisy"), num_cycles=40)
    assert [str(w.message) for w in caught] == []


# ---------------------------------------------------------------- state
def test_state_holds_every_robot_in_the_documented_layout():
    env = make(n_robots=5, control="sync", dtype=np.float64, action_mode="raw")
    env.reset(seed=4)
    e = env.engine
    S = env.state().reshape(5, 9)
    assert env.state_space.shape == (45,) and env.state_space.dtype == np.float64
    side = env.world.arena_side_m
    assert np.array_equal(S[:, 0], e.genomes[0]) and np.array_equal(S[:, 1], e.pi[0])
    assert np.array_equal(S[:, 2], e.msg_y[0]) and np.array_equal(S[:, 3], e.msg_rho[0])
    assert S[:, 4].tolist() == [1.0] * 5  # sync: every robot acts at tick 0
    assert np.allclose(S[:, 5:7], e.positions[0] / side, rtol=0, atol=1e-15)
    assert np.allclose(S[:, 7], np.cos(e.headings[0]), rtol=0, atol=1e-15)
    assert np.allclose(S[:, 8], np.sin(e.headings[0]), rtol=0, atol=1e-15)
    env.step({a: np.array([0.25, -1.0, 3.0]) for a in env.agents})
    S = env.state().reshape(5, 9)
    assert S[:, 0].tolist() == [0.25] * 5 and S[:, 3].tolist() == [3.0] * 5
    assert S[:, 4].tolist() == [0.0] * 5  # nobody acts at tick 1 in sync mode


# ---------------------------------------------------------------- seeding (Gymnasium rule)
def test_unseeded_resets_continue_a_stream_derived_from_the_seed():
    a, b = make(scenario="scenario1_noisy"), make(scenario="scenario1_noisy")
    ra, rb = np.random.default_rng(8), np.random.default_rng(8)
    first_a, first_b = episode(a, 21, ra), episode(b, 21, rb)
    assert first_a == first_b
    eps_a = [episode(a, None, ra) for _ in range(3)]
    eps_b = [episode(b, None, rb) for _ in range(3)]
    assert eps_a == eps_b  # same seed, same actions: the same sequence of episodes
    starts = [first_a[0], *(e[0] for e in eps_a)]
    assert len(set(starts)) == 4  # consecutive episodes differ
    c = make(scenario="scenario1_noisy")
    assert episode(c, 22, np.random.default_rng(8))[0] != first_a[0]


def test_seeded_reset_is_independent_of_what_came_before():
    a, b = make(), make()
    a.reset(seed=1)
    a.reset()
    oa, _ = a.reset(seed=5)
    ob, _ = b.reset(seed=5)
    assert stack(oa, a.agents).tobytes() == stack(ob, b.agents).tobytes()
    assert a.last_seed == 5
    a.reset()
    b.reset()
    assert a.last_seed == b.last_seed != 5


def test_reset_before_any_seed_draws_from_entropy():
    a, b = make(), make()
    a.reset()
    b.reset()
    assert a.last_seed != b.last_seed  # two fresh envs: two entropy draws (equal w.p. 2^-63)


def test_episode_seeds_stream():
    s = EpisodeSeeds()
    assert s.next(np.int64(9)) == 9
    follow = [s.next() for _ in range(3)]
    t = EpisodeSeeds()
    assert t.next(9) == 9 and [t.next() for _ in range(3)] == follow
    assert len(set(follow)) == 3 and all(0 <= v < 2**63 for v in follow)
    for bad in (-1, 1.5, "3"):
        with pytest.raises(ValueError, match="seed"):
            s.next(bad)


# ---------------------------------------------------------------- dtypes, action modes
def test_default_spaces_are_float32_normalized():
    env = make(rho_scale=2.0)
    obs, _ = env.reset(seed=0)
    act, osp = env.action_space("robot_0"), env.observation_space("robot_0")
    assert act.dtype == osp.dtype == env.state_space.dtype == np.float32
    assert act.low.tolist() == [-1, -1, -1] and act.high.tolist() == [1, 1, 1]
    assert obs["robot_0"].dtype == np.float32 and env.state().dtype == np.float32
    assert osp.low[3] == -2.0 and osp.high[3] == 2.0  # own rho within +-rho_scale
    assert act is not env.action_space("robot_1")  # one space per agent (seeded separately)


def test_normalized_actions_map_onto_raw_as_documented():
    A = np.array([[-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [0.5, -0.25, -0.5]],
                 dtype=np.float32)
    R = actions_to_raw(A, "normalized", 4.0)
    assert R.dtype == np.float64
    assert R.tolist() == [[0.0, -1.0, -4.0], [1.0, 1.0, 4.0], [0.5, 0.0, 0.0], [0.75, -0.25, -2.0]]
    assert actions_to_raw(A, "raw", 4.0).tolist() == A.astype(np.float64).tolist()
    B = np.random.default_rng(0).uniform(-1.0, 1.0, size=(10000, 3))  # float64 inputs too
    R = actions_to_raw(B, "normalized", 3.7)
    assert np.array_equal(R[:, 0], (B[:, 0] + 1.0) / 2.0) and np.array_equal(R[:, 1], B[:, 1])
    assert np.array_equal(R[:, 2], B[:, 2] * 3.7)


def test_normalized_env_applies_the_mapped_actions():
    env = make(n_robots=4, control="sync", rho_scale=4.0, dtype=np.float64)
    env.reset(seed=2)
    A = {"robot_0": [-1.0, -1.0, -1.0], "robot_1": [1.0, 1.0, 1.0], "robot_2": [0.0, 0.0, 0.0],
         "robot_3": [0.5, -0.25, -0.5]}
    obs, *_ = env.step({a: np.array(v, dtype=np.float32) for a, v in A.items()})
    got = [obs[a][[0, 2, 3]].tolist() for a in env.possible_agents]
    # y: the engine keeps only the sign (>= 0 means +1)
    assert got == [[0.0, -1.0, -4.0], [1.0, 1.0, 4.0], [0.5, 1.0, 0.0], [0.75, -1.0, -2.0]]


def test_float32_observations_are_the_float64_ones_rounded():
    kw = {"scenario": "scenario2_noisy", "action_mode": "raw"}
    a, b = make(**kw), make(**kw, dtype=np.float64)
    oa, _ = a.reset(seed=3)
    ob, _ = b.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert np.array_equal(stack(oa, a.agents), stack(ob, b.agents).astype(np.float32))
        assert np.array_equal(a.state(), b.state().astype(np.float32))
        A = rng.uniform([0.0, -1.0, -5.0], [1.0, 1.0, 5.0], size=(6, 3))
        oa, ra, *_ = a.step(dict(zip(a.agents, A, strict=True)))
        ob, rb, *_ = b.step(dict(zip(b.agents, A, strict=True)))
        assert ra == rb  # rewards stay exact Python floats


@pytest.mark.parametrize(("kwargs", "name", "shown"), [
    ({"dtype": np.int32}, "dtype", "int32"), ({"dtype": "float16"}, "dtype", "float16"),
    ({"action_mode": "scaled"}, "action_mode", "'normalized', 'raw'"),
    ({"rho_scale": 0.0}, "rho_scale", "0.0"), ({"rho_scale": math.nan}, "rho_scale", "nan"),
    ({"obs_slots": 6}, "obs_slots", "[0, 5]"), ({"obs_slots": -1}, "obs_slots", "-1"),
    ({"max_cycles": 2.5}, "max_cycles", "2.5"),
])
def test_bad_contract_arguments_raise_naming_parameter_and_value(kwargs, name, shown):
    with pytest.raises(ValueError) as info:
        make(**kwargs)
    assert name in str(info.value) and shown in str(info.value)


# ---------------------------------------------------------------- bounds, obs_slots
@pytest.mark.parametrize("kwargs", [
    {"scenario": "scenario2_noisy", "w": 0.8, "comm_range_m": 3.0},
    {"scenario": "scenario3_1_noisy", "w": 0.0, "message_model": "snapshot", "obs_slots": 2},
    {"scenario": "scenario1", "w": 1.0, "control": "sync", "action_mode": "raw", "rho_limit": 3.0},
])
def test_observations_and_states_stay_inside_their_finite_spaces(kwargs):
    env = stav0.parallel_env(n_robots=12, duration_s=2.0, **kwargs)
    space = env.observation_space("robot_0")
    assert np.isfinite(space.low).all() and np.isfinite(space.high).all()
    assert np.isfinite(env.state_space.low).all() and np.isfinite(env.state_space.high).all()
    obs, _ = env.reset(seed=0)
    lo_pi, hi_pi = np.inf, -np.inf
    while env.agents:
        assert all(space.contains(o) for o in obs.values())
        assert env.state_space.contains(env.state())
        lo_pi, hi_pi = min(lo_pi, env.engine.pi.min()), max(hi_pi, env.engine.pi.max())
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert lo_pi < hi_pi  # the run did measure varied Pi values


def test_pi_bounds_are_tight_for_a_noise_free_unimodal_scenario_and_widen_with_noise():
    space = make(w=0.5).observation_space("robot_0")
    lo, hi = space.low[1], space.high[1]
    assert -1e-3 < lo <= 0.0 and 1.0 <= hi < 1.001  # (f + g) / 2 with f, g in (0, 1]
    noisy = make(scenario="scenario1_noisy").observation_space("robot_0")
    assert noisy.high[1] == pytest.approx(hi + 8.5 * 0.1, abs=1e-6)  # the documented noise bound


def test_callable_scenario_has_unbounded_pi():
    from swarm_ta_env import Scenario

    mine = Scenario("mine", f=lambda x: x, g=lambda x: 1.0 - x)
    space = make(scenario=mine).observation_space("robot_0")
    assert space.low[1] == -np.inf and space.high[1] == np.inf and space.high[0] == 1.0


def test_obs_slots_truncates_the_message_slots():
    full = make(n_robots=8, comm_range_m=3.0, dtype=np.float64, action_mode="raw")
    few = make(n_robots=8, comm_range_m=3.0, dtype=np.float64, action_mode="raw", obs_slots=2)
    of, _ = full.reset(seed=7)
    os_, _ = few.reset(seed=7)
    assert few.observation_space("robot_0").shape == (6 + 5 * 2,)
    for _ in range(15):
        for a in full.agents:
            assert np.array_equal(os_[a], of[a][: 6 + 5 * 2])
            d = stav0.decode_observation(os_[a], 8, obs_slots=2)
            assert d["messages"].shape == (2, 4)
        A = {a: full.action_space(a).sample() for a in full.agents}
        of, *_ = full.step(A)
        os_, *_ = few.step(A)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_every_action_the_space_holds_is_accepted_with_an_unrepresentable_bound(dtype):
    # rho_limit = 0.1 is not a float32: the float32 Box holds float32(0.1) > 0.1, and the env
    # must accept its own space's bounds (it once validated against the float64 0.1 and
    # raised for action_space.high); a value past the Box's bound is still refused
    env = stav0.parallel_env(n_robots=3, action_mode="raw", rho_limit=0.1, dtype=dtype)
    env.reset(seed=0)
    space = env.action_space(env.agents[0])
    for corner in (space.high, space.low):
        env.step({a: corner for a in env.agents})
    space.seed(1)
    for _ in range(20):
        env.step({a: space.sample() for a in env.agents})
    beyond = space.high.astype(np.float64)
    beyond[2] = np.nextafter(beyond[2], np.inf)
    with pytest.raises(ValueError, match="rho = "):
        env.step({a: beyond for a in env.agents})


@pytest.mark.parametrize("mode", ["normalized", "raw"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_clip_to_raw_is_np_clip_then_to_raw_bit_for_bit(mode, dtype):
    # the one action conversion both envs apply (Contract.clip_to_raw), against its definition:
    # np.clip with the space's [3] bounds (a -0.0 at a zero bound becomes the bound's +0.0),
    # then to_raw; actions inside, outside and on the bounds, signed zeros, rho_limit 0.1 (not
    # a float32), leading shapes [B, N] and [N]
    env = stav0.parallel_env(n_robots=4, action_mode=mode, rho_limit=0.1, rho_scale=3.7, dtype=dtype)
    c = env.contract
    rng = np.random.default_rng(5)
    for adt in (np.float32, np.float64):
        A = (rng.standard_normal((6, 4, 3)) * 2).astype(adt)
        u = rng.random(A.shape)
        A[u < 0.15], A[(u >= 0.15) & (u < 0.3)] = -0.0, 0.0
        on_lo, on_hi = (u >= 0.3) & (u < 0.4), (u >= 0.4) & (u < 0.5)
        A[on_lo] = np.broadcast_to(c.space_low, A.shape)[on_lo]
        A[on_hi] = np.broadcast_to(c.space_high, A.shape)[on_hi]
        for actions in (A, A[0], np.asfortranarray(A)):
            want = np.moveaxis(c.to_raw(np.clip(actions, c.space_low, c.space_high)), -1, 0)
            got = c.clip_to_raw(actions)
            assert got.dtype == np.float64 and got.shape == want.shape
            assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_normalized_to_raw_is_the_normalized_envs_mapping():
    # the learned policies' training env and plug-in policy map their [-1, 1]^3 actions with
    # normalized_to_raw: it must be exactly what a normalized env applies (clip, then the affine
    # map), and give the engine what the documented formulas give: x = (a + 1) / 2 and rho =
    # a rho_scale bit for bit (up to the sign of a zero rho), y with the same sign class
    env = stav0.parallel_env(n_robots=4, rho_scale=3.7, dtype=np.float32)
    rng = np.random.default_rng(8)
    A = (rng.standard_normal((5, 4, 3)) * 1.5).astype(np.float32)
    A[rng.random(A.shape) < 0.1] = -0.0
    got = normalized_to_raw(A, 3.7)
    assert np.array_equal(got.view(np.uint64), env.contract.clip_to_raw(A).view(np.uint64))
    a = np.clip(A.astype(np.float64), -1.0, 1.0)
    assert np.array_equal(got[0], (a[..., 0] + 1.0) / 2.0)
    assert np.array_equal(got[2], a[..., 2] * 3.7)  # == compares -0.0 and +0.0 equal
    assert np.array_equal(got[1] >= 0.0, a[..., 1] >= 0.0)  # the engine's sign rule
    assert np.array_equal(normalized_to_raw(A[0, 0]), [(a[0, 0, 0] + 1) / 2, a[0, 0, 1], a[0, 0, 2] * 5.0])
