"""The paper's figures from a results table, with matplotlib (Agg).

One function per figure kind (the kinds, what each shows and which paper figure it redraws
are listed once, in :data:`benchmarks.experiments.figure_kinds.FIGURE_KINDS`); each takes the
rows (a DataFrame of one experiment, already restricted to one scenario where the figure shows
one), optionally a Pareto front or genome trajectories, and an optional ``path`` to save a
PNG; it returns the Figure. Means are drawn with 95% Student-t confidence intervals (error bars
or bands). :func:`draw_figures` draws the figures a definition lists.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

from swarm_ta_env.files import write_bytes_atomic

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from benchmarks.experiments.figure_kinds import FIGURE_KINDS, GROUP_AXES
from benchmarks.experiments.tables import (
    TABLE1_METRICS,
    algorithm_order,
    label,
    paper_table1,
    summarize,
)

# paper's Fig. 4 legend: red +, blue *, green diamond, black circle
STYLE = {"individual_random_walk": ("tab:red", "+"), "baseline_ee": ("tab:blue", "*"),
         "affinity_ee": ("tab:green", "D"), "biobjective_ee": ("black", "o")}
_EXTRA_COLOURS = itertools.cycle(["tab:purple", "tab:orange", "tab:brown", "tab:pink", "tab:olive"])
DPI = 110


def style(algorithm: str) -> tuple[str, str]:
    """(colour, marker) of an algorithm."""
    if algorithm not in STYLE:
        STYLE[algorithm] = (next(_EXTRA_COLOURS), "s")
    return STYLE[algorithm]


def scenario_title(name: str) -> str:
    """Scenario name, marked as a reconstruction for Scenarios 3.x (SPEC section 3)."""
    from swarm_ta_env.scenarios import make_scenario

    try:
        return name + (" (reconstruction)" if make_scenario(name).reconstructed else "")
    except ValueError:
        return name


def load_front(scenario: str, n_robots: int = 20) -> Any:
    """The exact Pareto front of a scenario (object with ``local`` and ``global_``), or None
    when the Pareto module is not available."""
    try:
        from swarm_ta_env.pareto import pareto_front
    except ImportError as exc:  # the Pareto module is optional
        warnings.warn(f"no Pareto front for {scenario}: {exc}", stacklevel=2)
        return None
    return pareto_front(scenario, n_robots=n_robots, method="exact")


def _finish(fig: Figure, path: str | Path | None) -> Figure:
    if path is not None:
        fig.savefig(path, dpi=DPI, bbox_inches="tight")
    return fig


def _panels(n: int, width: float = 4.2, height: float = 3.6) -> tuple[Figure, list[Any]]:
    cols = 2 if n == 4 else min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(width * cols, height * rows), squeeze=False,
                             layout="constrained")
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _draw_front(ax: Any, front: Any) -> None:
    if front is not None:
        ax.plot(front.local, front.global_, color="black", lw=1.2, label="Pareto front", gid="front")


def fig_table1(df: pd.DataFrame, path: str | Path | None = None) -> Figure:
    """Table 1 as a plot: per metric, our mean with 95% CI vs sigma_exp for each algorithm
    (solid: inbox, dashed: snapshot) and the paper's value (hollow squares)."""
    s = summarize(df, TABLE1_METRICS, ["algorithm", "message_model", "sigma_exp"])
    paper = paper_table1()
    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    for ax, m in zip(axes, TABLE1_METRICS, strict=True):
        for alg in algorithm_order(s["algorithm"].unique()):
            colour, marker = style(alg)
            for mm, ls in (("inbox", "-"), ("snapshot", "--")):
                r = s[(s["algorithm"] == alg) & (s["message_model"] == mm)]
                if r.empty:
                    continue
                y = r[f"{m}_mean"].to_numpy()
                err = np.vstack([y - r[f"{m}_lo"].to_numpy(), r[f"{m}_hi"].to_numpy() - y])
                bars = ax.errorbar(r["sigma_exp"], y, yerr=err, color=colour, marker=marker, ls=ls,
                                   capsize=2, label=f"{label(alg)} ({mm})")
                bars.lines[0].set_gid(f"{alg}|{mm}")
            p = paper[paper["algorithm"] == alg]
            ax.plot(p["sigma_exp"], p[m], ls="none", marker="s", mfc="none", color=colour,
                    ms=8, gid=f"{alg}|paper")
        ax.set_xscale("log")
        ax.set_xlabel("sigma_exp")
        ax.set_title(m.replace("_", " ") + " (squares: paper)")
    axes[0].legend(fontsize=6)
    fig.suptitle("Table 1: Scenario 1, w = 0.5, mean and 95% CI over seeds")
    fig.tight_layout()
    return _finish(fig, path)


