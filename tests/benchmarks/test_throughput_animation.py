"""benchmarks/throughput/animation.py: the ``swarm-ta animate`` rows of ``swarm-ta bench``."""

from __future__ import annotations

from agents.animation import default_frame_every, frame_ticks
from benchmarks.throughput.animation import TARGET_ANIMATE_S_MAX, measure_animation, measure_frame_cost


def test_frame_cost_row_counts_the_frames_written_and_divides_the_wall_time():
    r = measure_frame_cost(6, duration_s=0.3)
    assert r["frames"] == len(frame_ticks(30, default_frame_every(30, 0.01))) == 4
    assert r["unit"] == "ms/frame" and abs(r["rate"] * r["frames"] / 1e3 - r["wall_s"]) < 1e-9
    assert (r["B"], r["N"], r["target"], r["met"]) == (1, 6, None, None)


def test_quick_rows_are_in_process_only_and_the_target_is_the_issue_s():
    rows = measure_animation(quick=True)
    assert [(r["name"], r["frames"]) for r in rows] == [("animate/frame/N20", 21)]  # 2 s, 0.1 s apart
    assert TARGET_ANIMATE_S_MAX == 10.0  # issue 25: one 60 s episode of 20 robots
