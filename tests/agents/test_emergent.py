"""Emergent behaviour of the four algorithms over 20 seeds of 60 s (paper section 5, SPEC 8).

Every statistical tolerance is justified next to it from the run-to-run spread; the seeds are
fixed (0..19), so the tests are deterministic, and a correct model would fail a 3-standard-error
bound for a fresh set of seeds well under 1% of the time per comparison.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.registry import PAPER_ALGORITHMS
from swarm_ta_env import WorldConfig, make_scenario

pytestmark = pytest.mark.usefixtures("one_numba_thread")

SEEDS = 20
F2_OPTIMA = (0.3, 1.0)  # local optima of scenario 2's f (paper eq. 7)
G_OPTIMUM = 0.8  # optimum of g in scenarios 1 and 2


def se(values: np.ndarray) -> float:
    """Standard error of the mean of per-run values."""
    return float(np.std(values, ddof=1) / math.sqrt(len(values)))


# --------------------------------------------------------------- scenario 2 (paper 5.2.2)
def test_baseline_ee_ends_in_consensus_in_scenario2(cell):
    m = cell("baseline_ee", "scenario2").metrics
    # consensus: the initial U(0, 1) genomes have std 1/sqrt(12) = 0.29 and the random walk,
    # which never copies, keeps 0.25-0.34 (next test); a copying population keeps only the
    # mutation noise (sigma_exp = 0.02) and the tail of the last copy wave: measured at most
    # 0.065 over these 20 seeds, so 0.1 is a loose bound that a split population cannot meet
    assert np.all(m["final_genome_std"] < 0.1)
    # the paper: "converges to one of the two local optima" of f. The consensus sits where
    # copying the fittest (f dominates the comparisons, g~ is shared by neighbours) leads;
    # mutations truncated at 1 keep the upper one a few sigma_exp below 1.0
    dist = np.min(np.abs(m["final_xbar"][:, None] - np.array(F2_OPTIMA)[None]), axis=1)
    assert np.all(dist < 0.1)


def test_random_walk_keeps_xbar_near_its_initial_value_in_scenario2(cell):
    res = cell("individual_random_walk", "scenario2", record_series=True)
    m = res.metrics
    xbar0 = res.series[:, 3, 0]
    # paper Fig. 9: each robot climbs to the optimum of f nearest its U(0, 1) start, so xbar
    # stays near the initial ~0.5; no run moves it by 0.2 (measured at most 0.12)
    assert np.all(np.abs(m["final_xbar"] - xbar0) < 0.2)
    # from U(0, 1) starts, robots below f's valley go to 0.3 and the rest to 1.0: with the valley
    # at b the expected end is 0.3 b + 1.0 (1 - b) (~0.55); the mean over 20 runs (se ~0.02)
    # must lie within 0.1 of it, far from g's optimum 0.8
    grid = np.linspace(0.3, 1.0, 7001)
    b = grid[np.argmin(make_scenario("scenario2").f(grid))]
    expected = 0.3 * b + 1.0 * (1 - b)
    assert abs(m["final_xbar"].mean() - expected) < 0.1
    assert m["final_xbar"].mean() + 3 * se(m["final_xbar"]) < G_OPTIMUM - 0.1
    assert np.all(m["final_genome_std"] > 0.2)  # no consensus: two groups remain


def test_biobjective_ee_moves_xbar_to_g_optimum_with_two_groups(cell):
    res = cell("biobjective_ee", "scenario2", record_genomes=True)
    m = res.metrics
    # paper Fig. 9: xbar moves from ~0.5 to ~0.8. Runs spread with sd ~0.09 (se ~0.02): the
    # mean must be within 0.1 of 0.8 (5 se; g itself loses < 25% within 0.1 of its optimum)
    assert abs(m["final_xbar"].mean() - G_OPTIMUM) < 0.1
    irw = cell("individual_random_walk", "scenario2").metrics["final_xbar"]
    gap = m["final_xbar"].mean() - irw.mean()
    assert gap > 3 * math.hypot(se(m["final_xbar"]), se(irw))  # clearly above the random walk
    # the split: with groups at 0.3 and 1.0, xbar = 0.8 needs ~2/7 of the robots low. Pooled
    # over runs both groups are populated and almost nothing lies between them
    final = res.genomes[:, -1, :]
    low = np.abs(final - F2_OPTIMA[0]) < 0.15
    high = np.abs(final - F2_OPTIMA[1]) < 0.15
    assert low.mean() > 0.1 and high.mean() > 0.5
    assert np.mean((final > 0.45) & (final < 0.8)) < 0.05
    # per run: a run counts as split with >= 2 robots in each group; measured 16 of 20, so
    # "at least half" leaves ~3 binomial sd of room
    split = (low.sum(axis=1) >= 2) & (high.sum(axis=1) >= 2)
    assert split.sum() >= SEEDS // 2


# --------------------------------------------------------------- Table 1 setting (SPEC 8)
# SPEC section 8 reference (independent prototype): (peak G, peak L, mean total)
REFERENCE = {
    "inbox": {"individual_random_walk": (11.67, 17.27, 12.93), "baseline_ee": (11.01, 18.41, 13.51),
              "affinity_ee": (10.79, 18.60, 13.50), "biobjective_ee": (13.28, 17.38, 14.44)},
    "snapshot": {"individual_random_walk": (11.67, 17.27, 12.93),  # reads no messages
                 "baseline_ee": (11.35, 18.27, 13.74), "affinity_ee": (11.28, 18.36, 13.74),
                 "biobjective_ee": (14.91, 16.05, 14.52)},
}
TABLE1_METRICS = ("peak_global", "peak_local", "mean_total")


def table1(cell, algorithm: str, message_model: str = "inbox", dt_s: float = 0.01):
    """The 20-seed Table 1 cell: scenario 1, w = 0.5, Table-2 sigma_exp (the defaults)."""
    return cell(algorithm, "scenario1", 0.5, SEEDS,
                WorldConfig(message_model=message_model, dt_s=dt_s)).metrics


@pytest.mark.slow
@pytest.mark.parametrize("message_model", ["inbox", "snapshot"])
@pytest.mark.parametrize("algorithm", PAPER_ALGORITHMS)
def test_table1_matches_spec_reference(cell, algorithm, message_model):
    m = table1(cell, algorithm, message_model)
    for name, ref in zip(TABLE1_METRICS, REFERENCE[message_model][algorithm], strict=True):
        # both our figure and the reference are 20-seed means with about the same spread, so
        # their difference has se sqrt(2) x ours (peak G / L: single-run sd ~1.2, se of the
        # difference ~0.4; mean total: sd 0.1 for the EE variants, ~0.8 for the random walk);
        # 3 se of the difference is the tolerance
        tol = 3 * math.sqrt(2) * se(m[name])
        assert abs(m[name].mean() - ref) < tol, (name, m[name].mean(), ref, tol)


@pytest.mark.slow
def test_random_walk_is_blind_to_the_message_model(cell):
    a, b = table1(cell, "individual_random_walk", "inbox"), table1(cell, "individual_random_walk", "snapshot")
    for k in a:
        assert np.array_equal(a[k], b[k]), k


@pytest.mark.slow
@pytest.mark.parametrize("message_model", ["inbox", "snapshot"])
def test_biobjective_ee_has_best_mean_total_fitness(cell, message_model):
    bio = table1(cell, "biobjective_ee", message_model)["mean_total"]
    for other in PAPER_ALGORITHMS[:-1]:
        m = table1(cell, other, message_model)["mean_total"]
        # paper Table 1 (0.99 above the next) and SPEC 8 (0.70 above): require the gap to
        # exceed 3 se of the difference of the two means
        assert bio.mean() - m.mean() > 3 * math.hypot(se(bio), se(m)), other


@pytest.mark.slow
@pytest.mark.parametrize("message_model", ["inbox", "snapshot"])
@pytest.mark.parametrize("algorithm", PAPER_ALGORITHMS)
def test_table1_does_not_depend_on_dt(cell, algorithm, message_model):
    """SPEC 1: Table 1 figures at dt = 0.05 s agree with dt = 0.01 s within noise.

    The test: for peak G, peak L and mean total, |mean(dt 0.05) - mean(dt 0.01)| < max(3 se
    of the difference, 0.2). The floor 0.2 (1.4% of a mean total of ~14) is below the SPEC's
    quoted run-to-run spread of a 20-seed mean (+-0.3), i.e. below the precision at which
    Table 1 figures are compared; it matters only for the EE mean totals, whose spread is
    tiny (se ~0.02). Measured with 200 seeds, a real but small dt effect exists there: the
    bi-objective EE mean total rises by ~0.13 from dt 0.01 to 0.05 (coarser ticks make
    simultaneous loops, which hear each other, more common).
    """
    fine = table1(cell, algorithm, message_model, 0.01)
    coarse = table1(cell, algorithm, message_model, 0.05)
    for name in TABLE1_METRICS:
        tol = max(3 * math.hypot(se(fine[name]), se(coarse[name])), 0.2)
        diff = coarse[name].mean() - fine[name].mean()
        assert abs(diff) < tol, (name, diff, tol)


# --------------------------------------------------------------- control-loop rate
@pytest.mark.parametrize("dt_s", [0.01, 0.05])
def test_async_loop_rate_is_10_hz(cell, dt_s):
    rate = cell("static", "scenario1", 0.5, SEEDS, WorldConfig(dt_s=dt_s)).metrics["loop_rate_hz"]
    # Poisson loops at 10 Hz for 60 s: count sd sqrt(600) per robot, so the rate pooled over
    # 20 robots x 20 runs has se sqrt(10 / 60) / sqrt(400) = 0.02 Hz; allow 3 se
    pooled_se = math.sqrt(10.0 / 60.0) / math.sqrt(20 * SEEDS)
    assert abs(rate.mean() - 10.0) < 3 * pooled_se
    # and the runs spread as Poisson counts do (sd sqrt(10 / 60) / sqrt(20) = 0.09 Hz per run),
    # not as a periodic clock would (sd ~0): [0.5, 1.6] x is the 99.9% chi-square range, 19 dof
    ratio = np.std(rate, ddof=1) / (math.sqrt(10.0 / 60.0) / math.sqrt(20))
    assert 0.5 < ratio < 1.6


def test_sync_loop_rate_is_exactly_one_per_period(cell):
    world = WorldConfig(control="sync", control_period_s=0.1, duration_s=10.0)
    rate = cell("static", "scenario1", 0.5, 3, world).metrics["loop_rate_hz"]
    assert np.allclose(rate, 10.0, rtol=1e-12)
