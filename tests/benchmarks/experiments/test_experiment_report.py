"""The report: Table 1 beside the paper's, gap bins, computed differences, md and html."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pandas as pd

from agents.loop import mean_ci
from benchmarks.experiments.claims import check_genomes_s2
from benchmarks.experiments.definitions import load_definition
from benchmarks.experiments.runner import run_experiment
from benchmarks.experiments.store import read_results
from benchmarks.experiments.tables import gap_by_w_bin, table1
from swarm_ta_cli.cli import main

SIGMA = """
id = "sigma_sweep"
seeds = 3
duration_s = 2.0

[grid]
scenario = ["scenario1"]
algorithm = ["individual_random_walk", "baseline_ee"]
w = [0.5]
sigma_exp = [0.02, 0.05]
message_model = ["inbox", "snapshot"]

[figures]
table1 = "table1"
"""


def test_report_shows_table1_beside_the_paper(write_definition, tmp_path, capsys):
    root = tmp_path / "repro"
    run_experiment(load_definition(write_definition(SIGMA)), root / "sigma_sweep", workers=1, progress=False)
    _, df = read_results(root / "sigma_sweep")
    assert main(["report", str(root)]) == 0
    md = (root / "report.md").read_text()
    for mm in ("inbox", "snapshot"):
        d = df[(df["algorithm"] == "baseline_ee") & (df["sigma_exp"] == 0.02) & (df["message_model"] == mm)]
        c = mean_ci(d["peak_global"].to_numpy())
        # paper Table 1: baseline EE, sigma 0.02, peak global fitness 11.292
        cell = f"{c['mean']:.2f} ± {c['ci_high'] - c['mean']:.2f} (11.29; {c['mean'] - 11.292:+.2f})"
        section = md.split(f'Message model "{mm}"')[1].split("###")[0]
        assert cell in section
    assert "Differences from the paper" in md
    assert "Table 1, Baseline EE at sigma_exp 0.02 (inbox, truncated mutation)" in md
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", md)
    assert links and all(not link.startswith("/") and (root / link).exists() for link in links)
    page = (root / "report.html").read_text()
    assert page.count("data:image/png;base64,") == len(links) and ".png'" not in page
    t1 = pd.read_csv(root / "sigma_sweep" / "table1.csv")
    assert set(t1["message_model"]) == {"inbox", "snapshot"} and len(t1) == 8
    np.testing.assert_allclose(t1["mean_total_diff"], t1["mean_total"] - t1["mean_total_paper"], atol=1e-3)
    assert main(["report", str(tmp_path / "empty")]) == 2
    assert "no experiment results" in capsys.readouterr().err


def test_table1_diff_is_ours_minus_paper():
    df = pd.DataFrame({"message_model": "inbox", "algorithm": "biobjective_ee", "sigma_exp": 0.02,
                       "peak_global": [10.0, 12.0], "peak_local": [1.0, 1.0], "mean_total": [5.0, 7.0]})
    t = table1(df).iloc[0]
    assert t["peak_global"] == 11.0 and np.isclose(t["peak_global_diff"], 11.0 - 15.703)
    assert np.isclose(t["mean_total_diff"], 6.0 - 14.637) and t["peak_local_ci"] == 0.0


def test_gap_bins_split_w_as_documented():
    df = pd.DataFrame({"scenario": "scenario1", "comm_range_m": 0.5, "algorithm": "baseline_ee",
                       "w": [0.0, 0.28, 0.3, 0.69, 0.7, 1.0],
                       "optimality_gap": [1.0, 3.0, 10.0, 20.0, 5.0, 7.0]})
    g = gap_by_w_bin(df).set_index("w_bin")["optimality_gap_mean"]
    assert g.to_dict() == {"[0, 0.3)": 2.0, "[0.3, 0.7)": 15.0, "[0.7, 1]": 6.0}


def _genome_res(std_baseline: float) -> SimpleNamespace:
    rows = []
    for alg, xbar, std in (("baseline_ee", 0.95, std_baseline), ("biobjective_ee", 0.8, 0.3),
                           ("individual_random_walk", 0.5, 0.3), ("affinity_ee", 0.7, 0.3)):
        rows += [{"algorithm": alg, "cell_index": 0, "seed": s, "final_xbar": xbar + 0.01 * s,
                  "final_genome_std": std} for s in range(4)]
    return SimpleNamespace(df=pd.DataFrame(rows), genomes={},
                           definition=SimpleNamespace(id="genomes_s2", variant="full"))


def test_genome_claims_follow_the_numbers():
    by = {f.topic.split(" at ")[0]: f for f in check_genomes_s2(_genome_res(0.01))}
    assert by["Baseline EE"].agrees
    assert "consensus (final genome std < 0.05) in 4/4 runs" in by["Baseline EE"].ours
    assert by["Bi-objective EE"].agrees  # xbar 0.815 is within 0.1 of 0.8
    assert by["Individual random walk"].agrees
    assert not by["EE with affinity bias"].agrees  # xbar 0.715 is not around 0.5
    assert "differs" in by["EE with affinity bias"].markdown()
    flipped = {f.topic.split(" at ")[0]: f for f in check_genomes_s2(_genome_res(0.3))}
    assert not flipped["Baseline EE"].agrees and "in 0/4 runs" in flipped["Baseline EE"].ours
