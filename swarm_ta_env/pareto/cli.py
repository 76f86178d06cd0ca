"""``swarm-ta pareto``: compute, compare, save and plot Pareto fronts.

Output with ``--json`` (exactly one JSON object on stdout; fitness values are sums over the N
robots, dimensionless)::

    {"scenario": "scenario1", "method": "exact", "n_robots": 20, "w": 0.5 or null,
     "front": [[local, global], ...],        # sorted by local ascending
     "best_total": F*(w) or null,            # null when --w is not given
     "error_bound": [eps_L, eps_G] or null}  # exact front only

With ``--method both`` the object instead has ``"fronts": {"exact": [...], "nsga2": [...]}``,
``"best_total": {"exact": ..., "nsga2": ...}`` and the quality of NSGA-II against the exact
front in per-robot units (objectives / N): ``"igd"``, ``"hv"``, ``"hv_exact"`` and
``"hv_ref"`` (the HV reference point, (0, 0) whenever f, g >= 0).
``--scenario`` takes a built-in name or ``module:attribute`` naming your own ``Scenario``.
``--out FILE.csv`` writes columns method, local, global; ``--plot FILE.png`` draws the
front(s) like the paper's Fig. 2 (its black line), marking the F*(w) point when --w is given.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
from pathlib import Path

from swarm_ta_env.config import check_choice, check_range
from swarm_ta_env.pareto.front import (
    DEFAULT_GRID,
    DEFAULT_N_GEN,
    DEFAULT_POP_SIZE,
    DEFAULT_SEED,
    METHODS,
    FrontQuality,
    ParetoFront,
    front_quality,
)
from swarm_ta_env.scenarios import Scenario, make_scenario

CLI_METHODS = (*METHODS, "both")
TABLE_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``pareto`` subcommand."""
    p = sub.add_parser("pareto", help="Pareto front of local vs global fitness (exact and/or NSGA-II)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True,
                   help="built-in scenario name (e.g. scenario1), or module:attribute naming your own "
                        "Scenario object in an importable module")
    p.add_argument("--method", default="exact", help=f"one of {', '.join(CLI_METHODS)} (default exact)")
    p.add_argument("--n-robots", type=int, default=20, help="number of robots N (default 20)")
    p.add_argument("--w", type=float, default=None, help="weight of the global objective in [0, 1]: "
                   "report F*(w) = max over the front of (1-w) L + w G")
    p.add_argument("--grid", type=int, default=DEFAULT_GRID,
                   help=f"exact front: genome grid resolution R (default {DEFAULT_GRID})")
    p.add_argument("--pop", type=int, default=DEFAULT_POP_SIZE,
                   help=f"NSGA-II population (default {DEFAULT_POP_SIZE})")
    p.add_argument("--gens", type=int, default=DEFAULT_N_GEN,
                   help=f"NSGA-II generations (default {DEFAULT_N_GEN})")
    p.add_argument("--seed", type=int, default=DEFAULT_SEED, help=f"NSGA-II seed (default {DEFAULT_SEED})")
    p.add_argument("--out", default=None, help="write the front(s) to this CSV file")
    p.add_argument("--plot", default=None, help="draw the front(s) to this image file (e.g. .png)")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.add_argument("--no-cache", action="store_true", help="do not read or write the disk cache")
    p.set_defaults(func=run_pareto)


def run_pareto(args: argparse.Namespace) -> int:
    """Compute the front(s) asked for and report them; returns the exit status."""
    from swarm_ta_env.pareto import pareto_front

    check_choice("method", args.method, CLI_METHODS)
    check_range("n_robots", args.n_robots, 1, integer=True)
    if args.w is not None:
        check_range("w", args.w, 0, 1)
    for name, path in (("out", args.out), ("plot", args.plot)):
        if path is not None and not Path(path).expanduser().parent.is_dir():
            raise ValueError(f"{name}: directory of {path!r} does not exist")
    scenario = resolve_scenario(args.scenario)
    methods = METHODS if args.method == "both" else (args.method,)
    fronts = {m: pareto_front(scenario, args.n_robots, m, grid=args.grid, pop_size=args.pop,
                              n_gen=args.gens, seed=args.seed, use_disk_cache=not args.no_cache)
              for m in methods}
    quality = front_quality(fronts["nsga2"], fronts["exact"]) if len(fronts) == 2 else None
    if args.out is not None:
        _write_csv(Path(args.out).expanduser(), fronts)
    if args.plot is not None:
        _plot(Path(args.plot).expanduser(), fronts, args.w, scenario.name)
    if args.json:
        print(json.dumps(_json_report(args, fronts, quality)))
    else:
        _print_table(args, fronts, quality)
    return 0


def resolve_scenario(text: str) -> Scenario:
    """A built-in scenario by name, or ``"package.module:attribute"``: a :class:`Scenario`
    (or a function of no arguments returning one) defined in an importable module."""
    if ":" not in text:
        return make_scenario(text)
    module_name, _, attr = text.partition(":")
    try:
        obj = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"scenario {text!r}: cannot load {attr!r} from module {module_name!r} "
                         f"({exc})") from exc
    if callable(obj) and not isinstance(obj, Scenario):
        obj = obj()
    if not isinstance(obj, Scenario):
        raise ValueError(f"scenario {text!r} must name a Scenario, got {type(obj).__name__}")
    return obj


