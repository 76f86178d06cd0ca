"""The ratio rows of ``swarm-ta bench`` (issue 24): their arithmetic on fixed inputs, the targets
they carry, and the rows that stand in when a peer or memory is missing. Never speed."""

from __future__ import annotations

import math

import pytest

from benchmarks.throughput import efficiency as E
from benchmarks.throughput import estimates, harness, peers
from benchmarks.throughput.numpy_tick import fused_over_numpy_row
from benchmarks.throughput.pettingzoo import floor_row
from benchmarks.throughput.table import row_notes
from benchmarks.throughput.targets import RATIO_TARGETS


def _real_time(n: int, rate_rt: float, robot_ticks: float, ns: float, probe_ms: tuple[float, float],
               threads: int = 2) -> dict:
    """A measure_real_time row with the figures the ratios read."""
    return {"name": f"real_time/biobjective_ee/N{n}", "N": n, "B": 1, "rate": rate_rt,
            "robot_ticks_per_s": robot_ticks, "ns_per_robot_tick": ns, "threads": threads,
            "algorithm": "biobjective_ee", "wall_s": 3.0, "cpu_s": 5.5,
            "host_before": {"python_ms": probe_ms[0], "read_ns": 3.0},
            "host_after": {"python_ms": probe_ms[1], "read_ns": 3.0}}


IN_CACHE = {"N": 2000, "rate": 1e7, "ns_per_robot_tick": 100.0, "wall_s": 1.5, "cpu_s": 1.5,
            "algorithm": "biobjective_ee"}  # 100 ns per robot-tick on one thread: 1e7 robot-ticks/s


def test_efficiency_is_the_in_cache_ceiling_cost_over_the_measured_cost() -> None:
    # ceiling on 2 threads: 100 / 2 = 50 ns per robot-tick; measured 62.5 ns (1.6e7 robot-ticks/s)
    row = E.efficiency_row(_real_time(100_000, 1.6, 1.6e7, 62.5, (12.0, 12.0)), IN_CACHE)
    assert row["name"] == "efficiency/biobjective_ee/N100000" and row["unit"] == "ratio"
    assert row["rate"] == pytest.approx(50.0 / 62.5)
    assert row["numerator"]["rate"] == 1.6e7 and row["denominator"]["rate"] == pytest.approx(2e7)
    assert row["denominator"]["ns_per_robot_tick"] == pytest.approx(50.0)
    assert row["target"] == 0.85 and row["target_kind"] == "min" and row["met"] is False  # 0.8
    fast = E.efficiency_row(_real_time(100_000, 1.8, 1.8e7, 55.6, (12.0, 12.0)), IN_CACHE)
    assert fast["met"] is True  # 0.9 >= 0.85
    # one thread: the ceiling is the in-cache rate itself; N = 20,000 has no target
    one = E.efficiency_row(_real_time(20_000, 1.0, 5e6, 200.0, (12.0, 12.0), threads=1), IN_CACHE)
    assert one["rate"] == pytest.approx(0.5) and one["target"] is None and one["met"] is None
    million = E.efficiency_row(_real_time(1_000_000, 0.1, 1.4e7, 71.4, (12.0, 12.0)), IN_CACHE)
    assert million["target"] == 0.7 and million["met"] is True
    # a swarm the engine runs on one thread (below intra_env_min_robots) is judged against ONE
    # thread's ceiling, however many numba threads there were: at the ceiling's own cost, 1.0
    serial = E.efficiency_row({**_real_time(2000, 1.0, 1e7, 100.0, (12.0, 12.0)), "swarm_threads": 1},
                              IN_CACHE)
    assert serial["rate"] == pytest.approx(1.0) and serial["threads"] == 1
    assert serial["what"].endswith("2,000 robots, 1 thread")
    assert serial["denominator"]["rate"] == pytest.approx(1e7)


