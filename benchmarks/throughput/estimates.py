"""A Table-1 cell's wall time and the full-reproduction estimate derived from it."""

from __future__ import annotations

import math
import os
import statistics
import time
from typing import Any

from agents.loop import run_episodes
from agents.registry import PAPER_ALGORITHMS
from benchmarks.throughput.harness import numba_threads, result_row
from benchmarks.throughput.targets import TARGET_REPRODUCTION_S_MAX
from swarm_ta_env.config import WorldConfig, check_range


def reproduction_episodes() -> tuple[int, str]:
    """Episodes of the whole paper reproduction and where the count came from."""
    from benchmarks.experiments.definitions import builtin_definitions

    return sum(d.n_runs for d in builtin_definitions()), "benchmarks.experiments definitions"


def measure_experiment(n_seeds: int = 20, duration_s: float = 60.0, *, repeats: int = 3,
                       threads: int | None = None) -> list[dict[str, Any]]:
    """One Table-1 cell (scenario1, w = 0.5, Table-2 sigmas, ``n_seeds`` seeds x ``duration_s``)
    of each paper algorithm via ``run_episodes(path="auto")``, one batch of ``n_seeds`` as the
    experiment runner calls it (no optimality gap); median of ``repeats`` calls after a warm-up.
    Then a whole-cell row and the full-reproduction estimate: episodes x the mean per-episode
    time (scaled to 60 s episodes; every experiment runs the four algorithms equally often).
    ``threads``: numba threads (None: unchanged); with 1, the estimate assumes one worker
    process per core, as the experiment runner's default does."""
    check_range("n_seeds", n_seeds, 1, integer=True)
    check_range("repeats", repeats, 1, integer=True)
    world = WorldConfig(duration_s=duration_s)
    tag, how = ("", "") if threads is None else (f"/threads{threads}", f", {threads} thread(s)")
    rows = []
    with numba_threads(threads):
        for alg in PAPER_ALGORITHMS:
            run_episodes(alg, "scenario1", 0.5, 2, world.replace(duration_s=0.1), optimality_gap=False)
            walls, cpus = [], []
            for _ in range(repeats):
                cpu0, t0 = time.process_time(), time.perf_counter()
                run_episodes(alg, "scenario1", 0.5, n_seeds, world, optimality_gap=False,
                             batch_size=n_seeds)
                walls.append(time.perf_counter() - t0)
                cpus.append(time.process_time() - cpu0)
            wall = statistics.median(walls)
            rows.append(result_row(f"experiment/{alg}{tag}", f"Table-1 cell, {alg}{how}", path="auto",
                                B=n_seeds, N=world.n_robots, rate=n_seeds / wall, unit="episodes/s",
                                wall_s=wall, cpu_s=statistics.median(cpus), algorithm=alg,
                                duration_s=duration_s))
    cell_wall, n_alg = sum(r["wall_s"] for r in rows), len(rows)
    rows.append(result_row(f"experiment/table1_cell{tag}", f"one Table-1 cell: {n_alg} algorithms x "
                        f"{n_seeds} seeds x {duration_s:g} s{how}", path="auto", B=n_seeds,
                        N=world.n_robots, rate=n_alg * n_seeds / cell_wall, unit="episodes/s",
                        wall_s=cell_wall, cpu_s=sum(r["cpu_s"] for r in rows)))
    episodes, source = reproduction_episodes()
    workers = 1 if threads is None else max(1, (os.cpu_count() or 1) // int(threads))
    per_episode_s = statistics.fmean(r["wall_s"] / n_seeds for r in rows[:n_alg]) * 60.0 / duration_s
    estimate = episodes * per_episode_s / workers
    how = f", {workers} workers x {threads} thread(s)" if threads else ""
    rows.append(result_row(f"reproduction_estimate{tag}", f"full reproduction, {episodes} episodes x "
                        f"60 s (estimate{how})", path="auto",
                        B=n_seeds, N=world.n_robots, rate=estimate, unit="s", wall_s=estimate,
                        cpu_s=math.nan, target=TARGET_REPRODUCTION_S_MAX, target_max=True,
                        episodes=episodes, episodes_source=source, workers=workers,
                        episodes_per_s=workers / per_episode_s))
    return rows
