"""``swarm-ta pareto``: compute, compare, save and plot Pareto fronts.

``--scenario`` takes a built-in name or ``module:attribute`` naming your own ``Scenario``.
``--out FILE.csv`` writes columns method, local, global; ``--plot FILE.png`` draws the
front(s) like the paper's Fig. 2 (its black line), marking the F*(w) point when --w is given.
``--json`` prints exactly one JSON object on stdout and nothing else.

"""

from __future__ import annotations

import argparse

from swarm_ta_cli import options

SUMMARY = "Pareto front of local vs global fitness (exact and/or NSGA-II)"


def register(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``pareto`` subcommand."""
    from swarm_ta_env.pareto import report
    from swarm_ta_env.pareto.front import DEFAULT_GRID, DEFAULT_N_GEN, DEFAULT_POP_SIZE, DEFAULT_SEED

    p = sub.add_parser("pareto", help=SUMMARY, description=__doc__ + report.JSON_FORMAT,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_scenario(p, "built-in scenario name (e.g. scenario1), or module:attribute naming your "
                            "own Scenario object in an importable module", default=None)
    p.add_argument("--method", default="exact",
                   help=f"one of {', '.join(report.METHOD_CHOICES)} (default exact)")
    options.add_n_robots(p, 20, "number of robots N (default 20)")
    options.add_w(p, default=None, help="weight of the global objective in [0, 1]: "
                                        "report F*(w) = max over the front of (1-w) L + w G")
    p.add_argument("--grid", type=int, default=DEFAULT_GRID,
                   help=f"exact front: genome grid resolution R (default {DEFAULT_GRID})")
    p.add_argument("--pop", type=int, default=DEFAULT_POP_SIZE,
                   help=f"NSGA-II population (default {DEFAULT_POP_SIZE})")
    p.add_argument("--gens", type=int, default=DEFAULT_N_GEN,
                   help=f"NSGA-II generations (default {DEFAULT_N_GEN})")
    options.add_seed(p, "NSGA-II seed", DEFAULT_SEED)
    options.add_out(p, required=False, metavar="FILE.csv", help="write the front(s) to this CSV file")
    p.add_argument("--plot", default=None, help="draw the front(s) to this image file (e.g. .png)")
    options.add_json(p, "print one JSON object to stdout")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the disk cache")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Compute the front(s) asked for and report them; returns the exit status."""
    import json
    from pathlib import Path

    from swarm_ta_env.config import check_choice, check_range
    from swarm_ta_env.pareto import report

    check_choice("method", args.method, report.METHOD_CHOICES)
    check_range("n_robots", args.n_robots, 1, integer=True)
    if args.w is not None:
        check_range("w", args.w, 0, 1)
    for name, path in (("out", args.out), ("plot", args.plot)):
        if path is not None and not Path(path).expanduser().parent.is_dir():
            raise ValueError(f"{name}: directory of {path!r} does not exist")
    scenario = report.resolve_scenario(args.scenario)
    fronts, quality = report.compute_fronts(scenario, args.n_robots, args.method, grid=args.grid,
                                            pop_size=args.pop, n_gen=args.gens, seed=args.seed,
                                            use_disk_cache=not args.no_cache)
    if args.out is not None:
        report.write_fronts_csv(Path(args.out).expanduser(), fronts)
    if args.plot is not None:
        report.plot_fronts(Path(args.plot).expanduser(), fronts, args.w, scenario.name)
    if args.json:
        print(json.dumps(report.front_report(fronts, quality, scenario=args.scenario, method=args.method,
                                             n_robots=args.n_robots, w=args.w)))
    else:
        print(report.front_table(fronts, quality, scenario=args.scenario, n_robots=args.n_robots, w=args.w))
    return 0
