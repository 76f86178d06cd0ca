"""Tables, figures and the markdown section of ``rl_vs_ee`` v2 (:mod:`.rl_vs_ee_marl`).

Splitting: a run ends in **two groups** by the project's one definition,
:func:`swarm_ta_env.sim.metrics.two_groups` (the final genomes' best two-group split explains
>= 80% of their variance, the smaller group holds >= 10% of the robots, the group means are
>= 0.2 apart, each group's std is <= 0.1). Genomes spread at random are not two groups.
The **consensus bound** of a cell is max_x N ((1 - w) f(x) + w g(x)): the best total of a
swarm whose robots all share one genome.
A swarm that converges to one genome is held at or below it once converged (a peak above it
can only come from the transient while the initial genomes are still spread), while F*(w)
(exact Pareto front) may need two groups.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from agents.loop import ci_columns
from swarm_ta_env.files import write_bytes_atomic
from swarm_ta_env.sim.metrics import TWO_GROUPS_DEFINITION

METRICS = ("peak_total", "mean_total", "optimality_gap", "final_genome_std")
SUMMARY_METRICS = (*METRICS, "two_groups", "near_peak_1", "near_peak_2")
EE_LABELS = {"individual_random_walk": "individual random walk", "baseline_ee": "baseline EE",
             "affinity_ee": "EE with affinity bias", "biobjective_ee": "bi-objective EE"}


def consensus_bound(scenario: str, w: float, n_robots: int = 20) -> float:
    """max over x of N ((1 - w) f(x) + w g(x)): the best total of a one-genome swarm
    (:func:`swarm_ta_env.pareto.unilateral.consensus_point`)."""
    from swarm_ta_env.pareto.unilateral import consensus_point

    return float(n_robots * consensus_point(scenario, w)[1])


def best_total(scenario: str, w: float) -> float:
    """F*(w) of the exact Pareto front (NaN without the pareto module)."""
    try:
        from swarm_ta_env.pareto import best_total as bt
    except ImportError:
        return math.nan
    return float(bt(scenario, w, n_robots=20))


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and 95% t interval of each metric per (scenario, w, algorithm, regime, mode)."""
    keys = list(dict.fromkeys((r["scenario"], r["w"], r["algorithm"], r["regime"], r["mode"]) for r in rows))
    out = []
    for key in keys:
        sel = [r for r in rows if (r["scenario"], r["w"], r["algorithm"], r["regime"], r["mode"]) == key]
        entry: dict[str, Any] = dict(zip(("scenario", "w", "algorithm", "regime", "mode"), key, strict=True))
        entry["runs"] = len(sel)
        for tag in ("reward", "symmetry", "trainer"):
            entry[tag] = sel[0].get(tag)
        entry.update(ci_columns(sel, [m for m in SUMMARY_METRICS if m in sel[0]]))
        out.append(entry)
    return out


def _fmt(e: dict[str, Any], m: str, digits: int = 2) -> str:
    if m not in e or e[m] is None or (isinstance(e[m], float) and math.isnan(e[m])):
        return "n/a"
    return f"{e[m]:.{digits}f} [{e[m + '_ci_low']:.{digits}f}, {e[m + '_ci_high']:.{digits}f}]"


def _label(e: dict[str, Any]) -> str:
    return EE_LABELS.get(e["algorithm"], e["algorithm"])


