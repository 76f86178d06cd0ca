"""Fronts computed, compared, reported, saved and drawn: the library side of ``swarm-ta pareto``
(and the scenario loader ``swarm-ta deviation`` shares). :data:`JSON_FORMAT` describes the
object :func:`front_report` returns.
"""

from __future__ import annotations

import csv
import importlib
from pathlib import Path
from typing import Any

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

METHOD_CHOICES = (*METHODS, "both")  # "both": every method, and NSGA-II's quality against the exact front
TABLE_WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)
JSON_FORMAT = """\
The JSON object (fitness values are sums over the N robots, dimensionless)::

    {"scenario": "scenario1", "method": "exact", "n_robots": 20, "w": 0.5 or null,
     "front": [[local, global], ...],        # sorted by local ascending
     "best_total": F*(w) or null,            # null when no w is given
     "error_bound": [eps_L, eps_G] or null}  # exact front only

With method "both" the object instead has "fronts": {"exact": [...], "nsga2": [...]},
"best_total": {"exact": ..., "nsga2": ...} and the quality of NSGA-II against the exact
front in per-robot units (objectives / N): "igd", "hv", "hv_exact" and "hv_ref" (the HV
reference point, (0, 0) whenever f, g >= 0).
"""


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


def compute_fronts(scenario: Scenario, n_robots: int, method: str, *, grid: int = DEFAULT_GRID,
                   pop_size: int = DEFAULT_POP_SIZE, n_gen: int = DEFAULT_N_GEN,
                   seed: int = DEFAULT_SEED,
                   use_disk_cache: bool = True) -> tuple[dict[str, ParetoFront], FrontQuality | None]:
    """The front of ``scenario`` for ``n_robots`` robots by ``method`` (one of
    :data:`METHOD_CHOICES`), by method name; with ``"both"`` also NSGA-II's quality against the
    exact front (else None)."""
    from swarm_ta_env.pareto import pareto_front

    methods = METHODS if method == "both" else (method,)
    fronts = {m: pareto_front(scenario, n_robots, m, grid=grid, pop_size=pop_size, n_gen=n_gen,
                              seed=seed, use_disk_cache=use_disk_cache)
              for m in methods}
    quality = front_quality(fronts["nsga2"], fronts["exact"]) if len(fronts) == 2 else None
    return fronts, quality


def front_report(fronts: dict[str, ParetoFront], quality: FrontQuality | None, *, scenario: str,
                 method: str, n_robots: int, w: float | None) -> dict[str, Any]:
    """The JSON object of the module docstring (``scenario`` and ``method`` as the user named them)."""
    def best(front: ParetoFront) -> float | None:
        return None if w is None else float(front.best_total(w))

    def bound(front: ParetoFront) -> list[float] | None:
        return None if front.error_bound is None else list(front.error_bound)

    report: dict[str, Any] = {"scenario": scenario, "method": method, "n_robots": n_robots, "w": w}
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


def front_table(fronts: dict[str, ParetoFront], quality: FrontQuality | None, *, scenario: str,
                n_robots: int, w: float | None) -> str:
    """F*(w) of each front at :data:`TABLE_WEIGHTS` (and ``w``), the exact front's error bound
    and NSGA-II's quality, as text lines."""
    weights = sorted({*TABLE_WEIGHTS, *(() if w is None else (w,))})
    lines = [f"{scenario}, N = {n_robots}: F*(w) = max over the front of (1-w) L + w G",
             f"{'method':8s}{'points':>8s}" + "".join(f"{'w=' + format(v, 'g'):>10s}" for v in weights)]
    for method, front in fronts.items():
        lines.append(f"{method:8s}{len(front):8d}" + "".join(f"{front.best_total(v):10.4f}" for v in weights))
    for method, front in fronts.items():
        if front.error_bound is not None:
            lines.append(f"{method}: grid R = {front.settings['grid']}, lower bound of the true front "
                         f"within eps_L = {front.error_bound.local:.4f}, "
                         f"eps_G = {front.error_bound.global_:.4f}")
    if quality is not None:
        lines.append(f"nsga2 vs exact (objectives / N): IGD = {quality.igd:.5f}, HV = {quality.hv:.5f} "
                     f"(exact {quality.hv_reference:.5f}, ratio {quality.hv_ratio:.4f}), "
                     f"HV reference point {quality.hv_ref}")
    return "\n".join(lines)


def write_fronts_csv(path: Path, fronts: dict[str, ParetoFront]) -> None:
    """Columns method, local, global (sums over the robots), one row per front point."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["method", "local", "global"])
        for method, front in fronts.items():
            for local, global_ in zip(front.local, front.global_, strict=True):
                writer.writerow([method, repr(float(local)), repr(float(global_))])


def plot_fronts(path: Path, fronts: dict[str, ParetoFront], w: float | None, title: str) -> None:
    """The front(s) like the paper's Fig. 2 (its black line), marking the F*(w) point when ``w``
    is given, into the image file ``path``."""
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
