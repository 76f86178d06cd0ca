"""Training (agents/learned/train.py, cli.py): the learning path really learns, is
reproducible, and the CLI and learning curve do what they say."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecMonitor

from agents.learned.train import build_model, learning_curve, train
from agents.learned.vec_env import SwarmVecEnv
from swarm_ta_cli.cli import main
from swarm_ta_env import WorldConfig

TINY_PPO = {"n_steps": 16, "batch_size": 64, "n_epochs": 2}


def test_same_seed_gives_identical_weights(short_sync: WorldConfig) -> None:
    old = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        weights = []
        for _ in range(2):
            model = build_model("ppo", SwarmVecEnv(n_envs=1, world=short_sync), seed=7, hyperparams=TINY_PPO)
            model.learn(3 * 16 * 20)  # three rollouts of 16 steps x 20 robot slots
            weights.append({k: v.clone() for k, v in model.policy.state_dict().items()})
        other = build_model("ppo", SwarmVecEnv(n_envs=1, world=short_sync), seed=8, hyperparams=TINY_PPO)
        other.learn(3 * 16 * 20)
    finally:
        torch.use_deterministic_algorithms(old)
    assert weights[0].keys() == weights[1].keys()
    for k in weights[0]:
        assert torch.equal(weights[0][k], weights[1][k]), k
    changed = other.policy.state_dict()
    assert any(not torch.equal(weights[0][k], changed[k]) for k in weights[0])


def test_short_ppo_run_improves_on_the_untrained_policy() -> None:
    """Easy setting: scenario 1 at w = 0 in sync mode, Pi = f(x) = exp(-((x - 0.6) / 0.2)^2),
    so moving x toward 0.6 pays at the very next loop. The untrained policy's mean action is
    about 0: x stays ~ U(0, 1), mean Pi about 0.34 (the mean of f under U(0, 1)). A policy that
    reaches 0.6 within a few loops of a 29-step episode earns about 0.9 per step (0.86-0.96
    measured for 5k-20k timesteps); requiring a gain of 0.2 per step (160 evaluation
    episodes, whose mean has a spread of about 0.01) leaves room for a much weaker learner
    while no untrained policy can pass."""
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=3.0)
    hp = {"n_steps": 32, "batch_size": 256, "n_epochs": 4, "learning_rate": 1e-3}
    model = build_model("ppo", VecMonitor(SwarmVecEnv("scenario1", 0.0, 4, world, seed=0)), 0, hp)

    def mean_reward_per_step() -> float:
        ev = VecMonitor(SwarmVecEnv("scenario1", 0.0, 4, world, seed=100))
        rewards, lengths = evaluate_policy(model, ev, n_eval_episodes=160, return_episode_rewards=True)
        return float(np.sum(rewards) / np.sum(lengths))

    before = mean_reward_per_step()
    model.learn(10_000)
    after = mean_reward_per_step()
    assert 0.25 < before < 0.45
    assert after > before + 0.2


def test_learning_curve_groups_one_row_per_slot(tmp_path: Path) -> None:
    log = tmp_path / "m.monitor.csv"
    rows = ["#{}", "r,l,t,mean_total"]
    # 2 episode batches of 3 slots each, 10 steps per episode
    for r, m in [(1, 5), (2, 5), (3, 5), (4, 7), (5, 7), (6, 7)]:
        rows.append(f"{r},10,0.1,{m}")
    log.write_text("\n".join(rows) + "\n")
    curve = learning_curve(log, slots=3)
    np.testing.assert_allclose(curve["timesteps"], [30, 60])
    np.testing.assert_allclose(curve["reward"], [2, 5])
    np.testing.assert_allclose(curve["mean_total"], [5, 7])


def test_train_writes_model_settings_log_and_figure(tmp_path: Path, short_sync: WorldConfig) -> None:
    res = train("ppo", "scenario2", 0.2, out=tmp_path / "m", timesteps=2 * 16 * 40, n_envs=2,
                world=short_sync, hyperparams=TINY_PPO, progress=False)
    assert res.model_path == tmp_path / "m.zip" and res.model_path.is_file()
    assert res.figure_path is not None and res.figure_path.stat().st_size > 1000
    assert res.metadata["trained_on"] == "scenario2 w=0.2" and res.metadata["landscapes"] is None
    assert len(res.monitor_path.read_text().splitlines()) == 2 + 40  # header + one episode per slot
    assert res.rollout_transitions_per_s > 0


def test_cli_trains_and_rejects_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cli.zip"
    code = main(["train", "--algo", "ppo", "--landscapes", "random", "--timesteps", "100",
                 "--n-envs", "1", "--duration", "1", "--out", str(out), "--no-plot",
                 "--no-progress", "--json"])
    assert code == 0 and out.is_file() and '"model"' in capsys.readouterr().out
    assert main(["train", "--w", "1.5", "--out", str(out)]) == 2
    assert "--w must be a number in [0, 1], got 1.5" in capsys.readouterr().err
    assert main(["train", "--n-envs", "0", "--out", str(out)]) == 2
