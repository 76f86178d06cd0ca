"""The report's "Scaling" section: experiments with a swarm-size axis (``grid.n_robots``, e.g.
``defs/scaling.toml``), per robot against N, and how close the large-N limit of the exact
front is to the max-plus DP where both run (SPEC section 9)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.report_blocks import Block
from benchmarks.experiments.tables import algorithm_order, label, summarize

SCALING_METRICS = ("gap_per_robot", "convergence_time", "final_genome_std", "two_groups")


def scaling_table(df: pd.DataFrame) -> pd.DataFrame:
    """Per scenario, w, algorithm and N: runs, and mean / 95% CI of the gap per robot
    (``optimality_gap / n_robots``), convergence time (s), final genome std and the share of
    runs whose final genomes form two groups."""
    if "optimality_gap" in df.columns:
        df = df.assign(gap_per_robot=df["optimality_gap"] / df["n_robots"])
    return summarize(df, SCALING_METRICS, ["scenario", "w", "algorithm", "n_robots"])


def limit_vs_dp(scenario: str, w: float) -> dict[str, Any]:
    """phi(w), the large-N per-robot optimum, beside F*(w) / N of the exact DP at N = 20 and at
    N = EXACT_MAX_N (the largest N where the experiments use the DP)."""
    from swarm_ta_env.pareto import EXACT_MAX_N, best_total, limit_optimum

    opt = limit_optimum(scenario, w)
    dp = {n: float(best_total(scenario, w, n)) / n for n in sorted({20, EXACT_MAX_N})}
    return {"limit": opt, "dp": dp, "exact_max_n": EXACT_MAX_N}


def _ci(r: pd.Series, m: str, digits: int) -> str:
    mean, hi = r.get(f"{m}_mean", np.nan), r.get(f"{m}_hi", np.nan)
    if not np.isfinite(mean):
        return ""
    return f"{mean:.{digits}f}" + (f" ± {hi - mean:.{digits}f}" if np.isfinite(hi) else "")


def scaling_blocks(results: list[Any]) -> list[Any]:
    """The section's blocks (none when no experiment varies N)."""
    sized = [r for r in results if "n_robots" in r.df.columns and r.df["n_robots"].nunique() > 1]
    if not sized:
        return []
    blocks = [Block("h2", "Scaling with the swarm size"),
              Block("p", "Arena side 2 sqrt(N / 20) m (the paper's 5 robots per m^2), every other "
                         "constant unchanged. Per robot: gap = F*(w)/N - F(t*)/N, with F*(w)/N from "
                         "the exact max-plus front up to the DP's largest N and from its large-N "
                         "limit phi(w) beyond; mean ± 95% CI over runs. Two groups: the final "
                         "genomes' best two-group split explains >= 80% of their variance, the "
                         "smaller group holds >= 10% of the robots, the means are >= 0.1 apart.")]
    for res in sized:
        t = scaling_table(res.df)
        for (scen, w), sub in t.groupby(["scenario", "w"], sort=True):
            rows = []
            for alg in algorithm_order(sub["algorithm"].unique()):
                for _, r in sub[sub["algorithm"] == alg].sort_values("n_robots").iterrows():
                    rows.append([label(alg), f"{int(r['n_robots']):,}", int(r["n"]),
                                 _ci(r, "gap_per_robot", 4), _ci(r, "convergence_time", 1),
                                 _ci(r, "final_genome_std", 3), _ci(r, "two_groups", 2)])
            blocks += [Block("h3", f"{res.definition.id}: {scen}, w = {w:g}"),
                       Block("table", header=["algorithm", "N", "runs", "gap per robot",
                                              "convergence time (s)", "final genome std",
                                              "two groups"], rows=rows)]
            blocks.append(Block("p", _limit_text(str(scen), float(w))))
    return blocks


def _limit_text(scenario: str, w: float) -> str:
    c = limit_vs_dp(scenario, w)
    opt = c["limit"]
    (a, b), (lam, _) = opt.atoms, opt.weights
    mix = (f"all robots at {a:.3f}" if a == b else
           f"{100 * lam:.1f}% of the robots at {a:.3f}, {100 * (1 - lam):.1f}% at {b:.3f}")
    dp = "; ".join(f"N = {n}: {v:.5f} (limit - DP = {opt.per_robot - v:.2e})" for n, v in c["dp"].items())
    return (f"Large-N limit of F*({w:g})/N: phi = {opt.per_robot:.5f} (within {opt.error:.1e} of the "
            f"true limit), reached by {mix}. The exact DP's F*/N: {dp}. phi bounds F*/N from above at "
            f"every N (it is the optimum of an infinite swarm), so beyond N = {c['exact_max_n']} the gap "
            f"per robot is measured against an upper bound of the exact front, which exceeds the DP "
            f"by the amounts above where both run.")
