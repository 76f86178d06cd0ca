"""Throughput of the simulator: robot-ticks per wall second and whole-run wall times.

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

import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from agents.base import LoopView
from agents.loop import run_episodes, run_fused
from agents.registry import PAPER_ALGORITHMS, make_policy
from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.engine import SwarmEngine

PATHS = ("engine", "fused")
GRID_B = (1, 64, 1024)
GRID_N = (20, 200, 2000)
QUICK_GRID_B = (1, 64)
QUICK_GRID_N = (20, 200)

# Targets from the issues (same unit as the measurement's rate).
TARGET_STATIC_N20_B1024 = 2e7  # robot-ticks/s, trivial policy, N = 20, B = 1024, both cores
TARGET_EE_N20_B1024 = 1.5e7  # robot-ticks/s, bi-objective EE, N = 20, B = 1024
TARGET_PETTINGZOO = 2e5  # agent-steps/s, one env of 20 robots
TARGET_COST_RATIO_MAX = 3.0  # cost per robot-tick at N = 2000 over N = 20
TARGET_REPRODUCTION_S_MAX = 300.0  # whole paper reproduction, wall seconds

# Episodes of the paper reproduction (SPEC section 7), used when benchmarks.experiments is
# not importable: (cells, runs per cell); 51 weights 0, 0.02, .., 1; four algorithms each;
# the sigma sweep under both message models.
_REPRO_FALLBACK = {"sigma_sweep": (6 * 4 * 2, 20), "w_sweep_s1": (51 * 4, 20),
                   "w_sweep_s2": (51 * 4, 20), "genomes_s2": (4, 20), "sparse_s2": (51 * 4, 20),
                   "long_term": (3 * 51 * 4, 20), "long_term_noisy": (3 * 51 * 4, 20)}


def _result(name: str, what: str, *, path: str, B: int | None, N: int | None, rate: float,
            unit: str, wall_s: float, cpu_s: float, target: float | None = None,
            target_max: bool = False, **extra: Any) -> dict[str, Any]:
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


def measure_engine(n_envs: int, n_robots: int, *, path: str = "engine", algorithm: str = "static",
                   seconds: float = 1.5, min_ticks: int = 3, max_ticks: int | None = None,
                   threads: int | None = None, duration_s: float = 60.0,
                   scenario: str = "scenario1", w: float = 0.5) -> dict[str, Any]:
    """Robot-ticks per second of ``algorithm`` on B = ``n_envs`` swarms of N = ``n_robots``
    robots in a :meth:`WorldConfig.at_density` arena (density of 20 robots in 2 m x 2 m).

    ``path="engine"``: tick by tick, ``SwarmEngine.begin_tick`` / ``policy.act`` /
    ``end_tick`` from Python; ``path="fused"``: :func:`agents.loop.run_fused` (the whole
    episode in one compiled kernel). Runs at least ``min_ticks`` ticks and ``seconds`` wall
    seconds, at most ``max_ticks`` ticks (exactly ``min_ticks`` with ``seconds=0`` and
    ``max_ticks=min_ticks``), in episodes of at most ``duration_s`` simulated seconds; ``ticks``
    is counted by the engine itself. ``threads``: numba threads for this cell (None: as
    configured). Targets apply at B = 1024, N = 20 with every thread.
    """
    check_choice("path", path, PATHS)
    for name, v, lo in (("n_envs", n_envs, 1), ("n_robots", n_robots, 1), ("min_ticks", min_ticks, 1)):
        check_range(name, v, lo, integer=True)
    check_range("seconds", seconds, 0)
    if max_ticks is not None:
        check_range("max_ticks", max_ticks, min_ticks, integer=True)
    B, N = int(n_envs), int(n_robots)
    world = WorldConfig.at_density(N, duration_s=duration_s)
    cap = math.inf if max_ticks is None else int(max_ticks)
    runner = _engine_loop if path == "engine" else _fused_loop
    with numba_threads(threads) as used:
        first_call_s = _first_call(path, world, algorithm, scenario, w)
        ticks, episodes, wall, cpu, nbytes = runner(world, B, algorithm, scenario, w, seconds,
                                                    min_ticks, cap)
    robot_ticks = B * N * ticks
    rate = robot_ticks / wall if wall > 0 else math.inf
    target = None
    if (B, N) == (1024, 20) and threads is None:
        target = {"static": TARGET_STATIC_N20_B1024, "biobjective_ee": TARGET_EE_N20_B1024}.get(algorithm)
    tag = "" if threads is None else f"/threads{used}"
    what = f"{path} path, {algorithm} policy" + ("" if threads is None else f", {used} thread(s)")
    return _result(f"{path}/{algorithm}/B{B}/N{N}{tag}", what, path=path, B=B, N=N, rate=rate,
                   unit="robot-ticks/s", wall_s=wall, cpu_s=cpu, target=target, algorithm=algorithm,
                   threads=used, ticks=ticks, robot_ticks=robot_ticks, episodes=episodes,
                   arena_side_m=world.arena_side_m, inbox_capacity=world.resolved_inbox_capacity,
                   state_gb=nbytes / 2**30, first_call_s=first_call_s,
                   ns_per_robot_tick=1e9 / rate if rate > 0 else 0.0,
                   robot_ticks_per_cpu_s=robot_ticks / cpu if cpu > 0 else math.inf)


def _first_call(path: str, world: WorldConfig, algorithm: str, scenario: str, w: float) -> float:
    """Wall time of a 2-tick run of one environment on the same kernels (compilation or loading
    from numba's cache happens here)."""
    start = time.perf_counter()
    runner = _engine_loop if path == "engine" else _fused_loop
    runner(world.replace(duration_s=2 * world.dt_s), 1, algorithm, scenario, w, 0.0, 1, 1)
    return time.perf_counter() - start


def _engine_loop(world: WorldConfig, B: int, algorithm: str, scenario: str, w: float,
                 seconds: float, min_ticks: int, cap: float) -> tuple[int, int, float, float, int]:
    engine = SwarmEngine(world, scenario, w, B)
    policy = make_policy(algorithm)
    view = LoopView.from_engine(engine)
    seeds = list(range(B))
    engine.reset(seeds)  # untimed warm-up tick: the first touch of fresh pages is not throughput
    policy.reset(B, world.n_robots, seeds)
    engine.begin_tick()
    engine.end_tick(*policy.act(view))
    ticks = episodes = 0
    cpu0, t0 = time.process_time(), time.perf_counter()
    while ticks < cap and (ticks < min_ticks or time.perf_counter() - t0 < seconds):
        engine.reset(seeds)
        policy.reset(B, world.n_robots, seeds)
        episodes += 1
        while not engine.done and ticks + engine.tick < cap and (
                ticks + engine.tick < min_ticks or time.perf_counter() - t0 < seconds):
            engine.begin_tick()
            engine.end_tick(*policy.act(view))
        ticks += engine.tick
    return ticks, episodes, time.perf_counter() - t0, time.process_time() - cpu0, _state_bytes(engine)


def _state_bytes(engine: SwarmEngine) -> int:
    return sum(a.nbytes for a in vars(engine.state).values() if isinstance(a, np.ndarray))


def _fused_loop(world: WorldConfig, B: int, algorithm: str, scenario: str, w: float,
                seconds: float, min_ticks: int, cap: float) -> tuple[int, int, float, float, int]:
    # The fused kernel runs an episode to its end, so a run of k < n_ticks ticks starts, after a
    # reset, from ``mark_ticks_run(n_ticks - k)`` (the tick index only numbers the recorded
    # columns and drives sync clocks). One engine serves every run, its pages touched by an
    # untimed probe run whose rate sets k to fill ``seconds``.
    engine = SwarmEngine(world, scenario, w, B)
    policy = make_policy(algorithm)
    seeds = list(range(B))
    n = engine.n_ticks

    def run(k: int) -> tuple[int, float, float]:
        cpu0, t0 = time.process_time(), time.perf_counter()
        engine.reset(seeds)
        policy.reset(B, world.n_robots, seeds)
        engine.mark_ticks_run(n - k)
        run_fused(engine, policy)  # type: ignore[arg-type]
        return engine.tick - (n - k), time.perf_counter() - t0, time.process_time() - cpu0

    ran, dt, _ = run(int(min(2, n, cap)))
    ticks = episodes = 0
    wall = cpu = 0.0
    while ticks < cap and (ticks < min_ticks or wall < seconds):
        want = max(1, min_ticks - ticks, math.ceil(max(seconds - wall, 0.0) * ran / dt))
        ran, dt, dc = run(int(min(want, cap - ticks, n)))
        wall, cpu, ticks, episodes = wall + dt, cpu + dc, ticks + ran, episodes + 1
    return ticks, episodes, wall, cpu, _state_bytes(engine)


def measure_grid(batch_sizes: tuple[int, ...] = GRID_B, robot_counts: tuple[int, ...] = GRID_N, *,
                 paths: tuple[str, ...] = PATHS, seconds: float = 1.5,
                 progress: Callable[[str], None] | None = None) -> list[dict[str, Any]]:
    """:func:`measure_engine` with the static policy for every (path, B, N)."""
    out = []
    for path in paths:
        for B in batch_sizes:
            for N in robot_counts:
                if progress:
                    progress(f"{path} B={B} N={N}")
                out.append(measure_engine(B, N, path=path, algorithm="static", seconds=seconds))
    return out


def cost_ratios(grid: list[dict[str, Any]], small_n: int = 20,
                large_n: int = 2000) -> list[dict[str, Any]]:
    """Cost per robot-tick at ``large_n`` over ``small_n`` (rate ratio) for each (path, B)
    of ``grid`` that has both; <= 3 means no O(N^2) neighbour search."""
    by_key = {(r["path"], r["B"], r["N"]): r for r in grid}
    out = []
    for (path, B, N), small in sorted(by_key.items()):
        big = by_key.get((path, B, large_n))
        if N != small_n or big is None:
            continue
        out.append(_result(f"cost_ratio/{path}/B{B}", f"{path}: cost/robot-tick N={large_n} / N={small_n}",
                           path=path, B=B, N=large_n, rate=small["rate"] / big["rate"], unit="x",
                           wall_s=small["wall_s"] + big["wall_s"], cpu_s=small["cpu_s"] + big["cpu_s"],
                           target=TARGET_COST_RATIO_MAX, target_max=True))
    return out


def measure_policy_cost(n_envs: int = 1024, n_robots: int = 20, *, algorithm: str = "biobjective_ee",
                        seconds: float = 1.5, paths: tuple[str, ...] = PATHS) -> list[dict[str, Any]]:
    """``algorithm`` and the static policy on each path; adds, to the algorithm's row,
    ``policy_fraction`` = 1 - rate(algorithm) / rate(static): the share of the time per
    robot-tick that the policy adds."""
    out = []
    for path in paths:
        base = measure_engine(n_envs, n_robots, path=path, algorithm="static", seconds=seconds)
        ee = measure_engine(n_envs, n_robots, path=path, algorithm=algorithm, seconds=seconds)
        ee["policy_fraction"] = 1.0 - ee["rate"] / base["rate"]
        ee["static_rate"] = base["rate"]
        out += [base, ee]
    return out


def measure_pettingzoo(n_robots: int = 20, *, actions: str = "static", seconds: float = 1.0,
                       min_steps: int = 10) -> dict[str, Any]:
    """Agent-steps per second (robots x ``step()`` calls per wall second) of one
    ``swarm_task_allocation_v0.parallel_env``. ``actions="static"`` sends back each robot's
    own (x, y, rho) from its observation; ``"random"`` draws x ~ U(0, 1), y = +-1, rho = 0.
    Returns ``available: False`` (rate 0) when the env module cannot be imported."""
    check_choice("actions", actions, ("static", "random"))
    check_range("n_robots", n_robots, 1, integer=True)
    check_range("seconds", seconds, 0)
    name, what = f"pettingzoo/{actions}/N{n_robots}", f"PettingZoo parallel_env, {actions} actions"
    try:
        from swarm_ta_env import swarm_task_allocation_v0 as zoo
    except ImportError as exc:
        return _result(name, what, path="pettingzoo", B=1, N=n_robots, rate=0.0,
                       unit="agent-steps/s", wall_s=0.0, cpu_s=0.0, target=None,
                       available=False, reason=f"{type(exc).__name__}: {exc}")
    env = zoo.parallel_env(n_robots=n_robots, dtype=np.float64, action_mode="raw")  # [x, y, rho] as sent
    agents = list(env.possible_agents)
    rng = np.random.default_rng(0)

    def act(obs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        if actions == "static":  # each robot's own x, y, rho back: nothing changes
            return {a: o[[0, 2, 3]] for a, o in obs.items()}
        A = np.zeros((n_robots, 3))
        A[:, 0], A[:, 1] = rng.random(n_robots), np.where(rng.random(n_robots) < 0.5, -1.0, 1.0)
        return dict(zip(agents, A, strict=True))

    t_first = time.perf_counter()
    obs, _ = env.reset(seed=0)
    obs = env.step(act(obs))[0]
    first_call_s = time.perf_counter() - t_first
    steps = episodes = 0
    cpu0, t0 = time.process_time(), time.perf_counter()
    while steps < min_steps or time.perf_counter() - t0 < seconds:
        if not env.agents:
            obs, _ = env.reset(seed=episodes + 1)
            episodes += 1
        obs = env.step(act(obs))[0]
        steps += 1
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    rate = n_robots * steps / wall
    return _result(name, what, path="pettingzoo", B=1, N=n_robots, rate=rate, unit="agent-steps/s",
                   wall_s=wall, cpu_s=cpu, target=TARGET_PETTINGZOO if n_robots == 20 else None,
                   available=True, steps=steps, agent_steps=n_robots * steps,
                   first_call_s=first_call_s)


def reproduction_episodes() -> tuple[int, str]:
    """Episodes of the whole paper reproduction and where the count came from."""
    try:
        from benchmarks.experiments.definitions import builtin_definitions

        return sum(d.n_runs for d in builtin_definitions()), "benchmarks.experiments definitions"
    except (ImportError, ValueError, OSError):  # optional here; fall back to SPEC section 7
        return sum(c * r for c, r in _REPRO_FALLBACK.values()), "SPEC section 7 (built in)"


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
    with numba_threads(threads):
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
            rows.append(_result(f"experiment/{alg}{tag}", f"Table-1 cell, {alg}{how}", path="auto",
                                B=n_seeds, N=world.n_robots, rate=n_seeds / wall, unit="episodes/s",
                                wall_s=wall, cpu_s=statistics.median(cpus), algorithm=alg,
                                duration_s=duration_s))
    cell_wall, n_alg = sum(r["wall_s"] for r in rows), len(rows)
    rows.append(_result(f"experiment/table1_cell{tag}", f"one Table-1 cell: {n_alg} algorithms x "
                        f"{n_seeds} seeds x {duration_s:g} s{how}", path="auto", B=n_seeds,
                        N=world.n_robots, rate=n_alg * n_seeds / cell_wall, unit="episodes/s",
                        wall_s=cell_wall, cpu_s=sum(r["cpu_s"] for r in rows)))
    episodes, source = reproduction_episodes()
    workers = 1 if threads is None else max(1, (os.cpu_count() or 1) // int(threads))
    per_episode_s = statistics.fmean(r["wall_s"] / n_seeds for r in rows[:n_alg]) * 60.0 / duration_s
    estimate = episodes * per_episode_s / workers
    how = f", {workers} workers x {threads} thread(s)" if threads else ""
    rows.append(_result(f"reproduction_estimate{tag}", f"full reproduction, {episodes} episodes x "
                        f"60 s (estimate{how})", path="auto",
                        B=n_seeds, N=world.n_robots, rate=estimate, unit="s", wall_s=estimate,
                        cpu_s=math.nan, target=TARGET_REPRODUCTION_S_MAX, target_max=True,
                        episodes=episodes, episodes_source=source, workers=workers,
                        episodes_per_s=workers / per_episode_s))
    return rows


def _compile_probe() -> None:
    """Child-process side of :func:`measure_compile`: print the first-call times as JSON."""
    import json

    t0 = time.perf_counter()
    out = {f"{p}/{a}": _first_call(p, WorldConfig(), a, "scenario1", 0.5)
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
        code = "from benchmarks.throughput import _compile_probe; _compile_probe()"
        before = os.times()
        proc = subprocess.run([sys.executable, "-c", code], env={**os.environ, "NUMBA_CACHE_DIR": cache},
                              capture_output=True, text=True, timeout=timeout_s, check=False)
        after = os.times()
    if proc.returncode != 0:
        raise RuntimeError(f"compile probe failed: {proc.stderr.strip()[-500:]}")
    times = json.loads(proc.stdout.strip().splitlines()[-1])
    cpu = after.children_user + after.children_system - before.children_user - before.children_system
    return _result("compile/cold", "numba compilation, empty cache (both paths, 2 policies)",
                   path="all", B=None, N=None, rate=times["total"], unit="s", wall_s=times["total"],
                   cpu_s=cpu, parts_s=times)


def run_all(*, quick: bool = False, seconds: float | None = None, compile_cold: bool | None = None,
            progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Every measurement of ``swarm-ta bench``: ``{"machine", "settings", "measurements"}``.

    Full: the static grid B in {1, 64, 1024} x N in {20, 200, 2000} on both paths, cost ratios,
    the fused B = 1024, N = 20 cell on one thread (parallel efficiency), bi-objective EE at
    B = 1024, N = 20, PettingZoo, a Table-1 cell and the reproduction estimate (in process,
    and one numba thread per worker process), cold compilation (``compile_cold``; default:
    not with ``quick``). ``quick``: B in {1, 64} x N in {20, 200}, EE at B = 64, 0.1 s cells,
    a 5-seed x 10 s cell (a few seconds). ``seconds``: minimum wall time per cell (default
    1.5 s, quick 0.1 s)."""
    secs = (0.1 if quick else 1.5) if seconds is None else seconds
    check_range("seconds", secs, 0, 600)
    compile_cold = (not quick) if compile_cold is None else compile_cold
    note = progress or (lambda _m: None)
    load_before = machine_info()["load_avg_1_5_15"]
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
    note("Table-1 cell")
    if quick:
        measurements += measure_experiment(5, 10.0, repeats=1)
    else:
        measurements += measure_experiment(20, 60.0, repeats=3)
        measurements += measure_experiment(20, 60.0, repeats=3, threads=1)
    if compile_cold:
        note("cold compilation")
        measurements.append(measure_compile())
    import resource

    peak_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB on Linux
    machine = {**machine_info(), "load_avg_before": load_before, "peak_rss_gb": round(peak_gb, 2)}
    return {"machine": machine, "measurements": measurements,
            "settings": {"quick": quick, "seconds_per_cell": secs, "compile_cold": compile_cold}}
