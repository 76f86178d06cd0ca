"""Cold numba compilation, measured in a child process with an empty cache."""

from __future__ import annotations

import os
import sys
import time
from typing import Any

from benchmarks.throughput.harness import result_row
from benchmarks.throughput.paths import first_call
from benchmarks.throughput.targets import PATHS
from swarm_ta_env.config import WorldConfig


def _compile_probe() -> None:
    """Child-process side of :func:`measure_compile`: print the first-call times as JSON."""
    import json

    t0 = time.perf_counter()
    out = {f"{p}/{a}": first_call(p, WorldConfig(), a, "scenario1", 0.5)
           for p in PATHS for a in ("static", "biobjective_ee")}
    out["total"] = time.perf_counter() - t0
    print(json.dumps(out))


def measure_compile(timeout_s: float = 600.0) -> dict[str, Any]:
    """Cold numba compilation: a child process with an empty ``NUMBA_CACHE_DIR`` runs one tiny
    episode per path and policy; ``rate`` is the total in seconds (afterwards the kernels are
    cached on disk and only loaded: the ``first_call_s`` of the other rows)."""
    import json
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory(prefix="swarm_ta_numba_") as cache:
        code = "from benchmarks.throughput.compile_probe import _compile_probe; _compile_probe()"
        before = os.times()
        proc = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_CACHE_DIR": cache},
                              capture_output=True, text=True, timeout=timeout_s, check=False)
        after = os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"compile probe failed: {proc.stderr.strip()[-500:]}")
    times = json.loads(proc.stdout.strip().splitlines()[-1])
    cpu = after.children_user + after.children_system - before.children_user - before.children_system
    return result_row("compile/cold", "numba compilation, empty cache (both paths, 2 policies)",
                   path="all", B=None, N=None, rate=times["total"], unit="s", wall_s=times["total"],
                   cpu_s=cpu, parts_s=times)
