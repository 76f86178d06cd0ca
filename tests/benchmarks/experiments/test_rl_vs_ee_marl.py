"""rl_vs_ee v2 (benchmarks/experiments/rl_vs_ee_marl*.py): the split detector, the consensus
bound, the conclusion's logic, and an end-to-end run at tiny sizes."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("torchrl")
pytest.importorskip("stable_baselines3")

from benchmarks.experiments import rl_vs_ee_marl as B
from benchmarks.experiments import rl_vs_ee_marl_report as R

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def test_consensus_bound() -> None:
    # scenario 1 at w = 0: N max f = 20 (f = G(x; 0.6, 0.2) peaks at 1); w = 1: N max g = 20
    assert R.consensus_bound("scenario1", 0.0) == pytest.approx(20.0)
    assert R.consensus_bound("scenario1", 1.0) == pytest.approx(20.0)
    # scenario 2 at w = 0.5 needs a split: the one-genome bound lies well below F*(0.5) = 19.28
    assert R.consensus_bound("scenario2", 0.5) < R.best_total("scenario2", 0.5) - 3.0


def _entry(algo: str, regime: str, mean: float, groups: float, mode: str = "mean") -> dict:
    e = {"scenario": "scenario2", "w": 0.5, "algorithm": algo, "regime": regime, "mode": mode, "runs": 5}
    for m, v in (("mean_total", mean), ("peak_total", mean + 1), ("two_groups", groups),
                 ("final_genome_std", groups * 0.3), ("optimality_gap", 19.28 - mean - 1)):
        e.update({m: v, f"{m}_ci_low": v - 0.2, f"{m}_ci_high": v + 0.2})
    return e


def test_conclusion_says_no_when_learned_is_below_and_does_not_split() -> None:
    summary = [_entry("biobjective_ee", "EE (no training)", 14.5, 0.8),
               _entry("mappo_msg", "(a) this cell", 13.0, 0.0),
               _entry("ippo_msg", "(b) random landscapes", 12.0, 0.2)]
    text = R.conclusion(summary)
    assert text.startswith("**scenario2, w = 0.5: no.**")
    assert "mappo_msg" in text and "No learned policy splits" in text
    assert "the most: ippo_msg" in text  # the policy closest to splitting is named
    summary.append(_entry("mappo_code", "(a) this cell", 14.4, 0.6, mode="sampled"))
    text = R.conclusion(summary)
    assert text.startswith("**scenario2, w = 0.5: not significantly below")  # 14.4 +- 0.2 vs 14.5 +- 0.2
    summary.append(_entry("ippo_code", "(a) this cell", 14.6, 0.0))
    assert R.conclusion(summary).startswith("**scenario2, w = 0.5: yes.**")
    summary.pop()
    assert "split in at least half of their runs: mappo_code ((a) this cell, sampled: 60%)" in text


@pytest.mark.slow
def test_end_to_end_tiny(tmp_path: Path) -> None:
    cfg = B.MarlBenchmarkConfig(seeds=2, duration_s=2.0, train_duration_s=2.0, marl_iterations_fixed=1,
                                marl_iterations_random=1, n_envs=4, rollout_steps=20, cmaes_popsize=4,
                                cmaes_episode_s=2.0,
                                grid_variants=("sb3_ppo", "mappo_team_even", "cmaes_team_even"),
                                control_cells=(), control_variants=(), random_variants=("mappo_msg",),
                                random_cells=(("scenario2", 0.5),), workers=1)
    res = B.run_rl_vs_ee_marl(tmp_path, cfg, progress=False)
    algos = {(r["algorithm"], r["regime"], r["mode"]) for r in res["rows"]}
    # 4 EE + sb3 and mappo (a) x 2 action modes + CMA-ES (deterministic) + mappo_msg (b) x 2
    assert len(algos) == 4 + 2 * 2 + 1 + 2
    assert {r["seed"] for r in res["rows"]} == {0, 1}  # the same seeds for every policy
    team = [r for r in res["rows"] if r["algorithm"] == "mappo_team_even"]
    assert {(r["reward"], r["symmetry"]) for r in team} == {("team", "even")}
    md = Path(res["paths"]["markdown"]).read_text()
    assert "the grid" in md and "| mappo_team_even | team | even |" in md
    for key in ("figure", "curves", "runs", "summary"):
        assert Path(res["paths"][key]).stat().st_size > 0
    again = B.run_rl_vs_ee_marl(tmp_path, cfg, progress=False)  # models are reused, same results
    assert [r["mean_total"] for r in again["rows"]] == [r["mean_total"] for r in res["rows"]]
    with pytest.raises(ValueError, match="unknown variant"):
        B.MarlBenchmarkConfig(grid_variants=("qmix",))


def test_grid_covers_every_reward_and_symmetry_breaker() -> None:
    grid = {(B.VARIANTS[v].algo, B.VARIANTS[v].reward, B.VARIANTS[v].symmetry)
            for v in B.MarlBenchmarkConfig().grid_variants}
    for algo in ("mappo", "ippo"):
        for reward in ("individual", "team", "difference"):
            for sym in ("none", "random", "even", "unshared"):
                assert (algo, reward, sym) in grid
    assert ("cmaes", "team", "none") in grid and ("cmaes", "team", "even") in grid


def test_pivot_table_reads_reward_by_symmetry() -> None:
    def entry(algo: str, reward: str, sym: str, mean: float, groups: float) -> dict:
        e = _entry(algo, "(a) this cell", mean, groups)
        e.update({"reward": reward, "symmetry": sym})
        return e

    summary = [_entry("biobjective_ee", "EE (no training)", 16.74, 0.8),
               entry("mappo_individual_none", "individual", "none", 14.3, 0.0),
               entry("mappo_difference_even", "difference", "even", 16.7, 0.5),
               entry("ippo_team_unshared", "team", "unshared", 16.25, 0.55)]
    summary.append({**entry("mappo_difference_even", "difference", "even", 1.0, 1.0), "mode": "sampled"})
    lines = R.pivot_table(summary, "scenario2", 0.5)
    assert "| algorithm | reward | none | even | unshared |" in lines
    assert "| mappo | individual | 14.30 (0%) | - | - |" in lines
    assert "| mappo | difference | - | 16.70 (50%) | - |" in lines  # the mean action, not the sampled row
    assert "| ippo | team | - | - | 16.25 (55%) |" in lines
    assert not any(line.startswith("| ippo | individual") for line in lines)  # no such models: no row
    assert any(line.startswith("Bi-objective EE: 16.74 (80%)") for line in lines)
