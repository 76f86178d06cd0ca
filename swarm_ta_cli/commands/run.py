"""``swarm-ta run``: K seeded episodes of one algorithm on one cell, each metric's mean and 95% CI.

``run`` calls :func:`agents.loop.run_episodes` for K seeds and prints each metric's mean and
95% confidence interval (or, with ``--json``, one JSON object and nothing else on stdout);
``--out`` saves the per-run rows (CSV / Parquet), ``--trajectory`` re-runs the first seed
recording every genome and draws the paper's Fig. 8-9 (:mod:`agents.plots`). Bad input raises
``ValueError`` naming the option, the value and the allowed range.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from swarm_ta_cli import options

SUMMARY = "run K seeded episodes of one algorithm and print mean and 95%% CI per metric"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta run``."""
    p = sub.add_parser(
        "run", help=SUMMARY,
        description="Run K seeded episodes (seeds S .. S+K-1) of one algorithm on one scenario "
                    "and print each metric's mean and 95% t confidence interval.")
    options.add_cell(p)
    options.add_seeds(p, per="cell: the number of runs K", default="20", value=20)
    p.add_argument("--seed-offset", type=int, default=0, help="first seed S (default 0)")
    options.add_out(p, required=False, metavar="FILE", help="write one row per run (.csv or .parquet)")
    options.add_json(p, "print one JSON object {config, runs, summary} and nothing else on stdout")
    p.add_argument("--trajectory", default=None, metavar="FILE.png",
                   help="re-run the first seed and draw x_n(t) and xbar(t) (paper Fig. 8-9)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Validate everything, run, then print and write."""
    import json

    from agents.command import (
        FIGURE_FORMATS,
        ROW_FORMATS,
        check_output,
        format_table,
        json_payload,
        name_plugin_run,
        write_rows,
        write_trajectory,
    )
    from agents.loop import run_episodes
    from swarm_ta_env.config import check_range

    check_range("--w", args.w, 0, 1)
    check_range("--seeds", args.seeds, 1, integer=True)
    check_range("--seed-offset", args.seed_offset, 0, integer=True)
    out = check_output("--out", args.out, ROW_FORMATS) if args.out else None
    traj = check_output("--trajectory", args.trajectory, FIGURE_FORMATS) if args.trajectory else None
    world = options.world_from_args(args)
    scen = options.scenario_from_args(args)
    policy = options.policy_from_args(args)
    results = run_episodes(policy, scen, args.w, args.seeds, world, seed_offset=args.seed_offset,
                           progress=True)
    name_plugin_run(results, args.algorithm)
    note: Callable[[str], None] = (lambda s: print(s, file=sys.stderr)) if args.json else print
    if args.json:
        print(json.dumps(json_payload(results, args.seed_offset), allow_nan=False))
    else:
        print(format_table(results))
    if out is not None:
        write_rows(results, out)
        note(f"wrote {len(results.seeds)} rows to {out}")
    if traj is not None:
        seed = write_trajectory(results, policy, scen, args.w, world, traj)
        note(f"wrote genome trajectories of seed {seed} to {traj}")
    return 0
