"""Ablations 5-7 (initial genomes in Scenario 3.1, noise, bi-objective EE's group churn) and
:func:`all_verdicts`, every verdict for the results present (see :mod:`.ablations`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

from benchmarks.experiments.ablations import (
    AFF,
    BASE,
    BI,
    CONFIRMED,
    IRW,
    OPEN,
    REFUTED,
    Verdict,
    above,
    affinity_verdict,
    convergence_numbers,
    convergence_verdict,
    fisher_greater,
    frac_text,
    mean_half,
    messages_numbers,
    messages_verdict,
    mutation_numbers,
    mutation_verdict,
    pm,
    split_numbers,
)
from benchmarks.experiments.tables import label

Z95 = 1.959964


# ----------------------------------------------------------------------------- 5. initial mean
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


# ----------------------------------------------------------------------------- 6. noise
def noise_numbers(df: pd.DataFrame) -> dict[tuple[str, float], dict[str, tuple[float, float]]]:
    """(scenario, noise std > 0) -> algorithm -> drop (%) of the mean total (over w) from the
    noise-free cell, with a 95% half-width by error propagation."""
    df = df.assign(scenario=df["cell_id"].str.split("/").str[0])  # the grid's name, not "_noisy"
    s = {k: mean_half(g["mean_total"]) for k, g in df.groupby(["scenario", "noise_std", "algorithm", "w"])}
    out: dict[tuple[str, float], dict[str, tuple[float, float]]] = {}
    for scen in sorted(df["scenario"].unique()):
        for noise in sorted(v for v in df["noise_std"].unique() if v > 0):
            row = {}
            for a in df["algorithm"].unique():
                ws = sorted(df["w"].unique())
                clean = [s[(scen, 0.0, a, w)] for w in ws]
                noisy = [s[(scen, noise, a, w)] for w in ws]
                c, nz = np.mean([m for m, _ in clean]), np.mean([m for m, _ in noisy])
                hc = math.sqrt(sum(h * h for _, h in clean)) / len(ws)
                hn = math.sqrt(sum(h * h for _, h in noisy)) / len(ws)
                row[a] = (float(100 * (c - nz) / c), float(100 * math.hypot(hn, nz / c * hc) / c))
            out[(scen, float(noise))] = row
    return out


def paper_ranking(drops: dict[str, tuple[float, float]]) -> bool:
    """The paper's ranking: random walk loses most; bi-objective EE more than the two others."""
    d = {a: v[0] for a, v in drops.items()}
    return max(d, key=d.get) == IRW and d[BI] > max(d[BASE], d[AFF])


def noise_verdict(n: dict[tuple[str, float], dict[str, tuple[float, float]]], paper_noise: float = 0.1,
                  eid: str = "abl_noise") -> Verdict:
    """Confirmed if the paper's ranking holds at the paper's noise in some reconstructed
    scenario and fails in another; refuted if it fails in all (better: the noise level at
    which it holds in every scenario, if any)."""
    scen = sorted({s for s, _ in n})
    levels = sorted({v for _, v in n})
    at = {s: paper_ranking(n[(s, paper_noise)]) for s in scen if (s, paper_noise) in n}
    ev = (f"drop of the mean total at noise {paper_noise:g} (%): "
          + "; ".join(f"{s}: " + ", ".join(f"{label(a)} {pm(v, 1)}" for a, v in n[(s, paper_noise)].items())
                      for s in at)
          + ". Paper's ranking (random walk loses most, bi-objective EE more than the other two) at "
            "noise " + ", ".join(f"{v:g}: {sum(paper_ranking(n[(s, v)]) for s in scen)}/{len(scen)} scenarios"
                                  for v in levels) + ".")
    reason = "Scenarios 3.x are reconstructions"
    if any(at.values()) and not all(at.values()):
        return Verdict("noise", eid, reason, CONFIRMED, ev)
    if at and all(at.values()):
        return Verdict("noise", eid, reason, OPEN,
                       ev + " The paper's ranking holds in every reconstruction here.")
    everywhere = [v for v in levels if all(paper_ranking(n[(s, v)]) for s in scen)]
    if everywhere:
        return Verdict("noise", eid, reason, REFUTED, ev,
                       f"the noise scale: the paper's ranking holds in every scenario at noise "
                       f"{', '.join(f'{v:g}' for v in everywhere)}")
    worst = {s: max(n[(s, paper_noise)], key=lambda a, s=s: n[(s, paper_noise)][a][0]) for s in at}
    return Verdict("noise", eid, reason, REFUTED, ev,
                   "the ranking is the same kind of failure in all three reconstructions (largest drop: "
                   + ", ".join(f"{s} {label(a)}" for s, a in worst.items())
                   + "), so it belongs to the algorithms as SPEC section 4 reads them, not to one landscape")


# ----------------------------------------------------------------------------- 7. churn
STEP_OF_ARM = {"choice_nearest": "line 38 (nearest candidate instead of a uniform choice)",
               "choice_best": "line 38 (fittest candidate instead of a uniform choice)",
               "flip_off": "lines 29-30 (no flip)", "tie_first": "line 22 (tie to the first neighbour)",
               "tie_lowest": "line 22 (tie to -1)"}


