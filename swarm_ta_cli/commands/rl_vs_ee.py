"""``swarm-ta rl-vs-ee``: learned policies against the paper's four EE algorithms
(:mod:`benchmarks.experiments.rl_vs_ee_marl`, whose docstring is this command's description)."""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = ("learned policies (MAPPO, IPPO with individual / team / difference rewards and "
           "symmetry breakers, CMA-ES) vs the four EE algorithms")


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``swarm-ta rl-vs-ee``."""
    from benchmarks.experiments import rl_vs_ee_marl

    p = sub.add_parser("rl-vs-ee", help=SUMMARY, description=rl_vs_ee_marl.__doc__,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_out(p, help="output folder (RESULTS/rl_vs_ee for the report)")
    options.add_quick(p, "smoke-run sizes: a few variants, tiny budgets (a few minutes)")
    options.add_seeds(p, per="cell, in the tests", default="20")
    p.add_argument("--variants", nargs="+", choices=tuple(rl_vs_ee_marl.VARIANTS), default=None,
                   help="the grid's variants (default: the whole grid)")
    options.add_workers(p, default="2", in_process=False)
    p.add_argument("--retrain", action="store_true", help="train even where a matching model exists")
    p.add_argument("--render-only", action="store_true",
                   help="remake the tables, figures and markdown of a finished DIR from its CSV and JSON")
    options.add_no_progress(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run (or resume, or only re-render) the benchmark; print its markdown section."""
    import sys
    from dataclasses import replace
    from pathlib import Path

    from benchmarks.experiments import rl_vs_ee_marl
    from benchmarks.experiments import rl_vs_ee_marl_report as R

    if args.render_only:
        paths = R.rerender(args.out)
        print(Path(paths["markdown"]).read_text())
        return 0
    cfg = rl_vs_ee_marl.QUICK if args.quick else rl_vs_ee_marl.MarlBenchmarkConfig()
    if args.seeds is not None:
        cfg = replace(cfg, seeds=args.seeds)
    if args.variants:
        cfg = replace(cfg, grid_variants=tuple(args.variants))
    if args.workers is not None:
        cfg = replace(cfg, workers=args.workers)
    result = rl_vs_ee_marl.run_rl_vs_ee_marl(args.out, cfg, retrain=args.retrain,
                                             progress=not args.no_progress)
    print(Path(result["paths"]["markdown"]).read_text())
    print(f"wrote {', '.join(result['paths'].values())} in {result['wall_s']:.0f} s", file=sys.stderr)
    return 0