def test_bracketed_ceiling_is_the_mean_cost_of_the_two_around_a_row() -> None:
    before = dict(IN_CACHE, ns_per_robot_tick=80.0)
    after = dict(IN_CACHE, ns_per_robot_tick=120.0)
    c = E.bracket_ceiling(before, after)
    # mean cost 100 ns (not the mean rate: 1e9 / 80 and 1e9 / 120 average to 1.04e7)
    assert c["ns_per_robot_tick"] == pytest.approx(100.0) and c["rate"] == pytest.approx(1e7)
    assert c["robot_ticks_per_s"] == pytest.approx(1e7) and c["bracket_ns"] == [80.0, 120.0]
    assert c["drift"] == pytest.approx(1.5) and c["wall_s"] == 3.0 and c["N"] == 2000
    row = E.efficiency_row(_real_time(100_000, 1.6, 1.6e7, 62.5, (12.0, 12.0)), c)
    assert row["rate"] == pytest.approx(50.0 / 62.5)  # the same as against a steady 100 ns


def test_each_large_swarm_is_judged_against_the_ceilings_timed_around_it(monkeypatch) -> None:
    # the host slows down over the run: ceilings of 100, 120, 150, 150 ns in turn
    ceilings = iter([100.0, 120.0, 150.0, 150.0, 150.0])
    order = []

    def fake_in_cache(*a, **k):
        order.append("ceiling")
        return dict(IN_CACHE, ns_per_robot_tick=next(ceilings), host_before={}, host_after={})

    def fake_real_time(n, algorithm, **kw):
        order.append(n)
        return _real_time(n, 1.0, 1e7, 100.0, (12.0, 12.0))  # 100 wall ns on 2 threads

    monkeypatch.setattr(E, "measure_in_cache", fake_in_cache)
    monkeypatch.setattr(E, "measure_real_time", fake_real_time)
    monkeypatch.setattr(E, "measure_memory", lambda n: {"per_robot_bytes": 1000.0})
    monkeypatch.setattr(E, "available_memory_bytes", lambda: 1 * 2**30)  # no million
    rows = {r["name"]: r for r in E.run_efficiency(seconds=0.0)}
    assert order == ["ceiling", 2000, "ceiling", 20_000, "ceiling", 100_000, "ceiling"]
    # efficiency = (ceiling / 2 threads) / 100 ns, the ceiling the mean of the two around
    assert rows["efficiency/biobjective_ee/N2000"]["rate"] == pytest.approx(110.0 / 2 / 100.0)
    assert rows["efficiency/biobjective_ee/N20000"]["rate"] == pytest.approx(135.0 / 2 / 100.0)
    eff = rows["efficiency/biobjective_ee/N100000"]
    assert eff["rate"] == pytest.approx(150.0 / 2 / 100.0) and eff["ceiling_bracket_ns"] == [150.0, 150.0]
    assert "in_cache/biobjective_ee/N2000/after_N100000" in rows
    assert rows["real_time_ceiling/biobjective_ee/N100000"]["ns_per_robot_tick"] == pytest.approx(150.0)
    notes = row_notes(rows["efficiency/biobjective_ee/N20000"])
    assert "ceiling 120.0/150.0 ns before/after" in notes and "not to be trusted" not in notes
    moved = row_notes({**eff, "ceiling_bracket_ns": [100.0, 150.0]})
    assert "host moved 1.50x: not to be trusted" in moved


@pytest.mark.parametrize(("n_envs", "n_robots", "threads", "split"),
                         [(1, 10_000, 2, True), (1, 9_999, 2, False), (1, 100_000, 1, False),
                          (2, 100_000, 2, False)])
def test_which_runs_split_one_swarm_over_threads(n_envs, n_robots, threads, split) -> None:
    from swarm_ta_env.sim.engine import INTRA_ENV_MIN_ROBOTS, splits_over_threads

    assert INTRA_ENV_MIN_ROBOTS == 10_000  # the cases above sit on either side of it
    assert splits_over_threads(n_envs, n_robots, threads) is split


