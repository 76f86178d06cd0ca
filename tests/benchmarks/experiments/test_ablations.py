"""Ablation verdicts on hand-built numbers (a confirm and a refute case each), the SPEC
section 8 parser and comparison, and the ablation definitions (parse, quick variant runs)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from benchmarks.experiments.ablation_report import parse_spec8, spec8_reference, spec8_rows, spec_path
from benchmarks.experiments.ablations import (
    ABLATION_IDS,
    CONFIRMED,
    OPEN,
    REFUTED,
    above,
    affinity_verdict,
    churn_verdict,
    convergence_verdict,
    initial_verdict,
    messages_verdict,
    mutation_verdict,
    noise_verdict,
    wilson,
)
from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import run_in_memory

IRW, BASE, AFF, BI = "individual_random_walk", "baseline_ee", "affinity_ee", "biobjective_ee"


def test_above_and_wilson():
    assert above((1.0, 0.1), (0.5, 0.1)) and not above((1.0, 0.4), (0.5, 0.4))
    lo, hi = wilson(10, 20)
    assert lo < 0.5 < hi and hi - 0.5 == pytest.approx(0.5 - lo)  # symmetric at p = 1/2
    assert wilson(0, 20)[0] == pytest.approx(0.0, abs=1e-12) and wilson(0, 20)[1] > 0.1


def _messages(cap1: float, inbox: float, sync: float, snap: float, half: float = 0.2) -> dict:
    n = {("inbox", "cap1"): cap1, ("inbox", "cap2"): (cap1 + inbox) / 2, ("inbox", "default"): inbox,
         ("inbox", "sync"): sync, ("snapshot", "default"): snap}
    return {k: {"peak_global": (v, half), "peak_local": (0.0, 0.0), "mean_total": (0.0, 0.0)}
            for k, v in n.items()}


def test_messages_verdict():
    assert messages_verdict(_messages(12.5, 14.0, 15.5, 15.3)).verdict == CONFIRMED
    v = messages_verdict(_messages(12.5, 14.0, 14.1, 15.3))  # sync hears all, no better
    assert v.verdict == REFUTED and "age" in v.better
    assert messages_verdict(_messages(14.0, 14.0, 15.5, 15.3)).verdict == REFUTED  # cap does nothing


def _mutation(mad_top_clip: float, fewer: int) -> dict:
    algs = (IRW, BASE, AFF, BI)
    t = {"top_sigma": 0.5, "mad_top": 2.0, "mad_rest": 0.3, "bad": dict.fromkeys(algs, 5),
         "cells": dict.fromkeys(algs, 18)}
    c = {**t, "mad_top": mad_top_clip, "bad": {a: 1 if k < fewer else 5 for k, a in enumerate(algs)}}
    return {"truncated": t, "clip": c}


def test_mutation_verdict():
    assert mutation_verdict(_mutation(0.6, 4)).verdict == CONFIRMED
    assert mutation_verdict(_mutation(2.1, 4)).verdict == REFUTED
    assert mutation_verdict(_mutation(0.6, 1)).verdict == OPEN  # helps at 0.5 only, not across


def _conv(spec_slope: float, alt_slope: float) -> dict:
    means = {IRW: 8.0, BASE: 2.0, AFF: 3.0, BI: 4.0}
    return {"conv_f95": {"means": means, "slope": (spec_slope, 1.0)},
            "conv_f99": {"means": means, "slope": (alt_slope, 1.0)}}


def test_convergence_verdict():
    v = convergence_verdict(_conv(-0.2, 5.0))
    assert v.verdict == CONFIRMED and "F, 0.99" in v.evidence
    assert convergence_verdict(_conv(-0.2, 0.5)).verdict == REFUTED  # CI of 0.5 +- 1 covers 0
    assert convergence_verdict(_conv(5.0, 5.0)).verdict == OPEN  # no difference to explain


def _split(k_by_arm: dict[str, int], n: int = 20) -> dict:
    return {a: {"k": k, "n": n, "std": (0.1, 0.01), "xbar": (0.5, 0.02), "collapsed": 0}
            for a, k in k_by_arm.items()}


def test_affinity_verdict():
    scales = {"scale1": 2, "scale0_3": 4, "scale0_1": 12, "scale0_03": 15, "scale0_01": 16}
    assert affinity_verdict(_split(scales)).verdict == CONFIRMED
    flat = dict.fromkeys(scales, 2)
    v = affinity_verdict(_split({**flat, "biased": 19, "squared": 3}))
    assert v.verdict == REFUTED and "biased" in v.better and "squared" not in v.better
    # 10/20 at scale 0.1 is >= 50% but not significantly above 6/20 at scale 1
    assert affinity_verdict(_split({**flat, "scale1": 6, "scale0_1": 10})).verdict == REFUTED


def _initial(base: float, moved: list[float], half: float = 0.3) -> dict:
    arms = ["uniform", "init_high", "init_low", "shifted"]
    return {a: {"margin": (m, half), "means": {}, "xbar": (0.5, 0.01)}
            for a, m in zip(arms, [base, *moved], strict=True)}


def test_initial_verdict():
    assert initial_verdict(_initial(2.0, [0.1, -0.5, 0.3])).verdict == CONFIRMED
    assert initial_verdict(_initial(2.0, [2.1, 1.9, 2.2])).verdict == REFUTED
    assert initial_verdict(_initial(2.0, [0.1, 1.9, 2.2])).verdict == OPEN


def _noise(holds: dict[tuple[str, float], bool]) -> dict:
    paper = {IRW: (10.0, 1.0), BASE: (1.0, 1.0), AFF: (2.0, 1.0), BI: (5.0, 1.0)}
    ours = {IRW: (2.0, 1.0), BASE: (0.0, 1.0), AFF: (0.0, 1.0), BI: (3.0, 1.0)}
    return {k: paper if h else ours for k, h in holds.items()}


def test_noise_verdict():
    s = ["scenario3_1", "scenario3_2", "scenario3_3"]
    mixed = {(x, v): x == "scenario3_1" for x in s for v in (0.05, 0.1, 0.2)}
    assert noise_verdict(_noise(mixed)).verdict == CONFIRMED
    none = {(x, v): False for x in s for v in (0.05, 0.1, 0.2)}
    v = noise_verdict(_noise(none))
    assert v.verdict == REFUTED and "algorithms" in v.better
    scale = {(x, v): v == 0.2 for x in s for v in (0.05, 0.1, 0.2)}
    v = noise_verdict(_noise(scale))
    assert v.verdict == REFUTED and "noise scale" in v.better and "0.2" in v.better


def _churn(flip_switches: float, flip_collapsed: int = 0) -> dict:
    def arm(sw: float, collapsed: int) -> dict:
        return {"k": 15, "n": 40, "collapsed": collapsed, "std": (0, 0), "xbar": (0.8, 0.01),
                "group_switches_per_min": (sw, 0.5), "excursions_per_min": (50.0, 5.0),
                "group_tenure_s": (8.0, 1.0), "split_time_frac": (0.8, 0.05), "mean_total": (16.0, 0.3)}
    return {"paper": arm(4.0, 5), "choice_nearest": arm(4.1, 5),
            "flip_off": arm(flip_switches, flip_collapsed)}


def test_churn_verdict():
    v = churn_verdict(_churn(1.0))
    assert v.verdict == CONFIRMED and "lines 29-30" in v.evidence.split("Changing")[1]
    assert churn_verdict(_churn(3.0)).verdict == OPEN  # not halved
    assert churn_verdict(_churn(1.0, flip_collapsed=25)).verdict == OPEN  # halves churn, collapses more


SPEC_TEXT = """## 7. Experiments
| a | b |
## 8. Reference figures (independent prototype of this page, 400 seeds, 60 s, dt 0.01 s)
| algorithm | paper G / L / mean total | "inbox" G / L / mean total | "snapshot" G / L / mean total |
|---|---|---|---|
| individual random walk (0.05) | 12.51 / 17.16 / 13.14 | 12.12 / 17.22 / 13.14 | (no messages) |
| bi-objective EE (0.02) | 15.70 / 15.40 / 14.64 | 13.98 / 16.78 / 14.47 | 15.03 / 15.96 / 14.52 |
(An earlier 20-seed edition of this table gave individual random walk G 11.67.)
## 9. Larger swarms
| individual random walk (0.05) | 1.00 / 1.00 / 1.00 | 2.00 / 2.00 / 2.00 | 3.00 / 3.00 / 3.00 |
"""


def test_parse_spec8_reads_only_section_8():
    nums, seeds = parse_spec8(SPEC_TEXT)
    assert seeds == 400
    assert nums == {("inbox", IRW): (12.12, 17.22, 13.14), ("inbox", BI): (13.98, 16.78, 14.47),
                    ("snapshot", BI): (15.03, 15.96, 14.52)}
    with pytest.raises(ValueError, match="section 8"):
        parse_spec8("## 7. only\n")


def test_shared_spec_parses_when_present():
    nums, seeds, source = spec8_reference()
    assert len(nums) == 7 and seeds >= 20
    shared = spec_path()  # ../shared/SPEC.md beside the checkout (CI lays it there), if any
    if shared is None:
        assert "vendored copy" in source
    else:
        assert "parsed from" in source and nums == parse_spec8(shared.read_text())[0]


@pytest.mark.parametrize("z, flagged", [(2.5, "no"), (-4.0, "**yes**")])
def test_spec8_z_is_in_combined_standard_errors(z, flagged):
    rng = np.random.default_rng(0)
    g = rng.normal(0, 1.0, 400)
    se = g.std(ddof=1) / 20
    g += 12.12 - g.mean() + z * math.sqrt(2) * se  # ours = prototype + z combined SEs
    df = pd.DataFrame({"message_model": "inbox", "algorithm": IRW, "peak_global": g,
                       "peak_local": 17.22, "mean_total": 13.14})
    row = spec8_rows(df, {("inbox", IRW): (12.12, 17.22, 13.14)})[0]
    assert row[5].split(" / ")[0] == f"{z:+.1f}" and row[6] == flagged


@pytest.mark.usefixtures("one_numba_thread")
@pytest.mark.parametrize("eid", ABLATION_IDS)
def test_ablation_definitions_parse_and_quick_variants_run(eid):
    d = load_definition(eid)
    q = d.quick_variant()
    assert q.n_runs < d.n_runs and q.duration_s <= 20.0
    q = replace(q.with_seeds(2), duration_s=6.0)  # the same cells, shorter, for the test suite
    rows = run_in_memory(q)
    assert len(rows) == q.n_runs
    if d.arms:
        assert set(rows["arm"]) == {a for a, _ in d.arms}
        assert all(c.cell_id.endswith(f"/arm={c.arm}") for c in d.cells())
    if "groups" in d.derived:
        assert rows["two_groups_final"].isin([0.0, 1.0]).all() and (rows["group_tenure_s"] > 0).all()
    if "convergence" in d.derived:
        np.testing.assert_array_equal(rows["conv_f95"], rows["convergence_time"])  # SPEC's definition


def test_arms_change_what_they_name():
    d = load_definition("abl_initial")
    cells = {c.arm: c for c in d.cells() if c.algorithm == IRW and c.w == 0.5}
    assert d.world_config(cells["init_high"]).init_genome_low == 0.3
    assert d.world_config(cells["uniform"]).init_genome_low == 0.0
    d = load_definition("abl_biobjective")
    kw = {c.arm: d.policy_kwargs(c) for c in d.cells()}
    assert kw["flip_off"]["biobjective_flip"] == "off" and "biobjective_flip" not in kw["paper"]
    assert "arms" not in load_definition("sigma_sweep").results_key()  # older hashes unchanged


@pytest.mark.parametrize("extra, words", [
    ('[arms.a]\nworld = { warp = 1 }\n', ["arms.a.world", "warp"]),
    ('[arms.a]\ncolour = "red"\n', ["arms.a", "world", "policy", "landscape"]),
    ('[arms.a]\npolicy = { mode_tie = "coin" }\n', ["mode_tie", "'coin'"]),
    ('[record]\nderived = ["magic"]\n', ["record.derived", "magic"]),
    ('[arms.a]\nworld = { init_genome_low = 0.8, init_genome_high = 0.5 }\n', ["init_genome_high"])])
def test_bad_arms_raise_naming_them(write_definition, extra, words):
    text = 'id = "x"\n[grid]\nscenario = ["scenario2"]\nalgorithm = ["biobjective_ee"]\n' + extra
    with pytest.raises(ValueError) as err:
        load_definition(write_definition(text))
    assert all(w in str(err.value) for w in words)