def fig_peak_scatter(df: pd.DataFrame, front: Any = None, path: str | Path | None = None) -> Figure:
    """Peak local (x) vs peak global (y) fitness of every run, one panel per algorithm,
    coloured by w (colorbar), with the Pareto front as a black line (Fig. 2 and 6)."""
    algs = algorithm_order(df["algorithm"].unique())
    fig, axes = _panels(len(algs))
    sc = None
    for ax, alg in zip(axes, algs, strict=True):
        d = df[df["algorithm"] == alg]
        _draw_front(ax, front)
        sc = ax.scatter(d["peak_local"], d["peak_global"], c=d["w"], cmap="viridis", vmin=0, vmax=1,
                        s=9, alpha=0.8, gid="runs")
        ax.set_title(label(alg))
        ax.set_xlabel("peak local fitness  Σ f(x_n)")
        ax.set_ylabel("peak global fitness  N g(x̄)")
    if sc is not None:
        fig.colorbar(sc, ax=axes, label="w (weight of global fitness)")
    fig.suptitle(f"Peak fitness of every run, {scenario_title(str(df['scenario'].iloc[0]))}")
    return _finish(fig, path)


def fig_peak_means(df: pd.DataFrame, front: Any = None, path: str | Path | None = None) -> Figure:
    """Mean peak local vs mean peak global fitness at each w, 95% CI bars in both directions,
    coloured by w, one panel per algorithm, with the Pareto front (Fig. 3, 7 and 10)."""
    s = summarize(df, ["peak_local", "peak_global"], ["algorithm", "w"])
    algs = algorithm_order(s["algorithm"].unique())
    fig, axes = _panels(len(algs))
    sc = None
    for ax, alg in zip(axes, algs, strict=True):
        r = s[s["algorithm"] == alg]
        _draw_front(ax, front)
        x, y = r["peak_local_mean"].to_numpy(), r["peak_global_mean"].to_numpy()
        xerr = np.vstack([x - r["peak_local_lo"].to_numpy(), r["peak_local_hi"].to_numpy() - x])
        yerr = np.vstack([y - r["peak_global_lo"].to_numpy(), r["peak_global_hi"].to_numpy() - y])
        ax.errorbar(x, y, xerr=xerr, yerr=yerr, fmt="none", ecolor="0.6", lw=0.7, gid="ci")
        sc = ax.scatter(x, y, c=r["w"], cmap="viridis", vmin=0, vmax=1, s=16, zorder=3, gid="means")
        ax.set_title(label(alg))
        ax.set_xlabel("mean peak local fitness")
        ax.set_ylabel("mean peak global fitness")
    if sc is not None:
        fig.colorbar(sc, ax=axes, label="w (weight of global fitness)")
    extra = f", comm range {df['comm_range_m'].iloc[0]:g} m"
    fig.suptitle(f"Mean peak fitness per w (95% CI), {scenario_title(str(df['scenario'].iloc[0]))}{extra}")
    return _finish(fig, path)


def fig_metric_vs_w(df: pd.DataFrame, metric: str, ylabel: str, path: str | Path | None = None) -> Figure:
    """Mean of ``metric`` vs w, the algorithms in one panel per scenario, 95% CI bands."""
    s = summarize(df, [metric], ["scenario", "algorithm", "w"])
    scenarios = sorted(s["scenario"].unique())
    fig, axes = _panels(len(scenarios), width=5.0, height=3.8)
    for ax, scen in zip(axes, scenarios, strict=True):
        for alg in algorithm_order(s["algorithm"].unique()):
            r = s[(s["scenario"] == scen) & (s["algorithm"] == alg)]
            colour, marker = style(alg)
            ax.fill_between(r["w"], r[f"{metric}_lo"], r[f"{metric}_hi"], color=colour, alpha=0.2,
                            lw=0, gid=f"band|{alg}")
            ax.plot(r["w"], r[f"{metric}_mean"], color=colour, marker=marker, ms=4, lw=1,
                    label=label(alg), gid=f"mean|{alg}")
        ax.set_title(scenario_title(scen))
        ax.set_xlabel("w (weight of global fitness)")
        ax.set_ylabel(ylabel)
    axes[0].legend(fontsize=7)
    return _finish(fig, path)


def fig_convergence_time(df: pd.DataFrame, path: str | Path | None = None) -> Figure:
    """Mean convergence time (s) vs w (Fig. 4a)."""
    return fig_metric_vs_w(df, "convergence_time", "convergence time (s)", path)


