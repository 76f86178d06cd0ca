"""benchmarks/throughput/torchrl_env.py: rows of the TorchRL-side benchmarks (counts, never speed)."""

from __future__ import annotations

import pytest

pytest.importorskip("torchrl")

from benchmarks.throughput import torchrl_env as M
from benchmarks.throughput.table import MEASUREMENT_KEYS


def test_native_rows_are_the_best_window_and_targets_apply_only_to_the_issue_setting():
    r = M.measure_native(2, 3, seconds=0.0, min_steps=2, duration_s=0.05, numba_threads=1,
                         torch_threads=1)
    assert set(MEASUREMENT_KEYS) <= set(r)
    assert r["unit"] == "robot-steps/s" and r["rate"] == max(r["windows"]) > 0
    assert r["target"] is None and r["met"] is None and (r["B"], r["N"]) == (2, 3)
    assert r["numba_threads"] == 1 and r["torch_threads"] == 1
    k = M.measure_native(2, 3, seconds=0.0, min_steps=2, control="sync", ticks_per_step=10,
                         duration_s=0.5)
    assert k["robot_ticks_per_s"] == pytest.approx(10 * k["rate"])
    with pytest.raises(ValueError, match="loop must be one of 'step', 'rollout'"):
        M.measure_native(2, 3, loop="collector")


def test_a_rollout_call_counts_its_hundred_steps_of_every_env_and_robot():
    from swarm_ta_env.envs.torchrl import make_env

    env = make_env(2, 3, seed=0, duration_s=0.05)
    t = M.torchrl_rate(env, "rollout", seconds=0.0, min_calls=1)
    assert t["robot_steps_per_call"] == M.ROLLOUT_STEPS * 2 * 3
    assert t["robot_steps_per_s"] == pytest.approx(max(t["windows"]) * t["robot_steps_per_call"])
    assert t["calls"] == 3  # one per window (the untimed warm-up call is not counted)


def test_wrapper_row_counts_robot_steps():
    wrap = M.measure_pettingzoo_wrapper(3, seconds=0.0, min_steps=2)
    assert wrap["unit"] == "robot-steps/s" and wrap["rate"] == max(wrap["windows"]) > 0
    assert (wrap["B"], wrap["N"]) == (1, 3)


def test_action_guard_row_is_the_guard_time_over_the_step_time():
    r = M.measure_action_guard(4, 5, seconds=0.0, numba_threads=1, torch_threads=1)
    assert r["unit"] == "x step time" and (r["B"], r["N"]) == (4, 5)
    assert r["rate"] == pytest.approx(r["guard_us"] / r["step_us"])
    assert 0 < r["guard_us"] < r["step_us"]  # one isfinite over 60 numbers against a whole step
    assert r["target"] is None and r["met"] is None
