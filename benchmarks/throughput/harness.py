"""What every measurement shares: the result row, the machine description, numba threads."""

from __future__ import annotations

import os
import platform
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from swarm_ta_env.config import check_range


def result_row(name: str, what: str, *, path: str, B: int | None, N: int | None, rate: float,
               unit: str, wall_s: float, cpu_s: float, target: float | None = None,
               target_max: bool = False, **extra: Any) -> dict[str, Any]:
    """One measurement (the keys listed in :mod:`benchmarks.throughput`); ``met`` compares
    ``rate`` with ``target`` (at most it, with ``target_max``)."""
    met = None if target is None else bool(rate <= target if target_max else rate >= target)
    return {"name": name, "what": what, "path": path, "B": B, "N": N, "rate": float(rate),
            "unit": unit, "wall_s": float(wall_s), "cpu_s": float(cpu_s), "target": target,
            "target_kind": "max" if target_max else "min", "met": met, **extra}


def machine_info() -> dict[str, Any]:
    """Cores, CPU model, numba threads and threading layer, load average, library versions."""
    import numba
    import pettingzoo

    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel kernel has run yet
        layer = None
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), "")
    except OSError:
        cpu = platform.processor()
    return {"cores": os.cpu_count(), "processor": cpu, "numba_threads": numba.get_num_threads(),
            "numba_threading_layer": layer, "load_avg_1_5_15": [round(v, 2) for v in os.getloadavg()],
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "pettingzoo": pettingzoo.__version__, "platform": platform.platform()}


@contextmanager
def numba_threads(threads: int | None) -> Iterator[int]:
    """Run the block with numba's thread count set to ``threads`` (None: unchanged)."""
    import numba

    old = numba.get_num_threads()
    if threads is not None:
        check_range("threads", threads, 1, numba.config.NUMBA_NUM_THREADS, integer=True)
        numba.set_num_threads(int(threads))
    try:
        yield numba.get_num_threads()
    finally:
        numba.set_num_threads(old)