def fig_mean_total(df: pd.DataFrame, path: str | Path | None = None) -> Figure:
    """Mean total fitness per second vs w (Fig. 4b, 12, 13)."""
    return fig_metric_vs_w(df, "mean_total", "mean total fitness per second", path)


def _genome_cells(df: pd.DataFrame, genomes: dict[int, dict[str, np.ndarray]]) -> list[tuple[str, dict]]:
    by_cell = df.drop_duplicates("cell_index").set_index("cell_index")["algorithm"]
    cells = [(by_cell[i], genomes[i]) for i in sorted(genomes) if i in by_cell.index]
    order = {a: k for k, a in enumerate(algorithm_order([a for a, _ in cells]))}
    return sorted(cells, key=lambda c: order[c[0]])


def fig_genomes(df: pd.DataFrame, genomes: dict[int, dict[str, np.ndarray]],
                path: str | Path | None = None) -> Figure:
    """x_n(t) of every robot in the first stored run of each algorithm (Fig. 8); the dashed
    black line is xbar(t)."""
    cells = _genome_cells(df, genomes)
    fig, axes = _panels(len(cells))
    for ax, (alg, g) in zip(axes, cells, strict=True):
        x = g["genomes"][0]
        ax.plot(g["times_s"], x, lw=0.7, gid="robots")
        ax.plot(g["times_s"], x.mean(axis=1), color="black", ls="--", lw=1.2, gid="xbar")
        ax.set_title(f"{label(alg)} (seed {int(g['genome_seeds'][0])})")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("genome x_n")
        ax.set_ylim(0, 1)
    fig.suptitle(f"Genomes of every robot, {scenario_title(str(df['scenario'].iloc[0]))}, "
                 f"w = {df['w'].iloc[0]:g}")
    return _finish(fig, path)