def conclusion(summary: list[dict[str, Any]], scenario: str = "scenario2", w: float = 0.5) -> str:
    """The plain answer for one cell: does any learned policy reach bi-objective EE, and why."""
    cell = [e for e in summary if e["scenario"] == scenario and e["w"] == w]
    ee = next((e for e in cell if e["algorithm"] == "biobjective_ee"), None)
    learned = [e for e in cell if e["regime"] != "EE (no training)"]
    if ee is None or not learned:
        return ""
    best = max(learned, key=lambda e: e["mean_total"])
    best_peak = max(learned, key=lambda e: e["peak_total"])
    splitters = [e for e in learned if e["two_groups"] >= 0.5]
    bound, fstar = consensus_bound(scenario, w), best_total(scenario, w)
    if best["mean_total"] >= ee["mean_total"]:
        verdict = "yes"
    elif best["mean_total_ci_high"] < ee["mean_total_ci_low"]:
        verdict = "no"
    else:
        verdict = "not significantly below (95% CIs overlap), lower on average"
    text = [f"**{scenario}, w = {w:g}: {verdict}.** The best learned policy by mean "
            f"total, {_label(best)} ({best['regime']}, {best['mode']} action), reaches "
            f"{best['mean_total']:.2f} [{best['mean_total_ci_low']:.2f}, {best['mean_total_ci_high']:.2f}] "
            f"against bi-objective EE's {ee['mean_total']:.2f} [{ee['mean_total_ci_low']:.2f}, "
            f"{ee['mean_total_ci_high']:.2f}]; best learned peak total {best_peak['peak_total']:.2f} "
            f"({_label(best_peak)}, {best_peak['regime']}, {best_peak['mode']}) against "
            f"{ee['peak_total']:.2f}.",
            f"Why: a swarm whose robots share one genome can total at most {bound:.2f} here "
            f"(consensus bound), F*(w) = {fstar:.2f} needs a division of labour. Bi-objective EE "
            f"ends in two groups in {100 * ee['two_groups']:.0f}% of its runs (final genome std "
            f"{ee['final_genome_std']:.3f}). "]
    if splitters:
        names = ", ".join(f"{_label(e)} ({e['regime']}, {e['mode']}: {100 * e['two_groups']:.0f}%)"
                          for e in splitters)
        text[-1] += f"Learned policies that split in at least half of their runs: {names}."
    else:
        top = max(learned, key=lambda e: e["two_groups"])
        text[-1] += (f"No learned policy splits in half of its runs (the most: {_label(top)}, "
                     f"{top['regime']}, {top['mode']}, {100 * top['two_groups']:.0f}%; final genome std "
                     f"{top['final_genome_std']:.3f}): they gather at one genome, where the total is at "
                     f"most the consensus bound (best learned mean total {best['mean_total']:.2f} <= "
                     f"{bound:.2f}; their peaks above it are the transient of the spread initial "
                     "genomes), while bi-objective EE's two groups hold it above the bound.")
    return "\n\n".join(text)


