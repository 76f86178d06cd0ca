"""The swarm tasks as a BenchMARL task family: BenchMARL's own Experiment trains MAPPO, IPPO
and MASAC on them (two tiny iterations each) and its reported return is the swarm's Pi."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("benchmarl")

from benchmarl.algorithms import IppoConfig, MappoConfig, MasacConfig
from benchmarl.experiment import Experiment, ExperimentConfig
from benchmarl.models.mlp import MlpConfig

from agents.learned.marl.benchmarl_task import SwarmTask

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _config(tmp_path: Path) -> ExperimentConfig:
    cfg = ExperimentConfig.get_from_yaml()
    cfg.loggers, cfg.evaluation, cfg.render, cfg.create_json = [], False, False, False
    cfg.save_folder, cfg.checkpoint_at_end, cfg.checkpoint_interval = str(tmp_path), False, 0
    cfg.on_policy_collected_frames_per_batch, cfg.on_policy_n_envs_per_worker = 200, 4
    cfg.on_policy_n_minibatch_iters, cfg.on_policy_minibatch_size = 2, 50
    cfg.off_policy_collected_frames_per_batch, cfg.off_policy_n_envs_per_worker = 100, 4
    cfg.off_policy_n_optimizer_steps, cfg.off_policy_train_batch_size = 2, 32
    cfg.max_n_iters, cfg.max_n_frames = 2, None
    return cfg


@pytest.mark.slow
@pytest.mark.parametrize("algorithm", [MappoConfig, IppoConfig, MasacConfig])
def test_benchmarl_algorithms_run_on_the_swarm_task(tmp_path: Path, algorithm) -> None:
    task = SwarmTask.SCENARIO1.get_task({"w": 0.0, "duration_s": 2.0})
    exp = Experiment(task=task, algorithm_config=algorithm.get_from_yaml(),
                     model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                     seed=0, config=_config(tmp_path))
    exp.run()
    assert exp.n_iters_performed == 2
    # MAPPO / MASAC get the global state for their critics; the env reports it
    assert task.state_spec(task.get_env_fun(1, True, 0, "cpu")())["state"].shape == (180,)
    assert task.max_steps(None) == 20  # 2 s of 0.1 s control loops


@pytest.mark.slow
def test_benchmarl_without_parameter_sharing_on_the_difference_reward(tmp_path: Path) -> None:
    """BenchMARL's own switch for policies that share nothing, on a cooperative reward."""
    task = SwarmTask.SCENARIO2.get_task({"w": 0.5, "duration_s": 2.0, "n_robots": 4, "reward": "difference"})
    cfg = _config(tmp_path)
    cfg.share_policy_params = False
    exp = Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
                     model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
                     seed=0, config=cfg)
    exp.run()
    assert exp.n_iters_performed == 2
    actor_mlp = next(m for m in exp.policy.modules() if type(m).__name__ == "MultiAgentMLP")
    assert actor_mlp.share_params is False and actor_mlp.n_agents == 4
    assert task.get_env_fun(1, True, 0, "cpu")().reward_mode == "difference"


def test_task_options_are_checked() -> None:
    with pytest.raises(ValueError, match="unknown swarm task option 'wrong'"):
        SwarmTask.SCENARIO2.get_task({"wrong": 1}).get_env_fun(1, True, 0, "cpu")
    with pytest.raises(ValueError, match="continuous actions only"):
        SwarmTask.SCENARIO2.get_task({}).get_env_fun(1, False, 0, "cpu")
