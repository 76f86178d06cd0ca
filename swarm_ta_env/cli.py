"""``swarm-ta``: the command-line front end.

Each subcommand lives beside the code it drives and is listed once in ``_COMMANDS``
(name -> "module:register"); its ``register(subparsers)`` adds the parser and sets
``func(args) -> int``. Bad input (a ``ValueError`` anywhere) becomes a one-line message and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

_COMMANDS: dict[str, str] = {
    "demo": "swarm_ta_env.demo:register",
    "run": "agents.cli:register_run",
    "animate": "agents.cli:register_animate",
    "bench": "benchmarks.cli:register",
    "pareto": "swarm_ta_env.pareto.cli:register",
    "experiment": "benchmarks.experiments.cli:register_experiment",
    "reproduce": "benchmarks.experiments.cli:register_reproduce",
    "report": "benchmarks.experiments.cli:register_report",
    "train": "agents.learned.cli:register_train",
    "rl-vs-ee": "agents.learned.rl_vs_ee:register",
    "benchmark": "benchmarks.leaderboard.cli:add_parser",
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The full parser (``only`` registers just one subcommand, for speed)."""
    parser = argparse.ArgumentParser(
        prog="swarm-ta",
        description="Task allocation in robot swarms by embodied evolution (swarm-ta-env).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, target in _COMMANDS.items():
        if only is not None and name != only:
            continue
        module_name, func_name = target.split(":")
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:  # an optional part (e.g. the RL extra) is missing
            p = sub.add_parser(name, help=f"(unavailable: {exc.name} is not installed)")
            p.set_defaults(func=lambda _a, e=exc: _unavailable(e))
            continue
        getattr(module, func_name)(sub)
    return parser


def _unavailable(exc: ModuleNotFoundError) -> int:
    print(f"error: this command needs the '{exc.name}' package; install with "
          "pip install \"torch==2.13.0\" -e \".[rl]\"", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``swarm-ta`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(first if first in _COMMANDS else None)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
