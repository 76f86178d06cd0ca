"""The NSGA-II front (swarm_ta_env/pareto/nsga2.py) against the exact one."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env.pareto import front_quality, pareto_front
from swarm_ta_env.pareto.nsga2 import SwarmFitnessProblem, nsga2_front
from swarm_ta_env.scenarios import Scenario, make_scenario

SCENARIOS = ("scenario1", "scenario2", "scenario3_1", "scenario3_2", "scenario3_3")


def test_problem_is_vectorised_and_minimises_negated_objectives() -> None:
    scen = make_scenario("scenario2")
    problem = SwarmFitnessProblem(scen, 7)
    X = np.random.default_rng(0).random((13, 7))
    F = problem.evaluate(X)
    for row, x in zip(F, X, strict=True):  # a plain per-individual loop as the reference
        assert row[0] == pytest.approx(-sum(float(scen.f(np.array([v]))[0]) for v in x), abs=1e-12)
        assert row[1] == pytest.approx(-7 * float(scen.g(np.array([x.mean()]))[0]), abs=1e-12)
    assert problem.n_var == 7 and problem.n_obj == 2
    assert np.all(problem.xl == 0) and np.all(problem.xu == 1)


def test_seeded_runs_repeat_and_seeds_differ() -> None:
    scen = make_scenario("scenario1")
    a = nsga2_front(scen, 10, pop_size=20, n_gen=15, seed=3)
    b = nsga2_front(scen, 10, pop_size=20, n_gen=15, seed=3)
    c = nsga2_front(scen, 10, pop_size=20, n_gen=15, seed=4)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.genomes, b.genomes)
    assert a.points.shape != c.points.shape or not np.array_equal(a.points, c.points)
    assert a.settings["seed"] == 3 and a.error_bound is None


@pytest.mark.parametrize("name", SCENARIOS)
def test_no_nsga2_point_beats_the_exact_front_beyond_the_grid_bound(name: str) -> None:
    """Every achievable point (L, G) has an exact-front point (L', G') with L' >= L - eps_L and
    G' >= G - eps_G (the grid rounding argument of exact.py)."""
    scen = make_scenario(name)
    exact = pareto_front(name)
    approx = nsga2_front(scen, 20, pop_size=40, n_gen=60, seed=0)
    eps_l, eps_g = exact.error_bound
    covered = ((exact.local[None, :] >= approx.local[:, None] - eps_l)
               & (exact.global_[None, :] >= approx.global_[:, None] - eps_g)).any(axis=1)
    assert covered.all()
    w = np.linspace(0, 1, 21)
    assert np.all(approx.best_total(w) <= exact.best_total(w) + exact.best_total_error(w))


def test_default_nsga2_reaches_the_exact_front_on_scenario1() -> None:
    """Default settings (pop 200, 400 generations, seed 0; a few seconds).

    Measured (objectives / N) with seeds 0 and 1: IGD 0.0030 / 0.0027, HV ratio 0.995 / 0.996,
    worst interior F* shortfall (w >= 0.25) 0.027 / 0.031 on ~17. Shorter runs are measurably
    worse: 50 generations give IGD 0.0085, HV ratio 0.986, shortfall 0.09-0.11; 100 give IGD
    0.005-0.007. The IGD floor of 200 points spread along the ~0.6-long exact front is ~0.001.
    The tolerances (IGD < 0.005, HV ratio > 0.99, shortfall < 0.05) sit between the two, with
    ~1.6x margin over the defaults' seed-to-seed scatter.
    """
    exact = pareto_front("scenario1")
    approx = pareto_front("scenario1", method="nsga2")
    q = front_quality(approx, exact)
    assert q.igd < 0.005
    assert q.hv_ratio > 0.99
    # in the interior of the front NSGA-II is within ~0.2% of F*
    w = np.array([0.25, 0.5, 0.75, 1.0])
    assert np.all(exact.best_total(w) - approx.best_total(w) < 0.05)


def test_user_defined_scenario_runs_under_nsga2() -> None:
    mine = Scenario("mine", f=lambda x: 1.0 - (x - 0.25) ** 2, g=lambda m: np.sin(np.pi * m))
    front = pareto_front(mine, n_robots=4, method="nsga2", pop_size=20, n_gen=20, seed=1)
    assert front.method == "nsga2" and front.genomes.shape == (len(front), 4)
    assert front.best_total(0.0) <= 4.0 + 1e-12 and front.best_total(0.0) > 3.5


def test_bad_settings_are_rejected() -> None:
    scen = make_scenario("scenario1")
    with pytest.raises(ValueError, match=r"n_gen must be an integer in .* got 0"):
        nsga2_front(scen, 20, n_gen=0)
    with pytest.raises(ValueError, match=r"n_robots .* got 2.5"):
        nsga2_front(scen, 2.5)
