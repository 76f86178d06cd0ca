"""The report's "Ablations" section (one table per difference, 95% CIs), the verdict text of
each entry of "Differences from the paper", and the comparison with SPEC section 8's
prototype at matching seed counts.

SPEC section 8's table is parsed from ``SPEC.md`` when the shared file is found (``$SWARM_TA_SPEC``,
or ``shared/SPEC.md`` beside the checkout or one level up); otherwise a vendored copy of its
numbers (:data:`SPEC8_VENDORED`) is used, and the report says which.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks.experiments.ablations import (
    BI,
    CONVERGENCE_DEFS,
    IRW,
    SMALL_W,
    Verdict,
    all_verdicts,
    churn_finding,
    churn_numbers,
    convergence_numbers,
    frac_text,
    initial_numbers,
    mean_half,
    pm,
)
from benchmarks.experiments.report_blocks import Block
from benchmarks.experiments.tables import TABLE1_METRICS, algorithm_order, label, table1

# SPEC.md section 8 as of 2026-12-15 (400 seeds, Scenario 1, w = 0.5, Table 2 sigmas, 60 s,
# dt 0.01 s): (message model, algorithm) -> (peak G, peak L, mean total)
SPEC8_VENDORED = {
    ("inbox", "individual_random_walk"): (12.12, 17.22, 13.14),
    ("inbox", "baseline_ee"): (10.98, 18.34, 13.49),
    ("inbox", "affinity_ee"): (10.99, 18.36, 13.48),
    ("inbox", "biobjective_ee"): (13.98, 16.78, 14.47),
    ("snapshot", "baseline_ee"): (11.32, 18.29, 13.75),
    ("snapshot", "affinity_ee"): (11.26, 18.33, 13.74),
    ("snapshot", "biobjective_ee"): (15.03, 15.96, 14.52),
}
SPEC8_VENDORED_SEEDS = 400
_LABELS = {"individual random walk": IRW, "baseline ee": "baseline_ee",
           "ee with affinity bias": "affinity_ee", "bi-objective ee": BI}
BUG_Z = 3.0  # |difference| beyond 3 combined standard errors: a bug on one side


def spec_path() -> Path | None:
    """The shared SPEC.md, if found."""
    env = os.environ.get("SWARM_TA_SPEC")
    root = Path(__file__).resolve().parents[2]
    for p in ([Path(env)] if env else []) + [root.parent / "shared" / "SPEC.md",
                                             root.parent.parent / "shared" / "SPEC.md"]:
        if p.is_file():
            return p
    return None


def parse_spec8(text: str) -> tuple[dict[tuple[str, str], tuple[float, float, float]], int]:
    """Section 8's table of SPEC.md text: ((model, algorithm) -> (G, L, mean total), seeds)."""
    m = re.search(r"^## 8\..*?$(.*?)(?=^## |\Z)", text, re.S | re.M)
    if m is None:
        raise ValueError("SPEC.md has no section 8")
    head = m.group(0).splitlines()[0]
    seeds = int(re.search(r"(\d+) seeds", head).group(1)) if re.search(r"(\d+) seeds", head) else 0
    out = {}
    for line in m.group(1).splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) < 4:
            continue
        name = re.sub(r"\s*\(.*\)$", "", cells[0]).lower()
        if name not in _LABELS:
            continue
        for mm, cell in (("inbox", cells[2]), ("snapshot", cells[3])):
            nums = re.findall(r"-?\d+\.\d+", cell)
            if len(nums) == 3:
                out[(mm, _LABELS[name])] = tuple(float(v) for v in nums)
    if not out:
        raise ValueError("SPEC.md section 8 has no parsable table rows")
    return out, seeds


def spec8_reference() -> tuple[dict[tuple[str, str], tuple[float, float, float]], int, str]:
    """(numbers, seeds, source text): the shared SPEC.md when found, else the vendored copy."""
    p = spec_path()
    if p is not None:
        try:
            nums, seeds = parse_spec8(p.read_text())
            return nums, seeds, f"parsed from {p}"
        except ValueError:
            pass
    return dict(SPEC8_VENDORED), SPEC8_VENDORED_SEEDS, "vendored copy of SPEC.md section 8 (2026-12-15)"


