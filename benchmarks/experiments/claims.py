"""Differences from the paper, computed: each of the paper's section-5 claims is checked
against our numbers, with the numbers and a verdict, and a likely reason where we differ.

A verdict uses a stated rule (e.g. "Bi-objective EE has the smallest mean optimality gap at
w >= 0.3"); nothing here is a hard-coded conclusion. Tolerances: Table 1 cells differ when
|ours - paper| > max(0.5, 2 x our 95% CI half-width) (SPEC section 8 puts the run-to-run
spread of a 20-seed mean at about +-0.3); "around" a value means within 0.1 of it in genome
units; "consensus" means a final genome std below 0.05.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats

from benchmarks.experiments.findings import (
    AFF_NAME,
    BASE_NAME,
    BI_NAME,
    EE,
    IRW_NAME,
    PAPER4,
    RECON,
    WORDING,
    Finding,
    alg_text,
    means_by,
    quick_note,
)
from benchmarks.experiments.tables import algorithm_order, label

CONSENSUS_STD = 0.05
AROUND = 0.1


def _per_alg(df: pd.DataFrame, metric: str, mask: Any = None) -> dict[str, float]:
    d = df if mask is None else df[mask]
    means = d.groupby("algorithm")[metric].mean()
    return {a: float(means[a]) for a in algorithm_order(list(means.index))}


def _has(df: pd.DataFrame, algs: tuple[str, ...]) -> bool:
    return set(algs) <= set(df["algorithm"].unique())


# ----------------------------------------------------------------------------- Scenario 1
def check_w_sweep_s1(res: Any) -> list[Finding]:
    """Fig. 2-4 claims: Pareto closeness, baseline skew, convergence times, mean totals."""
    df, eid, out = res.df, res.definition.id, []
    if not _has(df, PAPER4) or df["w"].nunique() < 3:
        return out
    if "optimality_gap" in df:
        gaps = _per_alg(df, "optimality_gap", df["w"] >= 0.3)
        out.append(Finding(eid, "closeness to the Pareto front (Fig. 2, 3)",
                           "Bi-objective EE's peaks are very close to the front, closer than the others.",
                           "mean optimality gap at w >= 0.3: " + alg_text(gaps) + quick_note(res) + ".",
                           min(gaps, key=gaps.get) == BI_NAME, WORDING))
    mid = (df["w"] >= 0.3) & (df["w"] < 0.7)
    skew = {a: float((s["peak_local"] - s["peak_global"]).mean()) for a, s in df[mid].groupby("algorithm")}
    out.append(Finding(eid, "Baseline EE favours local fitness (Fig. 2)",
                       "Baseline EE's peaks cluster at high local, low global fitness except at w > 0.7.",
                       "mean (peak L - peak G) at 0.3 <= w < 0.7: " + alg_text(skew) + ".",
                       skew[BASE_NAME] > 0 and skew[BASE_NAME] > skew[BI_NAME], WORDING))
    conv = means_by(df, "convergence_time", ["algorithm", "w"])
    piv = conv.pivot(index="w", columns="algorithm", values="convergence_time_mean")
    slope = float(np.polyfit(piv.index, piv[IRW_NAME], 1)[0])
    means = {a: float(piv[a].mean()) for a in piv.columns}
    out.append(Finding(eid, "convergence of individual random walk (Fig. 4a)",
                       "it is usually slower than the others and its convergence time grows with w.",
                       f"mean convergence time over w (s): {alg_text(means, 1)}; its slope "
                       f"{slope:+.1f} s per unit w.",
                       max(means, key=means.get) == IRW_NAME and slope > 0, WORDING))
    fastest = float((piv.idxmin(axis=1) == BASE_NAME).mean())
    out.append(Finding(eid, "Baseline EE converges fastest (Fig. 4a)", "for most of the w values.",
                       f"it has the lowest mean convergence time at {100 * fastest:.0f}% of the w values.",
                       fastest > 0.5, WORDING))
    bi_slower = piv[BI_NAME] > piv[[BASE_NAME, AFF_NAME]].max(axis=1)
    lo, hi = float(bi_slower[piv.index < 0.7].mean()), float(bi_slower[piv.index >= 0.7].mean())
    out.append(Finding(eid, "Bi-objective EE convergence (Fig. 4a)",
                       "slightly slower than the two other EE variants except at high w.",
                       f"slower than both at {100 * lo:.0f}% of the w < 0.7 and {100 * hi:.0f}% of the "
                       "w >= 0.7 values.", lo > 0.5 and hi < 0.5, WORDING))
    out += _best_mean_total(df, eid, 0.4, 1.0, "Fig. 4b", res)
    return out


def _best_mean_total(df: pd.DataFrame, eid: str, w_lo: float, w_hi: float, fig: str,
                     res: Any) -> list[Finding]:
    s = means_by(df, "mean_total", ["scenario", "algorithm", "w"])
    out = []
    for scen, sub in s.groupby("scenario"):
        piv = sub.pivot(index="w", columns="algorithm", values="mean_total_mean")
        rng = piv[(piv.index >= w_lo - 1e-9) & (piv.index <= w_hi + 1e-9)]
        others = [a for a in piv.columns if a != BI_NAME]
        share = float((rng.idxmax(axis=1) == BI_NAME).mean())
        margin = float((rng[BI_NAME] - rng[others].max(axis=1)).mean())
        out.append(Finding(eid, f"Bi-objective EE's mean total, {scen} ({fig})",
                           f"Bi-objective EE outperforms the others at w from {w_lo:g} to {w_hi:g}.",
                           f"it has the highest mean total at {100 * share:.0f}% of those w values; mean "
                           f"margin over the best other {margin:+.2f}{quick_note(res)}.", share > 0.5,
                           RECON if scen.startswith("scenario3") else WORDING))
    return out


# ----------------------------------------------------------------------------- Scenario 2
def check_w_sweep_s2(res: Any) -> list[Finding]:
    """Fig. 6-7 claims: low-w local optimum, Bi-objective EE's global fitness."""
    df, eid, out = res.df, res.definition.id, []
    if not _has(df, PAPER4) or df["w"].nunique() < 3:
        return out
    low = _per_alg(df, "peak_local", df["w"] <= 0.1 + 1e-9)
    out.append(Finding(eid, "very low w (Fig. 7)",
                       "individual random walk fails to reach the optimal local fitness of about 20, "
                       "unlike Baseline EE and Bi-objective EE.",
                       "mean peak local fitness at w <= 0.1: " + alg_text(low) + ".",
                       low[IRW_NAME] < low[BASE_NAME] and low[IRW_NAME] < low[BI_NAME], WORDING))
    if "optimality_gap" in df:
        gaps = _per_alg(df, "optimality_gap", df["w"] >= 0.3)
        out.append(Finding(eid, "higher global fitness as w grows (Fig. 6, 7)",
                           "Bi-objective EE significantly outperforms the other algorithms.",
                           "mean optimality gap at w >= 0.3: " + alg_text(gaps) + quick_note(res) + ".",
                           min(gaps, key=gaps.get) == BI_NAME, WORDING))
    return out


