"""What every measurement shares: the result row (and the ratio row of two rates measured in
the same run), the machine description, the host's speed right now, free memory, and the timed
loop of the API benchmarks (best of a few windows)."""

from __future__ import annotations

import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.throughput.targets import HOST_REFERENCE_MS, RATIO_TARGETS, Target
from swarm_ta_env.config import check_range


def result_row(name: str, what: str, *, path: str, B: int | None, N: int | None, rate: float,
               unit: str, wall_s: float, cpu_s: float, target: float | None = None,
               target_max: bool = False, **extra: Any) -> dict[str, Any]:
    """One measurement (the keys listed in :mod:`benchmarks.throughput`); ``met`` compares
    ``rate`` with ``target`` (at most it, with ``target_max``); None without a target or when
    the row says ``available=False`` (nothing was measured)."""
    met = None if target is None or extra.get("available") is False or not math.isfinite(rate) else bool(
        rate <= target if target_max else rate >= target)
    return {"name": name, "what": what, "path": path, "B": B, "N": N, "rate": float(rate),
            "unit": unit, "wall_s": float(wall_s), "cpu_s": float(cpu_s), "target": target,
            "target_kind": "max" if target_max else "min", "met": met, **extra}


TORCH_HUGE_PAGES = "THP_MEM_ALLOC_ENABLE"  # PyTorch >= 2.2: CPU allocations >= 2 MiB on huge pages
THP_MODE_FILE = "/sys/kernel/mm/transparent_hugepage/enabled"


def torch_huge_pages(default: str = "1") -> str:
    """Put PyTorch's CPU allocations of 2 MiB and more on transparent huge pages
    (``THP_MEM_ALLOC_ENABLE``, read once, at torch's first such allocation), unless the
    caller's environment already sets the variable; returns the value in force.

    ``env.rollout`` keeps every step and stacks them at the end: for 256 envs x 20 robots
    that is ~460 MB of fresh memory per 100 steps, and with 4 KiB pages the kernel's page
    faults and zeroing took about half of the rollout (issue 24). ``swarm-ta bench`` calls this
    first, so the native env and VMAS, measured in the same process, run under the same
    allocator; ``THP_MEM_ALLOC_ENABLE=0 swarm-ta bench`` measures the default one."""
    return os.environ.setdefault(TORCH_HUGE_PAGES, default)


def thp_mode(path: str = THP_MODE_FILE) -> str | None:
    """The kernel's transparent-huge-page mode (the bracketed word of ``path``: "always",
    "madvise" or "never"), None where the file is missing (not Linux)."""
    try:
        with open(path) as fh:
            text = fh.read()
    except OSError:
        return None
    start, end = text.find("["), text.find("]")
    return text[start + 1:end] if 0 <= start < end else None


def machine_info() -> dict[str, Any]:
    """Cores, CPU model, numba threads and threading layer, load average, library versions,
    the kernel's huge-page mode and PyTorch's huge-page allocation setting."""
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
            "pettingzoo": pettingzoo.__version__, "platform": platform.platform(),
            "thp_mode": thp_mode(), "torch_thp_alloc": os.environ.get(TORCH_HUGE_PAGES)}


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


def unavailable_row(name: str, what: str, reason: str, *, path: str, unit: str, B: int | None = None,
                    N: int | None = None, **extra: Any) -> dict[str, Any]:
    """A row that stands for a measurement not made here (``available`` False, rate 0, ``met``
    None; the target of :data:`~benchmarks.throughput.targets.RATIO_TARGETS` for ``name``, if
    any, is kept); ``reason`` says why (the table prints "unavailable (reason)")."""
    target = RATIO_TARGETS.get(name)
    return result_row(name, what, path=path, B=B, N=N, rate=0.0, unit=unit, wall_s=0.0, cpu_s=0.0,
                      target=None if target is None else target.value,
                      target_max=target is not None and target.kind == "max",
                      available=False, reason=reason, **extra)


