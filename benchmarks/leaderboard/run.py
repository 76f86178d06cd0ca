"""Scoring policies on a versioned task suite: the runs, the scores and the leaderboard files
(``swarm-ta leaderboard`` parses its options and calls :func:`run_benchmark`).

Every policy (the reference rows :data:`REFERENCE_ALGORITHMS`, then each extra algorithm: a
built-in name, ``sb3:MODEL.zip``, ``package.module:factory`` or an installed
``swarm_ta.policies`` name) runs every task of the suite on the same seeds, through the
resumable experiment store (:mod:`benchmarks.experiments`). Layout of OUT::

    runs/<variant>-<K>seeds/<algorithm>/<comm group>/   one experiment results folder each
    scores.parquet      one row per run: algorithm, task, seed, F*, totals, scores
    leaderboard.csv     long format: algorithm, task, metric, mean, ci_low, ci_high
    leaderboard.md      the overall table and one table per metric (rows: policies; columns: tasks)
    leaderboard.png / .pdf   heat maps of both scores

Interrupting and rerunning continues where it stopped; rerunning with more algorithms runs only
the new policies. Scoring: :mod:`.scoring`.
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path
from typing import Any

import pandas as pd

from agents.registry import PAPER_ALGORITHMS, policy_names
from benchmarks.leaderboard.suite import DEFAULT_SUITE, Suite, load_suite

REFERENCE_ALGORITHMS = (*PAPER_ALGORITHMS, "random")
OUTPUT_FILES = ("leaderboard.csv", "leaderboard.md", "leaderboard.png", "leaderboard.pdf",
                "scores.parquet")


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
    from agents.command import policy_from_options

    policy_from_options(algorithm)


def run_benchmark(algorithms: list[str] | tuple[str, ...], out: str | Path, *,
                  suite: Suite | str = DEFAULT_SUITE, quick: bool = False, seeds: int | None = None,
                  workers: int | None = None, scheduler: str | None = None,
                  cells_per_task: int | None = None,
                  progress: bool = True) -> tuple[pd.DataFrame, list[Path]]:
    """Run (or resume) the reference rows and ``algorithms`` on every task of ``suite`` into
    ``out``, score them and write the outputs; returns (long leaderboard table, files)."""
    from benchmarks.experiments.runner import Job
    from benchmarks.experiments.store import read_results
    from benchmarks.experiments.workflow import run_reporting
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
    run_reporting(jobs, workers=workers, scheduler=scheduler, cells_per_task=cells_per_task,
                  progress=progress,
                  intro=f"{suite.name}: {len(algs)} policies x {len(suite.tasks())} tasks x {n_seeds} "
                        f"seeds = {n_runs} episodes of {duration:g} s ({variant})")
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
