"""Ablations: for each difference between our reproduction and the paper's section 5, an
experiment that tests its stated reason (``defs/abl_*.toml``, ``sigma_sweep_clip``), and the
verdict computed from its numbers: "confirmed", "refuted" (with the better explanation when
the ablation finds one) or "open".

Each ablation has a ``*_numbers`` function (results table -> the few numbers the verdict
needs) and a ``*_verdict`` function (numbers -> :class:`Verdict`), so the rules are tested on
hand-built numbers. The rules were written down before the runs, in each definition's header.
"Significantly above" means the difference of two means exceeds the root sum of squares of
their 95% CI half-widths; proportions use Wilson 95% intervals and Fisher's exact test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.experiments.tables import TABLE1_METRICS, label, table1

IRW, BASE, AFF, BI = "individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee"
ABLATION_IDS = ("abl_messages", "sigma_sweep_clip", "abl_convergence", "abl_affinity",
                "abl_split_reference", "abl_initial", "abl_noise", "abl_biobjective",
                "spec8_reference")
CONFIRMED, REFUTED, OPEN = "confirmed", "refuted", "still open"


@dataclass
class Verdict:
    """What one ablation showed about one difference's stated reason."""

    key: str  # the difference: messages, mutation, convergence, affinity, initial, noise, churn
    experiment: str
    reason: str  # the stated reason that was tested
    verdict: str  # CONFIRMED / REFUTED / OPEN
    evidence: str  # the key numbers
    better: str = ""  # a better explanation, when the ablation found one
    header: list[str] = field(default_factory=list)  # its table in the Ablations section
    rows: list[list[Any]] = field(default_factory=list)

    def text(self) -> str:
        """One sentence for the report."""
        out = f"Ablation {self.experiment}: stated reason ({self.reason}) **{self.verdict}**. {self.evidence}"
        return out + (f" Better explanation: {self.better}" if self.better else "")


# ----------------------------------------------------------------------------- statistics
def mean_half(v: Any) -> tuple[float, float]:
    """Mean and 95% Student-t half-width (NaN for fewer than two values), NaNs dropped."""
    a = np.asarray(v, dtype=np.float64)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return math.nan, math.nan
    if a.size < 2:
        return float(a.mean()), math.nan
    return float(a.mean()), float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))


def above(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """True when mean a exceeds mean b by more than the root sum of squares of their CIs."""
    return bool(a[0] - b[0] > math.hypot(a[1], b[1]))


def wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson 95% interval of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    z, p = 1.959964, k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def fisher_greater(k1: int, n1: int, k2: int, n2: int) -> float:
    """One-sided Fisher exact p-value that proportion 1 exceeds proportion 2."""
    return float(stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]], alternative="greater")[1])


def pm(m: tuple[float, float], digits: int = 2) -> str:
    """"mean ± half"."""
    return f"{m[0]:.{digits}f} ± {m[1]:.{digits}f}"


def frac_text(k: int, n: int) -> str:
    """"k/n (lo-hi)" with the Wilson interval in percent."""
    lo, hi = wilson(k, n)
    return f"{k}/{n} ({100 * lo:.0f}-{100 * hi:.0f}%)"


# ----------------------------------------------------------------------------- 1. messages
def messages_numbers(df: pd.DataFrame) -> dict[tuple[str, str], dict[str, tuple[float, float]]]:
    """(message model, arm) -> metric -> (mean, half) for peak G, peak L, mean total."""
    return {(mm, arm): {m: mean_half(g[m]) for m in TABLE1_METRICS}
            for (mm, arm), g in df.groupby(["message_model", "arm"])}


