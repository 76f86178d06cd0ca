"""``swarm-ta``: the command-line front end (the top layer: it may import every package below).

Each subcommand is listed once in :data:`COMMANDS`: its one-line summary and its module,
``swarm_ta_cli.commands.<name>`` (:mod:`swarm_ta_cli.commands`), whose one hook
``register(sub) -> ArgumentParser`` adds the parser and sets ``func(args) -> int``; shared
options come from :mod:`swarm_ta_cli.options`. Parsers are lazy: ``swarm-ta --help`` (and any
unknown command) lists the summaries without importing a single subcommand module, and
``swarm-ta NAME ...`` imports only NAME's module; each handler imports its heavy work (numba
kernels, pandas, matplotlib, torch) when it runs. Bad input (a ``ValueError`` anywhere) becomes a one-line
message and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NamedTuple


class Command(NamedTuple):
    """One subcommand: ``target`` is ``"module:register"`` (``module:function`` until every
    command lives in :mod:`swarm_ta_cli.commands`); ``summary`` its line in ``--help`` (the same
    text its ``register`` passes as ``help=``; tested)."""

    target: str
    summary: str


COMMANDS: dict[str, Command] = {
    "demo": Command("swarm_ta_cli.demo:register",
                    "run one episode of each paper algorithm and print its metrics"),
    "run": Command("agents.cli:register_run",
                   "run K seeded episodes of one algorithm and print mean and 95%% CI per metric"),
    "animate": Command("agents.cli:register_animate", "write an animated GIF or MP4 of one episode"),
    "bench": Command("swarm_ta_cli.commands.bench:register",
                     "measure simulator throughput (robot-ticks/s) against the targets"),
    "pareto": Command("swarm_ta_env.pareto.cli:register",
                      "Pareto front of local vs global fitness (exact and/or NSGA-II)"),
    "deviation": Command("swarm_ta_env.pareto.cli:register_deviation",
                         "one robot leaving the consensus: team gain and each reward's payment (analytic)"),
    "experiment": Command("benchmarks.experiments.cli:register_experiment",
                          "run one experiment (resumable) and draw its figures"),
    "reproduce": Command("benchmarks.experiments.cli:register_reproduce",
                         "run the seven experiments of the paper and the ablations; write the report"),
    "report": Command("benchmarks.experiments.cli:register_report",
                      "write report.md and report.html of a results folder"),
    "train": Command("agents.learned.cli:register_train", "train a learned (SB3) swarm policy"),
    "train-marl": Command("agents.learned.marl.cli:add_parser",
                          "train a MAPPO / IPPO swarm policy (TorchRL)"),
    "train-cmaes": Command("agents.learned.neuroevo.cli:add_parser",
                           "evolve a shared MLP swarm policy by CMA-ES on team fitness (neuroevolution)"),
    "rl-vs-ee": Command("benchmarks.experiments.rl_vs_ee_marl:add_parser",
                        "learned policies (MAPPO, IPPO with individual / team / difference rewards and "
                        "symmetry breakers, CMA-ES) vs the four EE algorithms"),
    "benchmark": Command("benchmarks.leaderboard.cli:add_parser",
                         "score policies on the task suite (normalised by F*) and write a leaderboard"),
}


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser; ``only`` names the one subcommand whose module is imported and whose options
    are defined (the others are listed by summary only). ``None``: summaries only."""
    parser = argparse.ArgumentParser(
        prog="swarm-ta",
        description="Task allocation in robot swarms by embodied evolution (swarm-ta-env).")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, command in COMMANDS.items():
        if name == only:
            register(sub, name)
        else:
            sub.add_parser(name, help=command.summary, add_help=False)
    return parser


def register(sub: argparse._SubParsersAction, name: str) -> None:
    """Import subcommand ``name``'s module and let it add its parser (a stand-in that explains
    the missing package when an optional extra is not installed)."""
    module_name, func_name = COMMANDS[name].target.split(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:  # an optional part (e.g. the RL extra) is missing
        p = sub.add_parser(name, help=f"(unavailable: {exc.name} is not installed)")
        p.set_defaults(func=lambda _a, e=exc: _unavailable(e))
        return
    getattr(module, func_name)(sub)


def _unavailable(exc: ModuleNotFoundError) -> int:
    print(f"error: this command needs the '{exc.name}' package; install with "
          "pip install \"torch==2.13.0\" -e \".[rl,marl]\"", file=sys.stderr)
    return 2


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``swarm-ta`` console script."""
    argv = sys.argv[1:] if argv is None else list(argv)
    first = next((a for a in argv if not a.startswith("-")), None)
    parser = build_parser(first if first in COMMANDS else None)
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
