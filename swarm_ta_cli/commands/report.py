"""``swarm-ta report DIR``: DIR/report.md and DIR/report.html of a results folder
(:func:`benchmarks.experiments.report.write_report`); with ``--docs`` / ``--readme`` also the
generated results page and the README's headline block
(:mod:`benchmarks.experiments.results_page`)."""

from __future__ import annotations

import argparse

SUMMARY = "write report.md and report.html of a results folder"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta report``."""
    p = sub.add_parser("report", help=SUMMARY,
                       description="Write DIR/report.md and DIR/report.html from the results of "
                                   "`swarm-ta reproduce` (or of one `swarm-ta experiment` folder).")
    p.add_argument("dir", metavar="DIR")
    p.add_argument("--docs", metavar="FILE",
                   help="also write the results page (the report without figures), e.g. docs/results.md")
    p.add_argument("--readme", metavar="FILE",
                   help="also fill the results:begin / results:end block of this README with the "
                        "report's headline lines")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Write the report (and the pages asked for) and say where."""
    from pathlib import Path

    from benchmarks.experiments.report import build_report, write_report
    from benchmarks.experiments.results_page import write_pages

    blocks = build_report(Path(args.dir))  # built once: the report and the pages share it
    md, html = write_report(Path(args.dir), blocks)
    print(f"report: {md} and {html}")
    if args.docs or args.readme:
        for path in write_pages(Path(args.dir), docs=args.docs, readme=args.readme, blocks=blocks):
            print(f"wrote {path}")
    return 0
