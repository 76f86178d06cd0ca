"""benchmarks/throughput/envs.py: figure dicts of the multi-agent env benchmarks (not timed tests)."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")

from benchmarks.throughput import envs as M


def test_native_figures_are_the_best_window_and_targets_apply_only_to_the_issue_setting():
    r = M.measure_native(2, 3, seconds=0.0, min_steps=2, duration_s=0.05, numba_threads=1,
                         torch_threads=1)
    assert r["unit"] == "robot-steps/s" and r["rate"] == max(r["windows"]) > 0
    assert r["target"] is None and r["met"] is None and (r["B"], r["N"]) == (2, 3)
    assert r["numba_threads"] == 1 and r["torch_threads"] == 1
    k = M.measure_native(2, 3, seconds=0.0, min_steps=2, control="sync", ticks_per_step=10,
                         duration_s=0.5)
    assert k["robot_ticks_per_s"] == pytest.approx(10 * k["rate"])
    with pytest.raises(ValueError, match="loop must be one of 'step', 'rollout'"):
        M.measure_native(2, 3, loop="collector")


def test_pettingzoo_figures():
    env = M.measure_pettingzoo_env(3, seconds=0.0, min_steps=3, duration_s=0.05)
    wrap = M.measure_pettingzoo_wrapper(3, seconds=0.0, min_steps=2)
    assert env["target"] is None and env["rate"] == max(env["windows"]) > 0
    assert wrap["unit"] == env["unit"] == "robot-steps/s" and wrap["rate"] > 0


def test_action_guard_row_is_the_guard_time_over_the_step_time():
    r = M.measure_action_guard(4, 5, seconds=0.0, numba_threads=1, torch_threads=1)
    assert r["unit"] == "x step time" and (r["B"], r["N"]) == (4, 5)
    assert r["rate"] == pytest.approx(r["guard_us"] / r["step_us"])
    assert 0 < r["guard_us"] < r["step_us"]  # one isfinite over 60 numbers against a whole step
    assert r["target"] is None and r["met"] is None