def fig_xbar(df: pd.DataFrame, genomes: dict[int, dict[str, np.ndarray]],
             path: str | Path | None = None) -> Figure:
    """xbar(t) of the first stored run of each algorithm (solid) and the mean of xbar(t) over
    all seeds with a 95% CI band (Fig. 9); the dotted line is the optimum of g."""
    from scipy import stats

    from swarm_ta_env.scenarios import make_scenario

    cells = _genome_cells(df, genomes)
    fig, ax = plt.subplots(figsize=(7, 4))
    for alg, g in cells:
        colour, _ = style(alg)
        ax.plot(g["times_s"], g["genomes"][0].mean(axis=1), color=colour, lw=1.2, label=label(alg),
                gid=f"run|{alg}")
        xb = g["xbar"].astype(np.float64)
        if xb.shape[0] > 1:
            mean = xb.mean(axis=0)
            half = stats.t.ppf(0.975, xb.shape[0] - 1) * xb.std(axis=0, ddof=1) / np.sqrt(xb.shape[0])
            ax.fill_between(g["times_s"], mean - half, mean + half, color=colour, alpha=0.15, lw=0,
                            gid=f"band|{alg}")
    scen = str(df["scenario"].iloc[0])
    ax.axhline(make_scenario(scen).g_optimum, color="0.4", ls=":", label="optimum of g")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("x̄(t)")
    ax.set_ylim(0, 1)
    ax.set_title(f"Swarm mean genome, {scenario_title(scen)}, w = {df['w'].iloc[0]:g} "
                 "(line: one run; band: 95% CI of the mean over seeds)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _finish(fig, path)


def _groups(df: pd.DataFrame, kind: str) -> list[tuple[str, pd.DataFrame]]:
    inside = FIGURE_KINDS[kind].inside
    axes = [a for a in GROUP_AXES if a not in inside and a in df.columns and df[a].nunique() > 1]
    if not axes:
        return [("", df)]
    out = []
    for key, sub in df.groupby(axes, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        out.append(("_" + "_".join(f"{a}-{v}" for a, v in zip(axes, key, strict=True)), sub))
    return out


def draw_figures(definition: Any, df: pd.DataFrame, out_dir: str | Path,
                 genomes: dict[int, dict[str, np.ndarray]] | None = None,
                 figures: Sequence[tuple[str, str]] | None = None) -> list[Path]:
    """Draw the figures a definition lists (``(file stem, kind)`` pairs) into ``out_dir``;
    returns the PNG paths. One figure per combination of the axes the kind does not show."""
    out_dir = Path(out_dir)
    paths: list[Path] = []
    fronts: dict[tuple[str, int], Any] = {}
    for stem, kind in (figures if figures is not None else definition.figures):
        spec = FIGURE_KINDS[kind]
        drawer = globals()[spec.drawer]
        for suffix, sub in _groups(df, kind):
            path = out_dir / f"{stem}{suffix}.png"
            if spec.data == "front":
                key = (str(sub["scenario"].iloc[0]), int(sub["n_robots"].iloc[0]))
                if key not in fronts:
                    fronts[key] = load_front(*key)
                fig = drawer(sub, fronts[key], path)
            elif spec.data == "genomes":
                sel = {i: genomes[i] for i in sub["cell_index"].unique() if genomes and i in genomes}
                if not sel:
                    continue
                fig = drawer(sub, sel, path)
            else:
                fig = drawer(sub, path)
            plt.close(fig)
            paths.append(path)
    return paths


def table1_figure_and_files(df: pd.DataFrame, path: str | Path) -> Figure:
    """The ``table1`` kind: :func:`fig_table1` at ``path``, and :func:`write_table1` beside it."""
    fig = fig_table1(df, path)
    write_table1(df, Path(path).parent)
    return fig


def write_table1(df: pd.DataFrame, out_dir: str | Path) -> pd.DataFrame:
    """Write ``table1.csv`` (ours beside the paper's, every message model) and ``table1.md``
    (one markdown table per message model) into ``out_dir``; returns the table."""
    from benchmarks.experiments.tables import table1, table1_markdown

    t1 = table1(df)
    out_dir = Path(out_dir)
    t1.to_csv(out_dir / "table1.csv", index=False, float_format="%.4f")
    parts = [f"### Table 1, message model \"{mm}\" (ours ± 95% CI (paper; ours - paper))\n\n"
             + table1_markdown(t1, mm) for mm in sorted(t1["message_model"].unique())]
    write_bytes_atomic(out_dir / "table1.md", ("\n\n".join(parts) + "\n").encode())
    return t1


SCALING_PANELS = (("gap_per_robot", "optimality gap per robot (F*/N - F(t*)/N)"),
                  ("convergence_time", "convergence time (s)"),
                  ("final_genome_std", "final genome std"),
                  ("two_groups", "share of runs in two groups"))


def fig_scaling(df: pd.DataFrame, path: str | Path | None = None) -> Figure:
    """The ``scaling`` kind: four panels against N (log axis), a line per algorithm with 95% CI
    bars; the gap per robot is ``optimality_gap / n_robots`` (F* from the exact front up to
    ``EXACT_MAX_N`` robots, its large-N limit beyond: the dotted line)."""
    from swarm_ta_env.pareto import EXACT_MAX_N

    df = df.assign(gap_per_robot=df["optimality_gap"] / df["n_robots"]) if "optimality_gap" in df else df
    panels = [(m, y) for m, y in SCALING_PANELS if m in df.columns]
    s = summarize(df, [m for m, _ in panels], ["algorithm", "n_robots"])
    fig, axes = _panels(len(panels), width=4.4, height=3.4)
    for ax, (metric, ylabel) in zip(axes, panels, strict=True):
        for alg in algorithm_order(s["algorithm"].unique()):
            r = s[s["algorithm"] == alg].sort_values("n_robots")
            colour, marker = style(alg)
            mean = r[f"{metric}_mean"].to_numpy()
            lo, hi = r[f"{metric}_lo"].to_numpy(), r[f"{metric}_hi"].to_numpy()
            if metric == "two_groups":  # a share: its interval stays inside [0, 1]
                lo, hi = np.clip(lo, 0, 1), np.clip(hi, 0, 1)
            err = np.nan_to_num(np.vstack((mean - lo, hi - mean)))
            ax.errorbar(r["n_robots"], mean, yerr=err, color=colour, marker=marker, ms=4, lw=1,
                        capsize=2, label=label(alg), gid=f"mean|{alg}")
        ax.set_xscale("log")
        ax.set_xlabel("robots N (arena side 2 sqrt(N/20) m)")
        ax.set_ylabel(ylabel)
        if metric == "two_groups":
            ax.set_ylim(-0.05, 1.05)
        if metric == "gap_per_robot":
            ax.axvline(EXACT_MAX_N, color="grey", ls=":", lw=1)
            ax.text(EXACT_MAX_N, ax.get_ylim()[1], " F*: exact | limit", fontsize=6, va="top",
                    color="grey")
    axes[0].legend(fontsize=7)
    title = ", ".join([*([str(df["scenario"].iloc[0])] if "scenario" in df.columns else []),
                       *([f"w = {df['w'].iloc[0]:g}"] if "w" in df.columns else [])])
    fig.suptitle(f"Scaling at the paper's density ({title})", fontsize=10)
    return _finish(fig, path)