def spec8_rows(df: Any, ref: dict[tuple[str, str], tuple[float, float, float]]) -> list[list[Any]]:
    """Per (model, algorithm): ours (mean ± SE), prototype, and ours - prototype in units of
    the combined standard error sqrt(2) SE (the prototype's SE taken equal to ours: same
    model, same seed count)."""
    rows = []
    for (mm, alg), proto in ref.items():
        d = df[(df["message_model"] == mm) & (df["algorithm"] == alg)]
        if d.empty:
            continue
        cells, zs = [], []
        for metric, p in zip(TABLE1_METRICS, proto, strict=True):
            v = d[metric].to_numpy()
            se = float(v.std(ddof=1) / math.sqrt(len(v)))
            diff = float(v.mean()) - p
            if se > 0:
                z = diff / (math.sqrt(2) * se)
            else:  # constant column: equal to the printed precision, or infinitely far
                z = 0.0 if abs(diff) < 5e-3 else math.copysign(math.inf, diff)
            cells.append(f"{v.mean():.2f} ± {se:.2f}")
            zs.append(z)
        rows.append([label(alg), mm, len(d), " / ".join(cells), " / ".join(f"{p:.2f}" for p in proto),
                     " / ".join(f"{z:+.1f}" for z in zs),
                     "**yes**" if max(abs(z) for z in zs) > BUG_Z else "no"])
    return rows


def spec8_blocks(results: dict[str, Any]) -> list[Any]:
    """The comparison with SPEC section 8 (the 400-seed spec8_reference run, else Table 1)."""

    ref, seeds, source = spec8_reference()
    res = results.get("spec8_reference") or results.get("sigma_sweep")
    if res is None:
        return []
    df = res.df
    if res.definition.id == "sigma_sweep":
        from agents.rule_based import DEFAULT_SIGMA_EXP

        df = df[np.isclose(df["sigma_exp"], df["algorithm"].map(DEFAULT_SIGMA_EXP))]
    rows = spec8_rows(df, ref)
    n = res.definition.seeds
    note = "" if n == seeds else (f" **Seed counts differ** (ours {n}, prototype {seeds}): the z values "
                                  "are not comparable.")
    return [Block("h3", "Against the SPEC section 8 prototype (Table-2 sigmas)"),
            Block("p", f"Prototype numbers {source}, {seeds} seeds; ours from {res.definition.id}, {n} seeds."
                       f"{note} z = (ours - prototype) / (sqrt(2) SE), taking the prototype's standard "
                       f"error equal to ours (same model and seed count); |z| > {BUG_Z:g} would mean a bug "
                       "on one side."),
            Block("table", header=["algorithm", "model", "runs", "ours G / L / mean (± SE)",
                                   "prototype", "z (G / L / mean)", f"|z| > {BUG_Z:g}"], rows=rows)]


# ----------------------------------------------------------------------------- tables
def _by(df: Any, keys: list[str], metrics: list[str], props: tuple[str, ...] = ()) -> list[list[Any]]:
    rows = []
    for k, g in df.groupby(keys, sort=False):
        k = k if isinstance(k, tuple) else (k,)
        rows.append([*k, len(g), *[pm(mean_half(g[m]), 3 if "std" in m else 2) for m in metrics],
                     *[frac_text(int(g[p].sum()), len(g)) for p in props]])
    return rows


def _tables(results: dict[str, Any]) -> dict[str, tuple[list[str], list[list[Any]]]]:
    t: dict[str, tuple[list[str], list[list[Any]]]] = {}
    if "abl_messages" in results:
        t["messages"] = (["model", "arm", "runs", "peak G", "peak L", "mean total"],
                         _by(results["abl_messages"].df, ["message_model", "arm"], list(TABLE1_METRICS)))
    if "sigma_sweep" in results and "sigma_sweep_clip" in results:
        rows = []
        a, b = (table1(results[k].df) for k in ("sigma_sweep", "sigma_sweep_clip"))
        for (_, r), (_, c) in zip(a[a["message_model"] == "inbox"].iterrows(),
                                  b[b["message_model"] == "inbox"].iterrows(), strict=True):
            rows.append([label(r["algorithm"]), f"{r['sigma_exp']:g}",
                         *[f"{r[m]:.2f} ± {r[m + '_ci']:.2f} / {c[m]:.2f} ± {c[m + '_ci']:.2f} "
                           f"({r[m + '_paper']:.2f})" for m in TABLE1_METRICS]])
        t["mutation"] = (["algorithm", "sigma",
                          *[f"{m}: truncated / clipped (paper)" for m in TABLE1_METRICS]], rows)
    if "abl_convergence" in results:
        df = results["abl_convergence"].df
        n = convergence_numbers(df)
        algs = algorithm_order(df["algorithm"].unique())
        header = ["definition", *[f"{label(a)} (s)" for a in algs], "random walk slope (s per unit w)"]
        t["convergence"] = (header, [[CONVERGENCE_DEFS[c],
                                      *[pm(mean_half(df[df["algorithm"] == a][c]), 1) for a in algs],
                                      pm(n[c]["slope"], 1)] for c in n])
    if "abl_affinity" in results:
        rows = _by(results["abl_affinity"].df, ["arm"], ["final_genome_std", "final_xbar", "mean_total"],
                   ("two_groups_final",))
        if "abl_split_reference" in results:
            rows += [[f"(reference) {label(r[0])}", *r[1:]] for r in
                     _by(results["abl_split_reference"].df, ["algorithm"],
                         ["final_genome_std", "final_xbar", "mean_total"], ("two_groups_final",))]
        t["affinity"] = (["arm", "runs", "final genome std", "final xbar", "mean total", "two groups"], rows)
    if "abl_initial" in results:
        df = results["abl_initial"].df
        algs = algorithm_order(df["algorithm"].unique())
        rows = []
        for w_range, text in ((SMALL_W, "w < 0.3"), ((0.3, 1.01), "w >= 0.3")):
            rows += [[arm, text, *[pm(v["means"][a]) for a in algs], pm(v["margin"]), pm(v["xbar"])]
                     for arm, v in initial_numbers(df, w_range).items()]
        t["initial"] = (["arm", "w", *[f"{label(a)} mean total" for a in algs],
                         "random walk - best copying EE", "random walk final xbar"], rows)
    if "abl_noise" in results:
        from benchmarks.experiments.ablations import noise_numbers, paper_ranking

        n = noise_numbers(results["abl_noise"].df)
        algs = algorithm_order(results["abl_noise"].df["algorithm"].unique())
        t["noise"] = (["scenario", "noise std", *[f"{label(a)} drop %" for a in algs], "paper's ranking"],
                      [[s, f"{v:g}", *[pm(d[a], 1) for a in algs], "yes" if paper_ranking(d) else "no"]
                       for (s, v), d in n.items()])
    if "abl_biobjective" in results:
        t["churn"] = (["arm", "runs", "lasting switches / robot-min", "excursions / robot-min", "tenure (s)",
                       "split share of 2nd half", "mean total", "two groups at end", "collapsed"],
                      _by(results["abl_biobjective"].df, ["arm"],
                          ["group_switches_per_min", "excursions_per_min", "group_tenure_s",
                           "split_time_frac", "mean_total"], ("two_groups_final", "collapsed")))
    return t


