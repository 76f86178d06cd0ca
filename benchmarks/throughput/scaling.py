"""Large swarms: cost per robot-tick against N, memory per robot, real-time factor, N = 1e6.

Every world keeps the paper's density (:func:`swarm_ta_env.config.density_side_m`, 5 robots per
m^2), so a robot has about the same number of neighbours at every N and the cost per
robot-tick should not grow with N (uniform neighbour grid). Rows are those of
:func:`benchmarks.throughput.result_row`:

- ``scaling/B{B}/N{N}``: :func:`~benchmarks.throughput.paths.measure_engine` on the fused path
  (static policy), with ``ns_per_robot_tick`` and ``cost_vs_n20`` (cost per robot-tick over
  that of the smallest N at the same B);
- ``memory/N{N}``: bytes per robot of the engine's arrays (``EngineState``, from ``nbytes``),
  split into what grows with N and the fixed part (the neighbour grid's cells);
- ``real_time/{algorithm}/N{N}``: one swarm, rate in simulated seconds per wall second
  (``x real time``; target 2 for 100,000 robots, issue 12);
- ``real_time_ceiling/{algorithm}/N{N}``: the most that row could read on this host if no
  robot ever waited on memory and the threads shared the work perfectly: the cost per
  robot-tick of a swarm small enough to stay in cache (:data:`CEILING_N` robots, one thread)
  spread over every thread (:func:`measure_real_time_ceiling`), so a row short of its target
  says whether the host's cores or the engine are short;
- ``N = 1,000,000``: the same, at one million robots (run by
  :mod:`~benchmarks.throughput.efficiency`, which judges these swarms against the ceiling).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from benchmarks.throughput.harness import host_speed, result_row
from benchmarks.throughput.paths import measure_engine
from benchmarks.throughput.targets import TARGET_REAL_TIME_100K
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.sim.engine import splits_over_threads

SCALING_N = (20, 200, 2000, 20_000, 100_000)
QUICK_SCALING_N = (20, 200, 2000)
SCALING_B = (1, 1024)
REAL_TIME_N = 100_000
MILLION = 1_000_000
CEILING_N = 2000  # robots of the in-cache swarm of the ceiling: ~2.5 MB of state, < any L3 here
MEMORY_BUDGET_BYTES = 4 * 2**30  # largest B x N state a scaling cell may allocate


def state_bytes(n_envs: int, n_robots: int, **world: Any) -> dict[str, int]:
    """Bytes of every array of the engine's state for B = ``n_envs`` swarms of N robots at the
    paper's density (allocated, then measured with ``nbytes``; no tick is run)."""
    from swarm_ta_env.sim.engine import SwarmEngine

    engine = SwarmEngine(WorldConfig.at_density(int(n_robots), **world), "scenario1", 0.5, int(n_envs))
    return {k: int(a.nbytes) for k, a in engine.state._asdict().items() if isinstance(a, np.ndarray)}


def measure_memory(n_robots: int = REAL_TIME_N) -> dict[str, Any]:
    """Bytes per robot of one swarm's state at N (and at 2N, to split the part that grows with
    N, ``per_robot_bytes``, from the fixed part, ``fixed_bytes``)."""
    check_range("n_robots", n_robots, 2, integer=True)
    one, two = sum(state_bytes(1, n_robots).values()), sum(state_bytes(1, 2 * n_robots).values())
    per_robot = (two - one) / n_robots
    parts = state_bytes(1, n_robots)
    return result_row(f"memory/N{n_robots}", "engine state bytes per robot (one swarm)",
                      path="memory", B=1, N=n_robots, rate=one / n_robots, unit="bytes/robot",
                      wall_s=0.0, cpu_s=0.0, per_robot_bytes=per_robot,
                      fixed_bytes=one - per_robot * n_robots,
                      inbox_capacity=WorldConfig.at_density(n_robots).resolved_inbox_capacity,
                      largest_arrays={k: v for k, v in sorted(parts.items(), key=lambda kv: -kv[1])[:4]})


