"""``swarm-ta leaderboard``: score policies on a versioned task suite and write a leaderboard.

    swarm-ta leaderboard [--algorithm A ...] --out DIR [--suite NAME|FILE] [--quick] [--seeds K]
                         [--workers J] [--scheduler ADDRESS] [--cells-per-task C] [--no-progress]

What runs and what DIR holds: :mod:`benchmarks.leaderboard.run`. ``swarm-ta benchmark`` is the
old name of this command (an alias for one release, :data:`swarm_ta_cli.cli.ALIASES`).
"""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "score policies on the task suite (normalised by F*) and write a leaderboard"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta leaderboard``."""
    from benchmarks.leaderboard.suite import DEFAULT_SUITE, shipped_suites

    p = sub.add_parser(
        "leaderboard", help=SUMMARY,
        description="Run every policy (the four paper algorithms and random, plus each --algorithm) "
                    "on every task of a versioned suite with the same seeds; write "
                    "DIR/leaderboard.csv, .md and a figure. Resumable.")
    p.add_argument("--algorithm", action="append", default=[], metavar="NAME",
                   help="a policy to score (repeatable): a built-in name, sb3:MODEL.zip, "
                        "package.module:factory or an installed swarm_ta.policies name; plug-ins "
                        "and models run code: load only what you trust")
    options.add_out(p)
    p.add_argument("--suite", default=DEFAULT_SUITE, metavar="NAME|FILE",
                   help=f"task suite: {', '.join(shipped_suites())} or a TOML file (default {DEFAULT_SUITE})")
    options.add_quick(p, "the suite's smoke variant: the same tasks, 5 seeds, 20 s episodes")
    options.add_seeds(p, per="task", default="the suite's, 20")
    options.add_workers(p)
    options.add_cluster(p, plugins_note=True)
    options.add_no_progress(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the leaderboard; print the overall table and the files written."""
    from benchmarks.leaderboard.run import REFERENCE_ALGORITHMS, run_benchmark
    from benchmarks.leaderboard.scoring import overall_table
    from benchmarks.leaderboard.suite import load_suite

    if args.workers is not None and (args.workers < 1):
        raise ValueError(f"--workers must be an integer >= 1, got {args.workers}")
    suite = load_suite(args.suite)
    board, paths = run_benchmark(args.algorithm, args.out, suite=suite, quick=args.quick,
                                 seeds=args.seeds, workers=args.workers, scheduler=args.scheduler,
                                 cells_per_task=args.cells_per_task, progress=not args.no_progress)
    print(overall_table(board, REFERENCE_ALGORITHMS))
    print(f"wrote {', '.join(str(p) for p in paths)}")
    return 0
