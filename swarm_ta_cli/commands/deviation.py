"""``swarm-ta deviation``: one robot leaving the consensus, analytically
(:mod:`swarm_ta_env.pareto.deviation`)."""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "one robot leaving the consensus: team gain and each reward's payment (analytic)"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``deviation`` subcommand."""
    from swarm_ta_env.pareto.deviation import DEFAULT_DELTA, DEFAULT_WS

    p = sub.add_parser(
        "deviation", help=SUMMARY, formatter_class=argparse.RawDescriptionHelpFormatter,
        description="For each scenario, w and neighbourhood model (well-mixed, local): the consensus "
                    "x_c = argmax (1-w) f + w g and its total, whether a one-robot step <= delta raises "
                    "the team objective G = sum Pi, the best one-robot jump and what the individual "
                    "(Delta Pi_n), team (Delta G / N) and difference (Delta G) rewards pay for it, the best "
                    "two-group split (checked against the exact front's F*(w)) and whether individual "
                    "rewards hold it. Totals are sums over the N robots (the units of F); pure "
                    "mathematics on f and g, no simulation. With --json: one object {\"rows\": [...]}.")
    p.add_argument("--scenarios", default=None,
                   help="comma-separated scenario names or module:attribute (default: every built-in "
                        "noise-free scenario; a _noisy twin has the same landscape)")
    p.add_argument("--w", nargs="+", default=None, metavar="W",
                   help=f"weights of the global objective in [0, 1], space- or comma-separated (default "
                        f"{' '.join(f'{v:g}' for v in DEFAULT_WS)})")
    options.add_n_robots(p, 20, "number of robots N >= 2 (default 20)")
    p.add_argument("--k-local", type=float, default=None,
                   help="local model: robots in range of a robot, itself included, in [1, N] (default "
                        "1 + (N-1) pi r^2 / A from the paper's world: 4.73 at N = 20)")
    p.add_argument("--delta", type=float, default=DEFAULT_DELTA,
                   help=f"small-step radius in genome units, in (0, 1] (default {DEFAULT_DELTA:g})")
    options.add_json(p, "print one JSON object to stdout")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Print the deviation table (markdown, or JSON with --json); returns the exit status."""
    import json

    from swarm_ta_env.pareto.deviation import DEFAULT_WS, deviation_table, markdown_table
    from swarm_ta_env.pareto.report import resolve_scenario

    scenarios = None if args.scenarios is None else [
        resolve_scenario(s.strip()) for s in args.scenarios.split(",") if s.strip()]
    ws = DEFAULT_WS if args.w is None else [_weight(v) for t in args.w for v in t.split(",") if v.strip()]
    rows = deviation_table(scenarios, ws, n_robots=args.n_robots, k_local=args.k_local, delta=args.delta)
    if args.json:
        print(json.dumps({"n_robots": args.n_robots, "delta": args.delta,
                          "rows": [r.to_dict() | {"split_gain": r.split_gain} for r in rows]}))
    else:
        print(markdown_table(rows))
    return 0


def _weight(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"w must be a number in [0, 1], got {text!r}") from None
