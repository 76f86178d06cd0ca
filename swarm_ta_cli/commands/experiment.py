"""``swarm-ta experiment``: run (or resume) one experiment and draw its figures, or verify folders.

    swarm-ta experiment ID|FILE --out DIR [--seeds K] [--workers J] [--scheduler ADDRESS] [--quick]
    swarm-ta experiment --verify DIR

A results folder made with another definition is refused (exit status 2). A damaged part found
on resuming is named, moved to DIR/damaged/ and its cells recomputed; ``--verify DIR`` only
checks (DIR or every DIR/<id>/) and exits with status 1 if anything is damaged
(:mod:`benchmarks.experiments.workflow`).
"""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "run one experiment (resumable) and draw its figures"


def add_run_options(p: argparse.ArgumentParser, out_required: bool = True) -> None:
    """The options of a sweep, shared with ``swarm-ta reproduce``."""
    options.add_out(p, required=out_required)
    options.add_quick(p, "the definition's smoke variant: fewer seeds, coarser w step, shorter runs")
    options.add_seeds(p)
    options.add_workers(p)
    options.add_cluster(p)
    options.add_no_progress(p)


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta experiment``."""
    from benchmarks.experiments.definitions import shipped_ids

    p = sub.add_parser("experiment", help=SUMMARY,
                       description=f"Run one experiment: an id ({', '.join(shipped_ids())}) or a TOML "
                                   "definition file (see benchmarks/experiments/definitions.py).")
    p.add_argument("definition", metavar="ID|FILE", nargs="?")
    add_run_options(p, out_required=False)
    p.add_argument("--verify", metavar="DIR",
                   help="only check the results folder DIR (or each DIR/<id>/): checksums and "
                        "readability of every part; exit status 1 if one is damaged")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run and draw one experiment, or (``--verify``) only check results folders."""
    from pathlib import Path

    from benchmarks.experiments import workflow
    from benchmarks.experiments.definitions import load_definition

    if args.verify is not None:
        if args.definition is not None or args.out is not None:
            raise ValueError("--verify DIR takes no ID|FILE and no --out: it runs nothing")
        return 1 if workflow.verify_folders(Path(args.verify)) else 0
    if args.definition is None or args.out is None:
        raise ValueError("experiment needs ID|FILE and --out DIR (or --verify DIR)")
    definition = workflow.variant(load_definition(args.definition), quick=args.quick, seeds=args.seeds)
    out = Path(args.out)
    paths = workflow.run_and_draw(definition, out, workers=args.workers, scheduler=args.scheduler,
                                  cells_per_task=args.cells_per_task, progress=not args.no_progress)
    print(f"results: {out / 'results.parquet'}; figures: {', '.join(p.name for p in paths) or 'none'}")
    return 0
