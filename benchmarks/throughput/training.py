"""Training throughput of MAPPO on the swarm env: robot transitions per second.

``measure_mappo_throughput()`` trains MAPPO for a few iterations (sync mode, one step per
control loop, 20 robots per env) and returns a dict: ``train_transitions_per_s`` (the whole
loop: collection, GAE and the PPO epochs, after one warm-up iteration), ``rollout_transitions_per_s``
(the collector with the stochastic actor, no learning) and ``env_transitions_per_s`` (the env
alone with random actions), with the sizes and the thread counts used. A robot transition is
one robot's control loop; a frame (environment step) holds 20 of them. Timings on a shared
machine are contended: the dict says how many cores the process could see, not how many it got.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numba
import torch

from benchmarks.throughput.targets import TARGET_MAPPO_TRANSITIONS
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.sim.threaded.limit import thread_limit


def measure_mappo_throughput(n_envs: int = 64, rollout_steps: int = 50, iterations: int = 3,
                             epochs: int = 4, minibatch_frames: int = 400, algo: str = "mappo",
                             messages: bool = True, backend: str = "auto", seed: int = 0,
                             threads: int = 1) -> dict[str, Any]:
    """Robot transitions per second of MAPPO training, rollout and env (see module docstring);
    ``threads`` torch and numba threads (1 by default: their OpenMP pools contend otherwise)."""
    check_range("iterations", iterations, 2, integer=True)
    with thread_limit(threads):
        return _measure(n_envs, rollout_steps, iterations, epochs, minibatch_frames, algo, messages,
                        backend, seed, threads)


def _measure(n_envs: int, rollout_steps: int, iterations: int, epochs: int, minibatch_frames: int,
             algo: str, messages: bool, backend: str, seed: int, threads: int) -> dict[str, Any]:
    from tensordict.nn import TensorDictSequential

    from agents.learned.marl.envs import make_train_env
    from agents.learned.marl.features import FeatureSettings
    from agents.learned.marl.networks import NetSettings, make_action_writer, make_actor
    from agents.learned.marl.train import PPOSettings, train_marl

    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=60.0)
    ppo = PPOSettings(n_envs=n_envs, rollout_steps=rollout_steps, iterations=iterations, epochs=epochs,
                      minibatch_frames=minibatch_frames)
    res = train_marl(algo, "scenario1", 0.5, ppo=ppo, seed=seed, world=world, backend=backend,
                     features=FeatureSettings(messages=messages), threads=threads)
    wall = res.curve["wall_s"]
    per_iter = ppo.frames_per_batch * res.checkpoint["n_robots"]
    train_rate = per_iter * (iterations - 1) / (wall[-1] - wall[0])
    feats = FeatureSettings(**res.checkpoint["features"])
    env = make_train_env(n_envs, "scenario1", 0.5, world=world, seed=seed, features=feats, backend=backend)
    policy = TensorDictSequential(make_actor(feats, NetSettings()), make_action_writer())
    n = env.observation_spec["robots", "observation"].shape[-2]
    env.rollout(3, policy, break_when_any_done=False)  # warm-up (numba compile)
    t0 = time.perf_counter()
    with torch.no_grad():
        env.rollout(rollout_steps, policy, break_when_any_done=False)
    rollout = time.perf_counter() - t0
    t0 = time.perf_counter()
    env.rollout(rollout_steps, break_when_any_done=False)
    bare = time.perf_counter() - t0
    steps = n_envs * rollout_steps * n
    return {"algo": algo, "backend": res.checkpoint["backend"], "n_envs": n_envs, "n_robots": int(n),
            "rollout_steps": rollout_steps, "epochs": epochs, "minibatch_frames": minibatch_frames,
            "train_transitions_per_s": train_rate, "target_train_transitions_per_s": TARGET_MAPPO_TRANSITIONS,
            "rollout_transitions_per_s": steps / rollout,
            "env_transitions_per_s": steps / bare, "torch_threads": torch.get_num_threads(),
            "numba_threads": numba.get_num_threads(), "cpus_visible": os.cpu_count(),
            "contended_note": "measured on a shared machine; compare back to back only"}


if __name__ == "__main__":
    import json

    print(json.dumps(measure_mappo_throughput(), indent=2))