def markdown(summary: list[dict[str, Any]], training: dict[str, dict[str, Any]], cfg: dict[str, Any],
             wall_s: float, train_wall_s: float) -> str:
    """The ``rl_vs_ee.md`` section."""
    lines = ["## Learned policies vs embodied evolution (`rl_vs_ee`: cooperative MARL and neuroevolution)",
             "",
             "The grid (scenario 2, w = 0.5): MAPPO and IPPO trained on each reward (individual Pi_n, team "
             "T = mean of the local rewards, difference D_n = G - G_{-n}; `swarm_ta_env.envs.rewards`) with "
             "each symmetry breaker (no code, a random per-robot code, an evenly spaced code (k + 0.5) / N "
             "over a random permutation, or one parameter set per robot), and CMA-ES evolving one shared MLP "
             "on team fitness (without and with the even code); all act on the genome only, all at the same "
             "budget in robot transitions. Every learned policy is trained in sync mode (one decision "
             "per control loop) and tested like the EE algorithms: async mode, "
             f"{cfg['duration_s']:g} s, {cfg['seeds']} seeds (the same for every policy), mean [95% CI]. "
             "MAPPO: critic on local features + the global state; IPPO: local critic; the actor sees one "
             "robot's local features (and its code) only. Budget: "
             f"{_budget(cfg):,} "
             "robot transitions per cell model (MARL: iterations x envs x loops x N; CMA-ES: popsize x "
             f"{cfg.get('cmaes_episode_s', 0):g} s episodes x the loops the engine counted), twice that on "
             "random landscapes; the MARL curves flatten within it (`rl_vs_ee_curves.png`), CMA-ES's still "
             "rise. Regime (a): trained on the cell; (b): trained on random landscapes only, never on a "
             "paper cell. Action: the mean, or sampled from the policy's Gaussian (CMA-ES: deterministic). "
             "Near peak k of f: share of robots within 0.1 of f's k-th highest peak at the end. "
             f"Two groups (fraction of runs), the project's one definition: {TWO_GROUPS_DEFINITION}. "
             "Consensus bound: "
             "the best total with one shared genome. Mean total fitness is a time average over the "
             "episode; peak total F(t*) its maximum; optimality gap = F*(w) - peak total.", ""]
    grid_cells = {tuple(c) for key in ("grid_cells", "control_cells") for c in cfg.get(key, ())}
    lines += analytic_answer(sorted(grid_cells, key=lambda c: c[0], reverse=True))
    for scen, w in dict.fromkeys((e["scenario"], e["w"]) for e in summary):
        if (scen, w) in grid_cells:
            lines += pivot_table(summary, scen, w) + grid_table(summary, scen, w)
            continue
        lines += [f"### {scen}, w = {w:g}, F*(w) = {best_total(scen, w):.2f}, consensus bound = "
                  f"{consensus_bound(scen, w):.2f}", "",
                  "| policy | regime | action | peak total | mean total / s | optimality gap | "
                  "final genome std | two groups |", "|---|---|---|---|---|---|---|---|"]
        for e in summary:
            if (e["scenario"], e["w"]) == (scen, w):
                lines.append(f"| {_label(e)} | {e['regime']} | {e['mode']} | {_fmt(e, 'peak_total')} | "
                             f"{_fmt(e, 'mean_total')} | {_fmt(e, 'optimality_gap')} | "
                             f"{_fmt(e, 'final_genome_std', 3)} | {_fmt(e, 'two_groups')} |")
        lines.append("")
    if any((e["scenario"], e["w"]) == ("scenario2", 0.5) for e in summary):
        lines += ["### Does any learned policy reach bi-objective EE in scenario 2 at w = 0.5?", "",
                  conclusion(summary), ""]
    lines += ["### Training", "",
              "| model | trained on | robot transitions | wall time (s) | transitions / s (SB3: rollout "
              "only; MARL: whole training loop) |",
              "|---|---|---|---|---|"]
    for name, t in training.items():
        lines.append(f"| {name} | {t['trained_on']} | {t['timesteps']:,} | {t['wall_s']:.0f} | "
                     f"{t['transitions_per_s']:,.0f} |")
    lines += ["", f"Wall time: {wall_s:.0f} s in all ({train_wall_s:.0f} s training or loading models), "
              f"{cfg.get('workers', 1)} worker processes (one torch and one numba thread each) on "
              f"{os.cpu_count()} cores; models found in DIR/models with matching settings are loaded, "
              "not trained. Learning curves: `rl_vs_ee_curves.png`.", ""]
    return "\n".join(lines)


def _budget(cfg: dict[str, Any]) -> int:
    """Robot transitions of one cell model: iterations x envs x loops per iteration x N."""
    return int(cfg.get("marl_iterations_fixed", 0) * cfg.get("n_envs", 0) * cfg.get("rollout_steps", 0)
               * cfg.get("n_robots", 20))


def analytic_answer(cells: list[tuple[str, float]]) -> list[str]:
    """Before training: the one-robot deviation answer of each grid cell
    (:mod:`swarm_ta_env.pareto.deviation`), what it predicts for each reward."""
    if not cells:
        return []
    from swarm_ta_env.pareto.deviation import deviation_cell, markdown_table

    rows = [deviation_cell(scen, w, model) for scen, w in cells for model in ("well-mixed", "local")]
    return ["### Before training: the analytic answer", "",
            "Every robot at the consensus x_c; one robot moves to x'. Delta G: the team objective's "
            "change (a total over robots); the team reward pays the mover Delta G / N, the difference "
            "reward Delta G, the individual reward Delta Pi_n (`swarm-ta deviation`; the full table and "
            "its formulas are in the report's section of that name).", "", markdown_table(rows), ""]