def check_genomes_s2(res: Any) -> list[Finding]:
    """Fig. 8-9 claims: consensus of Baseline EE, xbar of the others."""
    df, eid, out = res.df, res.definition.id, []
    late = _late_xbar(res)
    expect = {BASE_NAME: ("the whole population converges to one of the two local optima (consensus).", None),
              IRW_NAME: ("the population splits into two subgroups; xbar stays around 0.5.", 0.5),
              AFF_NAME: ("the population splits into two subgroups; xbar stays around 0.5.", 0.5),
              BI_NAME: ("the population splits into two subgroups and xbar moves to around 0.8.", 0.8)}
    for alg, (claim, target) in expect.items():
        d = df[df["algorithm"] == alg]
        if d.empty:
            continue
        cons = d["final_genome_std"] < CONSENSUS_STD
        xb = d["final_xbar"]
        x_late = late.get(alg, float(xb.mean()))
        ours = (f"consensus (final genome std < {CONSENSUS_STD}) in {int(cons.sum())}/{len(d)} runs; "
                f"final xbar {xb.mean():.2f} ± {_half(xb):.2f}; xbar averaged over the last third of "
                f"the runs {x_late:.2f}; mean final genome std {d['final_genome_std'].mean():.3f}")
        if alg == BASE_NAME:
            near_hi = int(((xb > 0.65) & cons).sum())
            ours += f"; of the consensus runs {near_hi} end near the optimum at 1.0, the rest near 0.3"
            ok = bool(cons.mean() >= 0.5)
        else:
            ok = bool(cons.mean() < 0.5 and abs(x_late - target) <= AROUND)
        reason = WORDING
        if alg == AFF_NAME and "affinity_scale" in d:
            scale = float(d["affinity_scale"].iloc[0])
            reason += (f"; with affinity_scale {scale:g} the factor exp(-|x_n - x_m| / {scale:g}) stays "
                       f"above {np.exp(-1 / scale):.2f} over the whole genome range, a weak bias, so "
                       "this variant copies much like Baseline EE")
        out.append(Finding(eid, f"{label(alg)} at w = 0.5 (Fig. 8, 9)", claim, ours + quick_note(res) + ".",
                           ok, reason))
    return out


