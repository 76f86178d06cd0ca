"""The first ``rl_vs_ee`` (SB3 PPO against the paper's four EE algorithms, in two regimes), kept as
a library: :func:`run_rl_vs_ee` (about 10-20 min on 2 cores; ``QUICK``: a few minutes), and
:class:`BenchmarkConfig` / :func:`ensure_model`, which :mod:`.rl_vs_ee_jobs` uses to train the
``sb3_ppo`` variant of ``swarm-ta rl-vs-ee`` (:mod:`.rl_vs_ee_marl`).

Regimes (every number in the outputs says which one it comes from):

- ``(a) fixed``: one PPO model per cell, trained on the very scenario and w it is tested on
  (scenario1 and scenario2, w in {0.2, 0.5, 0.8}). An upper reference: the model can
  memorise where that landscape's optimum lies.
- ``(b) random``: ONE PPO model trained on randomly drawn landscapes
  (:mod:`agents.learned.landscapes`: 1-3 bump f, 1 bump g, random w), never on the paper's
  scenarios, and tested on all six cells. It does not see w; it must adapt from Pi feedback.
  It is tested twice: with its mean action and with actions sampled from its Gaussian
  (:mod:`agents.learned.policy`).

Training runs in sync mode (:mod:`agents.learned.vec_env`); every algorithm is then tested the
same way: :func:`agents.loop.run_episodes` in the paper's async mode, 60 s, 20 seeds (the
same seeds for every algorithm), metrics peak total F(t*), mean total fitness per second and
the optimality gap F*(w) - F(t*) (:func:`swarm_ta_env.pareto.optimality_gap`), each with a
95% t confidence interval. Writes DIR/rl_vs_ee.md (a section the report can include),
DIR/rl_vs_ee.png, DIR/rl_vs_ee_runs.csv (one row per run), DIR/rl_vs_ee_summary.csv and the
models under DIR/models/ (reused by later runs unless ``retrain``).
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.loop import ci_columns, run_episodes
from agents.registry import PAPER_ALGORITHMS
from swarm_ta_env.config import WorldConfig, check_range

CELLS: tuple[tuple[str, float], ...] = tuple((s, w) for s in ("scenario1", "scenario2")
                                             for w in (0.2, 0.5, 0.8))
METRICS = ("peak_total", "mean_total", "optimality_gap")
PPO_FIXED, PPO_RANDOM, PPO_RANDOM_MEAN = "ppo (a) fixed", "ppo (b) random", "ppo (b) random, mean action"
LABELS = {"individual_random_walk": "individual random walk", "baseline_ee": "baseline EE",
          "affinity_ee": "EE with affinity bias", "biobjective_ee": "bi-objective EE",
          PPO_FIXED: "PPO (a): trained on this cell, mean action",
          PPO_RANDOM: "PPO (b): random landscapes, sampled actions",
          PPO_RANDOM_MEAN: "PPO (b): random landscapes, mean action"}


@dataclass(frozen=True)
class BenchmarkConfig:
    """Sizes of the benchmark (defaults: the full run)."""

    seeds: int = 20
    timesteps_fixed: int = 2_000_000
    timesteps_random: int = 8_000_000
    n_envs: int = 16
    train_seed: int = 0
    duration_s: float = 60.0

    def __post_init__(self) -> None:
        check_range("seeds", self.seeds, 2, integer=True)
        check_range("timesteps_fixed", self.timesteps_fixed, 1, integer=True)
        check_range("timesteps_random", self.timesteps_random, 1, integer=True)
        check_range("n_envs", self.n_envs, 1, integer=True)
        check_range("train_seed", self.train_seed, 0, integer=True)
        check_range("duration_s", self.duration_s, 1.0)


QUICK = BenchmarkConfig(seeds=5, timesteps_fixed=200_000, timesteps_random=400_000, n_envs=8,
                        duration_s=20.0)


def _model_path(models: Path, scenario: str | None, w: float | None) -> Path:
    return models / ("ppo_random_landscapes.zip" if scenario is None else f"ppo_{scenario}_w{w:g}.zip")


def ensure_model(models: Path, cfg: BenchmarkConfig, scenario: str | None, w: float | None,
                  retrain: bool, progress: bool) -> tuple[Path, dict[str, Any]]:
    from agents.learned.policy import read_metadata
    from agents.learned.train import train
    from agents.learned.vec_env import TRAIN_WORLD

    path = _model_path(models, scenario, w)
    steps = cfg.timesteps_random if scenario is None else cfg.timesteps_fixed
    if path.is_file() and not retrain:
        meta = read_metadata(path)
        if meta.get("timesteps") == steps and meta.get("seed") == cfg.train_seed:
            return path, meta
    world = TRAIN_WORLD.replace(duration_s=cfg.duration_s)
    res = train("ppo", scenario or "scenario1", w if w is not None else 0.5, out=path,
                timesteps=steps, seed=cfg.train_seed, n_envs=cfg.n_envs,
                landscapes="random" if scenario is None else None, world=world, progress=progress)
    return path, res.metadata


def run_rl_vs_ee(out: str | Path, config: BenchmarkConfig | None = None, *, retrain: bool = False,
                 progress: bool = True) -> dict[str, Any]:
    """Train (or reuse) the PPO models, test everything on the six cells, write the outputs.

    Returns {"rows": per-run dicts, "summary": per (regime, algorithm, cell) mean/CI dicts,
    "training": per-model metadata, "adapter": adapter throughput, "paths": written files}.
    """
    from agents.learned.vec_env import measure_adapter_throughput

    cfg = config or BenchmarkConfig()
    out = Path(out)
    models = out / "models"
    models.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    training: dict[str, dict[str, Any]] = {}
    random_path, training["random landscapes"] = ensure_model(models, cfg, None, None, retrain, progress)
    fixed_paths: dict[tuple[str, float], Path] = {}
    for scen, w in CELLS:
        fixed_paths[(scen, w)], training[f"{scen} w={w:g}"] = ensure_model(models, cfg, scen, w, retrain,
                                                                            progress)
    world = WorldConfig(duration_s=cfg.duration_s)
    rows: list[dict[str, Any]] = []
    for scen, w in CELLS:
        runs: list[tuple[str, str, str, dict[str, Any]]] = [
            (a, "EE (no training)", a, {}) for a in PAPER_ALGORITHMS]
        runs += [(PPO_FIXED, "(a) trained on this cell", f"sb3:{fixed_paths[(scen, w)]}",
                  {"deterministic": True}),
                 (PPO_RANDOM, "(b) trained on random landscapes", f"sb3:{random_path}",
                  {"deterministic": False}),
                 (PPO_RANDOM_MEAN, "(b) trained on random landscapes", f"sb3:{random_path}",
                  {"deterministic": True})]
        for name, regime, algorithm, kwargs in runs:
            res = run_episodes(algorithm, scen, w, cfg.seeds, world, policy_kwargs=kwargs)
            for i, seed in enumerate(res.seeds):
                rows.append({"algorithm": name, "regime": regime, "scenario": scen, "w": w, "seed": seed,
                             **{m: float(res.metrics[m][i]) for m in METRICS if m in res.metrics}})
        if progress:
            print(f"tested {scen} w={w:g} ({time.perf_counter() - t0:.0f} s so far)", file=sys.stderr)
    summary = summarise(rows)
    adapter = measure_adapter_throughput(n_envs=cfg.n_envs)
    paths = write_outputs(out, rows, summary, training, adapter, cfg)
    return {"rows": rows, "summary": summary, "training": training, "adapter": adapter,
            "paths": paths, "wall_s": time.perf_counter() - t0}


def summarise(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean and 95% CI of each metric per (algorithm, regime, scenario, w)."""
    keys = sorted({(r["scenario"], r["w"], r["algorithm"], r["regime"]) for r in rows},
                  key=lambda k: (k[0], k[1], list(LABELS).index(k[2])))
    out = []
    for scen, w, algo, regime in keys:
        sel = [r for r in rows if (r["scenario"], r["w"], r["algorithm"]) == (scen, w, algo)]
        entry: dict[str, Any] = {"scenario": scen, "w": w, "algorithm": algo, "regime": regime}
        entry.update(ci_columns(sel, METRICS))
        out.append(entry)
    return out


