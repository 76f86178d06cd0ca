"""The swarm tasks as a BenchMARL task family, so that any BenchMARL algorithm runs on them.

    from benchmarl.algorithms import MappoConfig
    from benchmarl.experiment import Experiment, ExperimentConfig
    from benchmarl.models.mlp import MlpConfig
    from agents.learned.marl.benchmarl_task import SwarmTask

    task = SwarmTask.SCENARIO2.get_task({"w": 0.5, "duration_s": 60.0})
    Experiment(task=task, algorithm_config=MappoConfig.get_from_yaml(),
               model_config=MlpConfig.get_from_yaml(), critic_model_config=MlpConfig.get_from_yaml(),
               seed=0, config=ExperimentConfig.get_from_yaml()).run()

Each member of :class:`SwarmTask` is a built-in scenario; its config (a plain dict, no yaml
needed) holds ``w``, ``n_robots``, ``duration_s`` and ``control_period_s``. The env is the
native TorchRL env (``swarm_ta_env.torchrl.make_env``) in sync mode with one step per control
loop, continuous normalised actions, group ``"robots"`` and the global ``"state"`` (so MAPPO,
MASAC, MADDPG ... get a centralised critic on it). BenchMARL feeds its models the raw
observation; this project's own trainer (:mod:`.train`) instead gives them the symmetric
features of :mod:`.features`, which is why it, not BenchMARL's ``Experiment``, makes the
``torchrl:`` models the rest of the project evaluates.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from typing import Any

from benchmarl.environments.common import Task, TaskClass
from torchrl.data import Composite
from torchrl.envs import EnvBase

DEFAULTS: dict[str, Any] = {"w": 0.5, "n_robots": 20, "duration_s": 60.0, "control_period_s": 0.1,
                             "reward": "individual"}  # reward: individual, team or difference


class SwarmTaskClass(TaskClass):
    """BenchMARL's view of one swarm task (see the module docstring)."""

    def _config(self) -> dict[str, Any]:
        unknown = sorted(set(self.config) - set(DEFAULTS))
        if unknown:
            raise ValueError(f"unknown swarm task option {unknown[0]!r}; known: {', '.join(DEFAULTS)}")
        return {**DEFAULTS, **copy.deepcopy(self.config)}

    def get_env_fun(self, num_envs: int, continuous_actions: bool, seed: int | None,
                    device: Any) -> Callable[[], EnvBase]:
        if not continuous_actions:
            raise ValueError("the swarm tasks have continuous actions only")
        from swarm_ta_env.config import WorldConfig
        from swarm_ta_env.envs.torchrl import make_env

        c = self._config()
        world = WorldConfig(n_robots=c["n_robots"], duration_s=c["duration_s"], control="sync",
                            control_period_s=c["control_period_s"])
        scenario = self.name.lower()
        return lambda: make_env(num_envs, n_robots=c["n_robots"], scenario=scenario, w=c["w"],
                                seed=seed, device=device, world=world,
                                ticks_per_step=world.control_period_ticks, reward=c["reward"])

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        c = self._config()
        return round(c["duration_s"] / c["control_period_s"])

    def group_map(self, env: EnvBase) -> dict[str, list[str]]:
        return env.group_map

    def state_spec(self, env: EnvBase) -> Composite | None:
        return Composite({"state": env.full_observation_spec_unbatched["state"].clone()})

    def action_mask_spec(self, env: EnvBase) -> Composite | None:
        return None

    def observation_spec(self, env: EnvBase) -> Composite:
        spec = env.full_observation_spec_unbatched.clone()
        del spec["state"]
        return spec

    def info_spec(self, env: EnvBase) -> Composite | None:
        return None

    def action_spec(self, env: EnvBase) -> Composite:
        return env.full_action_spec_unbatched

    @staticmethod
    def env_name() -> str:
        return "swarm_ta"


class SwarmTask(Task):
    """The built-in scenarios as BenchMARL tasks."""

    SCENARIO1 = None
    SCENARIO2 = None
    SCENARIO3_1 = None
    SCENARIO3_2 = None
    SCENARIO3_3 = None

    @staticmethod
    def associated_class() -> type[TaskClass]:
        return SwarmTaskClass
