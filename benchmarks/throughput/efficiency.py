"""Large swarms judged by ratios measured in the same run (issue 24): efficiency against the
host's in-cache ceiling, and real time scaled to a reference host.

- ``in_cache/{algorithm}/N2000``: one swarm of :data:`~benchmarks.throughput.scaling.CEILING_N`
  robots (its state stays in cache) on ONE thread (:func:`~benchmarks.throughput.scaling.measure_in_cache`),
  measured before the first large swarm and again after each one
  (``in_cache/{algorithm}/N2000/after_N{N}``): each large swarm is judged against the mean
  cost of the two ceilings timed just before and just after it (:func:`bracket_ceiling`),
  since these hosts drift by up to 1.4x within minutes;
- ``real_time/biobjective_ee/N{N}`` for N in :data:`~benchmarks.throughput.targets.EFFICIENCY_N`:
  one swarm of N robots, bi-objective EE, on :data:`~benchmarks.throughput.targets.EFFICIENCY_THREADS`
  threads (:func:`~benchmarks.throughput.scaling.measure_real_time`);
- ``efficiency/biobjective_ee/N{N}`` (:func:`efficiency_row`): in-cache ceiling cost / measured
  cost per robot-tick, the ceiling being the one-thread in-cache cost divided by the threads,
  i.e. the measured robot-ticks/s over threads x the in-cache robot-ticks/s (1.0: the large
  swarm runs as if it were in cache and the threads shared it perfectly);
- ``real_time_ceiling/biobjective_ee/N100000`` (:func:`~benchmarks.throughput.scaling.ceiling_row`);
- ``real_time_scaled/biobjective_ee/N{N}`` (:func:`real_time_scaled_row`): the real-time factor
  x probe_ms / 12, what it would read on a host whose python-loop probe takes 12 ms.

N = 1,000,000 runs only in the full bench, and only when its state fits in free memory (else a
row that says ``unavailable (needs X GB, have Y GB)``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from benchmarks.throughput.harness import (
    available_memory_bytes,
    host_factor,
    rate_of,
    ratio_row,
    unavailable_row,
)
from benchmarks.throughput.scaling import (
    CEILING_N,
    MEMORY_BUDGET_BYTES,
    REAL_TIME_N,
    ceiling_row,
    measure_in_cache,
    measure_memory,
    measure_real_time,
)
from benchmarks.throughput.targets import EFFICIENCY_N, EFFICIENCY_THREADS, QUICK_EFFICIENCY_N

ALGORITHM = "biobjective_ee"
MEMORY_HEADROOM = 2.0  # bytes needed per byte of engine state (policy arrays, scratch, the process)
# ticks per timed run of a large swarm at least: a user runs whole episodes, and a run of fewer
# than SPACE_ORDER_MIN_RUN_TICKS ticks (16) stays in index order (entering and leaving the space
# order costs about one tick at N = 1,000,000)
EFFICIENCY_MIN_TICKS = 20


def bracket_ceiling(before: dict[str, Any], after: dict[str, Any]) -> dict[str, Any]:
    """The in-cache ceiling a large swarm timed between two :func:`measure_in_cache` rows
    ``before`` and ``after`` is judged against: their mean cost per robot-tick (ns, one
    thread), i.e. the rate 1e9 / that cost, with both costs (``bracket_ns``) and
    ``drift`` = the larger cost over the smaller (1.0: the host held still; above
    :data:`~benchmarks.throughput.harness.HOST_CHANGE_WARN` the row's ratio is not to be
    trusted, and its notes say so)."""
    a, b = float(before["ns_per_robot_tick"]), float(after["ns_per_robot_tick"])
    ns = (a + b) / 2
    return {**before, "ns_per_robot_tick": ns, "rate": 1e9 / ns if ns > 0 else math.inf,
            "robot_ticks_per_s": 1e9 / ns if ns > 0 else math.inf,
            "wall_s": before["wall_s"] + after["wall_s"], "cpu_s": before["cpu_s"] + after["cpu_s"],
            "bracket_ns": [a, b], "drift": max(a, b) / min(a, b) if min(a, b) > 0 else math.inf}


def robot_ticks_per_s(row: dict[str, Any]) -> float:
    """Robot-ticks per wall second of a :func:`measure_engine` or :func:`measure_real_time` row."""
    return float(row["robot_ticks_per_s"] if "robot_ticks_per_s" in row else row["rate"])


def efficiency_row(measured: dict[str, Any], in_cache: dict[str, Any]) -> dict[str, Any]:
    """In-cache ceiling cost / measured cost per robot-tick of one large swarm: ``measured``
    (a :func:`measure_real_time` row of N robots whose tick is split over T =
    ``measured["swarm_threads"]`` threads: 1 for a swarm the engine runs on one thread, whatever
    numba's thread count) against ``in_cache`` (a one-thread :func:`measure_in_cache` row). As
    rates: measured robot-ticks/s over T x in-cache robot-ticks/s (unit ``ratio``)."""
    threads = int(measured.get("swarm_threads", measured["threads"]))
    on = f"{threads} thread" + ("s" if threads > 1 else "")
    n, small = measured["N"], in_cache["N"]
    ceiling = threads * robot_ticks_per_s(in_cache)
    return ratio_row(
        f"efficiency/{measured.get('algorithm', ALGORITHM)}/N{n}",
        f"efficiency: in-cache ceiling / measured cost, {n:,} robots, {on}",
        rate_of(f"one swarm of {n:,} robots, {on}", robot_ticks_per_s(measured), "robot-ticks/s",
                ns_per_robot_tick=measured["ns_per_robot_tick"]),
        rate_of(f"in-cache ceiling: {threads} x one thread at N = {small:,}", ceiling, "robot-ticks/s",
                ns_per_robot_tick=in_cache["ns_per_robot_tick"] / threads),
        path="fused", B=1, N=n, wall_s=measured["wall_s"] + in_cache["wall_s"],
        cpu_s=measured["cpu_s"] + in_cache["cpu_s"], threads=threads)


def real_time_scaled_row(real_time: dict[str, Any]) -> dict[str, Any]:
    """A :func:`measure_real_time` row's real-time factor scaled to a 12 ms host: factor x
    probe_ms / 12, probe_ms the mean python-loop time of the host probes taken just before and
    after the row (``host_before``, ``host_after``). As a ratio: the factor over the host's
    speed relative to the 12 ms host (:func:`~benchmarks.throughput.harness.host_factor`)."""
    n, alg = real_time["N"], real_time.get("algorithm", ALGORITHM)
    return ratio_row(
        f"real_time_scaled/{alg}/N{n}",
        f"one swarm of {n:,} robots, {alg}: real time scaled to a 12 ms host",
        rate_of(f"real-time factor, {n:,} robots", real_time["rate"], "x real time"),
        host_factor([real_time["host_before"], real_time["host_after"]]),
        path="fused", B=1, N=n, wall_s=real_time["wall_s"], cpu_s=real_time["cpu_s"],
        threads=real_time.get("threads"))


def memory_needed(n_robots: int, per_robot_bytes: float) -> float:
    """Bytes a one-swarm run of ``n_robots`` robots is expected to need: the engine state at
    ``per_robot_bytes`` each, times :data:`MEMORY_HEADROOM`."""
    return MEMORY_HEADROOM * per_robot_bytes * n_robots


def memory_short_row(n_robots: int, needed: float, have: float | None, budget: float) -> dict[str, Any]:
    """The row that stands for an efficiency row not measured for lack of memory."""
    if have is not None and have < needed:
        why = f"needs {needed / 2**30:.1f} GB, have {have / 2**30:.1f}"
    else:
        why = f"needs {needed / 2**30:.1f} GB, budget {budget / 2**30:.1f}"
    return unavailable_row(f"efficiency/{ALGORITHM}/N{n_robots}",
                           f"efficiency: in-cache ceiling / measured cost, {n_robots:,} robots", why,
                           path="fused", unit="ratio", B=1, N=n_robots, needed_bytes=needed,
                           available_bytes=have)


def run_efficiency(*, quick: bool = False, seconds: float | None = None,
                   progress: Callable[[str], None] | None = None,
                   budget: int = MEMORY_BUDGET_BYTES) -> list[dict[str, Any]]:
    """The rows listed in the module docstring. ``quick``: N in
    :data:`~benchmarks.throughput.targets.QUICK_EFFICIENCY_N`, no ceiling row. ``seconds``:
    minimum wall time per row (default 1.5 s, quick 0.1 s; the 100,000-robot row runs twice
    as long). A size whose expected memory (:func:`memory_needed`) exceeds the free memory or
    ``budget`` is replaced by :func:`memory_short_row`."""
    secs = (0.1 if quick else 1.5) if seconds is None else seconds
    note = progress or (lambda _m: None)
    note(f"in cache N={CEILING_N}")
    what = f"one swarm of {CEILING_N:,} robots in cache, {ALGORITHM}, 1 thread"
    before = measure_in_cache(ALGORITHM, seconds=secs)
    rows = [{**before, "name": f"in_cache/{ALGORITHM}/N{CEILING_N}", "what": what}]
    per_robot = measure_memory(CEILING_N)["per_robot_bytes"]
    for n in QUICK_EFFICIENCY_N if quick else EFFICIENCY_N:
        needed, have = memory_needed(n, per_robot), available_memory_bytes()
        if needed > budget or (have is not None and needed > have):
            rows.append(memory_short_row(n, needed, have, budget))
            continue
        note(f"efficiency N={n}")
        real = measure_real_time(n, ALGORITHM, seconds=2 * secs if n == REAL_TIME_N else secs,
                                 min_ticks=EFFICIENCY_MIN_TICKS, threads=EFFICIENCY_THREADS)
        after = measure_in_cache(ALGORITHM, seconds=secs)
        ceiling = bracket_ceiling(before, after)
        rows += [real, {**after, "name": f"in_cache/{ALGORITHM}/N{CEILING_N}/after_N{n}",
                        "what": f"{what}, after the {n:,}-robot row"},
                 {**efficiency_row(real, ceiling), "ceiling_bracket_ns": ceiling["bracket_ns"]}]
        if n == REAL_TIME_N or (quick and n == QUICK_EFFICIENCY_N[-1]):
            rows.append(real_time_scaled_row(real))
        if n == REAL_TIME_N:
            rows.append(ceiling_row(ceiling, n, int(real["threads"])))
        before = after
    return rows