def _half(v: pd.Series) -> float:
    return float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / np.sqrt(len(v))) if len(v) > 1 else np.nan


def _late_xbar(res: Any) -> dict[str, float]:
    by_cell = res.df.drop_duplicates("cell_index").set_index("cell_index")["algorithm"]
    out = {}
    for i, g in res.genomes.items():
        if i in by_cell.index and "xbar" in g:
            t = g["times_s"]
            out[by_cell[i]] = float(g["xbar"][:, t >= t[-1] * 2 / 3].mean())
    return out


def check_sparse(res: Any, full: Any) -> list[Finding]:
    """Fig. 10 claims: EE variants drop under sparse communication, Bi-objective EE less."""
    if full is None or not _has(res.df, PAPER4):
        return []
    sparse, dense = _per_alg(res.df, "peak_total"), _per_alg(full.df, "peak_total")
    change = {a: 100 * (sparse[a] - dense[a]) / dense[a] for a in sparse if a in dense}
    ok = change[BI_NAME] > max(change[BASE_NAME], change[AFF_NAME])
    return [Finding(res.definition.id, "sparse communication (Fig. 10)",
                    "Baseline EE and EE with affinity bias lose much performance; Bi-objective EE keeps "
                    "a high performance (with some drop).",
                    "change of the mean peak total fitness (over w) from range 0.5 m to 0.1 m: "
                    + ", ".join(f"{label(a)} {v:+.1f}%" for a, v in change.items()) + quick_note(res) + ".",
                    ok, WORDING)]


# ----------------------------------------------------------------------------- Scenarios 3.x
def check_long_term(res: Any) -> list[Finding]:
    """Fig. 12 claims per reconstructed scenario."""
    df, eid, out = res.df, res.definition.id, []
    if not _has(df, PAPER4):
        return out
    adv_bi, aff_gain = {}, {}
    for scen, d in df.groupby("scenario"):
        small, large = _per_alg(d, "mean_total", d["w"] < 0.3), _per_alg(d, "mean_total", d["w"] >= 0.5)
        ok = all(small[a] > small[IRW_NAME] for a in EE) and all(large[a] < large[IRW_NAME] for a in EE)
        out.append(Finding(eid, f"EE variants vs random walk, {scen} (Fig. 12)",
                           "Baseline EE and EE with affinity bias beat individual random walk at small w "
                           "and are overtaken at medium and large w.",
                           f"mean total at w < 0.3: {alg_text(small)}; at w >= 0.5: {alg_text(large)}.",
                           ok, RECON + _initial_split_note(scen)))
        mid = _per_alg(d, "mean_total", (d["w"] >= 0.3) & (d["w"] < 0.7))
        aff_gain[scen] = mid[AFF_NAME] - mid[BASE_NAME]
        hi = d[d["w"] >= 0.3]
        piv = means_by(hi, "mean_total", ["algorithm", "w"]).pivot(index="w", columns="algorithm",
                                                              values="mean_total_mean")
        adv_bi[scen] = float((piv[BI_NAME] - piv.drop(columns=BI_NAME).max(axis=1)).mean())
    scen = sorted(aff_gain)
    out.append(Finding(eid, "EE with affinity bias at medium w (Fig. 12)",
                       "it performs best and beats Baseline EE in Scenario 3.1; the advantage shrinks "
                       "in 3.2 and 3.3.",
                       "affinity - baseline mean total at 0.3 <= w < 0.7: "
                       + ", ".join(f"{s} {aff_gain[s]:+.2f}" for s in scen) + quick_note(res) + ".",
                       aff_gain[scen[0]] > 0 and aff_gain[scen[0]] >= max(aff_gain[s] for s in scen), RECON))
    out.append(Finding(eid, "Bi-objective EE as the target split gets imbalanced (Fig. 12)",
                       "comparable or better than the others, its advantage diminishing from 3.1 to 3.3.",
                       "mean (Bi-objective EE - best other) mean total at w >= 0.3: "
                       + ", ".join(f"{s} {adv_bi[s]:+.2f}" for s in scen) + ".",
                       all(adv_bi[a] >= adv_bi[b] for a, b in itertools.pairwise(scen))
                       and min(adv_bi.values()) > -0.3, RECON))
    return out


