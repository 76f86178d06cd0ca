"""Golden digests of swarm_task_allocation_v0 (swarm_ta_env/envs/swarm_task_allocation.py).

The digests were recorded from the env as it was before issue 10 (float64 spaces, raw [x, y, rho]
actions, commit 3d3d995), so ``dtype=np.float64, action_mode="raw"`` provably keeps every
observation and reward bit for bit: sha256 over the bytes of every step's float64 observations
(agent order) and rewards, 200 steps, fixed pseudo-random actions.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from swarm_ta_env import swarm_task_allocation_v0 as stav0

TODAY = {"dtype": np.float64, "action_mode": "raw"}  # selects the pre-issue-10 behaviour

GOLDEN = {
    "async": ({"scenario": "scenario1"},
              "57c968e161d3d018f6bd9293a85ef2e91c3b0766b51cb1dcf71c141ed6214889"),
    "sync": ({"scenario": "scenario2", "control": "sync"},
              "3081086e97db46aa2959f089febde82d3b569f3cee4e636f54b6f8f155b1f8cd"),
    "snapshot": ({"scenario": "scenario3_2", "message_model": "snapshot"},
              "acbde3485bbdc03915663a2b6a58700ac27729e8926f1525370cca619981521e"),
    "noisy": ({"scenario": "scenario2_noisy", "comm_range_m": 0.8},
              "c5ff5268cceb047294e4db24db09476b8ea369aded955d19a0df039f4af746ea"),
}


def rollout_digest(steps: int = 200, seed: int = 11, **kwargs) -> str:
    env = stav0.parallel_env(n_robots=12, duration_s=3.0, **TODAY, **kwargs)
    obs, _ = env.reset(seed=seed)
    agents = list(env.possible_agents)
    rng = np.random.default_rng(2024)
    h = hashlib.sha256()
    h.update(np.stack([obs[a] for a in agents]).astype(np.float64, copy=False).tobytes())
    for _ in range(steps):
        A = rng.uniform([0.0, -1.0, -5.0], [1.0, 1.0, 5.0], size=(len(agents), 3))
        obs, rew, _, trunc, _ = env.step(dict(zip(agents, A, strict=True)))
        h.update(np.stack([obs[a] for a in agents]).astype(np.float64, copy=False).tobytes())
        h.update(np.array([rew[a] for a in agents], dtype=np.float64).tobytes())
        h.update(bytes([any(trunc.values())]))
    return h.hexdigest()


@pytest.mark.parametrize("name", list(GOLDEN))
def test_float64_raw_env_reproduces_the_pre_issue_10_digest(name):
    kwargs, digest = GOLDEN[name]
    assert rollout_digest(**kwargs) == digest
