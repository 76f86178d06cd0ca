"""Throughput of the simulator: robot-ticks per wall second and whole-run wall times.

Split by concern: :mod:`~benchmarks.throughput.harness` (the result row, machine, threads),
:mod:`~benchmarks.throughput.targets` (the issues' numbers, the grids),
:mod:`~benchmarks.throughput.paths` (engine, fused, policy and PettingZoo throughput),
:mod:`~benchmarks.throughput.estimates` (a Table-1 cell, the reproduction estimate),
:mod:`~benchmarks.throughput.compile_probe` (cold compilation),
:mod:`~benchmarks.throughput.startup` (command start-up, cached-kernel loading),
:mod:`~benchmarks.throughput.animation` (``swarm-ta animate``: a 60 s GIF, ms per frame),
:mod:`~benchmarks.throughput.scaling` (cost per robot-tick vs N, memory, 1e5 and 1e6 robots);
:func:`run_all` runs them all.

Every ``measure_*`` function returns one plain dict (JSON-ready) with at least::

    name, what, path, B, N, rate, unit, wall_s, cpu_s, target, met

``rate`` is in ``unit``: robot-ticks/s (robots x ticks simulated per wall second),
agent-steps/s (PettingZoo), or episodes/s. ``cpu_s`` is this process's CPU time over the
same interval (``cpu_s / wall_s`` ~ cores actually used: well below the numba thread count
means the machine was busy with something else). ``target`` is the issue's number in the same
unit (None when there is none) and ``met`` whether ``rate`` reached it (for a ``*_max``
target, whether the value stayed at or below it).

A cell is timed after a warm-up (a tiny run, so numba compilation or cache loading is not in
``rate`` but in ``first_call_s``; then an untimed tick on the cell's own arrays, so the first
touch of fresh memory is not either) and runs for at least ``seconds`` of wall time, in runs of
at most one 60 s episode, resets included. Rates are wall-clock: on a machine busy with other
work they drop (see ``cpu_s``), and the tick-by-tick path, whose every tick launches several
parallel kernels, drops the most.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from agents.registry import PAPER_ALGORITHMS
from benchmarks.throughput.animation import measure_animation
from benchmarks.throughput.compile_probe import measure_compile
from benchmarks.throughput.estimates import measure_experiment, reproduction_episodes
from benchmarks.throughput.harness import host_speed, machine_info, numba_threads, result_row
from benchmarks.throughput.marl import measure_marl
from benchmarks.throughput.paths import (
    cost_ratios,
    measure_engine,
    measure_grid,
    measure_pettingzoo,
    measure_policy_cost,
)
from benchmarks.throughput.scaling import run_scaling
from benchmarks.throughput.startup import measure_kernel_load, measure_startup
from benchmarks.throughput.targets import (
    GRID_B,
    GRID_N,
    PATHS,
    QUICK_GRID_B,
    QUICK_GRID_N,
    TARGET_COST_RATIO_MAX,
    TARGET_EE_N20_B1024,
    TARGET_HELP_S_MAX,
    TARGET_PETTINGZOO,
    TARGET_REPRODUCTION_S_MAX,
    TARGET_RUN_ONE_SEED_S_MAX,
    TARGET_STATIC_N20_B1024,
)
from swarm_ta_env.config import check_range

__all__ = ["GRID_B", "GRID_N", "PAPER_ALGORITHMS", "PATHS", "QUICK_GRID_B", "QUICK_GRID_N",
           "TARGET_COST_RATIO_MAX", "TARGET_EE_N20_B1024", "TARGET_HELP_S_MAX", "TARGET_PETTINGZOO",
           "TARGET_REPRODUCTION_S_MAX", "TARGET_RUN_ONE_SEED_S_MAX", "TARGET_STATIC_N20_B1024",
           "cost_ratios", "host_speed", "machine_info", "measure_animation", "measure_compile",
           "measure_engine", "measure_experiment", "measure_grid", "measure_kernel_load", "measure_marl",
           "measure_pettingzoo", "measure_policy_cost", "measure_startup", "numba_threads",
           "reproduction_episodes", "result_row", "run_all", "run_scaling"]


def run_all(*, quick: bool = False, seconds: float | None = None, compile_cold: bool | None = None,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every measurement of ``swarm-ta bench``: ``{"machine", "settings", "measurements"}``.

    Full: the static grid B in {1, 64, 1024} x N in {20, 200, 2000} on both paths, cost ratios,
    the fused B = 1024, N = 20 cell on one thread (parallel efficiency), bi-objective EE at
    B = 1024, N = 20, PettingZoo, the native TorchRL env and MAPPO training
    (:mod:`~benchmarks.throughput.marl`; quick: the native env and its action guard), start-up
    (``swarm-ta --help``, a one-seed ``run``, loading the cached kernels; 5 fresh processes
    each), ``swarm-ta animate`` (quick: ms per frame only), a Table-1 cell and the
    reproduction estimate (in process, and one numba thread per
    worker process), cold compilation (``compile_cold``;
    default: not with ``quick``). ``quick``: B in {1, 64} x N in {20, 200}, EE at B = 64,
    0.1 s cells, one process per start-up figure, a 5-seed x 10 s cell (a few seconds). Both
    end with :func:`~benchmarks.throughput.scaling.run_scaling` (large swarms).
    ``seconds``: minimum wall time per cell (default 1.5 s, quick 0.1 s)."""
    secs = (0.1 if quick else 1.5) if seconds is None else seconds
    check_range("seconds", secs, 0, 600)
    compile_cold = (not quick) if compile_cold is None else compile_cold
    note = progress or (lambda _m: None)
    load_before = machine_info()["load_avg_1_5_15"]
    host_before = host_speed()
    grid = measure_grid(QUICK_GRID_B if quick else GRID_B, QUICK_GRID_N if quick else GRID_N,
                        seconds=secs, progress=note)
    measurements = grid + cost_ratios(grid, 20, 200 if quick else 2000)
    B_ee = 64 if quick else 1024
    note("one thread")
    measurements.append(measure_engine(B_ee, 20, path="fused", seconds=secs, threads=1))
    note("bi-objective EE")
    measurements += measure_policy_cost(B_ee, 20, seconds=secs)
    for actions in ("static", "random"):
        note(f"pettingzoo {actions}")
        measurements.append(measure_pettingzoo(20, actions=actions, seconds=secs))
    note("multi-agent RL")
    measurements += measure_marl(quick=quick, seconds=secs)
    note("start-up")
    measurements += measure_startup(repeats=1 if quick else 5)
    measurements.append(measure_kernel_load(repeats=1 if quick else 5))
    note("animation")
    measurements += measure_animation(quick=quick)
    note("Table-1 cell")
    if quick:
        measurements += measure_experiment(5, 10.0, repeats=1)
    else:
        measurements += measure_experiment(20, 60.0, repeats=3)
        measurements += measure_experiment(20, 60.0, repeats=3, threads=1)
    measurements += run_scaling(quick=quick, seconds=secs, progress=note)  # large swarms
    if compile_cold:
        note("cold compilation")
        measurements.append(measure_compile())
    import resource

    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    machine = {**machine_info(), "load_avg_before": load_before, "peak_rss_gb": round(peak_gb, 2),
               "host_before": host_before, "host_after": host_speed()}
    return {"machine": machine, "measurements": measurements,
            "settings": {"quick": quick, "seconds_per_cell": secs, "compile_cold": compile_cold}}
