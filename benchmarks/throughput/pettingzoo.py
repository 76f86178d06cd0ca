"""Throughput of the PettingZoo API: the one PettingZoo benchmark, and its floor.

- :func:`measure_pettingzoo`: robot-steps per wall second (robots x ``step()`` calls) of one
  ``swarm_task_allocation_v0.parallel_env`` with its default spaces (float32, normalized
  actions), uniform random in-space actions drawn beforehand (so the figure is the env's cost,
  not the sampler's); target :data:`~benchmarks.throughput.targets.TARGET_PETTINGZOO` with 20
  robots.
- :func:`measure_pettingzoo_floor`: the same loop on :class:`TextbookParallelEnv`, a ParallelEnv
  written as PettingZoo's tutorial writes one, with the same agents and spaces and no physics,
  against the env: the ratio textbook / ours says how far the env is above the cost of the API
  itself (1.0 would be an env whose physics and encoding cost nothing).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from benchmarks.throughput.harness import best_rate, rate_of, ratio_row, result_row
from benchmarks.throughput.targets import TARGET_PETTINGZOO
from swarm_ta_env.config import check_range
from swarm_ta_env.sim.threaded.limit import thread_limit

ACTION_POOL = 64  # pre-drawn action dicts, cycled


class TextbookParallelEnv(ParallelEnv):
    """A ParallelEnv that does no physics, written the way PettingZoo's custom-environment
    tutorial writes one: the agents and the observation and action spaces of ``like`` (another
    ParallelEnv), all-zero observations, zero rewards, no termination, truncation of every agent
    after ``max_cycles`` steps, empty infos. Actions are ignored (not validated). Its step is
    the least a ParallelEnv's Python API costs for these agents: five dicts of N entries and N
    fresh observation arrays."""

    metadata: ClassVar[dict[str, Any]] = {"name": "textbook_v0", "render_modes": []}

    def __init__(self, like: ParallelEnv, max_cycles: int = 6000) -> None:
        check_range("max_cycles", max_cycles, 1, integer=True)
        self.possible_agents = list(like.possible_agents)
        self.agents = self.possible_agents[:]
        self._obs_spaces = {a: like.observation_space(a) for a in self.possible_agents}
        self._act_spaces = {a: like.action_space(a) for a in self.possible_agents}
        self.max_cycles = int(max_cycles)
        self.timestep = 0

    def observation_space(self, agent: str) -> spaces.Space:
        """The observation space of ``agent`` (that of ``like``)."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Space:
        """The action space of ``agent`` (that of ``like``)."""
        return self._act_spaces[agent]

    def reset(self, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Every agent live again, step count 0; zero observations and empty infos."""
        self.agents = self.possible_agents[:]
        self.timestep = 0
        observations = {a: np.zeros(self._obs_spaces[a].shape, self._obs_spaces[a].dtype)
                        for a in self.agents}
        return observations, {a: {} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float],
                                                   dict[str, bool], dict[str, bool], dict[str, dict]]:
        """One step: zero observations and rewards; every agent truncated at ``max_cycles``."""
        self.timestep += 1
        done = self.timestep >= self.max_cycles
        observations = {a: np.zeros(self._obs_spaces[a].shape, self._obs_spaces[a].dtype)
                        for a in self.agents}
        rewards = {a: 0.0 for a in self.agents}
        terminations = {a: False for a in self.agents}
        truncations = {a: done for a in self.agents}
        infos: dict[str, dict] = {a: {} for a in self.agents}
        if done:
            self.agents = []
        return observations, rewards, terminations, truncations, infos


def _make_env(n_robots: int, **env_kwargs: Any) -> ParallelEnv:
    from swarm_ta_env import swarm_task_allocation_v0 as zoo

    return zoo.parallel_env(n_robots=n_robots, **env_kwargs)


def step_rate(env: ParallelEnv, *, seconds: float, min_steps: int, seed: int = 0) -> dict[str, Any]:
    """:func:`~benchmarks.throughput.harness.best_rate` of ``env.step`` with uniform random
    in-space actions (:data:`ACTION_POOL` dicts drawn beforehand, cycled), resetting when the
    episode ends; ``robot_steps_per_s`` is the best window's steps/s x agents."""
    agents = list(env.possible_agents)
    space = env.action_space(agents[0])
    rng = np.random.default_rng(seed)
    pool = [dict(zip(agents, rng.uniform(space.low, space.high, size=(len(agents), *space.shape))
                     .astype(space.dtype), strict=True)) for _ in range(ACTION_POOL)]
    env.reset(seed=seed)
    k = 0

    def step() -> None:
        nonlocal k
        if not env.agents:
            env.reset()
        env.step(pool[k % ACTION_POOL])
        k += 1

    timed = best_rate(step, seconds, min_steps)
    return {**timed, "robot_steps_per_s": timed["calls_per_s"] * len(agents)}


def measure_pettingzoo(n_robots: int = 20, *, seconds: float = 1.0, min_steps: int = 10,
                       numba_threads: int | None = None, **env_kwargs: Any) -> dict[str, Any]:
    """Robot-steps per wall second of one PettingZoo ``parallel_env`` of ``n_robots`` robots
    (``env_kwargs``: its arguments; default spaces), random actions (:func:`step_rate`), the
    best of 3 windows of ``seconds / 3``; ``numba_threads``: numba's count meanwhile (None:
    unchanged). Target :data:`TARGET_PETTINGZOO` at 20 robots with the default spaces."""
    check_range("n_robots", n_robots, 1, integer=True)
    with thread_limit(numba_threads, torch_threads=None) as used:
        env = _make_env(n_robots, **env_kwargs)
        t = step_rate(env, seconds=seconds, min_steps=min_steps)
    target = TARGET_PETTINGZOO if n_robots == 20 and not env_kwargs else None
    return result_row(f"pettingzoo/N{n_robots}", "PettingZoo parallel_env, random actions",
                      path="pettingzoo", B=1, N=n_robots, rate=t["robot_steps_per_s"],
                      unit="robot-steps/s", wall_s=t["wall_s"], cpu_s=t["cpu_s"], target=target,
                      steps=t["calls"], windows=[r * n_robots for r in t["windows"]],
                      numba_threads=used["numba_threads"])


def measure_pettingzoo_floor(n_robots: int = 20, *, seconds: float = 1.0, min_steps: int = 10,
                             numba_threads: int | None = None) -> dict[str, Any]:
    """The textbook env's robot-steps/s over the env's (unit ``ratio``), both timed here one
    after the other with the same loop (:func:`step_rate`): how many times the API's own floor
    the env costs per step."""
    check_range("n_robots", n_robots, 1, integer=True)
    with thread_limit(numba_threads, torch_threads=None):
        ours_env = _make_env(n_robots)
        ours = step_rate(ours_env, seconds=seconds, min_steps=min_steps)
        floor = step_rate(TextbookParallelEnv(ours_env), seconds=seconds, min_steps=min_steps)
    return floor_row(n_robots, floor, ours)


def floor_row(n_robots: int, floor: dict[str, Any], ours: dict[str, Any]) -> dict[str, Any]:
    """The ratio row of :func:`measure_pettingzoo_floor` from two :func:`step_rate` results."""
    return ratio_row(
        f"peer/pettingzoo_textbook_over_ours/N{n_robots}",
        f"PettingZoo: a no-physics textbook ParallelEnv / ours, {n_robots} robots, robot-steps/s",
        rate_of("textbook ParallelEnv (no physics, zeros)", floor["robot_steps_per_s"], "robot-steps/s"),
        rate_of("swarm_task_allocation_v0.parallel_env", ours["robot_steps_per_s"], "robot-steps/s"),
        path="pettingzoo", B=1, N=n_robots, wall_s=floor["wall_s"] + ours["wall_s"],
        cpu_s=floor["cpu_s"] + ours["cpu_s"])
