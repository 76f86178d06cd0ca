"""Throughput of the TorchRL side (issue 10 targets), as rows of
:func:`benchmarks.throughput.harness.result_row`'s shape (``path="torchrl"``).

- :func:`measure_native`: the native TorchRL env (``swarm_ta_env.torchrl.make_env``), random
  actions, robot-steps per wall second (target >= 1e6 at 256 envs x 20 robots);
- :func:`measure_action_guard`: the native env's guard on non-finite actions, as a share of
  one ``env.step``;
- :func:`measure_sync_decisions`: one decision per control loop in sync mode, the env's own
  ``ticks_per_step`` against TorchRL's ``FrameSkipTransform``;
- :func:`measure_pettingzoo_wrapper`: the PettingZoo env through TorchRL's ``PettingZooWrapper``.

:func:`torchrl_rate` is the one timed loop of a TorchRL env (``env.step`` or ``env.rollout``),
also used for the peers (:mod:`benchmarks.throughput.peers`). Every row has the thread counts
used (numba's and torch's: their OpenMP pools compete for the same cores, so one of each is
often the fastest on a small or loaded machine) and ``windows``, the robot-steps/s of each
timed window (the rate is the best one).
"""

from __future__ import annotations

from typing import Any

from benchmarks.throughput.harness import best_rate, result_row
from benchmarks.throughput.targets import TARGET_NATIVE
from swarm_ta_env.config import check_choice, check_range
from swarm_ta_env.sim.threaded.limit import thread_limit

LOOPS = ("step", "rollout")
ROLLOUT_STEPS = 100  # steps of one env.rollout call


def torchrl_rate(env: Any, loop: str, *, seconds: float, min_calls: int, repeats: int = 3) -> dict[str, Any]:
    """Robot-steps per second of TorchRL env ``env`` (batch [B], agents in its one group of N)
    with random actions from its action spec: ``loop="step"``, ``env.step(env.rand_action(td))``
    by hand (resetting when any env is done), or ``"rollout"``, ``env.rollout(100,
    break_when_any_done=False)`` (TorchRL's own loop, data stacked). The
    :func:`~benchmarks.throughput.harness.best_rate` dict (``repeats`` windows) plus
    ``robot_steps_per_s`` (best window) and ``robot_steps_per_call``."""
    check_choice("loop", loop, LOOPS)
    group = next(iter(env.group_map)) if hasattr(env, "group_map") else env.group
    n_agents = env.full_action_spec[group, "action"].shape[-2]
    n_envs = env.batch_size[0] if len(env.batch_size) else 1
    per_call = (1 if loop == "step" else ROLLOUT_STEPS) * n_envs * n_agents
    if loop == "step":
        td = env.reset()

        def call() -> None:
            nonlocal td
            td = env.step(env.rand_action(td))["next"]
            if bool(td["done"].any()):
                td = env.reset()
    else:
        def call() -> None:
            env.rollout(ROLLOUT_STEPS, break_when_any_done=False)
    t = best_rate(call, seconds, min_calls, repeats)
    return {**t, "robot_steps_per_s": t["calls_per_s"] * per_call, "robot_steps_per_call": per_call,
            "robot_steps_windows": [r * per_call for r in t["windows"]]}


def measure_native(num_envs: int = 256, n_robots: int = 20, *, loop: str = "step",
                   seconds: float = 2.0, min_steps: int = 5, numba_threads: int | None = None,
                   torch_threads: int | None = None, repeats: int = 3, **env_kwargs: Any) -> dict[str, Any]:
    """Robot-steps per second of the native env with random actions (:func:`torchrl_rate`,
    ``repeats`` windows of at least ``min_steps`` calls); ``env_kwargs`` go to ``make_env``.
    Target :data:`TARGET_NATIVE` at 256 x 20, one tick per step."""
    check_choice("loop", loop, LOOPS)
    check_range("seconds", seconds, 0)
    from swarm_ta_env.envs.torchrl import make_env

    with thread_limit(numba_threads, torch_threads=torch_threads) as used:
        env = make_env(num_envs, n_robots, seed=0, **env_kwargs)
        t = torchrl_rate(env, loop, seconds=seconds, min_calls=min_steps, repeats=repeats)
    ticks = env.ticks_per_step
    target = TARGET_NATIVE if (num_envs, n_robots, ticks) == (256, 20, 1) else None
    return result_row(f"native/{loop}/B{num_envs}/N{n_robots}/k{ticks}",
                      f"native TorchRL env, random actions, env.{loop}", path="torchrl", B=num_envs,
                      N=n_robots, rate=t["robot_steps_per_s"], unit="robot-steps/s", wall_s=t["wall_s"],
                      cpu_s=t["cpu_s"], target=target, ticks_per_step=ticks,
                      robot_ticks_per_s=t["robot_steps_per_s"] * ticks, windows=t["robot_steps_windows"],
                      **used)


