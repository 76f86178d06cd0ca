"""Run the cells of one or more experiments: in-process, on local worker processes, or on a
Dask cluster; store each finished task at once (resumable, see :mod:`.store`).

A *task* is a few cells (``cells_per_task``, by default about 200 runs) run by one call of
:func:`run_task` wherever it is placed; every cell is one :func:`agents.loop.run_episodes`
call over the definition's seeds. Each run's random streams come from its seed alone, so the
table does not depend on the worker count, the task size or the placement.

- ``workers=1`` (no scheduler): in this process; numba's parallel loops use every core.
- ``workers=J > 1``: a ``ProcessPoolExecutor`` with the "spawn" context; each worker process
  runs one numba thread (J processes share the cores without oversubscription) and loads
  the compiled kernels from numba's on-disk cache.
- ``scheduler=ADDRESS``: ``dask.distributed.Client(ADDRESS)``; tasks are submitted to the
  existing cluster (e.g. dask-jobqueue on SLURM/PBS) and run with one numba thread each.
Only this (parent) process writes the results folder.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.definitions import Cell, ExperimentDefinition, from_dict
from benchmarks.experiments.store import ResultsStore, canonical

TARGET_RUNS_PER_TASK = 200
_NUMBA_LOCK = threading.Lock()  # numba's default threading layer is not re-entrant across threads


@dataclass(frozen=True)
class Job:
    """One experiment to run into one results folder."""

    definition: ExperimentDefinition
    out: str


@dataclass
class RunSummary:
    """What a session did: cells and runs executed now, cells already stored, wall time (s),
    and the summed time of its tasks where they ran (s; / wall = effective parallelism)."""

    cells_run: int
    runs: int
    cells_skipped: int
    wall_s: float
    task_s: float = 0.0

    @property
    def runs_per_s(self) -> float:
        """Episodes per wall-clock second in this session."""
        return self.runs / self.wall_s if self.wall_s > 0 else math.nan


# ----------------------------------------------------------------------------- worker side
def run_cell(definition: ExperimentDefinition,
             cell: Cell) -> tuple[pd.DataFrame, dict[str, np.ndarray] | None]:
    """Run one cell over all seeds: (rows, genome arrays or None)."""
    from agents.loop import run_episodes
    from benchmarks.experiments.measures import arm_scenario, derived_measures
    from swarm_ta_env.pareto import optimality_gap
    from swarm_ta_env.scenarios import make_scenario

    world = definition.world_config(cell)
    scen = make_scenario(cell.scenario, None if isinstance(cell.noise_std, str) else cell.noise_std)
    scen = arm_scenario(scen, definition.arm_table(cell.arm), cell.arm)
    keep, derived = definition.genome_runs, definition.derived
    res = run_episodes(cell.algorithm, scen, cell.w, definition.seed_list, world,
                       policy_kwargs=definition.policy_kwargs(cell), optimality_gap=False,
                       record_series=keep > 0 or "convergence" in derived,
                       record_genomes=keep > 0 or "groups" in derived,
                       final_genomes=definition.two_groups)
    metrics = {**res.metrics, **derived_measures(derived, res, world.dt_s, scen.f)}
    if definition.two_groups:
        from swarm_ta_env.sim.metrics import two_groups

        metrics["two_groups"] = two_groups(res.final_genomes).astype(np.float64)
    # against the cell's own landscape (an arm may replace it); best_total is memoised
    metrics["optimality_gap"] = optimality_gap(scen, cell.w, metrics["peak_total"], world.n_robots)
    config = dict(res.config)
    policy_name = config.pop("algorithm", cell.algorithm)
    n = len(res.seeds)
    rows: dict[str, Any] = {
        "experiment": [definition.id] * n, "definition_hash": [definition.hash()] * n,
        "cell_index": np.full(n, cell.index, dtype=np.int64), "cell_id": [cell.cell_id] * n,
        "seed": np.asarray(res.seeds, dtype=np.int64),
        **{k: np.asarray(v, dtype=np.float64) for k, v in metrics.items()},
        **{k: [v] * n for k, v in config.items()},
        "algorithm": [cell.algorithm] * n, "policy_name": [policy_name] * n,
        "sigma_exp_setting": [str(cell.sigma_exp)] * n, "noise_std_setting": [str(cell.noise_std)] * n,
        **({"arm": [cell.arm] * n} if cell.arm else {}),
    }
    genomes = None
    if keep > 0:
        genomes = {"genomes": res.genomes[:keep].astype(np.float32),
                   "genome_seeds": np.asarray(res.seeds[:keep], dtype=np.int64),
                   "times_s": np.asarray(res.times_s, dtype=np.float64),
                   "xbar": res.series[:, 3].astype(np.float32),
                   "seeds": np.asarray(res.seeds, dtype=np.int64)}
    return pd.DataFrame(rows), genomes


def run_task(payload: dict[str, Any]) -> dict[str, Any]:
    """Worker entry point (picklable, top-level): run the cells ``payload["cells"]`` of
    ``payload["definition"]`` (a to_dict); returns rows, genomes by cell and the time (s)."""
    start = time.perf_counter()
    definition = from_dict(payload["definition"])
    cells = definition.cells()
    threads = payload.get("numba_threads")
    frames, genomes = [], {}
    with _NUMBA_LOCK:
        if threads:
            import numba

            numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
        for i in payload["cells"]:
            rows, gen = run_cell(definition, cells[i])
            frames.append(rows)
            if gen is not None:
                genomes[i] = gen
    return {"job": payload["job"], "cells": list(payload["cells"]),
            "rows": pd.concat(frames, ignore_index=True), "genomes": genomes,
            "elapsed_s": time.perf_counter() - start}


def _init_worker(threads: int) -> None:
    """Pool worker set-up: one numba thread, and exit if the parent process dies (a killed
    sweep must not leave workers behind)."""
    import numba

    numba.set_num_threads(threads)
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


# ----------------------------------------------------------------------------- planning
def plan_tasks(definition: ExperimentDefinition, remaining: Sequence[int], workers: int,
               cells_per_task: int | None = None) -> list[list[int]]:
    """Split the remaining cell indices (in order) into tasks of ``cells_per_task`` cells
    (default: about TARGET_RUNS_PER_TASK runs, and at least 4 tasks per worker)."""
    if not remaining:
        return []
    if cells_per_task is None:
        by_runs = max(1, TARGET_RUNS_PER_TASK // definition.seeds)
        by_balance = max(1, math.ceil(len(remaining) / (4 * max(1, workers))))
        cells_per_task = min(by_runs, by_balance)
    if cells_per_task < 1:
        raise ValueError(f"cells_per_task must be >= 1, got {cells_per_task}")
    rem = list(remaining)
    return [rem[i:i + cells_per_task] for i in range(0, len(rem), cells_per_task)]


def default_workers() -> int:
    """Worker processes by default: every core."""
    return max(1, os.cpu_count() or 1)


# ----------------------------------------------------------------------------- execution
def run_jobs(jobs: Sequence[Job], *, workers: int | None = None, scheduler: str | None = None,
             cells_per_task: int | None = None, progress: bool = True) -> RunSummary:
    """Run every missing cell of every job and store it; returns what this session did.
    Raises ValueError (before running anything) if a results folder holds another definition."""
    workers = default_workers() if workers is None else workers
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    start = time.perf_counter()
    stores = [ResultsStore(j.out, j.definition) for j in jobs]
    opened: list[ResultsStore] = []
    try:
        for s in stores:
            s.open()
            opened.append(s)
            for damage in s.damaged:  # moved aside by open(); their cells count as missing
                print(f"{s.path}: {damage.describe()}", file=sys.stderr)
        payloads, skipped, total_cells = [], 0, 0
        done_counts = []
        for k, (job, store) in enumerate(zip(jobs, stores, strict=True)):
            n_cells = len(job.definition.cells())
            done = store.done_cells()
            done_counts.append(len(done))
            skipped += len(done)
            total_cells += n_cells
            remaining = [i for i in range(n_cells) if i not in done]
            parallel = 1 if (scheduler is None and workers == 1) else workers
            for cells in plan_tasks(job.definition, remaining, parallel, cells_per_task):
                payloads.append({"job": k, "definition": job.definition.to_dict(), "cells": cells,
                                 "numba_threads": None if parallel == 1 and scheduler is None else 1})
            store.write_manifest(len(done), 0.0, complete=False)
        cells_run = runs = 0
        compute = [0.0] * len(jobs)
        bar = _progress_bar(total_cells, skipped, progress)
        for result in _execute(payloads, workers, scheduler):
            k = result["job"]
            stores[k].write_part(result["rows"], result["genomes"])
            done_counts[k] += len(result["cells"])
            compute[k] += result["elapsed_s"]
            stores[k].write_manifest(done_counts[k], time.perf_counter() - start, complete=False,
                                     compute_s=compute[k])
            cells_run += len(result["cells"])
            runs += len(result["rows"])
            if bar is not None:
                bar.update(len(result["cells"]))
                bar.set_postfix(runs_per_s=f"{runs / max(time.perf_counter() - start, 1e-9):.0f}")
        if bar is not None:
            bar.close()
        for k, store in enumerate(stores):
            store.finalize()
            store.write_manifest(len(store.definition.cells()), time.perf_counter() - start,
                                 complete=True, compute_s=compute[k])
    finally:
        for s in opened:
            s.close()
    return RunSummary(cells_run, runs, skipped, time.perf_counter() - start, sum(compute))


def _progress_bar(total: int, initial: int, enabled: bool) -> Any:
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="cell", desc="cells", smoothing=0.1)


def _execute(payloads: list[dict[str, Any]], workers: int,
             scheduler: str | None) -> Iterator[dict[str, Any]]:
    if not payloads:
        return
    if scheduler is not None:
        yield from _execute_dask(payloads, scheduler)
    elif workers == 1:
        for p in payloads:
            yield run_task(p)
    else:
        yield from _execute_pool(payloads, min(workers, len(payloads)))


def _execute_pool(payloads: list[dict[str, Any]], workers: int) -> Iterator[dict[str, Any]]:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    ctx = mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init_worker,
                             initargs=(1,)) as pool:
        pending = list(reversed(payloads))
        in_flight: set[Any] = set()
        try:
            while pending or in_flight:
                while pending and len(in_flight) < 2 * workers:  # bounded queue: results stream in
                    in_flight.add(pool.submit(run_task, pending.pop()))
                finished, in_flight = wait(in_flight, return_when=FIRST_COMPLETED)
                for fut in finished:
                    yield fut.result()
        except BaseException:
            for fut in in_flight:
                fut.cancel()
            raise


def _execute_dask(payloads: list[dict[str, Any]], address: str) -> Iterator[dict[str, Any]]:
    from dask.distributed import Client, as_completed

    with Client(address) as client:
        futures = [client.submit(run_task, p, pure=False) for p in payloads]
        try:
            for fut in as_completed(futures):
                result = fut.result()
                fut.release()
                yield result
        except BaseException:
            client.cancel(futures)
            raise


def run_experiment(definition: ExperimentDefinition, out: str, **kw: Any) -> RunSummary:
    """Run one experiment into ``out`` (see :func:`run_jobs` for the options)."""
    return run_jobs([Job(definition, str(out))], **kw)


def run_in_memory(definition: ExperimentDefinition,
                  on_cell: Callable[[Cell], None] | None = None) -> pd.DataFrame:
    """Every row of a (small) definition, in this process, without a results folder."""
    frames = []
    for cell in definition.cells():
        frames.append(run_cell(definition, cell)[0])
        if on_cell is not None:
            on_cell(cell)
    return canonical(pd.concat(frames, ignore_index=True))
