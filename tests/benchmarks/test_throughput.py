"""The throughput benchmarks return well-formed, correctly counted results (no timing asserts).

Speed itself is measured by ``swarm-ta bench``, never asserted here: the machine may be busy.
Runtime of this file: a few seconds (the CLI test runs the --quick grid once).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from benchmarks import throughput as T
from benchmarks.throughput.table import JSON_KEYS, MEASUREMENT_KEYS, format_table
from swarm_ta_cli.cli import main


@pytest.mark.parametrize("path", T.PATHS)
def test_robot_ticks_are_envs_times_robots_times_ticks(path: str) -> None:
    # 12 ticks in episodes of 5 ticks: the count must survive the resets between episodes.
    r = T.measure_engine(3, 4, path=path, seconds=0.0, min_ticks=12, max_ticks=12, duration_s=0.05)
    assert (r["B"], r["N"], r["ticks"]) == (3, 4, 12)
    assert r["robot_ticks"] == 3 * 4 * 12
    assert r["episodes"] == 3  # 5 + 5 + 2 ticks
    assert r["rate"] > 0 and r["wall_s"] > 0
    assert r["rate"] == pytest.approx(r["robot_ticks"] / r["wall_s"])
    assert r["unit"] == "robot-ticks/s" and r["target"] is None and r["met"] is None


def test_engine_cell_runs_at_least_the_asked_wall_time() -> None:
    r = T.measure_engine(2, 3, path="engine", seconds=0.05, min_ticks=1)
    assert r["wall_s"] >= 0.05
    assert r["robot_ticks"] == 2 * 3 * r["ticks"] and r["ticks"] >= 1


def test_targets_attach_to_the_issue_cells_only() -> None:
    # The target cell is B = 1024, N = 20; two ticks keep it cheap.
    r = T.measure_engine(1024, 20, path="fused", seconds=0.0, min_ticks=2, max_ticks=2)
    assert r["target"] == T.TARGET_STATIC_N20_B1024
    assert r["met"] is (r["rate"] >= T.TARGET_STATIC_N20_B1024)
    one = T.measure_engine(1024, 20, path="fused", seconds=0.0, min_ticks=2, max_ticks=2, threads=1)
    assert one["threads"] == 1 and one["target"] is None


@pytest.mark.parametrize("kwargs, word", [
    ({"path": "gpu"}, "path"), ({"n_envs": 0}, "n_envs"), ({"seconds": -1.0}, "seconds"),
    ({"min_ticks": 5, "max_ticks": 2}, "max_ticks"),
])
def test_bad_cell_settings_raise_value_error(kwargs: dict, word: str) -> None:
    args = {"n_envs": 1, "n_robots": 2, **kwargs}
    with pytest.raises(ValueError, match=word):
        T.measure_engine(args.pop("n_envs"), args.pop("n_robots"), **args)


def test_cost_ratio_is_small_n_rate_over_large_n_rate() -> None:
    def row(path: str, B: int, N: int, rate: float) -> dict:
        return {"path": path, "B": B, "N": N, "rate": rate, "wall_s": 1.0, "cpu_s": 1.0}

    grid = [row("fused", 64, 20, 8e6), row("fused", 64, 2000, 2e6), row("engine", 64, 20, 3e6),
            row("engine", 64, 2000, 2e6), row("engine", 1, 20, 1e6)]  # B = 1 lacks N = 2000
    ratios = {r["name"]: r for r in T.cost_ratios(grid)}
    assert set(ratios) == {"cost_ratio/fused/B64", "cost_ratio/engine/B64"}
    assert ratios["cost_ratio/fused/B64"]["rate"] == pytest.approx(4.0)
    assert ratios["cost_ratio/fused/B64"]["met"] is False  # 4x > 3x target
    assert ratios["cost_ratio/engine/B64"]["rate"] == pytest.approx(1.5)
    assert ratios["cost_ratio/engine/B64"]["met"] is True


def test_policy_cost_compares_against_the_static_policy_on_each_path() -> None:
    rows = T.measure_policy_cost(2, 5, seconds=0.0)
    assert [(r["path"], r["algorithm"]) for r in rows] == [
        ("engine", "static"), ("engine", "biobjective_ee"), ("fused", "static"), ("fused", "biobjective_ee")]
    for base, ee in (rows[0:2], rows[2:4]):
        assert ee["policy_fraction"] == pytest.approx(1.0 - ee["rate"] / base["rate"])


def test_pettingzoo_counts_robot_steps_and_its_target_is_for_20_robots_default_spaces() -> None:
    r = T.measure_pettingzoo(4, seconds=0.0, min_steps=6)
    assert r["steps"] == 3 * 6  # three windows of exactly min_steps steps with seconds = 0
    assert r["rate"] == pytest.approx(max(r["windows"])) and r["unit"] == "robot-steps/s"
    assert r["target"] is None
    assert T.measure_pettingzoo(20, seconds=0.0, min_steps=2)["target"] == T.TARGET_PETTINGZOO
    assert T.measure_pettingzoo(20, seconds=0.0, min_steps=2, dtype=np.float64)["target"] is None


def test_reproduction_episode_count_matches_spec_section_7() -> None:
    # SPEC section 7, 20 runs per cell, 4 algorithms: sigma_sweep 6 sigmas under both message
    # models (section 2: Table 1 is reported under both); w sweeps (51 weights 0, 0.02, .., 1)
    # for scenario 1, scenario 2 and the sparse scenario 2; genomes_s2 one cell; long_term and
    # long_term_noisy 3 scenarios x 51 weights.
    expected = 20 * 4 * (6 * 2 + 3 * 51 + 1 + 2 * 3 * 51)
    assert T.reproduction_episodes()[0] == expected


def test_experiment_rows_and_estimate_are_consistent() -> None:
    rows = T.measure_experiment(2, 0.2, repeats=1)
    names = [r["name"] for r in rows]
    assert names[:4] == [f"experiment/{a}" for a in T.PAPER_ALGORITHMS]
    assert names[4:] == ["experiment/table1_cell", "reproduction_estimate"]
    cell, est = rows[4], rows[5]
    assert cell["wall_s"] == pytest.approx(sum(r["wall_s"] for r in rows[:4]))
    per_episode_60s = sum(r["wall_s"] / 2 for r in rows[:4]) / 4 * (60.0 / 0.2)
    assert est["rate"] == pytest.approx(est["episodes"] * per_episode_60s)
    assert est["target"] == T.TARGET_REPRODUCTION_S_MAX and est["target_kind"] == "max"


def test_cli_quick_json_prints_exactly_one_strict_json_object(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "--quick", "--json"]) == 0
    out = capsys.readouterr().out

    def no_nan(token: str) -> None:
        raise AssertionError(f"non-standard JSON constant {token}")

    data = json.loads(out, parse_constant=no_nan)  # raises on any extra text around the object
    assert isinstance(data, dict) and set(JSON_KEYS) <= set(data)
    for key in ("cores", "numba_threads", "numba", "numpy", "pettingzoo", "python", "load_avg_1_5_15",
                "host_before", "host_after"):
        assert key in data["machine"]
    assert data["settings"]["quick"] is True
    names = {m["name"] for m in data["measurements"]}
    assert {"engine/static/B1/N20", "fused/static/B64/N200", "pettingzoo/N20", "reproduction_estimate",
            "reproduction_estimate/scaled", "efficiency/biobjective_ee/N2000",
            "efficiency/biobjective_ee/N20000", "fused_over_numpy/static/N2000",
            "peer/pettingzoo_textbook_over_ours/N20"} <= names
    assert "efficiency/biobjective_ee/N1000000" not in names  # never in --quick
    assert all(m["topic"] in T.TOPICS for m in data["measurements"])
    for m in data["measurements"]:
        assert set(MEASUREMENT_KEYS) <= set(m), m["name"]
        if m.get("available", True):
            assert m["rate"] > 0, m["name"]
        if "robot_ticks" in m:
            assert m["robot_ticks"] == m["B"] * m["N"] * m["ticks"]
        if m["unit"] == "ratio" and m.get("available", True):  # self-explaining: the two rates
            num, den = m["numerator"], m["denominator"]
            assert {"name", "rate", "unit"} <= set(num) and {"name", "rate", "unit"} <= set(den)
            assert m["rate"] == pytest.approx(num["rate"] / den["rate"]), m["name"]


def test_table_has_one_row_per_measurement_with_target_verdicts() -> None:
    machine = {"cores": 2, "processor": "cpu", "numba": "0", "numba_threads": 2,
               "numba_threading_layer": "omp", "numpy": "2", "pettingzoo": "1", "python": "3",
               "load_avg_1_5_15": [0.5, 0.5, 0.5], "load_avg_before": [0.4, 0.4, 0.4]}
    ms = [T.result_row("a", "engine cell", path="engine", B=1024, N=20, rate=2.5e7, unit="robot-ticks/s",
                    wall_s=1.0, cpu_s=2.0, target=2e7),
          T.result_row("b", "reproduction", path="auto", B=20, N=20, rate=400.0, unit="s", wall_s=400.0,
                    cpu_s=float("nan"), target=300.0, target_max=True)]
    text = format_table({"machine": machine, "measurements": ms, "settings": {}})
    lines = text.splitlines()
    engine_row = next(line for line in lines if line.startswith("engine cell"))
    repro_row = next(line for line in lines if line.startswith("reproduction"))
    assert ">= 2e+07" in engine_row and re.search(r"\byes\b", engine_row)
    assert "<= 300.0" in repro_row and re.search(r"\bNO\b", repro_row)
    assert "warning" not in text  # load below the core count


def test_cli_rejects_negative_seconds(capsys: pytest.CaptureFixture) -> None:
    assert main(["bench", "--seconds", "-1"]) == 2
    assert "--seconds" in capsys.readouterr().err


def test_startup_rows_time_real_commands_against_the_targets() -> None:
    rows = T.measure_startup(repeats=3)
    assert [r["name"] for r in rows] == ["startup/help", "startup/run_one_seed"]
    for r, target in zip(rows, (T.TARGET_HELP_S_MAX, T.TARGET_RUN_ONE_SEED_S_MAX), strict=True):
        assert r["target"] == target and r["target_kind"] == "max" and r["unit"] == "s"
        assert len(r["walls_s"]) == 3 and r["rate"] == sorted(r["walls_s"])[1]  # the median
        assert r["met"] is (r["rate"] <= target)
    # a run imports numpy and numba and loads kernels; --help does none of it
    assert rows[0]["rate"] < rows[1]["rate"]


def test_kernel_load_row_splits_a_fresh_process_into_phases() -> None:
    r = T.measure_kernel_load(repeats=1)
    assert r["name"] == "startup/kernel_load" and r["unit"] == "s"
    parts = r["parts_s"]
    assert set(parts) == {"import numpy", "import numba", "import project", "first run", "second run"}
    assert r["rate"] == pytest.approx(parts["first run"] - parts["second run"])
    assert r["rate"] > 0  # the first run of a process loads the kernels, the second does not
