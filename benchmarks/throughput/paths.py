"""Throughput of the engine's two paths (tick by tick, fused) and the cost of a policy on each."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from agents.base import LoopView
from agents.loop import run_fused
from agents.registry import make_policy
from benchmarks.throughput.harness import result_row
from benchmarks.throughput.targets import (
    GRID_B,
    GRID_N,
    PATHS,
    TARGET_COST_RATIO_MAX,
    TARGET_EE_N20_B1024,
    TARGET_STATIC_N20_B1024,
)
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.threaded.limit import thread_limit


def measure_engine(n_envs: int, n_robots: int, *, path: str = "engine", algorithm: str = "static",
                   seconds: float = 1.5, min_ticks: int = 3, max_ticks: int | None = None,
                   threads: int | None = None, duration_s: float = 60.0,
                   scenario: str = "scenario1", w: float = 0.5) -> dict[str, Any]:
    """Robot-ticks per second of ``algorithm`` on B = ``n_envs`` swarms of N = ``n_robots``
    robots in a :meth:`WorldConfig.at_density` arena (density of 20 robots in 2 m x 2 m).

    ``path="engine"``: tick by tick, ``SwarmEngine.begin_tick`` / ``policy.act`` /
    ``end_tick`` from Python; ``path="fused"``: :func:`agents.loop.run_fused` (the whole
    episode in one compiled kernel). Runs at least ``min_ticks`` ticks and ``seconds`` wall
    seconds, at most ``max_ticks`` ticks (exactly ``min_ticks`` with ``seconds=0`` and
    ``max_ticks=min_ticks``), in episodes of at most ``duration_s`` simulated seconds; ``ticks``
    is counted by the engine itself. ``threads``: numba threads for this cell (None: as
    configured). Targets apply at B = 1024, N = 20 with every thread.
    """
    check_choice("path", path, PATHS)
    for name, v, lo in (("n_envs", n_envs, 1), ("n_robots", n_robots, 1), ("min_ticks", min_ticks, 1)):
        check_range(name, v, lo, integer=True)
    check_range("seconds", seconds, 0)
    if max_ticks is not None:
        check_range("max_ticks", max_ticks, min_ticks, integer=True)
    B, N = int(n_envs), int(n_robots)
    world = WorldConfig.at_density(N, duration_s=duration_s)
    cap = math.inf if max_ticks is None else int(max_ticks)
    runner = _engine_loop if path == "engine" else _fused_loop
    with thread_limit(threads, torch_threads=None) as counts:
        used = counts["numba_threads"]
        first_call_s = first_call(path, world, algorithm, scenario, w)
        ticks, episodes, wall, cpu, nbytes = runner(world, B, algorithm, scenario, w, seconds,
                                                    min_ticks, cap)
    robot_ticks = B * N * ticks
    rate = robot_ticks / wall if wall > 0 else math.inf
    target = None
    if (B, N) == (1024, 20) and threads is None:
        target = {"static": TARGET_STATIC_N20_B1024, "biobjective_ee": TARGET_EE_N20_B1024}.get(algorithm)
    tag = "" if threads is None else f"/threads{used}"
    what = f"{path} path, {algorithm} policy" + ("" if threads is None else f", {used} thread(s)")
    return result_row(f"{path}/{algorithm}/B{B}/N{N}{tag}", what, path=path, B=B, N=N, rate=rate,
                   unit="robot-ticks/s", wall_s=wall, cpu_s=cpu, target=target, algorithm=algorithm,
                   threads=used, ticks=ticks, robot_ticks=robot_ticks, episodes=episodes,
                   arena_side_m=world.arena_side_m, inbox_capacity=world.resolved_inbox_capacity,
                   state_gb=nbytes / 2**30, first_call_s=first_call_s,
                   ns_per_robot_tick=1e9 / rate if rate > 0 else 0.0,
                   robot_ticks_per_cpu_s=robot_ticks / cpu if cpu > 0 else math.inf)


def first_call(path: str, world: WorldConfig, algorithm: str, scenario: str, w: float) -> float:
    """Wall time of a 2-tick run of one environment on the same kernels (compilation or loading
    from numba's cache happens here)."""
    start = time.perf_counter()
    runner = _engine_loop if path == "engine" else _fused_loop
    runner(world.replace(duration_s=2 * world.dt_s), 1, algorithm, scenario, w, 0.0, 1, 1)
    return time.perf_counter() - start


def _engine_loop(world: WorldConfig, B: int, algorithm: str, scenario: str, w: float,
                 seconds: float, min_ticks: int, cap: float) -> tuple[int, int, float, float, int]:
    engine = SwarmEngine(world, scenario, w, B)
    policy = make_policy(algorithm)
    view = LoopView.from_engine(engine)
    seeds = list(range(B))
    engine.reset(seeds)  # untimed warm-up tick: the first touch of fresh pages is not throughput
    policy.reset(B, world.n_robots, seeds)
    engine.begin_tick()
    engine.end_tick(*policy.act(view))
    ticks = episodes = 0
    cpu0, t0 = time.process_time(), time.perf_counter()
    while ticks < cap and (ticks < min_ticks or time.perf_counter() - t0 < seconds):
        engine.reset(seeds)
        policy.reset(B, world.n_robots, seeds)
        episodes += 1
        while not engine.done and ticks + engine.tick < cap and (
                ticks + engine.tick < min_ticks or time.perf_counter() - t0 < seconds):
            engine.begin_tick()
            engine.end_tick(*policy.act(view))
        ticks += engine.tick
    return ticks, episodes, time.perf_counter() - t0, time.process_time() - cpu0, _state_bytes(engine)


def _state_bytes(engine: SwarmEngine) -> int:
    return sum(a.nbytes for a in engine.state._asdict().values() if isinstance(a, np.ndarray))


def _fused_loop(world: WorldConfig, B: int, algorithm: str, scenario: str, w: float,
                seconds: float, min_ticks: int, cap: float) -> tuple[int, int, float, float, int]:
    # A run of k <= n_ticks ticks is a reset and ``run_fused(..., until=k)``. One engine serves
    # every run, its pages touched by an untimed probe run whose rate sets k to fill ``seconds``.
    engine = SwarmEngine(world, scenario, w, B)
    policy = make_policy(algorithm)
    seeds = list(range(B))
    n = engine.n_ticks

    def run(k: int) -> tuple[int, float, float]:
        cpu0, t0 = time.process_time(), time.perf_counter()
        engine.reset(seeds)
        policy.reset(B, world.n_robots, seeds)
        run_fused(engine, policy, until=k)
        return engine.tick, time.perf_counter() - t0, time.process_time() - cpu0

    ran, dt, _ = run(int(min(2, n, cap)))
    ticks = episodes = 0
    wall = cpu = 0.0
    while ticks < cap and (ticks < min_ticks or wall < seconds):
        want = max(1, min_ticks - ticks, math.ceil(max(seconds - wall, 0.0) * ran / dt))
        ran, dt, dc = run(int(min(want, cap - ticks, n)))
        wall, cpu, ticks, episodes = wall + dt, cpu + dc, ticks + ran, episodes + 1
    return ticks, episodes, wall, cpu, _state_bytes(engine)


def measure_grid(batch_sizes: tuple[int, ...] = GRID_B, robot_counts: tuple[int, ...] = GRID_N, *,
                 paths: tuple[str, ...] = PATHS, seconds: float = 1.5,
                 progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """:func:`measure_engine` with the static policy for every (path, B, N)."""
    out = []
    for path in paths:
        for B in batch_sizes:
            for N in robot_counts:
                if progress:
                    progress(f"{path} B={B} N={N}")
                out.append(measure_engine(B, N, path=path, algorithm="static", seconds=seconds))
    return out


def cost_ratios(grid: list[dict[str, Any]], small_n: int = 20,
                large_n: int = 2000) -> list[dict[str, Any]]:
    """Cost per robot-tick at ``large_n`` over ``small_n`` (rate ratio) for each (path, B)
    of ``grid`` that has both; <= 3 means no O(N^2) neighbour search."""
    by_key = {(r["path"], r["B"], r["N"]): r for r in grid}
    out = []
    for (path, B, N), small in sorted(by_key.items()):
        big = by_key.get((path, B, large_n))
        if N != small_n or big is None:
            continue
        out.append(result_row(f"cost_ratio/{path}/B{B}", f"{path}: cost/robot-tick N={large_n} / N={small_n}",
                           path=path, B=B, N=large_n, rate=small["rate"] / big["rate"], unit="x",
                           wall_s=small["wall_s"] + big["wall_s"], cpu_s=small["cpu_s"] + big["cpu_s"],
                           target=TARGET_COST_RATIO_MAX, target_max=True))
    return out


def measure_policy_cost(n_envs: int = 1024, n_robots: int = 20, *, algorithm: str = "biobjective_ee",
                        seconds: float = 1.5, paths: tuple[str, ...] = PATHS) -> list[dict[str, Any]]:
    """``algorithm`` and the static policy on each path; adds, to the algorithm's row,
    ``policy_fraction`` = 1 - rate(algorithm) / rate(static): the share of the time per
    robot-tick that the policy adds."""
    out = []
    for path in paths:
        base = measure_engine(n_envs, n_robots, path=path, algorithm="static", seconds=seconds)
        ee = measure_engine(n_envs, n_robots, path=path, algorithm=algorithm, seconds=seconds)
        ee["policy_fraction"] = 1.0 - ee["rate"] / base["rate"]
        ee["static_rate"] = base["rate"]
        out += [base, ee]
    return out
