"""Ablation 4, the affinity bias's reading and scale (``abl_affinity``, ``abl_split_reference``):
numbers and verdict."""

from __future__ import annotations

from typing import Any

import pandas as pd

from benchmarks.experiments.ablations.stats import fisher_greater, frac_text, mean_half, pm
from benchmarks.experiments.ablations.verdict import CONFIRMED, REFUTED, Verdict


def split_numbers(df: pd.DataFrame, by: str) -> dict[str, dict[str, Any]]:
    """Per group: two-group runs k / n, final genome std and final xbar (mean, half)."""
    return {k: {"k": int(g["two_groups_final"].sum()), "n": len(g),
                "std": mean_half(g["final_genome_std"]), "xbar": mean_half(g["final_xbar"]),
                "collapsed": int(g["collapsed"].sum()) if "collapsed" in g else 0}
            for k, g in df.groupby(by)}


SCALE_ARMS = {"scale1": 1.0, "scale0_3": 0.3, "scale0_1": 0.1, "scale0_03": 0.03, "scale0_01": 0.01}
READING_ARMS = {"squared": "squared distance exp(-(x_n - x_m)^2)",
                "literal": "literal exp(-(x_n + x_m))",
                "biased": "copy only when the biased max Pi'_m beats Pi_n",
                "biased_scale0_1": "biased copy condition at scale 0.1"}


def affinity_verdict(n: dict[str, dict[str, Any]], eid: str = "abl_affinity") -> Verdict:
    """Confirmed if some scale <= 0.1 splits >= 50% of the runs, significantly more than
    scale 1 (Fisher p < 0.05); else refuted, naming the readings that split that way."""
    ref = n["scale1"]

    def splits(arm: str) -> bool:
        a = n[arm]
        return a["k"] >= 0.5 * a["n"] and fisher_greater(a["k"], a["n"], ref["k"], ref["n"]) < 0.05
    ev = ("two groups at the end (gap >= 0.2, >= 2 robots a side): "
          + ", ".join(f"scale {s:g} {frac_text(n[a]['k'], n[a]['n'])}"
                      for a, s in SCALE_ARMS.items() if a in n)
          + f"; final genome std at scale 1 {pm(ref['std'], 3)}, at 0.01 "
          + (pm(n["scale0_01"]["std"], 3) if "scale0_01" in n else "-") + ".")
    reason = "the affinity factor at scale 1 is a weak bias"
    if any(splits(a) for a, s in SCALE_ARMS.items() if a in n and s <= 0.1):
        return Verdict("affinity", eid, reason, CONFIRMED, ev)
    good = [a for a in READING_ARMS if a in n and splits(a)]
    better = "; ".join(f"{READING_ARMS[a]} splits {frac_text(n[a]['k'], n[a]['n'])} of the runs, final "
                       f"xbar {pm(n[a]['xbar'])} (the paper: about 0.5)" for a in good)
    if better:
        better = "the reading of Algorithm 3's lines 6-7, not the scale: " + better
    return Verdict("affinity", eid, reason, REFUTED, ev, better)