def _best_total(scen: str, w: float) -> float:
    """F*(w) of the paper's 20-robot swarm (exact front, cached)."""
    from swarm_ta_env.pareto import best_total

    return float(best_total(scen, w, n_robots=20))


def _ci_text(entry: dict[str, Any], m: str) -> str:
    """``mean [ci_low, ci_high]`` of metric ``m`` of a summary entry, or n/a."""
    if m not in entry:
        return "n/a"
    return f"{entry[m]:.2f} [{entry[m + '_ci_low']:.2f}, {entry[m + '_ci_high']:.2f}]"


def markdown(summary: list[dict[str, Any]], training: dict[str, dict[str, Any]],
             adapter: dict[str, float], cfg: BenchmarkConfig) -> str:
    """The DIR/rl_vs_ee.md section."""
    lines = [
        "## Learned policies vs embodied evolution (`rl_vs_ee`)", "",
        f"PPO with one network shared by all robots, trained in sync mode, tested like the EE "
        f"algorithms: async mode, {cfg.duration_s:g} s, {cfg.seeds} seeds (the same for every "
        "algorithm), mean [95% CI]. Regime **(a)**: a model trained on the very cell it is "
        "tested on (meant as an upper reference: it can memorise where the optimum lies; not a "
        "bound, since PPO may settle in a local optimum). Regime **(b)**: "
        "one model trained only on random Gaussian-mixture landscapes with random w "
        "(`agents/learned/landscapes.py`); it never saw these scenarios and never sees w, and is "
        "tested with its mean action and with actions sampled from its Gaussian. "
        f"Training budgets: {cfg.timesteps_fixed:,} timesteps per (a) model, "
        f"{cfg.timesteps_random:,} for the (b) model (a timestep is one robot's control loop). "
        "Optimality gap = F*(w) - peak total, F*(w) from the exact Pareto front.", ""]
    for scen in dict.fromkeys(e["scenario"] for e in summary):
        for w in dict.fromkeys(e["w"] for e in summary if e["scenario"] == scen):
            lines += [f"### {scen}, w = {w:g}, F*(w) = {_best_total(scen, w):.2f}", "",
                      "| algorithm | regime | peak total | mean total / s | optimality gap |",
                      "|---|---|---|---|---|"]
            for e in summary:
                if e["scenario"] == scen and e["w"] == w:
                    lines.append(f"| {LABELS[e['algorithm']]} | {e['regime']} | "
                                 f"{_ci_text(e, 'peak_total')} | {_ci_text(e, 'mean_total')} | "
                                 f"{_ci_text(e, 'optimality_gap')} |")
            lines.append("")
    lines += ["### Training", "", "| model | timesteps | wall time (s) | rollout transitions / s |",
              "|---|---|---|---|"]
    for name, meta in training.items():
        lines.append(f"| PPO on {name} | {meta['timesteps']:,} | {meta['wall_s']:.0f} | "
                     f"{meta['rollout_transitions_per_s']:,.0f} |")
    lines += ["", f"Adapter alone (random actions, no network, {cfg.n_envs} envs x 20 robots): "
              f"{adapter['transitions_per_s']:,.0f} robot transitions / s.", ""]
    return "\n".join(lines)


