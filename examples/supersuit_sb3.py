"""PettingZoo's SB3 tutorial path on swarm_task_allocation_v0: SuperSuit's vector-env wrappers,
then stable-baselines3 PPO with one policy shared by every robot.

    python examples/supersuit_sb3.py [--timesteps 2000000]

Scenario 1 at w = 0 (each robot's reward is f(x) of its own genome, peak 1.0 at x = 0.6), sync
loops, 4 robots x 8 copies. Prints the mean reward per firing step (a robot's loop tick) of the
first and last rollouts; measured here: 0.28 -> 0.84 in 2M timesteps (266 s on 2 cores).
SuperSuit's concatenated vec env has no ``seed()``, so ``PPO(seed=...)`` fails: seed SB3 with
``set_random_seed`` and the copies with ``venv.venv.reset(seed=...)`` (README, env section).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import supersuit as ss
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.utils import set_random_seed

from swarm_ta_env import swarm_task_allocation_v0


class FiringRewards(BaseCallback):
    """Mean reward over the firing steps (non-zero rewards) of each rollout."""

    def __init__(self) -> None:
        super().__init__()
        self.means: list[float] = []

    def _on_rollout_end(self) -> None:
        r = self.model.rollout_buffer.rewards
        self.means.append(float(r[r != 0].mean()) if (r != 0).any() else float("nan"))

    def _on_step(self) -> bool:
        return True


def main(timesteps: int = 2_000_000, seed: int = 0) -> list[float]:
    """Train and return the per-rollout mean firing-step rewards."""
    torch.set_num_threads(1)
    set_random_seed(seed)
    env = swarm_task_allocation_v0.parallel_env(n_robots=4, max_cycles=300, scenario="scenario1", w=0.0,
                                                control="sync")
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(env), 8, num_cpus=0,
                                 base_class="stable_baselines3")
    venv.venv.reset(seed=seed)
    model = PPO("MlpPolicy", venv, n_steps=256, batch_size=1024, n_epochs=4, gamma=0.9, device="cpu",
                verbose=0)
    cb = FiringRewards()
    t0 = time.perf_counter()
    model.learn(total_timesteps=timesteps, callback=cb)
    print(f"{time.perf_counter() - t0:.0f} s; mean reward per firing step, first 3 rollouts "
          f"{np.round(cb.means[:3], 3)}, last 3 {np.round(cb.means[-3:], 3)} (max 1.0)")
    return cb.means


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--timesteps", type=int, default=2_000_000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    main(a.timesteps, a.seed)
