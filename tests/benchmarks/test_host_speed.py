"""The host-speed probe of ``swarm-ta bench``: what it reports and when the table warns."""

from __future__ import annotations

import itertools

import pytest

from benchmarks.throughput import harness as H
from benchmarks.throughput import scaling as S
from benchmarks.throughput.table import format_table

MACHINE = {"cores": 2, "processor": "cpu", "numba": "0", "numba_threads": 2,
           "numba_threading_layer": "omp", "numpy": "2", "pettingzoo": "1", "python": "3",
           "load_avg_1_5_15": [0.5, 0.5, 0.5], "load_avg_before": [0.4, 0.4, 0.4]}


def _table(before: dict[str, float], after: dict[str, float]) -> str:
    return format_table({"machine": {**MACHINE, "host_before": before, "host_after": after},
                         "measurements": [], "settings": {}})


def test_probe_reports_the_best_timing_of_each_part(monkeypatch: pytest.MonkeyPatch) -> None:
    # a fake clock: each timed block lasts the next of these durations (s); the python loop
    # runs 3 times (30, 10, 20 ms), then the random read 3 times (4, 2, 3 ms for 2**20 reads)
    durations = iter([0.030, 0.010, 0.020, 0.004, 0.002, 0.003])
    now = itertools.count()
    clock = {"t": 0.0}

    def fake() -> float:
        if next(now) % 2 == 1:  # the end of a timed block
            clock["t"] += next(durations)
        return clock["t"]

    monkeypatch.setattr(H.time, "perf_counter", fake)
    probe = H.host_speed(repeats=3)
    assert probe["python_ms"] == pytest.approx(10.0)
    assert probe["read_ns"] == pytest.approx(0.002 * 1e9 / 2**20, abs=0.01)


def test_probe_rejects_a_repeat_count_below_one() -> None:
    with pytest.raises(ValueError, match="repeats"):
        H.host_speed(repeats=0)


def test_speed_change_is_the_largest_factor_either_way() -> None:
    a = {"python_ms": 10.0, "read_ns": 4.0}
    assert H.speed_change(a, a) == 1.0
    assert H.speed_change(a, {"python_ms": 15.0, "read_ns": 4.0}) == pytest.approx(1.5)
    assert H.speed_change({"python_ms": 15.0, "read_ns": 4.0}, a) == pytest.approx(1.5)
    assert H.speed_change(a, {"python_ms": 11.0, "read_ns": 2.0}) == pytest.approx(2.0)


def test_table_prints_both_probes_and_warns_only_on_a_change_beyond_the_threshold() -> None:
    before = {"python_ms": 12.0, "read_ns": 5.0}
    steady = _table(before, {"python_ms": 12.5, "read_ns": 5.2})
    assert "python loop 12.0/12.5 ms" in steady and "random read 5.0/5.2 ns" in steady
    assert "warning" not in steady
    slowed = _table(before, {"python_ms": 12.0 * (H.HOST_CHANGE_WARN + 0.05), "read_ns": 5.0})
    assert "warning: the host's speed changed by a factor 1.30" in slowed
    # results written before the probe existed still print
    old = format_table({"machine": MACHINE, "measurements": [], "settings": {}})
    assert "host speed" not in old


def test_real_time_row_carries_the_probes_around_its_own_run() -> None:
    r = S.measure_real_time(50, "static", seconds=0.0, min_ticks=3)
    for key in ("host_before", "host_after"):
        assert r[key]["python_ms"] > 0 and r[key]["read_ns"] > 0
    row = format_table({"machine": MACHINE, "measurements": [r], "settings": {}})
    assert "host python loop" in row


CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 23
model\t\t: 1
model name\t: AMD EPYC
cache size\t: 512 KB

processor\t: 1
vendor_id\t: AuthenticAMD
cpu family\t: 25
model\t\t: 17
model name\t: Other CPU
"""


def test_cpu_description_names_family_model_and_l3_of_the_first_cpu() -> None:
    # a bare "AMD EPYC" names two machine kinds alike; family, model and L3 tell them apart,
    # and only the first CPU's block is read (the second's numbers must not leak in)
    assert H.cpu_description(CPUINFO, "8192K") == "AMD EPYC, family 23 model 1, L3 8192K"
    assert H.cpu_description(CPUINFO) == "AMD EPYC, family 23 model 1"
    assert H.cpu_description("model name\t: Some ARM core\n") == "Some ARM core"
    assert H.cpu_description("processor\t: 0\nflags\t: fpu\n") == ""
