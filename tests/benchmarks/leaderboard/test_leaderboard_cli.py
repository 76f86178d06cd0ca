"""``swarm-ta leaderboard`` (swarm_ta_cli/commands/leaderboard.py; benchmarks/leaderboard/run.py,
scoring.py, figure.py) on a tiny
two-environment suite (4 tasks, 3 seeds, 2 s episodes): scores recomputed independently from
``run_episodes`` and the exact front, outputs, resuming after an interrupt, plug-in rows and
errors."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from agents.loop import run_episodes
from benchmarks.experiments import runner
from benchmarks.leaderboard.run import REFERENCE_ALGORITHMS, run_benchmark
from swarm_ta_cli.cli import main
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.pareto import best_total

pytestmark = pytest.mark.usefixtures("one_numba_thread")
TINY = """
suite = "tiny"
version = 0
title = "two environments"
w = [0.2, 0.8]
seeds = 3
duration_s = 2.0

[quick]
seeds = 2
duration_s = 1.0

[[environment]]
id = "s1"
scenario = "scenario1"

[[environment]]
id = "s2_sparse"
scenario = "scenario2"
comm_range_m = 0.1
"""
TASKS = {"s1/w=0.2": ("scenario1", 0.5, 0.2), "s1/w=0.8": ("scenario1", 0.5, 0.8),
         "s2_sparse/w=0.2": ("scenario2", 0.1, 0.2), "s2_sparse/w=0.8": ("scenario2", 0.1, 0.8)}
SEEDS = [0, 1, 2]


@pytest.fixture
def suite_file(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(TINY)
    return path


def bench(capsys, suite_file: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    try:
        rc = main(["leaderboard", "--suite", str(suite_file), "--out", str(out), "--workers", "1",
                   "--no-progress", *extra])
    except SystemExit as exc:
        rc = exc.code
    o, e = capsys.readouterr()
    return int(rc or 0), o, e


def t_interval(values: np.ndarray) -> tuple[float, float, float]:
    """Mean and 95% Student-t interval, written out here rather than taken from the package."""
    n = len(values)
    m = float(np.mean(values))
    half = stats.t.ppf(0.975, n - 1) * float(np.std(values, ddof=1)) / math.sqrt(n)
    return m, m - half, m + half


def independent_scores(algorithm: str) -> dict[str, dict[str, np.ndarray]]:
    """task -> {"peak_score", "mean_score"} per seed, from run_episodes and the exact F*."""
    out = {}
    for task, (scen, comm, w) in TASKS.items():
        res = run_episodes(algorithm, scen, w, SEEDS, WorldConfig(duration_s=2.0, comm_range_m=comm),
                           optimality_gap=False)
        f_star = float(best_total(scen, w))
        out[task] = {"peak_score": res.metrics["peak_total"] / f_star,
                     "mean_score": res.metrics["mean_total"] / f_star}
    return out


def row(board: pd.DataFrame, alg: str, task: str, metric: str) -> pd.Series:
    r = board[(board["algorithm"] == alg) & (board["task"] == task) & (board["metric"] == metric)]
    assert len(r) == 1
    return r.iloc[0]


@pytest.fixture
def finished(capsys, suite_file, tmp_path, user_plugin) -> tuple[Path, str, str]:
    """A benchmark of the references plus a plug-in wrapping biobjective_ee: (DIR, stdout, spec)."""
    spec = f"{user_plugin}:wrapped_biobjective"
    out = tmp_path / "lb"
    rc, stdout, err = bench(capsys, suite_file, out, "--algorithm", spec)
    assert rc == 0, err
    return out, stdout, spec


# ---------------------------------------------------------------------------- scores
def test_task_scores_agree_with_run_episodes_on_the_same_seeds(finished):
    out, _, _ = finished
    board = pd.read_csv(out / "leaderboard.csv")
    assert list(board.columns) == ["algorithm", "task", "metric", "mean", "ci_low", "ci_high"]
    ref = independent_scores("baseline_ee")
    for task in ("s2_sparse/w=0.8", "s1/w=0.2"):
        for metric in ("peak_score", "mean_score"):
            r = row(board, "baseline_ee", task, metric)
            expected = t_interval(ref[task][metric])
            np.testing.assert_allclose([r["mean"], r["ci_low"], r["ci_high"]], expected, rtol=1e-12)


def test_overall_is_the_mean_over_tasks_with_an_interval_over_seeds(finished):
    out, _, _ = finished
    board = pd.read_csv(out / "leaderboard.csv")
    ref = independent_scores("individual_random_walk")
    for metric in ("peak_score", "mean_score"):
        per_seed = np.mean([ref[t][metric] for t in TASKS], axis=0)  # one task-mean per seed
        r = row(board, "individual_random_walk", "overall", metric)
        np.testing.assert_allclose([r["mean"], r["ci_low"], r["ci_high"]], t_interval(per_seed),
                                   rtol=1e-12)


def test_every_policy_has_every_task_and_the_plugin_row_equals_its_builtin(finished):
    out, _, spec = finished
    board = pd.read_csv(out / "leaderboard.csv")
    algs = [*REFERENCE_ALGORITHMS, spec]
    assert list(dict.fromkeys(board["algorithm"])) == algs
    assert len(board) == len(algs) * (1 + len(TASKS)) * 2
    mine = board[board["algorithm"] == spec].drop(columns="algorithm").reset_index(drop=True)
    ref = board[board["algorithm"] == "biobjective_ee"].drop(columns="algorithm").reset_index(drop=True)
    pd.testing.assert_frame_equal(mine, ref)
    scores = pd.read_parquet(out / "scores.parquet")
    assert len(scores) == len(algs) * len(TASKS) * len(SEEDS)
    assert set(scores["seed"]) == set(SEEDS)


def test_markdown_and_printed_table_rank_by_overall_mean_score(finished):
    out, stdout, _ = finished
    board = pd.read_csv(out / "leaderboard.csv")
    overall = board[(board["task"] == "overall") & (board["metric"] == "mean_score")]
    expected = list(overall.sort_values("mean", ascending=False, kind="stable")["algorithm"])
    printed = [line.split("|")[2].strip(" `").removesuffix(" (reference)")
               for line in stdout.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert printed == expected
    md = (out / "leaderboard.md").read_text()
    per_task = md.split("## mean_score per task")[1].split("##")[0]
    rows = [line for line in per_task.splitlines() if line.startswith("| `")]
    assert [r.split("|")[1].strip(" `") for r in rows] == expected
    assert all(len(r.split("|")) == len(TASKS) + 4 for r in rows)  # name, overall, tasks, edges
    assert (out / "leaderboard.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (out / "leaderboard.pdf").read_bytes()[:5] == b"%PDF-"


# ---------------------------------------------------------------------------- resuming
def test_interrupted_benchmark_continues_and_matches_an_uninterrupted_one(capsys, suite_file,
                                                                          tmp_path, monkeypatch):
    whole = tmp_path / "whole"
    assert bench(capsys, suite_file, whole)[0] == 0
    calls = {"n": 0}
    real = runner.run_task

    def interrupt_after_five(payload):
        calls["n"] += 1
        if calls["n"] > 5:
            raise KeyboardInterrupt
        return real(payload)

    part = tmp_path / "part"
    monkeypatch.setattr(runner, "run_task", interrupt_after_five)
    assert bench(capsys, suite_file, part)[0] == 130
    assert not (part / "leaderboard.csv").exists()
    monkeypatch.setattr(runner, "run_task", real)
    rc, _, err = bench(capsys, suite_file, part)
    assert rc == 0
    n_cells = len(REFERENCE_ALGORITHMS) * len(TASKS)
    assert f"ran {n_cells - 5} cells" in err and "5 cells were already stored" in err
    pd.testing.assert_frame_equal(pd.read_csv(part / "leaderboard.csv"),
                                  pd.read_csv(whole / "leaderboard.csv"))


def test_a_new_algorithm_runs_only_its_own_cells(capsys, suite_file, tmp_path):
    out = tmp_path / "lb"
    assert bench(capsys, suite_file, out)[0] == 0
    rc, _, err = bench(capsys, suite_file, out, "--algorithm", "static")
    assert rc == 0
    n_old = len(REFERENCE_ALGORITHMS) * len(TASKS)
    assert f"ran {len(TASKS)} cells" in err and f"{n_old} cells were already stored" in err
    assert "static" in set(pd.read_csv(out / "leaderboard.csv")["algorithm"])


def test_quick_and_seeds_change_the_runs(capsys, suite_file, tmp_path):
    board, _ = run_benchmark([], tmp_path / "q", suite=str(suite_file), quick=True, workers=1,
                             progress=False)
    capsys.readouterr()
    scores = pd.read_parquet(tmp_path / "q" / "scores.parquet")
    assert set(scores["seed"]) == {0, 1}  # [quick] seeds = 2
    rows = pd.read_parquet(next((tmp_path / "q" / "runs" / "quick-2seeds").rglob("results.parquet")))
    assert set(rows["duration_s"]) == {1.0}  # [quick] duration_s
    run_benchmark([], tmp_path / "q", suite=str(suite_file), quick=True, seeds=4, workers=1,
                  progress=False)
    assert set(pd.read_parquet(tmp_path / "q" / "scores.parquet")["seed"]) == {0, 1, 2, 3}
    assert set(board["algorithm"]) == set(REFERENCE_ALGORITHMS)


# ---------------------------------------------------------------------------- errors
@pytest.mark.parametrize("algorithm, token", [
    ("no_such_module_xyz:make", "no module named 'no_such_module_xyz'"),
    ("{mod}:gone", "has no attribute 'gone'"),
    ("{mod}:not_a_policy", "not an agents.base.Policy"),
    ("nothing_of_that_name", "unknown algorithm 'nothing_of_that_name'"),
])
def test_bad_algorithm_exits_2_before_running_anything(capsys, suite_file, tmp_path, user_plugin,
                                                       algorithm, token):
    out = tmp_path / "lb"
    rc, stdout, err = bench(capsys, suite_file, out, "--algorithm", algorithm.format(mod=user_plugin))
    assert rc == 2 and stdout == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and token in lines[0], err
    assert not out.exists()


def test_bad_suite_file_exits_2_naming_it(capsys, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace('scenario = "scenario1"', 'scenario = "scenario7"'))
    rc, _, err = bench(capsys, bad, tmp_path / "lb")
    assert rc == 2 and "bad.toml" in err and "unknown scenario 'scenario7'" in err