def rate_of(name: str, rate: float, unit: str, **extra: Any) -> dict[str, Any]:
    """One of the two rates a ratio row divides: what it is (``name``), ``rate`` in ``unit``."""
    return {"name": name, "rate": float(rate), "unit": unit, **extra}


def ratio_row(name: str, what: str, numerator: dict[str, Any], denominator: dict[str, Any], *,
              path: str, B: int | None, N: int | None, wall_s: float, cpu_s: float,
              target: Target | None = None, **extra: Any) -> dict[str, Any]:
    """A row whose rate is ``numerator["rate"] / denominator["rate"]`` (unit ``"ratio"``), two
    rates (:func:`rate_of`) measured in the same run and kept in the row (``numerator``,
    ``denominator``), so the JSON explains itself and no absolute figure is needed to compare
    two runs. ``target``: default :data:`~benchmarks.throughput.targets.RATIO_TARGETS`'s entry
    for ``name`` (None: no target). A zero or non-finite denominator gives a NaN rate (``met``
    None)."""
    target = RATIO_TARGETS.get(name) if target is None else target
    num, den = float(numerator["rate"]), float(denominator["rate"])
    rate = num / den if den > 0 and math.isfinite(den) and math.isfinite(num) else math.nan
    return result_row(name, what, path=path, B=B, N=N, rate=rate, unit="ratio", wall_s=wall_s,
                      cpu_s=cpu_s, target=None if target is None else target.value,
                      target_max=target is not None and target.kind == "max",
                      numerator=numerator, denominator=denominator, **extra)


def host_factor(probes: list[dict[str, float]], reference_ms: float = HOST_REFERENCE_MS) -> dict[str, Any]:
    """How fast this host ran beside a measurement, relative to a ``reference_ms`` host: the
    mean python-loop time of :func:`host_speed` ``probes`` (ms) is ``probe_ms``, and ``rate``
    = ``reference_ms / probe_ms`` (> 1: faster than the reference). A rate divided by it is the
    rate scaled to the reference host (a real-time factor x probe_ms / 12); a time multiplied
    by it, the time there (wall s x 12 / probe_ms). In :func:`rate_of` form."""
    if not probes:
        raise ValueError("host_factor needs at least one host_speed() probe")
    probe_ms = sum(p["python_ms"] for p in probes) / len(probes)
    return rate_of(f"speed vs a {reference_ms:g} ms host ({reference_ms:g} / probe_ms)",
                   reference_ms / probe_ms, "x", probe_ms=probe_ms, reference_ms=reference_ms)


def available_memory_bytes() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` in bytes (what can be allocated without swapping),
    None where the file does not exist."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024  # kB
    except OSError:
        return None
    return None


def best_rate(step: Callable[[], object], seconds: float, min_calls: int,
              repeats: int = 3) -> dict[str, Any]:
    """Call ``step`` once untimed (numba compiles or loads on first use), then in ``repeats``
    windows of ``seconds / repeats`` wall seconds (at least ``min_calls`` calls each). Returns
    ``calls_per_s`` (the best window: the least disturbed by other processes on a shared
    machine), ``windows`` (every window's calls per second), ``wall_s`` and ``cpu_s`` (this
    process's CPU seconds) over all windows, and ``calls``."""
    check_range("seconds", seconds, 0)
    check_range("min_calls", min_calls, 1, integer=True)
    check_range("repeats", repeats, 1, integer=True)
    step()
    rates, wall, calls = [], 0.0, 0
    cpu0 = time.process_time()
    for _ in range(repeats):
        n, t0 = 0, time.perf_counter()
        while n < min_calls or time.perf_counter() - t0 < seconds / repeats:
            step()
            n += 1
        dt = time.perf_counter() - t0
        rates.append(n / dt if dt > 0 else math.inf)
        wall, calls = wall + dt, calls + n
    return {"calls_per_s": max(rates), "windows": rates, "wall_s": wall,
            "cpu_s": time.process_time() - cpu0, "calls": calls}
