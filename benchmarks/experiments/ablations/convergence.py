"""Ablation 3, the definition of convergence time (``abl_convergence``): numbers and verdict."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.experiments.ablations.stats import pm
from benchmarks.experiments.ablations.verdict import CONFIRMED, IRW, OPEN, REFUTED, Verdict

CONVERGENCE_DEFS = {"conv_f95": "F, 0.95 of the rise to the peak (SPEC)",
                    "conv_f90": "F, 0.9", "conv_f99": "F, 0.99",
                    "conv_smooth95": "F averaged over 1 s, 0.95",
                    "conv_final95": "F, 0.95 of the rise to the last-10-s level",
                    "conv_l95": "L alone, 0.95", "conv_g95": "G alone, 0.95",
                    "peak_time_s": "time of the peak t*"}


def convergence_numbers(df: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Per definition: mean time (s) per algorithm over every run, and random walk's slope
    over w (s per unit w, least squares over its runs) with a 95% CI."""
    out = {}
    for col in CONVERGENCE_DEFS:
        if col not in df:
            continue
        means = {a: float(np.nanmean(g[col])) for a, g in df.groupby("algorithm")}
        d = df[(df["algorithm"] == IRW) & np.isfinite(df[col])]
        fit = stats.linregress(d["w"], d[col])
        half = float(stats.t.ppf(0.975, len(d) - 2) * fit.stderr)
        out[col] = {"means": means, "slope": (float(fit.slope), half)}
    return out


def convergence_verdict(n: dict[str, dict[str, Any]], eid: str = "abl_convergence") -> Verdict:
    """The paper's shape: random walk slowest on average and a slope over w whose CI is above
    0. Confirmed if SPEC's definition lacks it and another has it; refuted if none has it."""
    def shape(d: dict[str, Any]) -> bool:
        return max(d["means"], key=d["means"].get) == IRW and d["slope"][0] - d["slope"][1] > 0
    ok = [c for c in n if shape(n[c])]
    ev = ("random walk's slope over w (s per unit w) and whether it is the slowest: "
          + "; ".join(f"{CONVERGENCE_DEFS[c]}: {pm(n[c]['slope'], 1)}"
                      f"{'' if max(n[c]['means'], key=n[c]['means'].get) == IRW else ' (not slowest)'}"
                      for c in n) + ".")
    reason = "our convergence definition (threshold, quantity) differs from the paper's"
    if "conv_f95" in ok:
        return Verdict("convergence", eid, reason, OPEN,
                       ev + " SPEC's definition already gives the paper's shape.")
    if ok:
        return Verdict("convergence", eid, reason, CONFIRMED,
                       ev + " The paper's shape appears under: "
                       + ", ".join(CONVERGENCE_DEFS[c] for c in ok) + ".")
    return Verdict("convergence", eid, reason, REFUTED, ev,
                   "no definition gives a growing convergence time: in this model random walk's "
                   "approach to its peak does not slow down as w grows (the dynamics differ, not the "
                   "definition)")
