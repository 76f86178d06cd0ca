"""``swarm-ta report DIR``: DIR/report.md and DIR/report.html of a results folder
(:func:`benchmarks.experiments.report.write_report`)."""

from __future__ import annotations

import argparse

SUMMARY = "write report.md and report.html of a results folder"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta report``."""
    p = sub.add_parser("report", help=SUMMARY,
                       description="Write DIR/report.md and DIR/report.html from the results of "
                                   "`swarm-ta reproduce` (or of one `swarm-ta experiment` folder).")
    p.add_argument("dir", metavar="DIR")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Write the report and say where."""
    from pathlib import Path

    from benchmarks.experiments.report import write_report

    md, html = write_report(Path(args.dir))
    print(f"report: {md} and {html}")
    return 0