def fits(n_envs: int, n_robots: int, bytes_per_robot: float,
         budget: int = MEMORY_BUDGET_BYTES) -> bool:
    """Whether B x N robots' state stays within ``budget`` bytes."""
    return n_envs * n_robots * bytes_per_robot <= budget


def measure_cost_vs_n(robot_counts: tuple[int, ...] = SCALING_N, batch_sizes: tuple[int, ...] = SCALING_B,
                      *, seconds: float = 1.5, progress: Callable[[str], None] | None = None,
                      budget: int = MEMORY_BUDGET_BYTES) -> list[dict[str, Any]]:
    """Fused-path static-policy cost per robot-tick for every (B, N) whose state fits ``budget``
    (cells that do not fit are skipped); each row gets ``cost_vs_n20``, its ns per robot-tick
    over that of the smallest N measured at the same B."""
    per_robot = measure_memory(max(2, min(robot_counts)) * 10)["rate"] * 1.2  # small-N slack
    out = []
    for B in batch_sizes:
        base = None
        for N in robot_counts:
            if not fits(B, N, per_robot, budget):
                continue
            if progress:
                progress(f"scaling B={B} N={N}")
            row = measure_engine(B, N, path="fused", algorithm="static", seconds=seconds,
                                 min_ticks=3, duration_s=60.0)
            row["name"] = f"scaling/B{B}/N{N}"
            row["what"] = f"large swarms: cost per robot-tick vs N, B = {B} (fused, static)"
            base = row["ns_per_robot_tick"] if base is None else base
            row["cost_vs_n20"] = row["ns_per_robot_tick"] / base
            out.append(row)
    return out


