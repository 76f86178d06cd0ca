"""``swarm-ta bench``: simulator throughput against the issues' targets.

``swarm-ta bench`` prints one table row per measurement (what, B, N, rate and unit, wall
seconds, target, met?); ``--json`` prints exactly one JSON object instead (``machine``,
``settings``, ``measurements``: the dicts of :mod:`benchmarks.throughput`) and nothing else on
stdout; ``--quick`` runs a reduced grid in a few seconds; ``--seconds S`` sets the minimum
wall time of each timed cell.
"""

from __future__ import annotations

import argparse
import json
import sys

from swarm_ta_cli import options
from swarm_ta_env.config import check_range

SUMMARY = "measure simulator throughput (robot-ticks/s) against the targets"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bench`` subcommand."""
    p = sub.add_parser(
        "bench", help=SUMMARY,
        description="Throughput of the engine (tick-by-tick and fused paths), the bi-objective "
                    "EE policy, the PettingZoo env, and whole-experiment wall times.")
    options.add_json(p, "print one JSON object (machine info and every measurement) and nothing else")
    options.add_quick(p, "reduced grid (B in {1, 64}, N in {20, 200}, short cells): a few seconds")
    p.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="minimum wall seconds per timed cell (default 1.5; 0.1 with --quick)")
    p.add_argument("--no-compile", action="store_true",
                   help="skip the cold-compilation measurement (10-40 s; never run with --quick)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the measurements and print them (table or JSON)."""
    from benchmarks.throughput import run_all
    from benchmarks.throughput.table import format_table, json_safe

    if args.seconds is not None:
        check_range("--seconds", args.seconds, 0, 600)
    compile_cold = False if (args.no_compile or args.quick) else None
    bar = _ProgressBar()
    try:
        results = run_all(quick=args.quick, seconds=args.seconds, compile_cold=compile_cold,
                          progress=bar.step)
    finally:
        bar.close()
    if args.json:
        print(json.dumps(json_safe(results), allow_nan=False))
    else:
        print(format_table(results))
    return 0


class _ProgressBar:
    """A tqdm bar on stderr (silent when stderr is not a terminal)."""

    def __init__(self) -> None:
        from tqdm import tqdm

        self._bar = tqdm(desc="bench", unit="cell", file=sys.stderr, disable=None, leave=False)
        self._started = False

    def step(self, label: str) -> None:
        if self._started:
            self._bar.update(1)
        self._started = True
        self._bar.set_postfix_str(label)

    def close(self) -> None:
        self._bar.close()
