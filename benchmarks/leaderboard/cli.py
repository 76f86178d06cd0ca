"""``swarm-ta benchmark``: score policies on a versioned task suite and write a leaderboard.

    swarm-ta benchmark [--algorithm A ...] --out DIR [--suite NAME|FILE] [--quick] [--seeds K]
                       [--workers J] [--scheduler ADDRESS] [--cells-per-task C] [--no-progress]

Every policy (the reference rows :data:`REFERENCE_ALGORITHMS`, then each ``--algorithm``: a
built-in name, ``sb3:MODEL.zip``, ``package.module:factory`` or an installed
``swarm_ta.policies`` name) runs every task of the suite on the same seeds, through the
resumable experiment store (:mod:`benchmarks.experiments`). Layout of DIR::

    runs/<variant>-<K>seeds/<algorithm>/<comm group>/   one experiment results folder each
    scores.parquet      one row per run: algorithm, task, seed, F*, totals, scores
    leaderboard.csv     long format: algorithm, task, metric, mean, ci_low, ci_high
    leaderboard.md      the overall table and one table per metric (rows: policies; columns: tasks)
    leaderboard.png / .pdf   heat maps of both scores

Interrupting and rerunning the same command continues where it stopped; rerunning with more
``--algorithm`` options runs only the new policies. Scoring: :mod:`.scoring`.
"""

from __future__ import annotations

import argparse
import hashlib
import re
import sys
from pathlib import Path
from typing import Any

import pandas as pd

from agents.registry import PAPER_ALGORITHMS, policy_names
from benchmarks.leaderboard.suite import DEFAULT_SUITE, Suite, load_suite, shipped_suites

