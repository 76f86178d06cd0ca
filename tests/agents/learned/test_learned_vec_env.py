"""The SB3 VecEnv adapter (agents/learned/vec_env.py): contract, auto-reset, seeding, and
equality with a plain SwarmEngine loop."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecCheckNan, VecMonitor, VecNormalize

from agents.learned.landscapes import LandscapeFamily
from agents.learned.observation import ObservationSettings
from agents.learned.vec_env import SwarmVecEnv
from swarm_ta_env import GaussianMixture, Scenario, SwarmEngine, WorldConfig
from swarm_ta_env.scenarios import mixture_value
from swarm_ta_env.sim import layout as L

STEPS_PER_EPISODE = 19  # 2 s at one loop per 0.1 s: 20 loops, 19 transitions
FILL = ObservationSettings().feature_names().index("history_fill")


class ToOptimum:
    """A predictor without a network: move x toward 0.6 at full speed (obs feature 0 is x)."""

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.sign(0.6 - obs[:, :1]).astype(np.float32), None


def test_wrapped_in_checknan_normalize_monitor_and_evaluated(short_sync: WorldConfig) -> None:
    env = SwarmVecEnv("scenario1", 0.5, 2, short_sync, seed=0)
    venv = VecCheckNan(VecNormalize(VecMonitor(env), gamma=0.9), raise_exception=True)
    obs = venv.reset()
    assert obs.shape == (40, ObservationSettings().size) and obs.dtype == np.float32
    raw_sum = np.zeros(40)
    rng = np.random.default_rng(0)
    for k in range(STEPS_PER_EPISODE):
        obs, _, done, infos = venv.step(rng.uniform(-1, 1, (40, 1)).astype(np.float32))
        raw_sum += venv.get_original_reward()
        assert done.all() == (k == STEPS_PER_EPISODE - 1) and done.any() == done.all()
    assert all(i["episode"]["l"] == STEPS_PER_EPISODE for i in infos)
    np.testing.assert_allclose([i["episode"]["r"] for i in infos], raw_sum, rtol=1e-5)
    # evaluate_policy on the monitored adapter: one episode per slot, lengths as above
    rewards, lengths = evaluate_policy(ToOptimum(), VecMonitor(SwarmVecEnv("scenario1", 0.5, 1, short_sync,
                                                                           seed=1)),
                                       n_eval_episodes=20, return_episode_rewards=True)
    assert lengths == [STEPS_PER_EPISODE] * 20
    # moving to f's optimum 0.6 gives Pi > 0.5 * f(0.6) = 0.5 at most loops once there
    assert np.mean(rewards) / STEPS_PER_EPISODE > 0.5


def test_auto_reset_terminal_observation_and_truncation(short_sync: WorldConfig) -> None:
    longer = short_sync.replace(duration_s=3.0)  # same seeds: identical until its own end
    env, ref = SwarmVecEnv(n_envs=2, world=short_sync, seed=3), SwarmVecEnv(n_envs=2, world=longer, seed=3)
    env.reset()
    ref.reset()
    first_seeds = list(env.episode_seeds)
    rng = np.random.default_rng(1)
    for _ in range(STEPS_PER_EPISODE):
        a = rng.uniform(-1, 1, (40, 1))
        obs, _, done, infos = env.step(a)
        ref_obs, _, ref_done, _ = ref.step(a)
    assert done.all() and not ref_done.any()
    terminal = np.stack([i["terminal_observation"] for i in infos])
    np.testing.assert_array_equal(terminal, ref_obs)
    assert all(i["TimeLimit.truncated"] is True for i in infos)
    assert all(np.isfinite(i["mean_total"]) for i in infos)
    # the returned obs is the first loop of a fresh episode with new seeds
    assert env.loop_index == 0 and env.episode_seeds != first_seeds
    assert np.all(obs[:, FILL] == 0.0)
    fresh = SwarmEngine(short_sync, "scenario1", 0.5, 2)
    fresh.reset(env.episode_seeds)
    np.testing.assert_allclose(obs[:, 0], fresh.genomes.reshape(-1), atol=1e-7)


def test_seed_is_applied_at_the_next_reset(short_sync: WorldConfig) -> None:
    a, b = SwarmVecEnv(n_envs=2, world=short_sync), SwarmVecEnv(n_envs=2, world=short_sync)
    seeds_a = a.seed(42)
    b.seed(42)
    oa, ob = a.reset(), b.reset()
    np.testing.assert_array_equal(oa, ob)
    assert seeds_a == list(np.repeat(a.episode_seeds, 20))
    b.seed(43)
    np.testing.assert_array_equal(a.step(np.zeros((40, 1)))[0], b.step(np.zeros((40, 1)))[0])
    assert not np.array_equal(a.reset(), b.reset())  # b's new seed took effect only now


def test_matches_a_plain_engine_loop(short_sync: WorldConfig) -> None:
    """The adapter runs the engine's kernels with per-environment rows: on a fixed scenario its
    genomes, Pi and inboxes equal those of a SwarmEngine tick loop applying the same rule."""
    env = SwarmVecEnv("scenario2", 0.3, 3, short_sync, seed=5)
    env.reset()
    eng = SwarmEngine(short_sync, "scenario2", 0.3, 3)
    eng.reset(env.episode_seeds)
    assert eng.begin_tick().all()
    for _ in range(STEPS_PER_EPISODE - 1):  # up to the last loop (the next step auto-resets)
        env.step(np.sign(0.3 - env.engine.genomes).reshape(-1, 1))
        new_x = np.clip(eng.genomes + 0.1 * np.sign(0.3 - eng.genomes), 0, 1)
        eng.end_tick(new_x, np.ones_like(new_x), np.zeros_like(new_x))
        while not eng.begin_tick().any():
            eng.end_tick(eng.genomes.copy(), eng.msg_y.copy(), eng.msg_rho.copy())
        np.testing.assert_array_equal(env.engine.genomes, eng.genomes)
        np.testing.assert_array_equal(env.engine.pi, eng.pi)
        np.testing.assert_array_equal(env.engine.inbox_count, eng.inbox_count)
    assert env.tick == eng.tick == 10 * (STEPS_PER_EPISODE - 1)


def test_episode_metrics_equal_engine_metrics(short_sync: WorldConfig) -> None:
    env = SwarmVecEnv("scenario1", 0.5, 2, short_sync, seed=9)
    env.reset()
    eng = SwarmEngine(short_sync, "scenario1", 0.5, 2)
    eng.reset(env.episode_seeds)
    for _ in range(STEPS_PER_EPISODE):
        _, _, _, infos = env.step(np.full((40, 1), 0.5))
    while not eng.done:
        fires = eng.begin_tick()
        eng_x = np.where(fires, np.clip(eng.genomes + 0.05, 0, 1), eng.genomes)
        if eng.tick >= 10 * STEPS_PER_EPISODE:  # the adapter keeps genomes after the last loop
            eng_x = eng.genomes.copy()
        eng.end_tick(eng_x, np.ones_like(eng_x), np.zeros_like(eng_x))
    m = eng.episode_metrics()
    got = [infos[0]["mean_total"], infos[20]["mean_total"]]
    np.testing.assert_allclose(got, m["mean_total"], rtol=1e-12)


def test_random_landscapes_per_environment_and_reproducible(short_sync: WorldConfig) -> None:
    fam = LandscapeFamily()
    env = SwarmVecEnv(n_envs=3, world=short_sync, landscapes=fam, seed=2)
    env.reset()
    first = env.current_landscapes()
    assert len({round(w, 12) for _, _, w in first}) == 3
    # every env's Pi is (1 - w) f(x) + w g(local mean) with ITS OWN f, g, w
    R = env.engine.state.robots
    for b, (ftab, gtab, w) in enumerate(first):
        for n in range(20):
            want = (1 - w) * mixture_value(ftab, R[b, L.GENOME, n]) + w * mixture_value(
                gtab, R[b, L.XBAR_LOCAL, n])
            assert R[b, L.PI, n] == pytest.approx(want, rel=1e-12)
    for _ in range(STEPS_PER_EPISODE):
        env.step(np.zeros((60, 1)))
    assert not np.allclose(first[0][0], env.current_landscapes()[0][0])  # resampled at reset
    again = SwarmVecEnv(n_envs=3, world=short_sync, landscapes=fam, seed=2)
    again.reset()
    for (f1, g1, w1), (f2, g2, w2) in zip(first, again.current_landscapes(), strict=True):
        np.testing.assert_array_equal(f1, f2)
        np.testing.assert_array_equal(g1, g2)
        assert w1 == w2


def test_attribute_api(short_sync: WorldConfig) -> None:
    env = SwarmVecEnv(n_envs=1, world=short_sync, seed=0)
    assert env.get_attr("w", [0, 5]) == [0.5, 0.5]
    env.set_attr("reward_scale", 2.0)
    assert env.get_attr("reward_scale") == [2.0] * 20
    assert env.env_method("episode_metrics", indices=[3])[0].keys() >= {"mean_total"}
    assert env.env_is_wrapped(VecMonitor) == [False] * 20
    with pytest.raises(AttributeError):
        env.get_attr("no_such_attribute")


def test_bad_input_is_rejected(short_sync: WorldConfig) -> None:
    with pytest.raises(ValueError, match="control='sync'"):
        SwarmVecEnv(world=WorldConfig())
    mine = Scenario("mine", GaussianMixture.of((0.5, 0.2, 1.0)), lambda x: 1.0 - x)
    with pytest.raises(ValueError, match="GaussianMixture"):
        SwarmVecEnv(mine, world=short_sync)
    with pytest.raises(ValueError, match="two control loops"):
        SwarmVecEnv(world=short_sync.replace(duration_s=0.1))
    env = SwarmVecEnv(n_envs=1, world=short_sync, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"shape \(20, 1\)"):
        env.step(np.zeros((19, 1)))
    env.step_async(np.zeros((20, 1)))
    env.reset()  # cancels the pending step
    with pytest.raises(RuntimeError, match="without step_async"):
        env.step_wait()
