"""Large-swarm measurements (benchmarks/throughput/scaling.py): counts and bytes, never speed."""

from __future__ import annotations

import pytest

from benchmarks.throughput import scaling as S
from swarm_ta_env.config import WorldConfig


def test_memory_per_robot_is_linear_in_n_and_b():
    row = S.measure_memory(2000)
    assert row["unit"] == "bytes/robot" and row["N"] == 2000
    # no array grows faster than N: the fit at (N, 2N) predicts 3N within 1% (the inbox
    # capacity at a fixed density changes by at most one slot between these sizes)
    predicted = row["fixed_bytes"] + 3 * 2000 * row["per_robot_bytes"]
    assert sum(S.state_bytes(1, 6000).values()) == pytest.approx(predicted, rel=0.01)
    # B swarms hold B times the robot arrays (the engine keeps one state per swarm)
    one, three = sum(S.state_bytes(1, 500).values()), sum(S.state_bytes(3, 500).values())
    assert three == pytest.approx(3 * one, rel=0.01)
    # the per-robot part is at least the packed robot fields and the inbox of C slots x 4 floats
    c = WorldConfig.at_density(2000).resolved_inbox_capacity
    assert row["per_robot_bytes"] >= 8 * 4 * c


def test_real_time_factor_is_simulated_over_wall_seconds():
    r = S.measure_real_time(50, "static", seconds=0.0, min_ticks=7)
    assert r["ticks"] >= 7 and r["unit"] == "x real time"
    assert r["rate"] == pytest.approx(r["ticks"] * WorldConfig().dt_s / r["wall_s"])
    assert r["target"] is None and r["met"] is None  # the target is for 100,000 robots only


def test_cost_vs_n_skips_cells_beyond_the_memory_budget_and_normalises_by_the_smallest_n():
    rows = S.measure_cost_vs_n((20, 2000), (1, 1024), seconds=0.0, budget=5_000_000)
    # 1 x 2000 robots fit in 5 MB at ~1.3 kB each; 1024 x 20 = 20,480 robots do not
    assert [(r["B"], r["N"]) for r in rows] == [(1, 20), (1, 2000)]
    assert rows[0]["cost_vs_n20"] == 1.0
    ratio = rows[1]["ns_per_robot_tick"] / rows[0]["ns_per_robot_tick"]
    assert rows[1]["cost_vs_n20"] == pytest.approx(ratio)
    assert all(r["name"] == f"scaling/B{r['B']}/N{r['N']}" for r in rows)


def test_fits_and_bad_sizes():
    assert S.fits(2, 10, 100.0, budget=2000) and not S.fits(2, 11, 100.0, budget=2000)
    with pytest.raises(ValueError, match="n_robots"):
        S.measure_memory(1)


def test_real_time_ceiling_spreads_one_threads_in_cache_cost_over_every_thread(monkeypatch):
    import numba

    asked = {}

    def fake_measure(n_envs, n_robots, **kw):  # 100 ns per robot-tick, whatever is asked
        asked.update(n_envs=n_envs, n_robots=n_robots, **kw)
        return {"ns_per_robot_tick": 100.0, "wall_s": 1.0, "cpu_s": 1.0}

    monkeypatch.setattr(S, "measure_engine", fake_measure)
    r = S.measure_real_time_ceiling(50_000, "static", small_n=300, seconds=0.0)
    # the small swarm is measured alone, on one thread, with the same policy
    assert (asked["n_envs"], asked["n_robots"], asked["threads"], asked["algorithm"]) == (1, 300, 1, "static")
    # 100 ns x 50,000 robots over T threads per 0.01 s tick: 2 / T x real time
    T = numba.get_num_threads()
    assert r["threads"] == T and r["unit"] == "x real time" and r["N"] == 50_000
    assert r["rate"] == pytest.approx(WorldConfig().dt_s / (100e-9 * 50_000 / T))
    assert r["target"] is None  # a bound on this host, not a target
    for key in ("host_before", "host_after"):  # read beside the row, as the real-time row is
        assert r[key]["python_ms"] > 0 and r[key]["read_ns"] > 0
    with pytest.raises(ValueError, match="small_n"):
        S.measure_real_time_ceiling(50_000, small_n=0)