def test_real_time_is_scaled_to_a_12_ms_host_by_the_probes_around_its_row() -> None:
    # probes of 24 and 30 ms: a host 2.25x slower than the 12 ms one, so 1.2x here is 2.7x there
    row = E.real_time_scaled_row(_real_time(100_000, 1.2, 1.2e7, 83.3, (24.0, 30.0)))
    assert row["name"] == "real_time_scaled/biobjective_ee/N100000"
    assert row["rate"] == pytest.approx(1.2 * 27.0 / 12.0)
    assert row["denominator"]["probe_ms"] == pytest.approx(27.0)
    assert row["denominator"]["rate"] == pytest.approx(12.0 / 27.0)
    assert row["target"] == 2.5 and row["met"] is True  # 2.7 >= 2.5
    slow = E.real_time_scaled_row(_real_time(100_000, 1.2, 1.2e7, 83.3, (12.0, 12.0)))
    assert slow["rate"] == pytest.approx(1.2) and slow["met"] is False


def test_a_time_is_scaled_the_other_way_and_judged_at_most_its_target() -> None:
    measured = {"name": "reproduction/cold", "what": "swarm-ta reproduce", "path": "auto", "B": None,
                "N": None, "rate": 400.0, "wall_s": 400.0, "cpu_s": 700.0}
    probes = [{"python_ms": 30.0, "read_ns": 1.0}, {"python_ms": 30.0, "read_ns": 1.0}]
    row = estimates.scaled_time_row("reproduction/cold_scaled", "scaled", measured, probes)
    assert row["rate"] == pytest.approx(400.0 * 12.0 / 30.0) and row["unit"] == "s"  # 160 s
    assert row["target"] == 180.0 and row["target_kind"] == "max" and row["met"] is True
    assert row["measured"]["rate"] == 400.0 and row["host"]["probe_ms"] == 30.0
    fast_host = estimates.scaled_time_row("reproduction/cold_scaled", "scaled", measured,
                                          [{"python_ms": 12.0, "read_ns": 1.0}])
    assert fast_host["rate"] == pytest.approx(400.0) and fast_host["met"] is False


def test_native_over_vmas_divides_the_two_rates_and_only_dispersion_rollout_has_a_target() -> None:
    native = {"rate": 1.5e6, "wall_s": 1.0, "cpu_s": 1.0}
    vmas = {"rate": 5e4, "wall_s": 1.0, "cpu_s": 1.0, "B": 256, "N": 20}
    row = peers.native_over_vmas_row(native, {**vmas, "scenario": "dispersion", "loop": "rollout"})
    assert row["name"] == "peer/native_over_vmas/dispersion/rollout"
    assert row["rate"] == pytest.approx(30.0) and row["target"] == 25.0 and row["met"] is True
    assert (row["numerator"]["rate"], row["denominator"]["rate"]) == (1.5e6, 5e4)
    step = peers.native_over_vmas_row(native, {**vmas, "scenario": "flocking", "loop": "step"})
    assert step["rate"] == pytest.approx(30.0) and step["target"] is None and step["met"] is None


def test_pettingzoo_floor_and_numpy_reference_are_plain_quotients() -> None:
    floor = floor_row(20, {"robot_steps_per_s": 3e6, "wall_s": 1.0, "cpu_s": 1.0},
                      {"robot_steps_per_s": 5e5, "wall_s": 1.0, "cpu_s": 1.0})
    assert floor["rate"] == pytest.approx(6.0) and floor["denominator"]["rate"] == 5e5
    ratio = fused_over_numpy_row({"rate": 2e7, "threads": 2, "wall_s": 1.0, "cpu_s": 2.0},
                                 {"rate": 4e5, "N": 20_000, "wall_s": 1.0, "cpu_s": 1.0})
    assert ratio["name"] == "fused_over_numpy/static/N20000" and ratio["rate"] == pytest.approx(50.0)