def _one_swarm_probed(n_robots: int, algorithm: str, **kw: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """:func:`measure_engine` of one swarm on the fused path (``kw``: its options), and the
    host's speed just before and after it (``{"host_before", "host_after"}``)."""
    before = host_speed()
    row = measure_engine(1, n_robots, path="fused", algorithm=algorithm, **kw)
    return row, {"host_before": before, "host_after": host_speed()}


def measure_real_time(n_robots: int = REAL_TIME_N, algorithm: str = "biobjective_ee", *,
                      seconds: float = 3.0, min_ticks: int = 5, threads: int | None = None) -> dict[str, Any]:
    """One swarm of N robots on the fused path: simulated seconds per wall second (``rate``,
    unit ``x real time``), plus its robot-ticks/s and ns per robot-tick, and the host's speed
    just before and after (``host_before``, ``host_after``: :func:`host_speed`), which this
    memory-bound row depends on most. ``threads``: numba threads (None: as configured);
    ``swarm_threads``: those the swarm's tick is split over (1 below the engine's
    ``intra_env_min_robots``: :func:`swarm_ta_env.sim.engine.splits_over_threads`)."""
    row, probes = _one_swarm_probed(n_robots, algorithm, seconds=seconds, min_ticks=min_ticks,
                                    threads=threads)
    dt = WorldConfig().dt_s
    factor = row["ticks"] * dt / row["wall_s"] if row["wall_s"] > 0 else math.inf
    target = TARGET_REAL_TIME_100K if n_robots == REAL_TIME_N else None
    return result_row(f"real_time/{algorithm}/N{n_robots}",
                      f"one swarm of {n_robots:,} robots, {algorithm}: simulated s per wall s",
                      path="fused", B=1, N=n_robots, rate=factor, unit="x real time",
                      wall_s=row["wall_s"], cpu_s=row["cpu_s"], target=target, algorithm=algorithm,
                      ticks=row["ticks"],
                      robot_ticks_per_s=row["rate"], ns_per_robot_tick=row["ns_per_robot_tick"],
                      state_gb=row["state_gb"], first_call_s=row["first_call_s"], threads=row["threads"],
                      swarm_threads=row["threads"] if splits_over_threads(1, n_robots, row["threads"]) else 1,
                      **probes)


def measure_in_cache(algorithm: str = "biobjective_ee", *, small_n: int = CEILING_N,
                     seconds: float = 3.0, min_ticks: int = 5) -> dict[str, Any]:
    """The fused path's cost per robot-tick of one swarm small enough to stay in cache
    (``small_n`` robots) on ONE thread: :func:`measure_engine`'s row, with the host's speed just
    before and after (``host_before``, ``host_after``). The in-cache cost a large swarm would
    have if no robot ever waited on memory."""
    check_range("small_n", small_n, 1, integer=True)
    row, probes = _one_swarm_probed(small_n, algorithm, seconds=seconds, min_ticks=min_ticks, threads=1)
    return {**row, "N": small_n, "algorithm": algorithm, **probes}


def ceiling_row(in_cache: dict[str, Any], n_robots: int, threads: int) -> dict[str, Any]:
    """The real-time factor one swarm of N = ``n_robots`` robots would reach with the in-cache
    cost per robot-tick of ``in_cache`` (:func:`measure_in_cache`) shared perfectly over
    ``threads`` threads: dt / (ns per robot-tick x N / threads) (``rate``, unit ``x real
    time``; ``ns_per_robot_tick`` is the one-thread in-cache cost)."""
    check_range("n_robots", n_robots, 1, integer=True)
    check_range("threads", threads, 1, integer=True)
    tick_s = in_cache["ns_per_robot_tick"] * 1e-9 * n_robots / threads
    factor = WorldConfig().dt_s / tick_s if tick_s > 0 else math.inf
    small_n, algorithm = in_cache["N"], in_cache["algorithm"]
    return result_row(f"real_time_ceiling/{algorithm}/N{n_robots}",
                      f"one swarm of {n_robots:,} robots, {algorithm}: host ceiling "
                      f"({small_n:,} in cache, 1 thread, x {threads})",
                      path="fused", B=1, N=n_robots, rate=factor, unit="x real time",
                      wall_s=in_cache["wall_s"], cpu_s=in_cache["cpu_s"], small_n=small_n, threads=threads,
                      ns_per_robot_tick=in_cache["ns_per_robot_tick"],
                      host_before=in_cache["host_before"], host_after=in_cache["host_after"])


def measure_real_time_ceiling(n_robots: int = REAL_TIME_N, algorithm: str = "biobjective_ee", *,
                              small_n: int = CEILING_N, seconds: float = 3.0,
                              min_ticks: int = 5) -> dict[str, Any]:
    """The real-time factor one swarm of N = ``n_robots`` robots would reach on this host with
    no cache miss and perfect sharing over the T numba threads (:func:`ceiling_row` of
    :func:`measure_in_cache`). An upper bound: a larger swarm's robots wait on memory, and
    threads never split a tick's serial parts. Like :func:`measure_real_time`, it carries the
    host's speed just before and after (``host_before``, ``host_after``): a slow spell lowers
    the ceiling as much as the row."""
    import numba

    check_range("n_robots", n_robots, 1, integer=True)
    in_cache = measure_in_cache(algorithm, small_n=small_n, seconds=seconds, min_ticks=min_ticks)
    return ceiling_row(in_cache, n_robots, numba.get_num_threads())


def run_scaling(*, quick: bool = False, seconds: float | None = None,
                progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """The scaling rows of ``swarm-ta bench``. Full: cost per robot-tick at B in {1, 1024} x
    N in {20, ..., 100,000} (what fits in 4 GiB), memory per robot at N = 100,000, one swarm
    of 100,000 robots against real time with the static policy and its ceiling on this host
    (:func:`measure_real_time_ceiling`). ``quick``: N up to 2,000, memory and real time at
    N = 2,000. Bi-objective EE's large swarms, N = 1,000,000 included, are
    :func:`benchmarks.throughput.efficiency.run_efficiency`'s."""
    secs = (0.1 if quick else 1.5) if seconds is None else seconds
    note = progress or (lambda _m: None)
    rows = measure_cost_vs_n(QUICK_SCALING_N if quick else SCALING_N, (1, 64) if quick else SCALING_B,
                             seconds=secs, progress=note)
    big = QUICK_SCALING_N[-1] if quick else REAL_TIME_N
    note(f"memory N={big}")
    rows.append(measure_memory(big))
    note(f"real time static N={big}")
    rows.append(measure_real_time(big, "static", seconds=2 * secs))
    if not quick:
        rows.append(measure_real_time_ceiling(big, "static", seconds=secs))
    return rows