REFERENCE_ALGORITHMS = (*PAPER_ALGORITHMS, "random")
OUTPUT_FILES = ("leaderboard.csv", "leaderboard.md", "leaderboard.png", "leaderboard.pdf",
                "scores.parquet")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add ``swarm-ta benchmark``."""
    p = subparsers.add_parser(
        "benchmark", help="score policies on the task suite (normalised by F*) and write a leaderboard",
        description="Run every policy (the four paper algorithms and random, plus each --algorithm) "
                    "on every task of a versioned suite with the same seeds; write "
                    "DIR/leaderboard.csv, .md and a figure. Resumable.")
    p.add_argument("--algorithm", action="append", default=[], metavar="NAME",
                   help="a policy to score (repeatable): a built-in name, sb3:MODEL.zip, "
                        "package.module:factory or an installed swarm_ta.policies name; plug-ins "
                        "and models run code: load only what you trust")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (created; resumed if present)")
    p.add_argument("--suite", default=DEFAULT_SUITE, metavar="NAME|FILE",
                   help=f"task suite: {', '.join(shipped_suites())} or a TOML file (default {DEFAULT_SUITE})")
    p.add_argument("--quick", action="store_true",
                   help="the suite's smoke variant: the same tasks, 5 seeds, 20 s episodes")
    p.add_argument("--seeds", type=int, metavar="K", help="seeds per task (default: the suite's, 20)")
    p.add_argument("--workers", type=int, metavar="J",
                   help="local worker processes (default: every core; 1 = in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run the tasks on this Dask distributed scheduler (e.g. tcp://host:8786); "
                        "plug-in modules must be importable on its workers")
    p.add_argument("--cells-per-task", type=int, metavar="C",
                   help="cells per task (default: about 200 runs, >= 4 tasks per worker)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    """Body of ``swarm-ta benchmark``."""
    if args.workers is not None and (args.workers < 1):
        raise ValueError(f"--workers must be an integer >= 1, got {args.workers}")
    suite = load_suite(args.suite)
    board, paths = run_benchmark(args.algorithm, args.out, suite=suite, quick=args.quick,
                                 seeds=args.seeds, workers=args.workers, scheduler=args.scheduler,
                                 cells_per_task=args.cells_per_task, progress=not args.no_progress)
    from benchmarks.leaderboard.scoring import overall_table

    print(overall_table(board, REFERENCE_ALGORITHMS))
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0


def algorithm_list(extra: list[str] | tuple[str, ...]) -> list[str]:
    """The reference rows, then each extra algorithm once (in the given order)."""
    out = list(REFERENCE_ALGORITHMS)
    for a in extra:
        if not isinstance(a, str) or not a:
            raise ValueError(f"--algorithm must be a non-empty name, got {a!r}")
        if a not in out:
            out.append(a)
    return out


def folder_name(algorithm: str) -> str:
    """A folder name for an algorithm string: built-in names as they are; anything else
    sanitised, plus 8 hex digits of its SHA-1 so that two strings never share a folder."""
    if algorithm in policy_names():
        return algorithm
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", algorithm).strip("._")[:60] or "policy"
    return f"{safe}-{hashlib.sha1(algorithm.encode()).hexdigest()[:8]}"


def check_algorithm(algorithm: str) -> None:
    """Build the policy once here, so that a bad name, module, attribute or model is a one-line
    error before anything runs (the workers build their own by name)."""
    from agents.cli import policy_from_args

    policy_from_args(argparse.Namespace(algorithm=algorithm, sigma_exp=None))


def run_benchmark(algorithms: list[str] | tuple[str, ...], out: str | Path, *,
                  suite: Suite | str = DEFAULT_SUITE, quick: bool = False, seeds: int | None = None,
                  workers: int | None = None, scheduler: str | None = None,
                  cells_per_task: int | None = None,
                  progress: bool = True) -> tuple[pd.DataFrame, list[Path]]:
    """Run (or resume) the reference rows and ``algorithms`` on every task of ``suite`` into
    ``out``, score them and write the outputs; returns (long leaderboard table, files)."""
    from benchmarks.experiments.runner import Job, run_jobs
    from benchmarks.experiments.store import read_results
    from benchmarks.leaderboard.scoring import leaderboard, score_runs

    suite = load_suite(suite) if isinstance(suite, str) else suite
    algs = algorithm_list(list(algorithms))
    for a in algs:
        if a not in policy_names():
            check_algorithm(a)
    variant, n_seeds, duration = suite.settings(quick, seeds)
    out = Path(out)
    runs = out / "runs" / f"{variant}-{n_seeds}seeds"
    jobs = [Job(definition, str(runs / folder_name(a) / group))
            for a in algs for group, definition in suite.definitions(a, quick, seeds)]
    n_runs = sum(j.definition.n_runs for j in jobs)
    print(f"{suite.name}: {len(algs)} policies x {len(suite.tasks())} tasks x {n_seeds} seeds = "
          f"{n_runs} episodes of {duration:g} s ({variant})", file=sys.stderr)
    s = run_jobs(jobs, workers=workers, scheduler=scheduler, cells_per_task=cells_per_task,
                 progress=progress)
    print(f"ran {s.cells_run} cells ({s.runs} episodes) in {s.wall_s:.1f} s; {s.cells_skipped} "
          "cells were already stored", file=sys.stderr)
    scores = pd.concat([score_runs(suite, *read_results(j.out)) for j in jobs], ignore_index=True)
    board = leaderboard(scores, algs, suite)
    return board, write_outputs(board, scores, suite, out, variant, n_seeds, duration)


def write_outputs(board: pd.DataFrame, scores: pd.DataFrame, suite: Suite, out: Path,
                  variant: str, seeds: int, duration_s: float) -> list[Path]:
    """leaderboard.csv / .md / .png / .pdf and scores.parquet, each written atomically."""
    from benchmarks.leaderboard.figure import draw_leaderboard
    from benchmarks.leaderboard.scoring import markdown
    from swarm_ta_env.files import atomic_path

    paths = [out / name for name in OUTPUT_FILES]
    csv, md, png, pdf, parquet = paths
    title = f"{suite.name} ({variant}: {seeds} seeds, {duration_s:g} s episodes)"
    with atomic_path(png) as png_tmp, atomic_path(pdf) as pdf_tmp:  # one drawing, two formats
        draw_leaderboard(board, suite, [Path(png_tmp), Path(pdf_tmp)], title)
    writers: list[tuple[Path, Any]] = [
        (csv, lambda tmp: board.to_csv(tmp, index=False)),
        (parquet, lambda tmp: scores.to_parquet(tmp, index=False)),
        (md, lambda tmp: Path(tmp).write_text(markdown(board, suite, variant, seeds, duration_s,
                                                       REFERENCE_ALGORITHMS, png.name))),
    ]
    for path, write in writers:
        with atomic_path(path) as tmp:
            write(tmp)
    return paths
