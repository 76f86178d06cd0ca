"""The ablations' per-run measures on hand-built genome trajectories and fitness series."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.experiments.measures import (
    convergence_measures,
    first_reach,
    group_boundary,
    group_measures,
    largest_gap,
    lasting_switches,
    tenure,
)
from swarm_ta_env.scenarios import make_scenario

DT = 0.1


def test_largest_gap_leaves_two_robots_a_side():
    np.testing.assert_allclose(largest_gap(np.array([[0.0, 0.1, 0.8, 0.9], [0.5, 0.5, 0.5, 0.5]])),
                               [0.7, 0.0])


def test_group_boundary_is_the_dip_of_f():
    assert group_boundary(make_scenario("scenario3_1").f) == pytest.approx(0.5, abs=1e-3)  # symmetric
    b = group_boundary(make_scenario("scenario2").f)
    f = make_scenario("scenario2").f
    grid = np.linspace(0.3, 1.0, 7001)
    assert b == pytest.approx(grid[np.argmin(f(grid))], abs=2e-3)
    assert group_boundary(make_scenario("scenario1").f) == 0.5  # unimodal: no dip


def test_lasting_switches_ignore_short_excursions():
    lab = np.array([0] * 20 + [1] * 3 + [0] * 20 + [1] * 30)  # an excursion of 3, then a move
    assert lasting_switches(lab, 10) == 1
    assert lasting_switches(lab, 3) == 3
    assert lasting_switches(np.zeros(50, dtype=np.int8), 10) == 0


def test_tenure_counts_moves_between_groups():
    t = np.arange(601) * DT  # 60 s
    traj = np.tile(np.where(t < 30, 0.3, 1.0)[:, None], (1, 4))  # every robot moves once at 30 s
    traj[100:102, 0] = 1.0  # robot 0: a 0.2 s excursion at 10 s (two label changes)
    traj[:, 3] = 0.3  # robot 3 stays
    exc, lasting, ten = tenure(traj, DT, boundary=0.65)
    minutes = 4 * 60 / 60
    assert exc == pytest.approx((3 + 2) / minutes)
    assert lasting == pytest.approx(3 / minutes)
    assert ten == pytest.approx(4 * 60 / (3 + 4))  # robot-time / stretches
    # jitter inside the hysteresis band (0.65 +- 0.1) is not a move
    jitter = np.tile((0.6 + 0.1 * (np.arange(601) % 2))[:, None], (1, 2))
    assert tenure(jitter, DT, 0.65)[0] == 0.0


def test_collapse_and_split_fraction():
    t = np.arange(601) * DT
    split = np.where(np.arange(20) < 10, 0.3, 1.0)
    runs = np.empty((3, 601, 20))
    runs[0] = split  # split throughout
    runs[1] = np.where(t[:, None] < 30, split, 1.0)  # split, then everyone at 1.0 from 30 s
    runs[2] = 0.3  # consensus throughout: never split, so not "collapsed"
    m = group_measures(runs, DT, boundary=0.65)
    np.testing.assert_array_equal(m["two_groups_final"], [1, 0, 0])
    np.testing.assert_array_equal(m["collapsed"], [0, 1, 0])
    np.testing.assert_allclose(m["split_time_frac"], [1, 0, 0])
    assert m["group_switches_per_min"][0] == 0 and m["group_switches_per_min"][1] == pytest.approx(10 / 20)


def test_convergence_measures_on_a_ramp():
    # F rises linearly from 0 to 10 over 10 s (dt 0.1), stays at 10, with one spike to 10.5 at
    # 20 s (the peak); L rises twice as slowly; G jumps to 5 at 1 s
    t = np.arange(601) * DT
    f = np.minimum(t, 10.0)
    f[200] = 10.5
    lo = np.minimum(t / 2, 10.0)
    g = np.where(t >= 1.0, 5.0, 0.0)
    m = convergence_measures(np.stack([f, lo, g, np.zeros_like(t)])[None], DT)
    assert m["conv_f90"][0] == pytest.approx(9.5)  # first F >= 0.9 * 10.5 = 9.45
    assert m["conv_f95"][0] == pytest.approx(10.0)  # 9.975
    assert m["conv_f99"][0] == pytest.approx(20.0)  # 10.395: only the spike
    assert m["conv_final95"][0] == pytest.approx(9.5)  # 0.95 of the final level 10
    assert m["conv_l95"][0] == pytest.approx(19.0)
    assert m["conv_g95"][0] == pytest.approx(1.0)
    # 1 s average: t - 0.45 on the ramp, peak 10.05 (the spike spread over 10 samples), so
    # 0.95 * 10.05 is first reached at t = 10.0
    assert m["conv_smooth95"][0] == pytest.approx(10.0)
    # a level never reached is NaN, not the end of the episode
    assert np.isnan(first_reach(np.array([[0.0, 1.0, 2.0]]), np.array([5.0]), 0.95, DT)[0])
