"""Learned policies in the common loop (agents/learned/policy.py): load_sb3_policy round trip
through make_policy("sb3:...") and run_episodes, in the paper's async mode."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from agents.base import LoopView
from agents.learned.model_file import read_metadata
from agents.learned.observation import ObservationHistory, ObservationSettings, encode_batch
from agents.learned.policy import LearnedPolicy, load_sb3_policy
from agents.learned.train import train
from agents.loop import run_episodes
from agents.registry import make_policy
from swarm_ta_env import SwarmEngine, WorldConfig

ASYNC_3S = WorldConfig(duration_s=3.0)


class Constant:
    """A predictor without a network: the same action for every robot."""

    def __init__(self, value: float) -> None:
        self.value = value
        self.calls: list[int] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.calls.append(obs.shape[0])
        return np.full((obs.shape[0], 1), self.value, dtype=np.float32), None


@pytest.fixture(scope="module")
def tiny_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=2.0)
    out = tmp_path_factory.mktemp("model") / "tiny.zip"
    train("ppo", "scenario1", 0.5, out=out, timesteps=2 * 16 * 20, n_envs=1, world=world,
          observation=ObservationSettings(history=1),
          hyperparams={"n_steps": 16, "batch_size": 64, "n_epochs": 1}, progress=False, plot=False)
    return out


def test_round_trip_through_make_policy_and_run_episodes(tiny_model: Path) -> None:
    policy = make_policy(f"sb3:{tiny_model}")
    assert isinstance(policy, LearnedPolicy)
    assert policy.observation == ObservationSettings(history=1)  # settings came back from the zip
    a = run_episodes(f"sb3:{tiny_model}", "scenario1", 0.5, 3, ASYNC_3S, optimality_gap=False)
    b = run_episodes(policy, "scenario1", 0.5, 3, ASYNC_3S, optimality_gap=False)
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    assert a.config["algorithm"] == "sb3:tiny.zip" and a.config["control"] == "async"
    assert a.config["obs_history"] == 1


def test_policy_feeds_the_shared_encoder_to_the_model_in_one_batch(tiny_model: Path) -> None:
    policy = load_sb3_policy(tiny_model)
    eng = SwarmEngine(ASYNC_3S, "scenario1", 0.5, 4)
    eng.reset([0, 1, 2, 3])
    policy.reset(4, 20, [0, 1, 2, 3])
    while not (fires := eng.begin_tick()).any():
        eng.end_tick(eng.genomes.copy(), eng.msg_y.copy(), eng.msg_rho.copy())
    view = LoopView.from_engine(eng)
    obs = encode_batch(view.fires, view.genomes, view.pi, view.inbox_count, view.inbox_messages,
                       ObservationHistory(4, 20, 1), policy.observation)[fires]
    want, _ = policy.model.predict(obs, deterministic=True)
    x, y, rho = policy.act(view)
    np.testing.assert_allclose(x[fires], np.clip(eng.genomes[fires] + 0.1 * np.clip(want[:, 0], -1, 1), 0, 1))
    np.testing.assert_array_equal(x[~fires], eng.genomes[~fires])
    assert np.all(y == 1.0) and np.all(rho == 0.0)


def test_constant_policy_in_async_mode_moves_only_firing_robots() -> None:
    """Action +1 in delta mode adds 0.1 per loop: after 3 s (about 30 loops per robot) every
    genome is 1; after one tick only the robots that fired have moved, by exactly 0.1."""
    model = Constant(1.0)
    res = run_episodes(LearnedPolicy(model), "scenario1", 0.5, 2, ASYNC_3S, optimality_gap=False)
    assert np.all(res.metrics["final_xbar"] == 1.0)
    assert len(model.calls) < ASYNC_3S.n_ticks and max(model.calls) < 40  # one call per tick
    eng = SwarmEngine(ASYNC_3S, "scenario1", 0.5, 1)
    eng.reset([0])
    policy = LearnedPolicy(Constant(1.0))
    policy.reset(1, 20, [0])
    before = eng.genomes.copy()
    fires = eng.begin_tick()
    x, _, _ = policy.act(LoopView.from_engine(eng))
    np.testing.assert_allclose(x - before, np.where(fires, np.minimum(0.1, 1 - before), 0.0), atol=1e-12)


def test_bad_model_files_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        load_sb3_policy(tmp_path / "missing.zip")
    plain = tmp_path / "plain.zip"
    with zipfile.ZipFile(plain, "w") as z:
        z.writestr("data", "{}")
    with pytest.raises(ValueError, match="not a swarm-ta model"):
        make_policy(f"sb3:{plain}")
    text = tmp_path / "text.zip"
    text.write_text("hello")
    with pytest.raises(ValueError, match="not a model zip"):
        read_metadata(text)


def test_sampled_actions_are_reproducible_and_batch_independent(tiny_model: Path) -> None:
    kw = {"deterministic": False}
    a = run_episodes(f"sb3:{tiny_model}", "scenario2", 0.5, 3, ASYNC_3S, policy_kwargs=kw,
                     optimality_gap=False)
    b = run_episodes(f"sb3:{tiny_model}", "scenario2", 0.5, 3, ASYNC_3S, policy_kwargs=kw,
                     batch_size=1, optimality_gap=False)
    again = run_episodes(f"sb3:{tiny_model}", "scenario2", 0.5, 3, ASYNC_3S, policy_kwargs=kw,
                         optimality_gap=False)
    mean = run_episodes(f"sb3:{tiny_model}", "scenario2", 0.5, 3, ASYNC_3S, optimality_gap=False)
    np.testing.assert_array_equal(a.metrics["mean_total"], again.metrics["mean_total"])
    # the network's float32 matrix products may round differently for another batch size
    # (measured: 1e-7 relative on mean totals); a batch-dependent noise stream would differ by
    # about 1e-2, the size of the sampled actions' effect
    np.testing.assert_allclose(a.metrics["mean_total"], b.metrics["mean_total"], rtol=1e-5)
    assert not np.array_equal(a.metrics["mean_total"], mean.metrics["mean_total"])
    assert a.config["deterministic"] is False and mean.config["deterministic"] is True
    with pytest.raises(ValueError, match="PPO model"):
        LearnedPolicy(Constant(0.0), deterministic=False)


def test_sac_models_round_trip_too(tmp_path: Path) -> None:
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=2.0)
    out = tmp_path / "sac.zip"
    train("sac", "scenario1", 0.0, out=out, timesteps=600, n_envs=1, world=world,
          hyperparams={"learning_starts": 200, "batch_size": 64}, progress=False, plot=False)
    a = run_episodes(f"sb3:{out}", "scenario1", 0.0, 2, ASYNC_3S, optimality_gap=False)
    b = run_episodes(f"sb3:{out}", "scenario1", 0.0, 2, ASYNC_3S, optimality_gap=False)
    np.testing.assert_array_equal(a.metrics["mean_total"], b.metrics["mean_total"])
    assert type(load_sb3_policy(out).model).__name__ == "SAC"
    with pytest.raises(ValueError, match="PPO model"):
        load_sb3_policy(out, deterministic=False)
    with pytest.raises(ValueError, match="needs algo 'ppo'"):
        train("sac", out=tmp_path / "x.zip", timesteps=10, world=world, deterministic_eval=False)