TITLES = {"messages": "1. Messages heard per loop (abl_messages)",
          "mutation": "2. Truncated vs clipped mutation, whole sigma sweep, \"inbox\" (sigma_sweep_clip)",
          "convergence": "3. Convergence definitions, mean over w (abl_convergence)",
          "affinity": "4. Affinity scale and readings of Algorithm 3 line 7 (abl_affinity)",
          "initial": "5. Initial genome mean vs g's optimum, Scenario 3.1 (abl_initial)",
          "noise": "6. Noise level x reconstructed scenario (abl_noise)",
          "churn": "7. Bi-objective EE's group churn in Scenario 2 (abl_biobjective)"}
# which entries of "Differences from the paper" each verdict speaks to
MATCH = {"messages": lambda f: f.experiment == "sigma_sweep"
         and f.topic.startswith("Table 1, Bi-objective EE at sigma_exp") and "(inbox" in f.topic,
         "mutation": lambda f: f.experiment == "sigma_sweep" and f.topic.startswith("Table 1, every cell"),
         "convergence": lambda f: f.topic.startswith("convergence of individual random walk"),
         "affinity": lambda f: f.topic.startswith("EE with affinity bias at w = 0.5"),
         "initial": lambda f: f.experiment == "long_term" and "scenario3_1" in f.topic,
         "noise": lambda f: f.topic.startswith("who loses most to noise"),
         "churn": lambda f: f.topic.startswith("Bi-objective EE's split in Scenario 2")}


def ablation_blocks(results: dict[str, Any], verdicts: list[Verdict]) -> list[Any]:
    """The "Ablations" section: per difference its verdict and its table."""

    if not verdicts:
        return []
    tables = _tables(results)
    blocks = [Block("h2", "Ablations"),
              Block("p", "Each difference from the paper with a stated reason, tested by an experiment whose "
                         "outcome would differ if the reason were wrong (the rules, written before the "
                         "runs, are in each definition's header and in "
                         "benchmarks/experiments/ablations*.py). Means ± 95% CI; proportions k/n with "
                         "Wilson 95% intervals.")]
    for v in verdicts:
        blocks += [Block("h3", TITLES[v.key]), Block("p", v.text())]
        if v.key in tables:
            header, rows = tables[v.key]
            blocks.append(Block("table", header=header, rows=rows))
    return blocks


def annotated_findings(findings: list[Any], results: dict[str, Any], verdicts: list[Verdict]) -> list[str]:
    """The "Differences from the paper" items, each followed by what its ablation showed; the
    seventh difference (bi-objective EE's churn) is added when its ablation ran."""
    findings = list(findings)
    if "abl_biobjective" in results:
        findings.append(churn_finding(churn_numbers(results["abl_biobjective"].df), "abl_biobjective"))
    items = []
    for f in findings:
        text = f.markdown()
        for v in verdicts:
            if MATCH[v.key](f):
                text += " " + v.text()
        items.append(text)
    return items


__all__ = ["ablation_blocks", "all_verdicts", "annotated_findings", "spec8_blocks"]