def _initial_split_note(scenario: str) -> str:
    from swarm_ta_env.scenarios import make_scenario

    opt = make_scenario(scenario).g_optimum
    if opt is not None and abs(opt - 0.5) < 0.05:
        return (f"; in this reconstruction the optimum of g (xbar = {opt:.2f}) is the expected initial "
                "mean of U(0, 1) genomes, so a swarm that keeps its initial split between the two "
                "optima of f (individual random walk) is already near optimal")
    return ""


def check_noise(res: Any, clean: Any) -> list[Finding]:
    """Fig. 13 claims: who loses most to noise; Bi-objective EE at 0.4 <= w <= 0.8."""
    df, eid, out = res.df, res.definition.id, []
    if not _has(df, PAPER4):
        return out
    if clean is not None:
        noisy, base = _per_alg(df, "mean_total"), _per_alg(clean.df, "mean_total")
        drop = {a: 100 * (base[a] - noisy[a]) / base[a] for a in noisy if a in base}
        out.append(Finding(eid, "who loses most to noise (Fig. 13)",
                           "individual random walk loses more than every EE variant; Bi-objective EE "
                           "slightly more than the two other EE variants.",
                           "drop of the mean total (over scenarios and w) with noise 0.1: "
                           + ", ".join(f"{label(a)} {v:.1f}%" for a, v in drop.items())
                           + quick_note(res) + ".",
                           max(drop, key=drop.get) == IRW_NAME
                           and drop[BI_NAME] > max(drop[BASE_NAME], drop[AFF_NAME]), RECON))
    band = (df["w"] >= 0.4 - 1e-9) & (df["w"] <= 0.8 + 1e-9)
    s = means_by(df[band], "mean_total", ["scenario", "w", "algorithm"])
    ok_share = []
    for _, g in s.groupby(["scenario", "w"]):
        g = g.set_index("algorithm")
        ok_share.append(g.loc[BI_NAME, "mean_total_hi"] >= g.drop(index=BI_NAME)["mean_total_mean"].max())
    share = float(np.mean(ok_share)) if ok_share else np.nan
    out.append(Finding(eid, "Bi-objective EE under noise at 0.4 <= w <= 0.8 (Fig. 13)",
                       "consistently equivalent to or better than the other algorithms.",
                       f"its 95% CI reaches the best other mean at {100 * share:.0f}% of the (scenario, w) "
                       "points.", share >= 0.8, RECON))
    return out


CHECKS: dict[str, Callable[..., list[Finding]]] = {
    "w_sweep_s1": check_w_sweep_s1, "w_sweep_s2": check_w_sweep_s2, "genomes_s2": check_genomes_s2,
}


def differences(results: dict[str, Any]) -> list[Finding]:
    """Every finding for the experiments present (keyed by experiment id); Table 1 checks run
    for every experiment that draws Table 1, each compared with the others."""
    from benchmarks.experiments.claims_table1 import check_table1

    out: list[Finding] = []
    t1 = [r for r in results.values() if "table1" in dict(r.definition.figures).values()]
    for res in t1:
        out += check_table1(res, [o for o in t1 if o is not res])
    for eid, check in CHECKS.items():
        if eid in results:
            out += check(results[eid])
    if "sparse_s2" in results:
        out += check_sparse(results["sparse_s2"], results.get("w_sweep_s2"))
    if "long_term" in results:
        out += check_long_term(results["long_term"])
    if "long_term_noisy" in results:
        out += check_noise(results["long_term_noisy"], results.get("long_term"))
    return out
