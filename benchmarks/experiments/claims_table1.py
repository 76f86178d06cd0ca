"""Table 1 against the paper, computed (see :mod:`benchmarks.experiments.claims` for the rules).

A Table 1 cell differs when |ours - paper| > max(0.5, 2 x our 95% CI half-width); SPEC
section 8 puts the run-to-run spread of a 20-seed mean at about +-0.3.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.experiments.findings import (
    AFF_NAME,
    BASE_NAME,
    BI_NAME,
    IRW_NAME,
    WORDING,
    Finding,
    alg_text,
    means_by,
    quick_note,
)
from benchmarks.experiments.tables import TABLE1_METRICS, algorithm_order, label, table1


def _mutation(res: Any) -> str:
    return str(dict(res.definition.policy).get("mutation", "truncated"))


def _bad(t1: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    diff = t1[[f"{m}_diff" for m in TABLE1_METRICS]].to_numpy()
    tol = np.maximum(0.5, 2 * t1[[f"{m}_ci" for m in TABLE1_METRICS]].to_numpy())
    return diff, np.abs(diff) > tol


def _at_table2(res: Any, t1: pd.DataFrame) -> list[Finding]:
    from agents.rule_based import DEFAULT_SIGMA_EXP

    out = []
    worst = {k: float(np.nanmax(np.abs(g[[f"{m}_diff" for m in TABLE1_METRICS]].to_numpy())))
             for k, g in t1.groupby(["message_model", "algorithm"])}
    for (mm, alg), sub in t1.groupby(["message_model", "algorithm"]):
        row = sub[np.isclose(sub["sigma_exp"], DEFAULT_SIGMA_EXP.get(alg, np.nan))]
        if row.empty or not np.isfinite(row["peak_global_paper"].iloc[0]):
            continue
        r = row.iloc[0]
        bad = [m for m in TABLE1_METRICS if abs(r[f"{m}_diff"]) > max(0.5, 2 * r[f"{m}_ci"])]
        ours = (" / ".join(f"{r[m]:.2f} ± {r[m + '_ci']:.2f}" for m in TABLE1_METRICS)
                + " (paper " + " / ".join(f"{r[m + '_paper']:.2f}" for m in TABLE1_METRICS)
                + "; diff " + " / ".join(f"{r[m + '_diff']:+.2f}" for m in TABLE1_METRICS) + ")")
        other = [k for k in worst if k[1] == alg and k[0] != mm]
        reason = ("beyond the ±0.3 spread of SPEC section 8: details the paper leaves unstated "
                  "(motion, loop and message timing, the mutation operator) or a bug on one side")
        if other and worst[other[0]] < worst[(mm, alg)]:
            reason = (f"under \"{other[0][0]}\" the largest difference of this algorithm is "
                      f"{worst[other[0]]:.2f} (here {worst[(mm, alg)]:.2f}): the paper does not say "
                      "which robots a loop hears (SPEC section 2 defines both readings"
                      + ("; \"inbox\" hears about half of the robots in range per loop)"
                         if mm == "inbox" else ")"))
        out.append(Finding(res.definition.id,
                           f"Table 1, {label(alg)} at sigma_exp {r['sigma_exp']:g} ({mm}, "
                           f"{_mutation(res)} mutation)",
                           "peak G / peak L / mean total as in its Table 1.", ours + quick_note(res),
                           not bad, reason + (f" (differs in {', '.join(bad)})" if bad else "")))
    return out


def _every_cell(res: Any, t1: pd.DataFrame, others: list[Any]) -> Finding:
    diff, bad = _bad(t1)
    mm_rows = {mm: (t1["message_model"] == mm).to_numpy() for mm in sorted(t1["message_model"].unique())}
    per_mm = {mm: (int(bad[m].sum()), float(np.nanmean(np.abs(diff[m])))) for mm, m in mm_rows.items()}
    k = np.unravel_index(np.nanargmax(np.abs(diff)), diff.shape)
    w = t1.iloc[k[0]]
    by_alg = t1.assign(bad=bad.sum(axis=1)).groupby("algorithm")["bad"].sum()
    top = float(t1["sigma_exp"].max())
    at_top = (t1["sigma_exp"] == top).to_numpy()
    mean_top, mean_rest = float(np.nanmean(np.abs(diff[at_top]))), float(np.nanmean(np.abs(diff[~at_top])))
    closest = min(per_mm, key=lambda m: per_mm[m][1])
    reason = (f"the message model \"{closest}\" is closest to the paper on average; mean |diff| is "
              f"{mean_top:.2f} at sigma {top:g} against {mean_rest:.2f} at the other sigmas")
    if mean_top > 2 * mean_rest:
        reason += (", so the largest gap is where a mutation is nearly a fresh draw: the mutation "
                   f"operator (here \"{_mutation(res)}\"; SPEC section 4: the paper's \"restricted to "
                   "[a, b]\" may mean clipping) matters most there")
    for o in others:
        od, _ = _bad(table1(o.df))
        ot = table1(o.df)
        o_top = (ot["sigma_exp"] == top).to_numpy()
        if o_top.any():
            reason += (f"; with \"{_mutation(o)}\" mutation ({o.definition.id}) mean |diff| is "
                       f"{float(np.nanmean(np.abs(od[o_top]))):.2f} at sigma {top:g} and "
                       f"{float(np.nanmean(np.abs(od[~o_top]))):.2f} at the others")
    ours = (f"{int(bad.sum())} of {int(np.isfinite(diff).sum())} cells differ by more than max(0.5, 2 CI) ("
            + "; ".join(f"\"{mm}\": {b} cells, mean |diff| {d:.2f}" for mm, (b, d) in per_mm.items())
            + "; by algorithm: " + ", ".join(f"{label(a)} {int(by_alg[a])}"
                                            for a in algorithm_order(list(by_alg.index)))
            + f"); the largest is {label(w['algorithm'])} sigma {w['sigma_exp']:g} ({w['message_model']}) "
            f"{TABLE1_METRICS[k[1]]}: {diff[k]:+.2f}{quick_note(res)}.")
    return Finding(res.definition.id, f"Table 1, every cell ({_mutation(res)} mutation)", "its 72 numbers.",
                   ours, not bad.any(), reason)


def _trends(res: Any) -> list[Finding]:
    inbox = res.df[res.df["message_model"] == sorted(res.df["message_model"].unique())[0]]
    if inbox["sigma_exp"].nunique() < 3:
        return []
    rhos = []
    for alg in algorithm_order(list(inbox["algorithm"].unique())):
        d = inbox[inbox["algorithm"] == alg]
        g, lo = means_by(d, "peak_global", ["sigma_exp"]), means_by(d, "peak_local", ["sigma_exp"])
        rhos.append((alg, stats.spearmanr(g["sigma_exp"], g["peak_global_mean"])[0],
                     stats.spearmanr(lo["sigma_exp"], lo["peak_local_mean"])[0]))
    out = [Finding(res.definition.id, "sigma_exp trade-off",
                   "a higher sigma_exp gives a higher peak global and a lower peak local fitness, "
                   "for all algorithms.",
                   "Spearman rho(sigma, G) / rho(sigma, L): " + "; ".join(
                       f"{label(a)} {g:+.2f} / {lo:+.2f}" for a, g, lo in rhos)
                   + " (agreement: rho_G > 0.8 and rho_L < -0.5).",
                   all(g > 0.8 and lo < -0.5 for _, g, lo in rhos), WORDING)]
    s = means_by(inbox, "mean_total", ["algorithm", "sigma_exp"])
    best = {a: float(s.loc[s[s["algorithm"] == a]["mean_total_mean"].idxmax(), "sigma_exp"])
            for a in algorithm_order(list(s["algorithm"].unique()))}
    lowest = min(best.values())
    ok = best.get(IRW_NAME) == 0.05 and all(best[a] == lowest for a in (BASE_NAME, AFF_NAME, BI_NAME)
                                            if a in best)
    out.append(Finding(res.definition.id, "best sigma_exp for the mean total",
                       "individual random walk peaks at sigma 0.05; the EE variants' mean total "
                       "decreases as sigma grows (best at 0.01).",
                       "sigma of the highest mean total: " + alg_text(best, 3) + ".", ok, WORDING))
    return out


def check_table1(res: Any, others: list[Any] | None = None) -> list[Finding]:
    """Table 1 at the Table-2 sigmas under each message model, every cell, and its trends;
    ``others`` are further Table 1 experiments (e.g. another mutation) to compare with."""
    t1 = table1(res.df)
    return [*_at_table2(res, t1), _every_cell(res, t1, others or []), *_trends(res)]
