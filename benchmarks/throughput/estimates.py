"""A Table-1 cell's wall time, the full-reproduction estimate derived from it, and the
reproduction itself (``swarm-ta reproduce`` from a cold numba cache, on request), each time
also scaled to a 12 ms host (:func:`scaled_time_row`)."""

from __future__ import annotations

import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

from agents.loop import run_episodes
from agents.registry import PAPER_ALGORITHMS
from benchmarks.throughput.harness import host_factor, host_speed, rate_of, result_row
from benchmarks.throughput.targets import RATIO_TARGETS, TARGET_REPRODUCTION_S_MAX
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.sim.threaded.limit import thread_limit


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
    with thread_limit(threads, torch_threads=None):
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


def scaled_time_row(name: str, what: str, measured: dict[str, Any],
                    probes: list[dict[str, float]]) -> dict[str, Any]:
    """A wall time (``measured``: a row in s) scaled to a 12 ms host: s x 12 / probe_ms,
    probe_ms the mean python-loop time of the :func:`host_speed` ``probes`` taken beside it
    (:func:`~benchmarks.throughput.harness.host_factor`); the target is
    :data:`~benchmarks.throughput.targets.RATIO_TARGETS`'s for ``name``. ``measured`` and
    ``host`` (the factor) are kept in the row."""
    host = host_factor(probes)
    target = RATIO_TARGETS.get(name)
    return result_row(name, what, path=measured["path"], B=measured["B"], N=measured["N"],
                      rate=measured["rate"] * host["rate"], unit="s", wall_s=measured["wall_s"],
                      cpu_s=measured["cpu_s"], target=None if target is None else target.value,
                      target_max=target is not None and target.kind == "max",
                      measured=rate_of(measured["what"], measured["rate"], "s"), host=host)


def measure_reproduction(*, quick: bool = False, timeout_s: float = 7200.0,
                         extra_args: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Wall time of ``swarm-ta reproduce`` (``--quick`` with ``quick``; ``extra_args`` appended)
    in a fresh process with an empty numba cache (every kernel compiles, in the workers too),
    into a temporary folder, with host probes just before and after: the ``reproduction/cold``
    row (s) and ``reproduction/cold_scaled`` (:func:`scaled_time_row`, target <= 180 s for the
    full reproduction). Minutes: only ``swarm-ta bench --reproduce`` runs it."""
    before = host_speed()
    with tempfile.TemporaryDirectory(prefix="swarm-ta-reproduce-") as tmp:
        args = [sys.executable, "-m", "swarm_ta_cli", "reproduce", "--out", os.path.join(tmp, "out"),
                "--no-progress", *(("--quick",) if quick else ()), *extra_args]
        env = {**os.environ, "NUMBA_CACHE_DIR": os.path.join(tmp, "numba")}
        t0, times0 = time.perf_counter(), os.times()
        proc = subprocess.run(args, env=env, capture_output=True, text=True, timeout=timeout_s, check=False)
        wall, times1 = time.perf_counter() - t0, os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed: {proc.stderr.strip()[-500:]}")
    cpu = times1.children_user + times1.children_system - times0.children_user - times0.children_system
    after = host_speed()
    how = " --quick" if quick else ""
    raw = result_row("reproduction/cold" + ("_quick" if quick else ""),
                     f"swarm-ta reproduce{how}, cold numba cache, fresh process", path="auto", B=None,
                     N=None, rate=wall, unit="s", wall_s=wall, cpu_s=cpu, quick=quick,
                     host_before=before, host_after=after)
    scaled = scaled_time_row("reproduction/cold_scaled" + ("_quick" if quick else ""),
                             f"swarm-ta reproduce{how}, cold cache, scaled to a 12 ms host", raw,
                             [before, after])
    return [raw, scaled]