def test_a_zero_denominator_gives_no_ratio_and_no_verdict() -> None:
    row = harness.ratio_row("efficiency/biobjective_ee/N100000", "x", harness.rate_of("a", 1.0, "u"),
                            harness.rate_of("b", 0.0, "u"), path="fused", B=1, N=1, wall_s=0.0, cpu_s=0.0)
    assert math.isnan(row["rate"]) and row["met"] is None and row["target"] == 0.85


def test_every_ratio_target_says_its_kind_and_whether_it_is_a_ratio() -> None:
    for name, t in RATIO_TARGETS.items():
        assert t.kind in ("min", "max") and (t.unit == "ratio") is t.ratio, name
    assert RATIO_TARGETS["reproduction/cold_scaled"].kind == "max"


def test_million_row_says_what_memory_it_needs_when_short(monkeypatch: pytest.MonkeyPatch) -> None:
    measured = []

    def fake_real_time(n, algorithm, **kw):
        measured.append((n, kw["threads"]))
        return _real_time(n, 1.0, 1e7, 100.0, (12.0, 12.0))

    monkeypatch.setattr(E, "measure_in_cache", lambda *a, **k: dict(IN_CACHE, host_before={}, host_after={}))
    monkeypatch.setattr(E, "measure_real_time", fake_real_time)
    monkeypatch.setattr(E, "measure_memory", lambda n: {"per_robot_bytes": 1000.0})
    monkeypatch.setattr(E, "available_memory_bytes", lambda: 3 * 2**30)  # 3 GB free
    rows = E.run_efficiency(seconds=0.0)
    # 1000 bytes x 2 headroom: 2 GB for a million robots fits in 3 GB; 100,000 trivially
    assert measured == [(n, 2) for n in (2000, 20_000, 100_000, 1_000_000)]
    names = [r["name"] for r in rows]
    assert "real_time_scaled/biobjective_ee/N100000" in names
    assert "real_time_ceiling/biobjective_ee/N100000" in names
    measured.clear()
    monkeypatch.setattr(E, "available_memory_bytes", lambda: 1 * 2**30)  # 1 GB free
    short = {r["name"]: r for r in E.run_efficiency(seconds=0.0)}
    assert measured == [(n, 2) for n in (2000, 20_000, 100_000)]
    m = short["efficiency/biobjective_ee/N1000000"]
    assert m["available"] is False and m["reason"] == "needs 1.9 GB, have 1.0"
    assert m["met"] is None and m["target"] == 0.7  # the target stays beside the missing row
    quick = [r["name"] for r in E.run_efficiency(quick=True, seconds=0.0)]
    assert "efficiency/biobjective_ee/N1000000" not in quick and "efficiency/biobjective_ee/N20000" in quick


def test_without_vmas_the_peer_rows_say_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(peers, "missing_peers", lambda: 'vmas is not installed: pip install ".[peers]"')
    monkeypatch.setattr(peers, "measure_pettingzoo_floor", lambda n, **kw: {"name": "floor"})
    rows = peers.run_peers(quick=True)
    assert [r["name"] for r in rows] == ["floor", "peer/native_over_vmas/dispersion/rollout"]
    row = rows[1]
    assert row["available"] is False and "pip install" in row["reason"] and row["met"] is None
    assert row["target"] == 25.0


def test_vmas_row_counts_robot_steps_of_every_env_and_agent() -> None:
    pytest.importorskip("vmas")
    pytest.importorskip("torchrl")
    r = peers.measure_vmas("dispersion", "step", num_envs=2, n_agents=3, seconds=0.0, min_calls=2)
    assert (r["B"], r["N"], r["unit"]) == (2, 3, "robot-steps/s")
    assert r["rate"] == pytest.approx(max(r["windows"])) and r["torch_threads"] == 1