def pivot_table(summary: list[dict[str, Any]], scen: str, w: float) -> list[str]:
    """Reward x symmetry breaker, one cell per algorithm: mean total (mean action) and the share
    of runs in two groups, so what blocks a split reads off one table."""
    cell = [e for e in summary if (e["scenario"], e["w"]) == (scen, w) and e["regime"] == "(a) this cell"
            and e["mode"] == "mean" and e.get("reward")]
    algos = list(dict.fromkeys(str(e["algorithm"]).split("_")[0] for e in cell))
    syms = [s for s in ("none", "random", "even", "unshared") if any(e.get("symmetry") == s for e in cell)]
    if not cell or not syms:
        return []
    lines = [f"#### {scen}, w = {w:g}: mean total (two groups) by reward and symmetry breaker", "",
             "| algorithm | reward | " + " | ".join(syms) + " |", "|---|---|" + "---|" * len(syms)]
    for algo in algos:
        for reward in ("individual", "team", "difference"):
            row = []
            for sym in syms:
                e = next((e for e in cell if str(e["algorithm"]).startswith(algo + "_")
                          and e.get("reward") == reward and e.get("symmetry") == sym), None)
                row.append("-" if e is None else f"{e['mean_total']:.2f} ({100 * e['two_groups']:.0f}%)")
            if any(r != "-" for r in row):
                lines.append(f"| {algo} | {reward} | " + " | ".join(row) + " |")
    ee = next((e for e in summary
               if (e["scenario"], e["w"]) == (scen, w) and e["algorithm"] == "biobjective_ee"), None)
    if ee is not None:
        lines += ["", f"Bi-objective EE: {ee['mean_total']:.2f} ({100 * ee['two_groups']:.0f}%); "
                      f"consensus bound {consensus_bound(scen, w):.2f}, F*(w) = {best_total(scen, w):.2f}."]
    return [*lines, ""]


