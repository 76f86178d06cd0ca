"""``swarm-ta bench``: simulator throughput, judged by ratios measured in the same run.

``swarm-ta bench`` prints one table row per measurement (what, B, N, rate and unit, wall
seconds, target, met?); ``--json`` prints exactly one JSON object instead (``machine``,
``settings``, ``measurements``: the dicts of :mod:`benchmarks.throughput`, ratio rows with the
two rates they divide) and nothing else on stdout; ``--markdown PATH`` also writes the results
as Markdown (``docs/benchmarks.md`` is made this way: ``swarm-ta bench --markdown
docs/benchmarks.md``); ``--quick`` runs a reduced set in well under a minute; ``--seconds S``
sets the minimum wall time of each timed cell; ``--reproduce`` adds a whole ``swarm-ta
reproduce`` from a cold numba cache (minutes).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from swarm_ta_cli import options
from swarm_ta_env.config import check_range

SUMMARY = "measure simulator throughput (robot-ticks/s) against the targets"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bench`` subcommand."""
    p = sub.add_parser(
        "bench", help=SUMMARY,
        description="Throughput of the engine (tick-by-tick and fused paths), the bi-objective "
                    "EE policy, large swarms against the host's in-cache ceiling, a plain numpy "
                    "tick, the PettingZoo and TorchRL envs against their peers (VMAS, a textbook "
                    "ParallelEnv), and whole-experiment wall times; speed targets are ratios of "
                    "two rates measured in the same run.")
    options.add_json(p, "print one JSON object (machine info and every measurement) and nothing else")
    options.add_quick(p, "reduced set (B in {1, 64}, N in {20, 200}, short cells, no 1e6 robots)")
    p.add_argument("--seconds", type=float, default=None, metavar="S",
                   help="minimum wall seconds per timed cell (default 1.5; 0.1 with --quick)")
    p.add_argument("--no-compile", action="store_true",
                   help="skip the cold-compilation measurement (10-40 s; never run with --quick)")
    p.add_argument("--reproduce", action="store_true",
                   help="also time a whole `swarm-ta reproduce` from a cold numba cache (minutes; "
                        "with --quick: `reproduce --quick`)")
    p.add_argument("--markdown", metavar="PATH",
                   help="also write the results as Markdown to PATH (docs/benchmarks.md is made by "
                        "`swarm-ta bench --markdown docs/benchmarks.md`)")
    p.set_defaults(func=run)
    return p


def command_line(args: argparse.Namespace) -> str:
    """The ``swarm-ta bench`` command that reproduces ``args`` (for the Markdown's "remake with")."""
    parts = ["swarm-ta", "bench"]
    parts += ["--quick"] * bool(args.quick) + ["--no-compile"] * bool(args.no_compile)
    parts += ["--reproduce"] * bool(args.reproduce)
    if args.seconds is not None:
        parts += ["--seconds", f"{args.seconds:g}"]
    if args.markdown:
        parts += ["--markdown", args.markdown]
    return shlex.join(parts)


def run(args: argparse.Namespace) -> int:
    """Run the measurements and print them (table or JSON); write the Markdown if asked."""
    from benchmarks.throughput import run_all
    from benchmarks.throughput.table import format_table, json_safe

    if args.seconds is not None:
        check_range("--seconds", args.seconds, 0, 600)
    compile_cold = False if (args.no_compile or args.quick) else None
    bar = _ProgressBar()
    try:
        results = run_all(quick=args.quick, seconds=args.seconds, compile_cold=compile_cold,
                          reproduce=args.reproduce, progress=bar.step)
    finally:
        bar.close()
    if args.markdown:
        from benchmarks.throughput.markdown import format_markdown

        path = Path(args.markdown)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(format_markdown(json_safe(results), command_line(args)))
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
