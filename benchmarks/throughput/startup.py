"""Start-up: wall time of ``swarm-ta`` commands in fresh processes, and what loading the cached
numba kernels costs.

The commands run as ``python -m swarm_ta_cli ...`` (what the ``swarm-ta`` script runs) with this
process's environment; each figure is the median of ``repeats`` runs, since one start-up on a
busy machine can take several times the usual.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from typing import Any

from benchmarks.throughput.harness import result_row
from benchmarks.throughput.targets import TARGET_HELP_S_MAX, TARGET_RUN_ONE_SEED_S_MAX
from swarm_ta_env.config import check_range

# name -> (arguments of swarm-ta, what, target in s)
STARTUP_COMMANDS: dict[str, tuple[tuple[str, ...], str, float]] = {
    "help": (("--help",), "swarm-ta --help", TARGET_HELP_S_MAX),
    "run_one_seed": (("run", "--algorithm", "biobjective_ee", "--scenario", "scenario1", "--w", "0.5",
                      "--seeds", "1", "--duration", "0.1"),
                     "swarm-ta run, 1 seed x 0.1 s, bi-objective EE", TARGET_RUN_ONE_SEED_S_MAX),
}


def _wall_of(args: list[str], timeout_s: float) -> tuple[float, float]:
    """(wall s, child CPU s) of one subprocess, which must exit with status 0."""
    before = os.times()
    t0 = time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout_s, check=False)
    wall = time.perf_counter() - t0
    after = os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed: {proc.stderr.strip()[-500:]}")
    cpu = after.children_user + after.children_system - before.children_user - before.children_system
    return wall, cpu


def measure_startup(repeats: int = 5, timeout_s: float = 120.0) -> list[dict[str, Any]]:
    """One row per :data:`STARTUP_COMMANDS` entry: the median wall time (s) of ``repeats``
    fresh ``python -m swarm_ta_cli`` processes, after one untimed run (which fills numba's cache
    if it is empty), against the issue's target."""
    check_range("repeats", repeats, 1, integer=True)
    rows = []
    for name, (argv, what, target) in STARTUP_COMMANDS.items():
        args = [sys.executable, "-m", "swarm_ta_cli", *argv]
        _wall_of(args, timeout_s)
        times = [_wall_of(args, timeout_s) for _ in range(repeats)]
        walls = sorted(t[0] for t in times)
        wall = statistics.median(walls)
        rows.append(result_row(f"startup/{name}", f"{what} (median of {repeats} fresh processes)",
                               path="cli", B=None, N=None, rate=wall, unit="s", wall_s=wall,
                               cpu_s=statistics.median(t[1] for t in times), target=target,
                               target_max=True, walls_s=walls))
    return rows


# run with ``python -c`` so that nothing is imported before the first timer
_KERNEL_LOAD_PROBE = """
import time
t0 = time.perf_counter()
import numpy
t1 = time.perf_counter()
import numba
t2 = time.perf_counter()
from agents.loop import run_episodes
from swarm_ta_env.config import WorldConfig
t3 = time.perf_counter()
world = WorldConfig(duration_s=0.02)
run_episodes("biobjective_ee", "scenario1", 0.5, 1, world, optimality_gap=False)
t4 = time.perf_counter()
run_episodes("biobjective_ee", "scenario1", 0.5, 1, world, optimality_gap=False)
t5 = time.perf_counter()
import json
print(json.dumps({"import numpy": t1 - t0, "import numba": t2 - t1, "import project": t3 - t2,
                  "first run": t4 - t3, "second run": t5 - t4}))
"""


def measure_kernel_load(repeats: int = 5, timeout_s: float = 300.0) -> dict[str, Any]:
    """Cost of loading the cached numba kernels: in a fresh process, the first 2-tick
    bi-objective EE run minus the second (numba's one-time start of its compiler target plus
    reading every kernel the run needs from the cache); medians over ``repeats`` processes,
    after one untimed process that fills the cache if it is empty. ``parts_s`` holds the
    median of each phase, imports included."""
    check_range("repeats", repeats, 1, integer=True)
    samples = []
    for k in range(repeats + 1):
        proc = subprocess.run([sys.executable, "-c", _KERNEL_LOAD_PROBE], capture_output=True, text=True,
                              timeout=timeout_s, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"kernel-load probe failed: {proc.stderr.strip()[-500:]}")
        if k > 0:
            samples.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    parts = {key: statistics.median(s[key] for s in samples) for key in samples[0]}
    load = statistics.median(s["first run"] - s["second run"] for s in samples)
    return result_row("startup/kernel_load", f"load of the cached kernels, first run - second run "
                      f"(median of {repeats} fresh processes)", path="fused", B=1, N=20, rate=load,
                      unit="s", wall_s=load, cpu_s=float("nan"), parts_s=parts)