def plot(summary: list[dict[str, Any]], path: Path) -> Path:
    """Bars per algorithm and w with 95% CIs: mean total and peak total, one column per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scens = list(dict.fromkeys(e["scenario"] for e in summary))
    algos = [a for a in LABELS if any(e["algorithm"] == a for e in summary)]
    fig, axes = plt.subplots(2, len(scens), figsize=(6.5 * len(scens), 7.8), squeeze=False)
    for col, scen in enumerate(scens):
        ws = list(dict.fromkeys(e["w"] for e in summary if e["scenario"] == scen))
        for row, m in enumerate(("mean_total", "peak_total")):
            ax = axes[row, col]
            width = 0.8 / len(algos)
            for k, algo in enumerate(algos):
                es = [next(e for e in summary if (e["scenario"], e["w"], e["algorithm"]) == (scen, w, algo))
                      for w in ws]
                mean = np.array([e[m] for e in es])
                err = np.array([[e[m] - e[m + "_ci_low"] for e in es],
                                [e[m + "_ci_high"] - e[m] for e in es]])
                ax.bar(np.arange(len(ws)) + (k - (len(algos) - 1) / 2) * width, mean, width, yerr=err,
                       capsize=2, label=LABELS[algo], hatch="//" if algo.startswith("ppo") else None)
            if m == "peak_total":
                for i, w in enumerate(ws):
                    ax.hlines(_best_total(scen, w), i - 0.45, i + 0.45, colors="k", linestyles="--",
                              label="F*(w)" if i == 0 else None)
            ax.set_xticks(range(len(ws)), [f"w = {w:g}" for w in ws])
            lo = min(e[m + "_ci_low"] for e in summary if e["scenario"] == scen)
            ax.set_ylim(max(0.0, lo - 1.0), None)
            ax.set_title(f"{scen}: {'mean total fitness / s' if m == 'mean_total' else 'peak total F(t*)'}")
            ax.grid(axis="y", alpha=0.3)
    handles, labels = axes[-1, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize=8)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_outputs(out: Path, rows: list[dict[str, Any]], summary: list[dict[str, Any]],
                  training: dict[str, dict[str, Any]], adapter: dict[str, float],
                  cfg: BenchmarkConfig) -> dict[str, str]:
    """Write the CSVs, the figure and the markdown section; return their paths."""
    import pandas as pd

    paths = {"runs": out / "rl_vs_ee_runs.csv", "summary": out / "rl_vs_ee_summary.csv",
             "figure": out / "rl_vs_ee.png", "markdown": out / "rl_vs_ee.md",
             "training": out / "rl_vs_ee_training.json"}
    pd.DataFrame(rows).to_csv(paths["runs"], index=False)
    pd.DataFrame(summary).to_csv(paths["summary"], index=False)
    plot(summary, paths["figure"])
    paths["markdown"].write_text(markdown(summary, training, adapter, cfg))
    paths["training"].write_text(json.dumps({"training": training, "adapter": adapter}, indent=2,
                                            default=str))
    return {k: str(v) for k, v in paths.items()}
