"""Options that several ``swarm-ta`` subcommands share, declared once.

Each ``add_*`` adds one option (or one group) to a subcommand's parser; the subcommand passes
the text that says what the option means for it where that differs (``--quick``).
"""

from __future__ import annotations

import argparse


def add_out(p: argparse.ArgumentParser, required: bool = True,
            help: str = "results folder (created; resumed if present)") -> None:
    """``--out DIR``."""
    p.add_argument("--out", required=required, metavar="DIR", help=help)


def add_quick(p: argparse.ArgumentParser, what: str) -> None:
    """``--quick``: the command's smoke variant; ``what`` says what it shrinks."""
    p.add_argument("--quick", action="store_true", help=what)


def add_seeds(p: argparse.ArgumentParser, per: str = "cell", default: str = "the definition's") -> None:
    """``--seeds K``: seeds per cell (or per task)."""
    p.add_argument("--seeds", type=int, metavar="K", help=f"seeds per {per} (default: {default})")


def add_workers(p: argparse.ArgumentParser, default: str = "every core") -> None:
    """``--workers J``: local worker processes (checked >= 1 by the command)."""
    p.add_argument("--workers", type=int, metavar="J",
                   help=f"local worker processes (default: {default}; 1 = in this process)")


def add_cluster(p: argparse.ArgumentParser, plugins_note: bool = False) -> None:
    """``--scheduler ADDRESS`` and ``--cells-per-task C``: a Dask cluster and the task size."""
    note = "; plug-in modules must be importable on its workers" if plugins_note else ""
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help=f"run the tasks on this Dask distributed scheduler (e.g. tcp://host:8786){note}")
    p.add_argument("--cells-per-task", type=int, metavar="C",
                   help="cells per task (default: about 200 runs, >= 4 tasks per worker)")


def add_no_progress(p: argparse.ArgumentParser) -> None:
    """``--no-progress``: no progress bar (bars are drawn on stderr, and only on a terminal)."""
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def add_json(p: argparse.ArgumentParser, what: str = "print one JSON object and nothing else") -> None:
    """``--json``: machine-readable output on stdout."""
    p.add_argument("--json", action="store_true", help=what)
