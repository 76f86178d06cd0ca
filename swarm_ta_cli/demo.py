"""``swarm-ta demo``: one short episode per algorithm, its metrics printed (a smoke run)."""

from __future__ import annotations

import argparse

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim.metrics import METRIC_NAMES


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``demo`` subcommand."""
    p = sub.add_parser("demo", help="run one episode of each paper algorithm and print its metrics")
    p.add_argument("--scenario", default="scenario1", help="scenario name (default scenario1)")
    p.add_argument("--w", type=float, default=0.5, help="weight of the global objective, in [0, 1]")
    p.add_argument("--seed", type=int, default=0, help="episode seed (default 0)")
    p.add_argument("--duration", type=float, default=60.0, help="simulated seconds (default 60)")
    p.set_defaults(func=_demo)


def _demo(args: argparse.Namespace) -> int:
    from agents.loop import run_episodes
    from agents.registry import PAPER_ALGORITHMS
    from swarm_ta_env.config import check_range
    from swarm_ta_env.scenarios import make_scenario

    world = WorldConfig(duration_s=args.duration)
    check_range("w", args.w, 0, 1)
    make_scenario(args.scenario)
    print(f"{args.scenario}, w = {args.w:g}, seed {args.seed}, {args.duration:g} s, 20 robots")
    print(f"{'algorithm':24s}" + "".join(f"{m:>18s}" for m in METRIC_NAMES))
    for name in PAPER_ALGORITHMS:
        res = run_episodes(name, args.scenario, args.w, [args.seed], world, optimality_gap=False)
        print(f"{name:24s}" + "".join(f"{float(res.metrics[m][0]):18.3f}" for m in METRIC_NAMES))
    return 0
