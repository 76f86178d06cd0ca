"""What every measurement shares: the result row, the machine description, the host's speed
right now, numba threads."""

from __future__ import annotations

import os
import platform
import time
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
            cpuinfo = fh.read()
    except OSError:
        cpuinfo = ""
    try:
        with open("/sys/devices/system/cpu/cpu0/cache/index3/size") as fh:
            l3 = fh.read().strip()
    except OSError:
        l3 = None
    cpu = cpu_description(cpuinfo, l3) or platform.processor()
    return {"cores": os.cpu_count(), "processor": cpu, "numba_threads": numba.get_num_threads(),
            "numba_threading_layer": layer, "load_avg_1_5_15": [round(v, 2) for v in os.getloadavg()],
            "python": platform.python_version(), "numpy": np.__version__, "numba": numba.__version__,
            "pettingzoo": pettingzoo.__version__, "platform": platform.platform()}


def cpu_description(cpuinfo: str, l3: str | None = None) -> str:
    """The first CPU of ``/proc/cpuinfo``'s text as "model name, family F model M, L3 size".
    Virtual machines often report a bare "AMD EPYC": the family and model numbers and the L3
    size (``l3``, as sysfs gives it, e.g. "8192K") tell two machine kinds apart (on 2026-12-18
    this project's machine was a family-23 model-1 EPYC with 8 MiB of L3, and 2-3x slower
    than the machine of the 15th). Empty if ``cpuinfo`` names no model."""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        if not line.strip():
            break  # the end of the first CPU's block
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    name = fields.get("model name", "")
    if not name:
        return ""
    parts = [name]
    if "cpu family" in fields and "model" in fields:
        parts.append(f"family {fields['cpu family']} model {fields['model']}")
    if l3:
        parts.append(f"L3 {l3}")
    return ", ".join(parts)


HOST_READ_MIB = 64  # the random-read probe's array: well beyond any cache of the machines we use
HOST_CHANGE_WARN = 1.25  # a probe's best-of-n moves a few % between quiet runs; 25% is the host


def host_speed(repeats: int = 7) -> dict[str, float]:
    """How fast the host runs right now, to read the rates measured beside it. A load average
    does not show a host that runs a virtual machine's cores slowly (on 2026-12-17 this
    project's 2-core machine ran everything 2-3x slower all day at a load average below 1).

    ``python_ms``: the best of ``repeats`` timings of ``sum(range(10**6))``, in ms (what
    ``python -m timeit "sum(range(10**6))"`` reports); ``read_ns``: the best of 3 timings of
    a random gather of 2**20 int64 values from a ``HOST_READ_MIB`` MiB array, in ns per value
    (memory latency and bandwidth, what a large swarm's tick waits on)."""
    check_range("repeats", repeats, 1, 1000, integer=True)
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        sum(range(10**6))
        best = min(best, time.perf_counter() - t0)
    values = np.arange(HOST_READ_MIB * 2**20 // 8, dtype=np.int64)
    idx = np.random.default_rng(0).integers(0, values.size, 2**20)
    read = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        values.take(idx).sum()
        read = min(read, time.perf_counter() - t0)
    return {"python_ms": round(best * 1e3, 2), "read_ns": round(read * 1e9 / idx.size, 2)}


def speed_change(before: dict[str, float], after: dict[str, float]) -> float:
    """The largest factor by which a :func:`host_speed` figure moved between two probes (1.0:
    unchanged; 1.5: one of them is 50% slower or faster than the other)."""
    return max(max(before[k], after[k]) / max(min(before[k], after[k]), 1e-12) for k in before)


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
