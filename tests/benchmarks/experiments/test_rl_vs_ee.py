"""The first rl_vs_ee benchmark's bookkeeping (benchmarks/experiments/rl_vs_ee.py, a library now:
run_rl_vs_ee); the full run is a benchmark, not a test."""

from __future__ import annotations

from pathlib import Path

import pytest

from benchmarks.experiments.rl_vs_ee import PPO_RANDOM, BenchmarkConfig, markdown, plot, summarise


def _rows() -> list[dict]:
    rows = []
    for algo, regime, values in (("biobjective_ee", "EE (no training)", (1.0, 2.0, 3.0)),
                                 (PPO_RANDOM, "(b) trained on random landscapes", (4.0, 4.0, 7.0))):
        for seed, v in enumerate(values):
            rows.append({"algorithm": algo, "regime": regime, "scenario": "scenario1", "w": 0.5,
                         "seed": seed, "peak_total": v + 1, "mean_total": v})
    return rows


def test_summary_has_mean_and_t_interval() -> None:
    summary = summarise(_rows())
    bio = next(e for e in summary if e["algorithm"] == "biobjective_ee")
    # values 1, 2, 3: mean 2, sd 1, half width t(0.975, 2) / sqrt(3) = 4.3027 / 1.7321
    assert bio["mean_total"] == pytest.approx(2.0)
    assert bio["mean_total_ci_high"] - bio["mean_total"] == pytest.approx(4.302653 / 3**0.5, rel=1e-5)
    assert "optimality_gap" not in bio
    assert [e["algorithm"] for e in summary] == ["biobjective_ee", PPO_RANDOM]  # EE rows first


def test_markdown_names_the_regime_of_every_row_and_the_figure_is_drawn(tmp_path: Path) -> None:
    summary = summarise(_rows())
    adapter = {"transitions_per_s": 1e6}
    training = {"random landscapes": {"timesteps": 10, "wall_s": 1.0, "rollout_transitions_per_s": 5.0}}
    text = markdown(summary, training, adapter, BenchmarkConfig())
    assert "| PPO (b): random landscapes, sampled actions | (b) trained on random landscapes |" in text
    assert "| bi-objective EE | EE (no training) | 3.00 [" in text and text.count("| n/a |") == 2
    assert plot(summary, tmp_path / "f.png").stat().st_size > 1000


def test_bad_sizes_are_refused_naming_the_setting() -> None:
    with pytest.raises(ValueError, match=r"seeds must be an integer in \[2, inf\), got 1"):
        BenchmarkConfig(seeds=1)
    with pytest.raises(ValueError, match=r"n_envs must be an integer in \[1, inf\), got 0"):
        BenchmarkConfig(n_envs=0)
