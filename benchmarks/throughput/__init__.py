"""Throughput of the simulator: robot-ticks per wall second, whole-run wall times, and the
ratios that judge speed on any host (issue 24: each a ratio of two rates measured in one run).

Split by concern: :mod:`~benchmarks.throughput.harness` (the result and ratio rows, machine,
host probe, timed loop), :mod:`~benchmarks.throughput.targets` (the issues' numbers, absolute
and ratio, the grids), :mod:`~benchmarks.throughput.paths` (engine and fused paths, policy cost),
:mod:`~benchmarks.throughput.numpy_tick` (a plain numpy tick, the fused path's speed reference),
:mod:`~benchmarks.throughput.scaling` (cost per robot-tick vs N, memory, real time, the in-cache
ceiling), :mod:`~benchmarks.throughput.efficiency` (large swarms against that ceiling, real time
scaled to a 12 ms host, N = 1e6), :mod:`~benchmarks.throughput.pettingzoo` (the PettingZoo env
and its textbook floor), :mod:`~benchmarks.throughput.torchrl_env` (the TorchRL side),
:mod:`~benchmarks.throughput.peers` (VMAS against the native TorchRL env),
:mod:`~benchmarks.throughput.marl` (TorchRL rows and MAPPO training,
:mod:`~benchmarks.throughput.training`), :mod:`~benchmarks.throughput.startup` (command
start-up, cached-kernel loading), :mod:`~benchmarks.throughput.animation` (``swarm-ta animate``),
:mod:`~benchmarks.throughput.estimates` (a Table-1 cell, the reproduction estimate, a cold
``swarm-ta reproduce``), :mod:`~benchmarks.throughput.compile_probe` (cold compilation);
:func:`run_all` runs them all, :mod:`~benchmarks.throughput.table` and
:mod:`~benchmarks.throughput.markdown` print them. Developer tools beside them:
:mod:`~benchmarks.throughput.ab` (old against new code in one process),
:mod:`~benchmarks.throughput.floor` (a tick phase by phase).

Every ``measure_*`` function returns one plain dict (JSON-ready) with at least::

    name, what, path, B, N, rate, unit, wall_s, cpu_s, target, target_kind, met

``rate`` is in ``unit``: robot-ticks/s (robots x ticks simulated per wall second),
robot-steps/s (PettingZoo and TorchRL envs: robots x env steps), episodes/s, s, or ``ratio``: a
ratio row (:func:`~benchmarks.throughput.harness.ratio_row`) also holds the two rates it divides,
``numerator`` and ``denominator`` (each ``name``, ``rate``, ``unit``), measured in the same run.
``cpu_s`` is this process's CPU time over the same interval (``cpu_s / wall_s`` ~ cores actually
used: well below the numba thread count means the machine was busy with something else).
``target`` is the issue's number in the same unit (None when there is none), ``target_kind``
"min" or "max", and ``met`` whether ``rate`` reached it (None without a target or when the row
says ``available: False``, with a ``reason``). :func:`run_all` adds ``topic``, the section of
the bench the row belongs to.

A cell is timed after a warm-up (a tiny run, so numba compilation or cache loading is not in
``rate`` but in ``first_call_s``; then an untimed tick on the cell's own arrays, so the first
touch of fresh memory is not either) and runs for at least ``seconds`` of wall time, in runs of
at most one 60 s episode, resets included. Rates are wall-clock: on a machine busy with other
work they drop (see ``cpu_s``), and the tick-by-tick path, whose every tick launches several
parallel kernels, drops the most; ratios of two rates measured side by side drop much less.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from agents.registry import PAPER_ALGORITHMS
from benchmarks.throughput.animation import measure_animation
from benchmarks.throughput.compile_probe import measure_compile
from benchmarks.throughput.efficiency import run_efficiency
from benchmarks.throughput.estimates import (
    measure_experiment,
    measure_reproduction,
    reproduction_episodes,
    scaled_time_row,
)
from benchmarks.throughput.harness import host_speed, machine_info, ratio_row, result_row, torch_huge_pages
from benchmarks.throughput.marl import measure_marl
from benchmarks.throughput.numpy_tick import measure_fused_over_numpy
from benchmarks.throughput.paths import cost_ratios, measure_engine, measure_grid, measure_policy_cost
from benchmarks.throughput.peers import run_peers
from benchmarks.throughput.pettingzoo import measure_pettingzoo
from benchmarks.throughput.scaling import run_scaling
from benchmarks.throughput.startup import measure_kernel_load, measure_startup
from benchmarks.throughput.targets import (
    GRID_B,
    GRID_N,
    NUMPY_REFERENCE_N,
    PATHS,
    QUICK_GRID_B,
    QUICK_GRID_N,
    RATIO_TARGETS,
    TARGET_COST_RATIO_MAX,
    TARGET_EE_N20_B1024,
    TARGET_HELP_S_MAX,
    TARGET_PETTINGZOO,
    TARGET_REPRODUCTION_S_MAX,
    TARGET_RUN_ONE_SEED_S_MAX,
    TARGET_STATIC_N20_B1024,
)
from swarm_ta_env.config import check_range

__all__ = ["GRID_B", "GRID_N", "PAPER_ALGORITHMS", "PATHS", "QUICK_GRID_B", "QUICK_GRID_N", "RATIO_TARGETS",
           "TARGET_COST_RATIO_MAX", "TARGET_EE_N20_B1024", "TARGET_HELP_S_MAX", "TARGET_PETTINGZOO",
           "TARGET_REPRODUCTION_S_MAX", "TARGET_RUN_ONE_SEED_S_MAX", "TARGET_STATIC_N20_B1024", "TOPICS",
           "cost_ratios", "host_speed", "machine_info", "measure_animation", "measure_compile",
           "measure_engine", "measure_experiment", "measure_grid", "measure_kernel_load", "measure_marl",
           "measure_pettingzoo", "measure_policy_cost", "measure_reproduction", "measure_startup",
           "ratio_row", "reproduction_episodes", "result_row", "run_all", "run_scaling"]

TOPICS = ("engine paths", "plain numpy reference", "large swarms", "efficiency and host-scaled real time",
          "PettingZoo", "TorchRL and peers", "multi-agent RL", "start-up", "animation",
          "experiments and reproduction", "compilation")  # the sections of the bench, in order


def _topic(rows: list[dict[str, Any]], topic: str) -> list[dict[str, Any]]:
    """``rows``, each tagged with ``topic`` (one of :data:`TOPICS`)."""
    assert topic in TOPICS, topic
    for r in rows:
        r["topic"] = topic
    return rows


def run_all(*, quick: bool = False, seconds: float | None = None, compile_cold: bool | None = None,
            reproduce: bool = False, progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every measurement of ``swarm-ta bench``: ``{"machine", "settings", "measurements"}``,
    each row tagged with its ``topic`` (:data:`TOPICS`).

    Full: the static grid B in {1, 64, 1024} x N in {20, 200, 2000} on both paths, cost ratios,
    the fused B = 1024, N = 20 cell on one thread (parallel efficiency), bi-objective EE at
    B = 1024, N = 20; the fused path against a plain numpy tick (N = 20,000); large swarms
    (:func:`~benchmarks.throughput.scaling.run_scaling`) and their efficiency against the host's
    in-cache ceiling at N = 2,000 ... 1,000,000 with real time scaled to a 12 ms host
    (:func:`~benchmarks.throughput.efficiency.run_efficiency`); PettingZoo and its textbook floor;
    the native TorchRL env against VMAS (:func:`~benchmarks.throughput.peers.run_peers`); the
    TorchRL rows and MAPPO training (:mod:`~benchmarks.throughput.marl`); start-up (``swarm-ta
    --help``, a one-seed ``run``, loading the cached kernels; 5 fresh processes each),
    ``swarm-ta animate``, a Table-1 cell and the reproduction estimate (in process, and one
    numba thread per worker process; scaled to a 12 ms host), cold compilation
    (``compile_cold``; default: not with ``quick``), and with ``reproduce`` a whole ``swarm-ta
    reproduce`` from a cold cache (minutes; quick: ``reproduce --quick``).
    ``quick``: B in {1, 64} x N in {20, 200}, EE at B = 64, numpy at N = 2,000, efficiency at
    N = 2,000 and 20,000, the rollout loop and dispersion only for VMAS, 0.1 s cells, one
    process per start-up figure, a 5-seed x 10 s cell. ``seconds``: minimum wall time per cell
    (default 1.5 s, quick 0.1 s)."""
    secs = (0.1 if quick else 1.5) if seconds is None else seconds
    check_range("seconds", secs, 0, 600)
    torch_huge_pages()  # before torch's first large allocation: the same allocator for every row
    compile_cold = (not quick) if compile_cold is None else compile_cold
    note = progress or (lambda _m: None)
    load_before = machine_info()["load_avg_1_5_15"]
    host_before = host_speed()
    rows: list[dict[str, Any]] = []
    grid = measure_grid(QUICK_GRID_B if quick else GRID_B, QUICK_GRID_N if quick else GRID_N,
                        seconds=secs, progress=note)
    B_ee = 64 if quick else 1024
    note("one thread")
    one = measure_engine(B_ee, 20, path="fused", seconds=secs, threads=1)
    note("bi-objective EE")
    rows += _topic(grid + cost_ratios(grid, 20, 200 if quick else 2000) + [one]
                   + measure_policy_cost(B_ee, 20, seconds=secs), "engine paths")
    note("plain numpy tick")
    rows += _topic(measure_fused_over_numpy(2000 if quick else NUMPY_REFERENCE_N, seconds=secs),
                   "plain numpy reference")
    rows += _topic(run_scaling(quick=quick, seconds=secs, progress=note), "large swarms")
    rows += _topic(run_efficiency(quick=quick, seconds=secs, progress=note),
                   "efficiency and host-scaled real time")
    note("pettingzoo")
    rows += _topic([measure_pettingzoo(20, seconds=secs)], "PettingZoo")
    note("peers")
    rows += _topic(run_peers(quick=quick, seconds=secs), "TorchRL and peers")
    note("multi-agent RL")
    rows += _topic(measure_marl(quick=quick, seconds=secs), "multi-agent RL")
    note("start-up")
    repeats = 1 if quick else 5
    rows += _topic([*measure_startup(repeats=repeats), measure_kernel_load(repeats=repeats)], "start-up")
    note("animation")
    rows += _topic(measure_animation(quick=quick), "animation")
    note("Table-1 cell")
    rows += _topic(_experiments(quick), "experiments and reproduction")
    if reproduce:
        note("swarm-ta reproduce, cold cache")
        rows += _topic(measure_reproduction(quick=quick), "experiments and reproduction")
    if compile_cold:
        note("cold compilation")
        rows += _topic([measure_compile()], "compilation")
    import resource
    import time

    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    machine = {**machine_info(), "load_avg_before": load_before, "peak_rss_gb": round(peak_gb, 2),
               "host_before": host_before, "host_after": host_speed(),
               "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())}
    return {"machine": machine, "measurements": rows,
            "settings": {"quick": quick, "seconds_per_cell": secs, "compile_cold": compile_cold,
                         "reproduce": reproduce}}


def _experiments(quick: bool) -> list[dict[str, Any]]:
    """The Table-1 cell rows, the reproduction estimate(s), and the estimate of the run the
    reproduction makes (one numba thread per worker; in process when ``quick``) scaled to a
    12 ms host by probes taken around its cell."""
    before = host_speed()
    if quick:
        rows = measure_experiment(5, 10.0, repeats=1)
    else:
        rows = measure_experiment(20, 60.0, repeats=3) + measure_experiment(20, 60.0, repeats=3, threads=1)
    after = host_speed()
    estimate = rows[-1]  # the last estimate: one thread per worker (full), in process (quick)
    scaled = scaled_time_row("reproduction_estimate/scaled", f"{estimate['what']}, scaled to a 12 ms host",
                             estimate, [before, after])
    return [*rows, scaled]
