"""Ablation 2, the mutation's boundary handling (``sigma_sweep_clip`` against ``sigma_sweep``):
numbers and verdict."""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.ablations.verdict import AFF, BASE, BI, CONFIRMED, IRW, OPEN, REFUTED, Verdict
from benchmarks.experiments.tables import TABLE1_METRICS, label, table1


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
