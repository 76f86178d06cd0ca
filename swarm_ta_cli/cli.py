"""``swarm-ta``: the command-line front end (the top layer: it may import every package below).

Each subcommand is listed once in :data:`COMMANDS`: its one-line summary and its module,
``swarm_ta_cli.commands.<name>`` (:mod:`swarm_ta_cli.commands`), whose one hook
``register(sub) -> ArgumentParser`` adds the parser and sets ``func(args) -> int``; shared
options come from :mod:`swarm_ta_cli.options`. Parsers are lazy: ``swarm-ta --help`` (and any
unknown command) lists the summaries without importing a single subcommand module, and
``swarm-ta NAME ...`` imports only NAME's module; each handler imports its heavy work (numba
kernels, pandas, matplotlib, torch) when it runs. Bad input (a ``ValueError`` anywhere) becomes a one-line
message and exit status 2, never a traceback. An old command name (:data:`ALIASES`) still runs its
command for one release, with a note on stderr; ``--help`` lists only the current names.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NamedTuple


class Command(NamedTuple):
    """One subcommand: ``target`` is ``"swarm_ta_cli.commands.<module>:register"``; ``summary``
    its line in ``--help`` (the same text its ``register`` passes as ``help=``; tested)."""

    target: str
    summary: str


def _command(module: str, summary: str) -> Command:
    return Command(f"swarm_ta_cli.commands.{module}:register", summary)


COMMANDS: dict[str, Command] = {
    "demo": _command("demo", "run one episode of each paper algorithm and print its metrics"),
    "run": _command("run", "run K seeded episodes of one algorithm and print mean and 95%% CI per metric"),
    "animate": _command("animate", "write an animated GIF or MP4 of one episode"),
    "bench": _command("bench", "measure simulator throughput (robot-ticks/s) against the targets"),
    "pareto": _command("pareto", "Pareto front of local vs global fitness (exact and/or NSGA-II)"),
    "deviation": _command("deviation",
                          "one robot leaving the consensus: team gain and each reward's payment (analytic)"),
    "experiment": _command("experiment", "run one experiment (resumable) and draw its figures"),
    "reproduce": _command("reproduce",
                          "run the seven experiments of the paper and the ablations; write the report"),
    "report": _command("report", "write report.md and report.html of a results folder"),
    "train": _command("train", "train a learned (SB3) swarm policy"),
    "train-marl": _command("train_marl", "train a MAPPO / IPPO swarm policy (TorchRL)"),
    "train-cmaes": _command("train_cmaes",
                            "evolve a shared MLP swarm policy by CMA-ES on team fitness (neuroevolution)"),
    "rl-vs-ee": _command("rl_vs_ee",
                         "learned policies (MAPPO, IPPO with individual / team / difference rewards and "
                         "symmetry breakers, CMA-ES) vs the four EE algorithms"),
    "leaderboard": _command("leaderboard",
                            "score policies on the task suite (normalised by F*) and write a leaderboard"),
}
# old name -> command, each kept for one release (not listed by --help; using one prints a note)
ALIASES: dict[str, str] = {"benchmark": "leaderboard"}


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


def parse(argv: list[str]) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    """The parser and the parsed ``argv`` (an old name of :data:`ALIASES` is replaced by its
    command, with a one-line note on stderr); argparse exits on malformed options."""
    argv = list(argv)
    i = next((k for k, a in enumerate(argv) if not a.startswith("-")), None)
    first = None if i is None else argv[i]
    if i is not None and first in ALIASES:
        old, first = first, ALIASES[first]
        argv[i] = first
        print(f"note: `swarm-ta {old}` is now `swarm-ta {first}`; the old name goes in the next release",
              file=sys.stderr)
    parser = build_parser(first if first in COMMANDS else None)
    return parser, parser.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``swarm-ta`` console script."""
    parser, args = parse(sys.argv[1:] if argv is None else argv)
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
