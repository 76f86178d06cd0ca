"""benchmarks/throughput/pettingzoo.py: the textbook ParallelEnv (the API's floor) is a valid
ParallelEnv with the env's agents and spaces, and the floor row divides the two rates."""

from __future__ import annotations

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

from benchmarks.throughput import pettingzoo as P
from swarm_ta_env import swarm_task_allocation_v0 as zoo


def test_textbook_env_passes_the_parallel_api_test_with_the_envs_agents_and_spaces() -> None:
    ours = zoo.parallel_env(n_robots=4)
    env = P.TextbookParallelEnv(ours, max_cycles=5)
    parallel_api_test(env, num_cycles=10)
    assert env.possible_agents == ours.possible_agents
    for a in ours.possible_agents:
        assert env.observation_space(a) == ours.observation_space(a)
        assert env.action_space(a) == ours.action_space(a)


def test_textbook_env_returns_zeros_and_truncates_everyone_at_max_cycles() -> None:
    ours = zoo.parallel_env(n_robots=3)
    env = P.TextbookParallelEnv(ours, max_cycles=2)
    obs, infos = env.reset(seed=0)
    assert infos == {a: {} for a in ours.possible_agents}
    space = ours.observation_space("robot_0")
    assert all(o.shape == space.shape and o.dtype == space.dtype and not o.any() for o in obs.values())
    actions = {a: ours.action_space(a).sample() for a in env.agents}
    _, rewards, terms, truncs, _ = env.step(actions)
    assert set(rewards.values()) == {0.0} and not any(terms.values()) and not any(truncs.values())
    _, _, _, truncs, _ = env.step(actions)
    assert all(truncs.values()) and env.agents == []
    with pytest.raises(ValueError, match="max_cycles"):
        P.TextbookParallelEnv(ours, max_cycles=0)


def test_step_rate_counts_the_steps_of_every_agent() -> None:
    env = P.TextbookParallelEnv(zoo.parallel_env(n_robots=5), max_cycles=4)
    t = P.step_rate(env, seconds=0.0, min_steps=3)  # 1 + 3 x 3 steps: episodes of 4 steps
    assert t["calls"] == 9 and t["robot_steps_per_s"] == pytest.approx(5 * max(t["windows"]))


def test_floor_row_is_textbook_over_ours() -> None:
    r = P.measure_pettingzoo_floor(3, seconds=0.0, min_steps=2)
    assert r["unit"] == "ratio" and r["N"] == 3
    assert r["rate"] == pytest.approx(r["numerator"]["rate"] / r["denominator"]["rate"])
    assert r["numerator"]["name"].startswith("textbook") and r["target"] is None
    assert np.isfinite(r["rate"]) and r["rate"] > 0
