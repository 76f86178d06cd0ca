"""Ablation 5, the initial genomes in Scenario 3.1 (``abl_initial``): numbers and verdict."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.ablations.stats import above, mean_half, pm
from benchmarks.experiments.ablations.verdict import AFF, BASE, CONFIRMED, IRW, OPEN, REFUTED, Verdict

SMALL_W = (0.0, 0.3)  # where the paper has the copying EE variants ahead of random walk (Fig. 12)


def initial_numbers(df: pd.DataFrame, w_range: tuple[float, float] = SMALL_W) -> dict[str, dict[str, Any]]:
    """Per arm: mean total per algorithm at w_range[0] <= w < w_range[1] (mean over w of the
    per-w means, with a normal 95% half-width), and random walk's margin over the best
    copying EE variant."""
    out = {}
    inside = (df["w"] >= w_range[0] - 1e-9) & (df["w"] < w_range[1] - 1e-9)
    for arm, d in df[inside].groupby("arm"):
        per = {a: [mean_half(g["mean_total"]) for _, g in d[d["algorithm"] == a].groupby("w")]
               for a in d["algorithm"].unique()}
        avg = {a: (float(np.mean([m for m, _ in v])), math.sqrt(sum(h * h for _, h in v)) / len(v))
               for a, v in per.items()}
        margins, halves = [], []
        for k in range(len(per[IRW])):
            best = max((BASE, AFF), key=lambda a, k=k: per[a][k][0])
            margins.append(per[IRW][k][0] - per[best][k][0])
            halves.append(math.hypot(per[IRW][k][1], per[best][k][1]))
        margin = (float(np.mean(margins)), math.sqrt(sum(h * h for h in halves)) / len(halves))
        out[arm] = {"means": avg, "margin": margin,
                    "xbar": mean_half(d[d["algorithm"] == IRW]["final_xbar"])}
    return out


MOVED_ARMS = {"init_high": "initial genomes U(0.3, 1)", "init_low": "initial genomes U(0, 0.7)",
              "shifted": "f's optima at 0.35 / 0.95, g's at 0.65"}


def initial_verdict(n: dict[str, dict[str, Any]], eid: str = "abl_initial") -> Verdict:
    """Confirmed if random walk's margin falls significantly in every moved arm; refuted if
    it falls significantly in none."""
    base = n["uniform"]["margin"]
    moved = [a for a in MOVED_ARMS if a in n]
    drops = [a for a in moved if above(base, n[a]["margin"])]
    ev = (f"random walk minus the best copying EE variant, mean total at w < 0.3: U(0, 1) start "
          f"{pm(base)}; " + "; ".join(f"{MOVED_ARMS[a]} {pm(n[a]['margin'])}" for a in moved)
          + "; random walk's final xbar: " + ", ".join(f"{a} {n[a]['xbar'][0]:.2f}" for a in n) + ".")
    reason = "g's optimum at 0.5 coincides with the mean of U(0, 1) initial genomes"
    if moved and len(drops) == len(moved):
        return Verdict("initial", eid, reason, CONFIRMED, ev)
    if not drops:
        return Verdict("initial", eid, reason, REFUTED, ev,
                       "random walk keeps its margin wherever the initial mean lies: its win does not "
                       "come from the coincidence")
    low = min(n[a]["margin"][0] for a in moved)
    return Verdict("initial", eid, reason, OPEN,
                   ev + f" The margin falls significantly in {len(drops)} of {len(moved)} moved arms; the "
                        f"smallest is {low:.2f} ({100 * low / base[0]:.0f}% of the U(0, 1) start's).")