def _json_report(args: argparse.Namespace, fronts: dict[str, ParetoFront],
                 quality: FrontQuality | None) -> dict:
    def best(front: ParetoFront) -> float | None:
        return None if args.w is None else float(front.best_total(args.w))

    def bound(front: ParetoFront) -> list[float] | None:
        return None if front.error_bound is None else list(front.error_bound)

    report: dict = {"scenario": args.scenario, "method": args.method, "n_robots": args.n_robots,
                    "w": args.w}
    if quality is None:
        (front,) = fronts.values()
        report.update(front=front.points.tolist(), best_total=best(front), error_bound=bound(front))
    else:
        report.update(fronts={m: f.points.tolist() for m, f in fronts.items()},
                      best_total={m: best(f) for m, f in fronts.items()},
                      error_bound={m: bound(f) for m, f in fronts.items()},
                      igd=quality.igd, hv=quality.hv, hv_exact=quality.hv_reference,
                      hv_ref=list(quality.hv_ref))
    return report


def _print_table(args: argparse.Namespace, fronts: dict[str, ParetoFront],
                 quality: FrontQuality | None) -> None:
    weights = sorted({*TABLE_WEIGHTS, *(() if args.w is None else (args.w,))})
    print(f"{args.scenario}, N = {args.n_robots}: F*(w) = max over the front of (1-w) L + w G")
    print(f"{'method':8s}{'points':>8s}" + "".join(f"{'w=' + format(w, 'g'):>10s}" for w in weights))
    for method, front in fronts.items():
        print(f"{method:8s}{len(front):8d}" + "".join(f"{front.best_total(w):10.4f}" for w in weights))
    for method, front in fronts.items():
        if front.error_bound is not None:
            print(f"{method}: grid R = {front.settings['grid']}, lower bound of the true front within "
                  f"eps_L = {front.error_bound.local:.4f}, eps_G = {front.error_bound.global_:.4f}")
    if quality is not None:
        print(f"nsga2 vs exact (objectives / N): IGD = {quality.igd:.5f}, HV = {quality.hv:.5f} "
              f"(exact {quality.hv_reference:.5f}, ratio {quality.hv_ratio:.4f}), "
              f"HV reference point {quality.hv_ref}")


def _write_csv(path: Path, fronts: dict[str, ParetoFront]) -> None:
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["method", "local", "global"])
        for method, front in fronts.items():
            for local, global_ in zip(front.local, front.global_, strict=True):
                writer.writerow([method, repr(float(local)), repr(float(global_))])


def _plot(path: Path, fronts: dict[str, ParetoFront], w: float | None, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    styles = {"exact": {"color": "black", "lw": 1.5, "label": "exact front (grid)"},
              "nsga2": {"color": "tab:orange", "marker": "o", "ms": 3, "lw": 0, "label": "NSGA-II"}}
    for method, front in fronts.items():
        ax.plot(front.local, front.global_, **styles[method])
        if w is not None:
            i = front.argbest(w)
            ax.plot(front.local[i], front.global_[i], marker="*", ms=14, ls="none", zorder=5,
                    color=styles[method]["color"], markeredgecolor="white",
                    label=f"F*(w={w:g}) = {front.best_total(w):.3f} ({method})")
    ax.set_xlabel("local fitness sum f(x_n)")
    ax.set_ylabel("global fitness N g(xbar)")
    n = next(iter(fronts.values())).n_robots
    ax.set_title(f"{title}, N = {n}")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


DEVIATION_HELP = "one robot leaving the consensus: team gain and each reward's payment (analytic)"


def register_deviation(sub: argparse._SubParsersAction) -> None:
    """Add the ``deviation`` subcommand (:mod:`swarm_ta_env.pareto.deviation`)."""
    from swarm_ta_env.pareto.deviation import DEFAULT_DELTA, DEFAULT_WS

    p = sub.add_parser(
        "deviation", help=DEVIATION_HELP, formatter_class=argparse.RawDescriptionHelpFormatter,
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
    p.add_argument("--n-robots", type=int, default=20, help="number of robots N >= 2 (default 20)")
    p.add_argument("--k-local", type=float, default=None,
                   help="local model: robots in range of a robot, itself included, in [1, N] (default "
                        "1 + (N-1) pi r^2 / A from the paper's world: 4.73 at N = 20)")
    p.add_argument("--delta", type=float, default=DEFAULT_DELTA,
                   help=f"small-step radius in genome units, in (0, 1] (default {DEFAULT_DELTA:g})")
    p.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    p.set_defaults(func=run_deviation)


def run_deviation(args: argparse.Namespace) -> int:
    """Print the deviation table (markdown, or JSON with --json); returns the exit status."""
    from swarm_ta_env.pareto.deviation import DEFAULT_WS, deviation_table, markdown_table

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