def messages_verdict(n: dict[tuple[str, str], dict[str, tuple[float, float]]],
                     eid: str = "abl_messages") -> Verdict:
    """Confirmed if peak G rises with the messages heard (cap 1 < inbox < sync and snapshot,
    each significantly); refuted if sync-inbox is not above inbox or cap 1 not below it."""
    g = {k: v["peak_global"] for k, v in n.items()}
    inbox, cap1 = g[("inbox", "default")], g[("inbox", "cap1")]
    sync, snap = g[("inbox", "sync")], g[("snapshot", "default")]
    ev = (f"Bi-objective EE peak G: inbox capped at 1 sender {pm(cap1)}, at 2 {pm(g[('inbox', 'cap2')])}, "
          f"default inbox {pm(inbox)}, sync control (hears every robot in range) {pm(sync)}, snapshot "
          f"{pm(snap)} (paper 15.70).")
    if above(inbox, cap1) and above(sync, inbox) and above(snap, inbox):
        return Verdict("messages", eid, "a loop hears about half of the robots in range", CONFIRMED,
                       ev + " Peak G rises with the number of messages heard.")
    better = ""
    if above(snap, inbox) and not above(sync, inbox):
        better = ("hearing every robot in range in sync does not help, snapshot does: what "
                  "matters is which messages a loop sees (their age), not how many")
    if not above(sync, inbox) or not above(inbox, cap1):
        return Verdict("messages", eid, "a loop hears about half of the robots in range", REFUTED, ev, better)
    return Verdict("messages", eid, "a loop hears about half of the robots in range", OPEN, ev)


# ----------------------------------------------------------------------------- 2. mutation
def mutation_numbers(trunc: pd.DataFrame, clip: pd.DataFrame,
                     message_model: str = "inbox") -> dict[str, dict[str, Any]]:
    """Per mutation: mean |ours - paper| at the largest sigma and at the others, and per
    algorithm the count of Table 1 cells that differ (|diff| > max(0.5, 2 CI))."""
    out: dict[str, dict[str, Any]] = {}
    for name, df in (("truncated", trunc), ("clip", clip)):
        t1 = table1(df[df["message_model"] == message_model])
        diff = t1[[f"{m}_diff" for m in TABLE1_METRICS]].to_numpy()
        bad = np.abs(diff) > np.maximum(0.5, 2 * t1[[f"{m}_ci" for m in TABLE1_METRICS]].to_numpy())
        top = (t1["sigma_exp"] == t1["sigma_exp"].max()).to_numpy()
        out[name] = {"top_sigma": float(t1["sigma_exp"].max()),
                     "mad_top": float(np.nanmean(np.abs(diff[top]))),
                     "mad_rest": float(np.nanmean(np.abs(diff[~top]))),
                     "bad": {a: int(bad[(t1["algorithm"] == a).to_numpy()].sum())
                             for a in t1["algorithm"].unique()},
                     "cells": {a: int(np.isfinite(diff[(t1["algorithm"] == a).to_numpy()]).sum())
                               for a in t1["algorithm"].unique()}}
    return out


def mutation_verdict(n: dict[str, dict[str, Any]], eid: str = "sigma_sweep_clip") -> Verdict:
    """Confirmed if clipping halves the mean |diff| at the largest sigma and lowers the number
    of differing cells for at least 3 of the 4 algorithms; refuted if it does not lower the
    mean |diff| at the largest sigma at all."""
    t, c = n["truncated"], n["clip"]
    algs = [a for a in (IRW, BASE, AFF, BI) if a in t["bad"] and a in c["bad"]]
    fewer = [a for a in algs if c["bad"][a] < t["bad"][a]]
    ev = (f"mean |ours - paper| at sigma {t['top_sigma']:g}: truncated {t['mad_top']:.2f}, clipped "
          f"{c['mad_top']:.2f} (other sigmas {t['mad_rest']:.2f} / {c['mad_rest']:.2f}); Table 1 cells "
          "that differ, truncated -> clipped: "
          + ", ".join(f"{label(a)} {t['bad'][a]} -> {c['bad'][a]} of {t['cells'][a]}" for a in algs) + ".")
    reason = "the paper clipped mutations to [0, 1] rather than truncating them"
    if c["mad_top"] <= 0.5 * t["mad_top"] and len(fewer) >= 3:
        return Verdict("mutation", eid, reason, CONFIRMED, ev)
    if c["mad_top"] >= t["mad_top"]:
        return Verdict("mutation", eid, reason, REFUTED, ev)
    return Verdict("mutation", eid, reason, OPEN,
                   ev + f" Clipping helps at the largest sigma but lowers the count for {len(fewer)} of "
                        f"{len(algs)} algorithms only.")


# ----------------------------------------------------------------------------- 3. convergence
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


# ----------------------------------------------------------------------------- 4. affinity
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