def churn_numbers(df: pd.DataFrame) -> dict[str, dict[str, Any]]:
    """Per arm: split numbers plus switches per robot-minute, tenure (s), mean total."""
    out = split_numbers(df, "arm")
    for arm, g in df.groupby("arm"):
        out[arm].update({m: mean_half(g[m]) for m in ("group_switches_per_min", "excursions_per_min",
                                                       "group_tenure_s", "split_time_frac", "mean_total")})
    return out


def churn_verdict(n: dict[str, dict[str, Any]], eid: str = "abl_biobjective") -> Verdict:
    """A step drives the churn if changing it alone halves the lasting-switch rate with the
    95% CIs apart and does not raise the collapse fraction (Fisher p >= 0.05)."""
    p = n["paper"]
    sw = p["group_switches_per_min"]

    def drives(arm: str) -> bool:
        a = n[arm]
        s = a["group_switches_per_min"]
        return (s[0] <= 0.5 * sw[0] and s[0] + s[1] < sw[0] - sw[1]
                and fisher_greater(a["collapsed"], a["n"], p["collapsed"], p["n"]) >= 0.05)
    arms = [a for a in STEP_OF_ARM if a in n]
    ev = ("lasting group switches per robot-minute / runs collapsing: SPEC's reading "
          f"{pm(sw)} / {frac_text(p['collapsed'], p['n'])}; "
          + "; ".join(f"{STEP_OF_ARM[a]} {pm(n[a]['group_switches_per_min'])} / "
                      f"{frac_text(n[a]['collapsed'], n[a]['n'])}" for a in arms) + ".")
    drivers = [a for a in arms if drives(a)]
    reason = "one step of Algorithm 4 (line 38's choice, lines 29-30's flip, line 22's tie rule) drives it"
    cut = [a for a in arms if a not in drivers and n[a]["group_switches_per_min"][0] <= 0.5 * sw[0]]
    if cut:
        ev += (" " + "; ".join(f"{STEP_OF_ARM[a]} halves the churn but {n[a]['collapsed']}/{n[a]['n']} runs "
                               f"collapse and the mean total is {pm(n[a]['mean_total'])} (SPEC's reading "
                               f"{pm(p['mean_total'])})" for a in cut)
               + ": it stops the moves by breaking the split.")
    if drivers:
        return Verdict("churn", eid, reason, CONFIRMED,
                       ev + " Changing " + " or ".join(STEP_OF_ARM[a] for a in drivers)
                       + " alone at least halves the churn.")
    return Verdict("churn", eid, reason, OPEN,
                   ev + " No single step's alternative halves the churn and keeps the split.")


def churn_finding(n: dict[str, dict[str, Any]], eid: str) -> Any:
    """The seventh difference: the paper's lasting split (Fig. 8) against ours. Agrees when
    >= 90% of the runs end with two groups and the mean tenure is >= 30 s."""
    from benchmarks.experiments.claims import WORDING, Finding

    p = n["paper"]
    ours = (f"two groups at the end in {frac_text(p['k'], p['n'])} runs; collapse (split at some second "
            f"from 5 s, one group at the end) in {frac_text(p['collapsed'], p['n'])}; lasting group "
            f"switches {pm(p['group_switches_per_min'])} per robot-minute, mean tenure in a group "
            f"{pm(p['group_tenure_s'], 1)} s; two groups during {100 * p['split_time_frac'][0]:.0f}% "
            "of the second half.")
    ok = p["k"] >= 0.9 * p["n"] and p["group_tenure_s"][0] >= 30.0
    return Finding(eid, "Bi-objective EE's split in Scenario 2 (Fig. 8)",
                   "the swarm splits into two subgroups that persist, xbar oscillating around 0.8.",
                   ours, ok,
                   WORDING + "; robots move between the groups (see the ablation verdict that follows)")


# ----------------------------------------------------------------------------- all
def all_verdicts(results: dict[str, Any]) -> list[Verdict]:
    """Every verdict whose experiments are present (keyed by experiment id; values have .df)."""
    out = []
    if "abl_messages" in results:
        out.append(messages_verdict(messages_numbers(results["abl_messages"].df)))
    if "sigma_sweep" in results and "sigma_sweep_clip" in results:
        out.append(mutation_verdict(mutation_numbers(results["sigma_sweep"].df,
                                                     results["sigma_sweep_clip"].df)))
    if "abl_convergence" in results:
        out.append(convergence_verdict(convergence_numbers(results["abl_convergence"].df)))
    if "abl_affinity" in results:
        out.append(affinity_verdict(split_numbers(results["abl_affinity"].df, "arm")))
    if "abl_initial" in results:
        out.append(initial_verdict(initial_numbers(results["abl_initial"].df)))
    if "abl_noise" in results:
        out.append(noise_verdict(noise_numbers(results["abl_noise"].df)))
    if "abl_biobjective" in results:
        out.append(churn_verdict(churn_numbers(results["abl_biobjective"].df)))
    return out
