"""Throughput of the multi-agent env APIs (issue 10 targets), as dicts of figures.

- :func:`measure_native`: the native TorchRL env (``swarm_ta_env.torchrl.make_env``), random
  actions, robot-steps per wall second (target >= 1e6 at 256 envs x 20 robots);
- :func:`measure_action_guard`: the native env's guard on non-finite actions, as a share of
  one ``env.step``;
- :func:`measure_sync_decisions`: one decision per control loop in sync mode, the env's own
  ``ticks_per_step`` against TorchRL's ``FrameSkipTransform``;
- :func:`measure_pettingzoo_env`: the PettingZoo ParallelEnv with its default (float32,
  normalized) spaces, random actions (target >= 4e5 robot-steps/s with 20 robots);
- :func:`measure_pettingzoo_wrapper`: the same env through TorchRL's ``PettingZooWrapper``.

Every result has ``name``, ``rate``, ``unit``, ``target``, ``met`` and the thread counts used
(numba's and torch's: their OpenMP pools compete for the same cores, so one of each is often the
fastest on a small or loaded machine). :func:`run_all` returns them all.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from swarm_ta_env.config import check_choice, check_range

TARGET_NATIVE = 1e6  # robot-steps/s, 256 envs x 20 robots, random actions
TARGET_PETTINGZOO = 4e5  # robot-steps/s, one env of 20 robots


@contextmanager
def threads(numba_threads: int | None, torch_threads: int | None) -> Iterator[dict[str, int]]:
    """Run the block with numba's and torch's intra-op thread counts set (None: unchanged)."""
    import numba
    import torch

    old = numba.get_num_threads(), torch.get_num_threads()
    if numba_threads is not None:
        check_range("numba_threads", numba_threads, 1, numba.config.NUMBA_NUM_THREADS, integer=True)
        numba.set_num_threads(int(numba_threads))
    if torch_threads is not None:
        check_range("torch_threads", torch_threads, 1, integer=True)
        torch.set_num_threads(int(torch_threads))
    try:
        yield {"numba_threads": numba.get_num_threads(), "torch_threads": torch.get_num_threads()}
    finally:
        numba.set_num_threads(old[0])
        torch.set_num_threads(old[1])


def _result(name: str, what: str, rate: float, unit: str, wall_s: float, target: float | None,
            **extra: Any) -> dict[str, Any]:
    met = None if target is None else bool(rate >= target)
    return {"name": name, "what": what, "rate": float(rate), "unit": unit, "wall_s": float(wall_s),
            "target": target, "met": met, **extra}


def _timed(step, seconds: float, min_steps: int, repeats: int = 3) -> tuple[float, float, list[float]]:
    """Call ``step`` in ``repeats`` windows of ``seconds / repeats`` (at least ``min_steps``
    calls each); return (best calls per second, total wall seconds, every window's calls per
    second). The best window is the least disturbed by other processes on a shared machine."""
    step()  # warm-up (numba compiles on first use)
    rates, total = [], 0.0
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while n < min_steps or time.perf_counter() - t0 < seconds / repeats:
            step()
            n += 1
        wall = time.perf_counter() - t0
        rates.append(n / wall)
        total += wall
    return max(rates), total, rates


def measure_native(num_envs: int = 256, n_robots: int = 20, *, loop: str = "step",
                   seconds: float = 2.0, min_steps: int = 5, numba_threads: int | None = None,
                   torch_threads: int | None = None, **env_kwargs: Any) -> dict[str, Any]:
    """Robot-steps per second of the native env with random actions drawn from its action spec.
    ``loop="step"``: ``env.step(env.rand_step-like td)`` (the env alone); ``"rollout"``:
    ``env.rollout(100, break_when_any_done=False)`` (TorchRL's own loop, data stacked)."""
    check_choice("loop", loop, ("step", "rollout"))
    check_range("seconds", seconds, 0)
    from swarm_ta_env.envs.torchrl import make_env

    with threads(numba_threads, torch_threads) as used:
        env = make_env(num_envs, n_robots, seed=0, **env_kwargs)
        td = env.reset()
        if loop == "step":
            def step() -> None:
                nonlocal td
                td = env.step(env.rand_action(td))["next"]
                if bool(td["done"].any()):
                    td = env.reset()
            steps_per_call = 1
        else:
            steps_per_call = 100

            def step() -> None:
                env.rollout(steps_per_call, break_when_any_done=False)
        calls, wall, windows = _timed(step, seconds, min_steps)
    per_call = steps_per_call * num_envs * n_robots
    ticks = env.ticks_per_step
    target = TARGET_NATIVE if (num_envs, n_robots, ticks) == (256, 20, 1) else None
    return _result(f"native/{loop}/B{num_envs}/N{n_robots}/k{ticks}",
                   f"native TorchRL env, random actions, env.{loop}", calls * per_call,
                   "robot-steps/s", wall, target, B=num_envs, N=n_robots, ticks_per_step=ticks,
                   robot_ticks_per_s=calls * per_call * ticks,
                   windows=[r * per_call for r in windows], **used)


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

    with threads(numba_threads, torch_threads) as used:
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
        steps, wall_step, _ = _timed(step, seconds / 2, 5)
        actions = pool[0].numpy()
        guards, wall_guard, _ = _timed(lambda: check_finite_actions(actions), seconds / 2, 100)
    return _result(f"native/action-guard/B{num_envs}/N{n_robots}",
                   "native TorchRL env: non-finite action guard / env.step", steps / guards,
                   "x step time", wall_step + wall_guard, None, B=num_envs, N=n_robots,
                   guard_us=1e6 / guards, step_us=1e6 / steps, **used)


def measure_sync_decisions(num_envs: int = 256, n_robots: int = 20, *, seconds: float = 2.0,
                           numba_threads: int | None = None,
                           torch_threads: int | None = None) -> list[dict[str, Any]]:
    """Robot-decisions per second in ``control="sync"`` mode (one decision per 0.1 s loop = 10
    ticks): ``ticks_per_step=10`` against ``FrameSkipTransform(10)`` on a one-tick env."""
    from torchrl.envs import FrameSkipTransform, TransformedEnv

    from swarm_ta_env.envs.torchrl import make_env

    out = []
    with threads(numba_threads, torch_threads) as used:
        for how in ("ticks_per_step", "frame_skip"):
            if how == "ticks_per_step":
                env = make_env(num_envs, n_robots, seed=0, control="sync", ticks_per_step=10)
            else:
                env = TransformedEnv(make_env(num_envs, n_robots, seed=0, control="sync"),
                                     FrameSkipTransform(10))
            td = env.reset()

            def step(env=env) -> None:
                nonlocal td
                td = env.step(env.rand_action(td))["next"]
                if bool(td["done"].any()):
                    td = env.reset()
            calls, wall, windows = _timed(step, seconds, 3)
            per_call = num_envs * n_robots
            out.append(_result(f"native/sync-decisions/{how}/B{num_envs}/N{n_robots}",
                               f"sync mode, one decision per loop via {how}", calls * per_call,
                               "robot-decisions/s", wall, None, B=num_envs, N=n_robots,
                               windows=[r * per_call for r in windows], **used))
    return out


def measure_pettingzoo_env(n_robots: int = 20, *, seconds: float = 2.0, min_steps: int = 10,
                           numba_threads: int | None = None, **env_kwargs: Any) -> dict[str, Any]:
    """Robot-steps per second of one ``swarm_task_allocation_v0.parallel_env`` (default float32,
    normalized spaces unless ``env_kwargs`` says otherwise), uniform random actions in the space
    (pre-drawn, so the figure is the env's cost, not the sampler's)."""
    from swarm_ta_env import swarm_task_allocation_v0 as zoo

    with threads(numba_threads, None) as used:
        env = zoo.parallel_env(n_robots=n_robots, **env_kwargs)
        agents = list(env.possible_agents)
        space = env.action_space(agents[0])
        rng = np.random.default_rng(0)
        pool = [dict(zip(agents, rng.uniform(space.low, space.high, size=(n_robots, 3)).astype(space.dtype),
                         strict=True)) for _ in range(64)]
        env.reset(seed=0)
        k = 0

        def step() -> None:
            nonlocal k
            if not env.agents:
                env.reset()
            env.step(pool[k % 64])
            k += 1
        calls, wall, windows = _timed(step, seconds, min_steps)
    return _result(f"pettingzoo-env/N{n_robots}", "PettingZoo parallel_env, random actions",
                   calls * n_robots, "robot-steps/s", wall,
                   TARGET_PETTINGZOO if n_robots == 20 else None, N=n_robots,
                   windows=[r * n_robots for r in windows], numba_threads=used["numba_threads"])


def measure_pettingzoo_wrapper(n_robots: int = 20, *, seconds: float = 2.0, min_steps: int = 5,
                               numba_threads: int | None = None,
                               torch_threads: int | None = None) -> dict[str, Any]:
    """Robot-steps per second of the PettingZoo env through TorchRL's ``PettingZooWrapper``
    (``return_state=True``), random actions from its spec; for comparison with the native env."""
    from torchrl.envs.libs.pettingzoo import PettingZooWrapper

    from swarm_ta_env import swarm_task_allocation_v0 as zoo

    with threads(numba_threads, torch_threads) as used:
        env = PettingZooWrapper(env=zoo.parallel_env(n_robots=n_robots), return_state=True,
                                categorical_actions=False, seed=0)
        td = env.reset()

        def step() -> None:
            nonlocal td
            td = env.step(env.rand_action(td))["next"]
            if bool(td["done"].any()):
                td = env.reset()
        calls, wall, windows = _timed(step, seconds, min_steps)
    return _result(f"pettingzoo-wrapper/N{n_robots}", "TorchRL PettingZooWrapper, random actions",
                   calls * n_robots, "robot-steps/s", wall, None, N=n_robots,
                   windows=[r * n_robots for r in windows], **used)


def run_all(*, seconds: float = 2.0) -> list[dict[str, Any]]:
    """Every figure above: the native env with (1, 1) and (default) thread counts, step and
    rollout loops; sync decisions; the PettingZoo env; the wrapper."""
    out = []
    for nt, tt in ((1, 1), (None, None)):
        for loop in ("step", "rollout"):
            out.append(measure_native(loop=loop, seconds=seconds, numba_threads=nt, torch_threads=tt))
    out.append(measure_action_guard(seconds=seconds, numba_threads=1, torch_threads=1))
    out += measure_sync_decisions(seconds=seconds, numba_threads=1, torch_threads=1)
    out.append(measure_pettingzoo_env(seconds=seconds, numba_threads=1))
    out.append(measure_pettingzoo_wrapper(seconds=seconds, numba_threads=1, torch_threads=1))
    return out


if __name__ == "__main__":  # python -m benchmarks.throughput.envs
    for r in run_all():
        flag = "" if r["met"] is None else ("  (target met)" if r["met"] else "  (target MISSED)")
        print(f"{r['name']:<48} {r['rate']:>10.3g} {r['unit']}{flag}")
