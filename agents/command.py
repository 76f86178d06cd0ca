"""Running a subcommand's module on its own (``python -m MODULE ...``): the same options and the
same exit status as under ``swarm-ta`` (2 with a one-line ``error:`` for bad input)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable


def run_standalone(prog: str, description: str | None,
                   add_arguments: Callable[[argparse.ArgumentParser], None],
                   run: Callable[[argparse.Namespace], int], argv: list[str] | None = None) -> int:
    """Parse ``argv`` with the options ``add_arguments`` defines, then ``run`` them; a
    ValueError becomes ``error: ...`` on stderr and exit status 2."""
    p = argparse.ArgumentParser(prog=prog, description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    try:
        return run(p.parse_args(argv))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def print_summary(summary: dict[str, object], as_json: bool) -> None:
    """A training command's one-line summary: one JSON object, or aligned ``name: value`` lines."""
    import json

    print(json.dumps(summary) if as_json else "\n".join(f"{k:>24}: {v}" for k, v in summary.items()))
