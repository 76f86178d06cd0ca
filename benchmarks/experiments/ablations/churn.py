"""Ablation 7, bi-objective EE's group churn (``abl_biobjective``): numbers, verdict and finding."""

from __future__ import annotations

from typing import Any

import pandas as pd

from benchmarks.experiments.ablations.affinity import split_numbers
from benchmarks.experiments.ablations.stats import fisher_greater, frac_text, mean_half, pm
from benchmarks.experiments.ablations.verdict import CONFIRMED, OPEN, Verdict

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