def measure_action_guard(num_envs: int = 256, n_robots: int = 20, *, seconds: float = 2.0,
                         numba_threads: int | None = None,
                         torch_threads: int | None = None) -> dict[str, Any]:
    """The cost of the native env's guard on non-finite actions
    (:func:`swarm_ta_env.envs.contract.check_finite_actions`: one ``isfinite`` over the
    [B, N, 3] actions of every step) as a share of one ``env.step`` at the same size, with
    pre-drawn random in-space actions. ``rate`` is guard time / step time (dimensionless);
    ``guard_us`` and ``step_us`` are the two times in microseconds (best window of each)."""
    check_range("seconds", seconds, 0)
    from swarm_ta_env.envs.contract import check_finite_actions
    from swarm_ta_env.envs.torchrl import make_env

    with thread_limit(numba_threads, torch_threads=torch_threads) as used:
        env = make_env(num_envs, n_robots, seed=0)
        key = (env.group, "action")
        td = env.reset()
        pool = [env.rand_action(td.clone()).get(key) for _ in range(8)]
        k = 0

        def step() -> None:
            nonlocal td, k
            td.set(key, pool[k % len(pool)])
            k += 1
            td = env.step(td)["next"]
            if bool(td["done"].any()):
                td = env.reset()
        steps = best_rate(step, seconds / 2, 5)
        actions = pool[0].numpy()
        guards = best_rate(lambda: check_finite_actions(actions), seconds / 2, 100)
    return result_row(f"native/action-guard/B{num_envs}/N{n_robots}",
                      "native TorchRL env: non-finite action guard / env.step", path="torchrl",
                      B=num_envs, N=n_robots, rate=steps["calls_per_s"] / guards["calls_per_s"],
                      unit="x step time", wall_s=steps["wall_s"] + guards["wall_s"],
                      cpu_s=steps["cpu_s"] + guards["cpu_s"], guard_us=1e6 / guards["calls_per_s"],
                      step_us=1e6 / steps["calls_per_s"], **used)


def measure_sync_decisions(num_envs: int = 256, n_robots: int = 20, *, seconds: float = 2.0,
                           numba_threads: int | None = None,
                           torch_threads: int | None = None) -> list[dict[str, Any]]:
    """Robot-decisions per second in ``control="sync"`` mode (one decision per 0.1 s loop = 10
    ticks): ``ticks_per_step=10`` against ``FrameSkipTransform(10)`` on a one-tick env."""
    from torchrl.envs import FrameSkipTransform, TransformedEnv

    from swarm_ta_env.envs.torchrl import make_env

    out = []
    with thread_limit(numba_threads, torch_threads=torch_threads) as used:
        for how in ("ticks_per_step", "frame_skip"):
            if how == "ticks_per_step":
                env = make_env(num_envs, n_robots, seed=0, control="sync", ticks_per_step=10)
            else:
                env = TransformedEnv(make_env(num_envs, n_robots, seed=0, control="sync"),
                                     FrameSkipTransform(10))
            t = torchrl_rate(env, "step", seconds=seconds, min_calls=3)
            out.append(result_row(f"native/sync-decisions/{how}/B{num_envs}/N{n_robots}",
                                  f"sync mode, one decision per loop via {how}", path="torchrl",
                                  B=num_envs, N=n_robots, rate=t["robot_steps_per_s"],
                                  unit="robot-decisions/s", wall_s=t["wall_s"], cpu_s=t["cpu_s"],
                                  windows=t["robot_steps_windows"], **used))
    return out


def measure_pettingzoo_wrapper(n_robots: int = 20, *, seconds: float = 2.0, min_steps: int = 5,
                               numba_threads: int | None = None,
                               torch_threads: int | None = None) -> dict[str, Any]:
    """Robot-steps per second of the PettingZoo env through TorchRL's ``PettingZooWrapper``
    (``return_state=True``), random actions from its spec (:func:`torchrl_rate`'s step loop);
    for comparison with the native env."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from swarm_ta_env import swarm_task_allocation_v0 as zoo

    with thread_limit(numba_threads, torch_threads=torch_threads) as used:
        env = PettingZooWrapper(env=zoo.parallel_env(n_robots=n_robots), return_state=True,
                                categorical_actions=False, seed=0)
        t = torchrl_rate(env, "step", seconds=seconds, min_calls=min_steps)
    return result_row(f"pettingzoo-wrapper/N{n_robots}", "TorchRL PettingZooWrapper, random actions",
                      path="torchrl", B=1, N=n_robots, rate=t["robot_steps_per_s"], unit="robot-steps/s",
                      wall_s=t["wall_s"], cpu_s=t["cpu_s"], windows=t["robot_steps_windows"], **used)