def grid_table(summary: list[dict[str, Any]], scen: str, w: float) -> list[str]:
    """The grid's table of one cell: EE first, then each learned policy with its training
    reward, symmetry breaker and action mode."""
    cell = [e for e in summary if (e["scenario"], e["w"]) == (scen, w)]
    lines = [f"### {scen}, w = {w:g}: the grid (F*(w) = {best_total(scen, w):.2f}, consensus bound = "
             f"{consensus_bound(scen, w):.2f})", "",
             "| policy | reward | symmetry breaker | regime | action | mean total / s | optimality gap | "
             "final genome std | near peak 1 of f | near peak 2 of f | two groups |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in cell:
        reward = e.get("reward") or "-"
        sym = e.get("symmetry") or "-"
        lines.append(f"| {_label(e)} | {reward} | {sym} | {e['regime']} | {e['mode']} | "
                     f"{_fmt(e, 'mean_total')} | {_fmt(e, 'optimality_gap')} | "
                     f"{_fmt(e, 'final_genome_std', 3)} | {_fmt(e, 'near_peak_1')} | "
                     f"{_fmt(e, 'near_peak_2')} | {_fmt(e, 'two_groups')} |")
    return [*lines, ""]


def plot_cells(summary: list[dict[str, Any]], path: Path) -> Path:
    """Mean total with 95% CIs of every policy, one panel per cell; dashed: consensus bound."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = list(dict.fromkeys((e["scenario"], e["w"]) for e in summary))
    n = max(len([e for e in summary if (e["scenario"], e["w"]) == c]) for c in cells)
    fig, axes = plt.subplots(1, len(cells), figsize=(5.5 * len(cells), 0.28 * n + 1.5), squeeze=False)
    for ax, (scen, w) in zip(axes[0], cells, strict=True):
        es = [e for e in summary if (e["scenario"], e["w"]) == (scen, w)]
        y = np.arange(len(es))
        mean = np.array([e["mean_total"] for e in es])
        err = np.array([[e["mean_total"] - e["mean_total_ci_low"] for e in es],
                        [e["mean_total_ci_high"] - e["mean_total"] for e in es]])
        colors = ["C0" if e["regime"] == "EE (no training)"
                  else ("C1" if e["regime"].startswith("(a)") else "C2") for e in es]
        ax.barh(y, mean, xerr=err, color=colors, capsize=2)
        ax.set_yticks(y, [_label(e) if e["regime"] == "EE (no training)" else
                          f"{_label(e)} {e['regime'][:3]} {e['mode']}" for e in es], fontsize=7)
        ax.axvline(consensus_bound(scen, w), color="k", ls="--", lw=1, label="consensus bound")
        ax.set_xlabel("mean total fitness / s")
        ax.set_title(f"{scen}, w = {w:g}")
        ax.invert_yaxis()
        ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


CURVE_PANELS = ("individual", "team", "difference", "cmaes")
SYMMETRY_COLORS = {"none": "C0", "random": "C1", "even": "C2", "unshared": "C3", "onehot": "C4"}


def plot_curves(training: dict[str, dict[str, Any]], path: Path) -> Path:
    """Learning curves against robot transitions: one row per training cell (and one for the
    random landscapes), one panel per training reward (each in its own units: Pi, T or D per
    robot loop) and one for CMA-ES (team fitness per robot); colour = symmetry breaker, solid
    MAPPO, dashed IPPO, dotted others."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = list(dict.fromkeys(name.split(" / ")[-1] for name in training))
    size = (4.2 * len(CURVE_PANELS), 2.9 * len(cells))
    fig, axes = plt.subplots(len(cells), len(CURVE_PANELS), figsize=size, squeeze=False, sharex="row")
    for name, t in training.items():
        c = t.get("curve") or {}
        if not c.get("reward"):
            continue
        row = cells.index(name.split(" / ")[-1])
        panel = "cmaes" if t.get("trainer") == "cmaes" else t.get("reward", "individual")
        ax = axes[row][CURVE_PANELS.index(panel)]
        style = {"mappo": "-", "ippo": "--"}.get(t.get("algo", ""), ":")
        sym = "unshared" if t.get("share") is False else t.get("code", "none")
        ax.plot(c["robot_transitions"], c["reward"], style, color=SYMMETRY_COLORS.get(sym, "k"), lw=1,
                label=f"{t.get('algo', '?')}, {sym}" + ("" if t.get("messages") is not True else ", msg"))
    units = {"individual": "Pi per robot loop", "team": "T per robot loop", "difference": "D per robot loop",
             "cmaes": "team fitness / N per episode"}
    for r, cell in enumerate(cells):
        for k, panel in enumerate(CURVE_PANELS):
            ax = axes[r][k]
            ax.set_title(f"{cell}: {panel if panel != 'cmaes' else 'CMA-ES (team)'}", fontsize=9)
            ax.set_ylabel(units[panel], fontsize=8)
            ax.grid(alpha=0.3)
            if ax.lines:
                ax.legend(fontsize=6, loc="lower right")
            else:
                ax.set_axis_off()
        axes[r][0].set_xlabel("robot transitions", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def rerender(out: str | Path) -> dict[str, str]:
    """Rewrite the tables, figures and markdown of a finished ``rl_vs_ee`` folder from its
    ``rl_vs_ee_runs.csv`` and ``rl_vs_ee_training.json`` (no training, no runs)."""
    import pandas as pd

    out = Path(out)
    saved = json.loads((out / "rl_vs_ee_training.json").read_text())
    frame = pd.read_csv(out / "rl_vs_ee_runs.csv")
    rows = [{k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items()}
            for r in frame.to_dict("records")]
    return write_outputs(out, rows, saved["training"], saved["config"], saved["wall_s"],
                         saved.get("train_wall_s", float("nan")))


def write_outputs(out: Path, rows: list[dict[str, Any]], training: dict[str, dict[str, Any]],
                  cfg: dict[str, Any], wall_s: float, train_wall_s: float) -> dict[str, str]:
    """Write the CSVs, both figures, the markdown and the training JSON; return their paths."""
    import pandas as pd

    summary = summarise(rows)
    paths = {"runs": out / "rl_vs_ee_runs.csv", "summary": out / "rl_vs_ee_summary.csv",
             "figure": out / "rl_vs_ee.png", "curves": out / "rl_vs_ee_curves.png",
             "markdown": out / "rl_vs_ee.md", "training": out / "rl_vs_ee_training.json"}
    pd.DataFrame(rows).to_csv(paths["runs"], index=False)
    pd.DataFrame(summary).to_csv(paths["summary"], index=False)
    plot_cells(summary, paths["figure"])
    plot_curves(training, paths["curves"])
    write_bytes_atomic(paths["markdown"], markdown(summary, training, cfg, wall_s, train_wall_s).encode())
    paths["training"].write_text(json.dumps({"config": cfg, "training": training, "wall_s": wall_s,
                                             "train_wall_s": train_wall_s}, indent=2, default=str))
    return {k: str(v) for k, v in paths.items()}
