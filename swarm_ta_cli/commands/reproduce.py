"""``swarm-ta reproduce``: the seven experiments of the paper and the ablations, then the report.

    swarm-ta reproduce --out DIR [--quick] [--workers J] [--scheduler ADDRESS] [--only ID,...]

Runs every experiment into DIR/<id>/ as one sweep (resumable), draws the figures and writes
DIR/report.md and DIR/report.html (:func:`benchmarks.experiments.workflow.reproduce`).
"""

from __future__ import annotations

import argparse

from swarm_ta_cli.commands.experiment import add_run_options

SUMMARY = "run the seven experiments of the paper and the ablations; write the report"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta reproduce``."""
    p = sub.add_parser("reproduce", help=SUMMARY,
                       description="Run every experiment of SPEC section 7 and the ablations into "
                                   "DIR/<id>/, draw the figures and write DIR/report.md and "
                                   "DIR/report.html.")
    add_run_options(p)
    p.add_argument("--only", metavar="ID[,ID...]", help="run only these experiment ids")
    p.add_argument("--no-ablations", action="store_true",
                   help="only the seven experiments of the paper, not the ablations")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the reproduction; print Table 1 and where the report went, with the wall times."""
    from pathlib import Path

    from benchmarks.experiments.workflow import reproduce

    only = [s.strip() for s in args.only.split(",") if s.strip()] if args.only else None
    r = reproduce(args.out, only=only, ablations=not args.no_ablations, quick=args.quick,
                  seeds=args.seeds, workers=args.workers, scheduler=args.scheduler,
                  cells_per_task=args.cells_per_task, progress=not args.no_progress)
    table = Path(args.out) / "sigma_sweep" / "table1.md"
    if table.exists():
        print(table.read_text())
    print(f"report: {r.markdown} and {r.html}; wall time {r.total_s:.1f} s (runs {r.runs_s:.1f} s, "
          f"figures and report {r.total_s - r.runs_s:.1f} s)")
    return 0
