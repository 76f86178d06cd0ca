"""``swarm-ta demo``: one short episode per algorithm, its metrics printed (a smoke run)."""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "run one episode of each paper algorithm and print its metrics"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser("demo", help=SUMMARY)
    options.add_scenario(p, "scenario name (default scenario1)")
    options.add_w(p, help="weight of the global objective, in [0, 1]")
    options.add_seed(p)
    options.add_duration(p, 60.0, "simulated seconds (default 60)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """One episode of each paper algorithm on the given cell; a table of its metrics."""
    from agents.loop import run_episodes
    from agents.registry import PAPER_ALGORITHMS
    from swarm_ta_env.config import WorldConfig, check_range
    from swarm_ta_env.scenarios import make_scenario
    from swarm_ta_env.sim.metrics import METRIC_NAMES

    world = WorldConfig(duration_s=args.duration)
    check_range("w", args.w, 0, 1)
    make_scenario(args.scenario)
    print(f"{args.scenario}, w = {args.w:g}, seed {args.seed}, {args.duration:g} s, 20 robots")
    print(f"{'algorithm':24s}" + "".join(f"{m:>18s}" for m in METRIC_NAMES))
    for name in PAPER_ALGORITHMS:
        res = run_episodes(name, args.scenario, args.w, [args.seed], world, optimality_gap=False)
        print(f"{name:24s}" + "".join(f"{float(res.metrics[m][0]):18.3f}" for m in METRIC_NAMES))
    return 0
