"""The scaling experiment: a swarm-size axis through the runner, its table, figure and report."""

from __future__ import annotations

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from benchmarks.experiments import figures as F
from benchmarks.experiments.definitions import load_definition, parse_definition
from benchmarks.experiments.runner import run_in_memory
from benchmarks.experiments.scaling_report import scaling_blocks, scaling_table
from swarm_ta_env.config import density_side_m
from swarm_ta_env.pareto import EXACT_MAX_N, best_total, limit_optimum


def test_runner_runs_each_size_at_the_density_with_the_right_reference():
    d = parse_definition({"id": "s", "seeds": 2, "duration_s": 0.5,
                          "grid": {"scenario": ["scenario2"], "algorithm": ["biobjective_ee"],
                                   "w": [0.5], "n_robots": [20, 80]},
                          "world": {"arena_side_m": "auto"}, "record": {"two_groups": True}})
    df = run_in_memory(d)
    assert sorted(df["n_robots"].unique()) == [20, 80]
    for n, sub in df.groupby("n_robots"):
        assert (sub["arena_side_m"] == density_side_m(int(n))).all()
        assert set(sub["two_groups"]) <= {0.0, 1.0}
    small, big = df[df["n_robots"] == 20], df[df["n_robots"] == 80]
    # F* from the exact DP up to EXACT_MAX_N robots, 80 phi(w) beyond
    assert 80 > EXACT_MAX_N
    np.testing.assert_allclose(small["optimality_gap"],
                               best_total("scenario2", 0.5, 20) - small["peak_total"])
    np.testing.assert_allclose(big["optimality_gap"],
                               80 * limit_optimum("scenario2", 0.5).per_robot - big["peak_total"])


def test_shipped_scaling_definition_is_not_part_of_reproduce():
    from benchmarks.experiments.definitions import EXPERIMENT_IDS

    d = load_definition("scaling")
    assert "scaling" not in EXPERIMENT_IDS
    assert d.n_robots == (20, 200, 2000, 20000, 100000) and d.two_groups
    assert dict(d.figures) == {"scaling": "scaling"}
    worlds = [d.world_config(c) for c in d.cells()]
    assert all(w.n_robots / w.arena_side_m**2 == pytest.approx(5.0) for w in worlds)


def _rows() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = []
    for alg in ("baseline_ee", "biobjective_ee"):
        for n in (20, 200, 2000):
            for seed in range(4):
                rows.append({"scenario": "scenario2", "w": 0.5, "algorithm": alg, "n_robots": n,
                             "seed": seed, "optimality_gap": n * rng.uniform(0, 0.2),
                             "convergence_time": rng.uniform(0, 60),
                             "final_genome_std": rng.uniform(0, 0.4),
                             "two_groups": float(rng.random() < 0.5)})
    return pd.DataFrame(rows)


def test_table_is_per_robot_means():
    df = _rows()
    t = scaling_table(df)
    assert len(t) == 6 and (t["n"] == 4).all()
    for _, r in t.iterrows():
        sub = df[(df["algorithm"] == r["algorithm"]) & (df["n_robots"] == r["n_robots"])]
        assert r["gap_per_robot_mean"] == pytest.approx((sub["optimality_gap"] / sub["n_robots"]).mean())
        assert r["two_groups_mean"] == pytest.approx(sub["two_groups"].mean())


def test_figure_draws_the_table_means_against_n():
    df = _rows()
    fig = F.fig_scaling(df)
    t = scaling_table(df)
    try:
        assert len(fig.axes) == 4
        for ax, (metric, _) in zip(fig.axes, F.SCALING_PANELS, strict=True):
            assert ax.get_xscale() == "log"
            for alg in ("baseline_ee", "biobjective_ee"):
                line = next(ln for ln in ax.get_lines() if ln.get_gid() == f"mean|{alg}")
                r = t[t["algorithm"] == alg].sort_values("n_robots")
                np.testing.assert_allclose(np.asarray(line.get_xdata(), float), r["n_robots"])
                np.testing.assert_allclose(np.asarray(line.get_ydata(), float), r[f"{metric}_mean"])
    finally:
        plt.close(fig)


def test_report_section_only_for_experiments_with_a_size_axis():
    df = _rows()
    res = SimpleNamespace(df=df, definition=SimpleNamespace(id="scaling"))
    blocks = scaling_blocks([res])
    tables = [b for b in blocks if b.kind == "table"]
    assert len(tables) == 1 and len(tables[0].rows) == 6
    assert any("phi" in b.text and "N = 20" in b.text for b in blocks if b.kind == "p")
    assert scaling_blocks([SimpleNamespace(df=df[df["n_robots"] == 20], definition=res.definition)]) == []
