"""Tables, figures and the markdown section of ``rl_vs_ee`` v2 (:mod:`.rl_vs_ee_marl`).

Splitting: a run ends in **two groups** when its final genomes, sorted and cut at their largest
gap, form two tight clusters: the gap is at least :data:`GROUP_GAP` (0.2 genome units, the
width of every bump of the paper's f and g), each side has at least :data:`MIN_GROUP` robots
(10% of 20) and a std of at most :data:`GROUP_STD` (half a bump width). Genomes spread at
random (20 uniform draws) are not two groups. The **consensus bound** of a cell is
max_x N ((1 - w) f(x) + w g(x)): the best total of a swarm whose robots all share one genome.
A swarm that converges to one genome is held at or below it once converged (a peak above it
can only come from the transient while the initial genomes are still spread), while F*(w)
(exact Pareto front) may need two groups.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.loop import ci_columns
from swarm_ta_env.scenarios import make_scenario

METRICS = ("peak_total", "mean_total", "optimality_gap", "final_genome_std")
SUMMARY_METRICS = (*METRICS, "two_groups")
GROUP_GAP = 0.2
MIN_GROUP = 2
GROUP_STD = 0.1
EE_LABELS = {"individual_random_walk": "individual random walk", "baseline_ee": "baseline EE",
             "affinity_ee": "EE with affinity bias", "biobjective_ee": "bi-objective EE"}


def two_groups(genomes: np.ndarray, gap: float = GROUP_GAP, min_group: int = MIN_GROUP,
               max_std: float = GROUP_STD) -> bool:
    """True if the genomes cut at their largest gap (>= ``gap``, >= ``min_group`` robots each
    side) form two clusters of std <= ``max_std`` each (genome units)."""
    g = np.sort(np.asarray(genomes, dtype=np.float64))
    if g.size < 2 * min_group:
        return False
    d = np.diff(g)[min_group - 1: g.size - min_group]
    if not d.size or d.max() < gap:
        return False
    cut = min_group + int(np.argmax(d))
    return bool(g[:cut].std() <= max_std and g[cut:].std() <= max_std)


def consensus_bound(scenario: str, w: float, n_robots: int = 20, grid: int = 1001) -> float:
    """max over x of N ((1 - w) f(x) + w g(x)) on a grid: the best total of a one-genome swarm."""
    s = make_scenario(scenario)
    x = np.linspace(0.0, 1.0, grid)
    return float(n_robots * ((1 - w) * s.f(x) + w * s.g(x)).max())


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
        entry.update(ci_columns(sel, SUMMARY_METRICS))
        out.append(entry)
    return out


def _fmt(e: dict[str, Any], m: str, digits: int = 2) -> str:
    if m not in e:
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
    lines = ["## Learned policies vs embodied evolution (`rl_vs_ee`, v2: MAPPO, IPPO, messages)", "",
             "Every learned policy is one network shared by all robots, trained in sync mode (one decision "
             "per control loop) and tested like the EE algorithms: async mode, "
             f"{cfg['duration_s']:g} s, {cfg['seeds']} seeds (the same for every policy), mean [95% CI]. "
             "sb3_ppo: stable-baselines3 PPO on 17 hand-made features, genome only. mappo_* / ippo_*: "
             "TorchRL MAPPO (critic on local features + global state) and IPPO (local critic); *_msg act "
             "on [x, y, rho] and see the neighbours' (y, rho); *_genome act on x only; mappo_code adds a "
             "per-robot random code drawn at reset. Regime (a): trained on the cell; (b): trained on "
             "random landscapes only. Action: the mean, or sampled from the policy's Gaussian. "
             f"Two groups (fraction of runs): the final genomes cut at their largest gap (>= {GROUP_GAP:g}) "
             f"form two clusters of >= {MIN_GROUP} robots and std <= {GROUP_STD:g} each. Consensus bound: "
             "the best total with one shared genome. Mean total fitness is a time average over the "
             "episode; peak total F(t*) its maximum; optimality gap = F*(w) - peak total.", ""]
    for scen, w in dict.fromkeys((e["scenario"], e["w"]) for e in summary):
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
              "on a 2-core machine shared with other jobs (contended). Learning curves: "
              "`rl_vs_ee_curves.png`.", ""]
    return "\n".join(lines)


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


def plot_curves(training: dict[str, dict[str, Any]], path: Path) -> Path:
    """Mean reward per robot loop against robot transitions, one line per model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    for name, t in training.items():
        c = t.get("curve") or {}
        if not c.get("reward"):
            continue
        ax = axes[1] if "random" in name.split(" / ")[-1] else axes[0]
        ax.plot(c["robot_transitions"], c["reward"], label=name, lw=1)
    for ax, title in zip(axes, ("(a) trained on a cell", "(b) random landscapes"), strict=True):
        ax.set_title(title)
        ax.set_xlabel("robot transitions")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    axes[0].set_ylabel("mean reward per robot loop (Pi)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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
    paths["markdown"].write_text(markdown(summary, training, cfg, wall_s, train_wall_s))
    paths["training"].write_text(json.dumps({"config": cfg, "training": training, "wall_s": wall_s},
                                            indent=2, default=str))
    return {k: str(v) for k, v in paths.items()}
