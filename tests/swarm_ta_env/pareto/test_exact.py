"""The exact (grid max-plus convolution) front of swarm_ta_env/pareto/exact.py."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from scipy.optimize import minimize

from swarm_ta_env.pareto import best_total, non_dominated, optimality_gap, pareto_front
from swarm_ta_env.pareto.exact import (
    best_local_sums,
    exact_front,
    grid_error_bound,
    lipschitz_estimate,
    max_plus_convolve,
)
from swarm_ta_env.scenarios import Scenario, make_scenario

SCENARIOS = ("scenario1", "scenario2", "scenario3_1", "scenario3_2", "scenario3_3")
FINE = np.linspace(0.0, 1.0, 100_001)  # contains every grid point k/1000 and mean s/20000


@pytest.mark.parametrize(("la", "lb"), [(1, 1), (5, 3), (3, 7), (11, 11)])
def test_max_plus_convolve_matches_brute_force(la: int, lb: int) -> None:
    rng = np.random.default_rng(la * 100 + lb)
    a, b = rng.normal(size=la), rng.normal(size=lb)
    c, arg = max_plus_convolve(a, b)
    expect = np.full(la + lb - 1, -np.inf)
    for i, j in itertools.product(range(la), range(lb)):
        expect[i + j] = max(expect[i + j], a[i] + b[j])
    np.testing.assert_allclose(c, expect, rtol=0, atol=1e-12)
    # the recorded split attains the maximum
    s = np.arange(c.size)
    np.testing.assert_allclose(a[arg] + b[s - arg], c, rtol=0, atol=1e-12)


def test_best_local_sums_matches_exhaustive_enumeration_n3_r10() -> None:
    scen = make_scenario("scenario2")  # bimodal f: a non-concave case
    R, N = 10, 3
    f_grid = scen.f(np.arange(R + 1) / R)
    node = best_local_sums(f_grid, N)
    expect = np.full(N * R + 1, -np.inf)
    for idx in itertools.product(range(R + 1), repeat=N):  # all 11^3 genome triples
        expect[sum(idx)] = max(expect[sum(idx)], float(f_grid[list(idx)].sum()))
    np.testing.assert_allclose(node.values, expect, rtol=0, atol=1e-12)
    # the whole front equals the non-dominated set of the enumerated points
    front = exact_front(scen, N, R)
    g_vals = N * scen.g(np.arange(N * R + 1) / (N * R))
    keep = non_dominated(expect, g_vals)
    np.testing.assert_allclose(front.local, expect[keep], atol=1e-12)
    np.testing.assert_allclose(front.global_, g_vals[keep], atol=1e-12)


@pytest.mark.parametrize("n", [1, 2, 5, 7, 20])
def test_binary_decomposition_equals_sequential_convolution(n: int) -> None:
    f_grid = make_scenario("scenario3_1").f(np.arange(21) / 20)
    seq = f_grid
    for _ in range(n - 1):
        seq = max_plus_convolve(seq, f_grid)[0]
    np.testing.assert_allclose(best_local_sums(f_grid, n).values, seq, atol=1e-12)


@pytest.mark.parametrize("name", SCENARIOS)
def test_known_points_and_shape(name: str) -> None:
    scen = make_scenario(name)
    front = pareto_front(name)
    N, (eps_l, eps_g) = 20, front.error_bound
    max_f, max_g = float(scen.f(FINE).max()), float(scen.g(FINE).max())
    # the grid front is a lower bound (every grid point lies in FINE, hence the 1e-9 slack
    # for float sums) within the error bound of the true value
    assert N * max_f - eps_l <= front.best_total(0.0) <= N * max_f + 1e-9
    assert N * max_g - eps_g <= front.best_total(1.0) <= N * max_g + 1e-9
    assert np.all(np.diff(front.local) > 0) and np.all(np.diff(front.global_) < 0)
    # no point weakly dominates another (pairwise, on every 7th point to keep it small)
    pts = front.points[::7]
    dominated = (pts[:, None, :] >= pts[None, :, :]).all(axis=2)
    np.fill_diagonal(dominated, False)
    assert not dominated.any()


@pytest.mark.parametrize("name", SCENARIOS)
def test_genomes_achieve_the_front_points(name: str) -> None:
    """Every front point is achievable: the grid front is a valid lower bound."""
    scen, front = make_scenario(name), pareto_front(name)
    assert front.genomes.shape == (len(front), 20)
    assert np.all((front.genomes >= 0) & (front.genomes <= 1))
    np.testing.assert_allclose(scen.f(front.genomes).sum(axis=1), front.local, atol=1e-9)
    np.testing.assert_allclose(20 * scen.g(front.genomes.mean(axis=1)), front.global_, atol=1e-9)


def test_error_bound_formula_and_lipschitz_estimate() -> None:
    scen = make_scenario("scenario1")
    lip = math.sqrt(2) / 0.2 * math.exp(-0.5)  # max |d/dx exp(-((x-c)/s)^2)| = sqrt(2)/s e^-1/2
    # the 1e-5-step slope estimate misses the true max by O(step * max|f''|) ~ 1e-4 relative
    assert lipschitz_estimate(scen.f) == pytest.approx(lip, rel=1e-4)
    bound = grid_error_bound(scen, 20, 500)
    assert bound.local == pytest.approx(20 * lip / 1000, rel=1e-4)
    assert bound.global_ == pytest.approx(20 * lip / 1000, rel=1e-4)


@pytest.mark.parametrize("name", ["scenario1", "scenario2"])
def test_finer_grid_stays_within_the_coarse_bound(name: str) -> None:
    """Grid 1/200 is a subset of grid 1/1000, so F*_200 <= F*_1000 <= true F* <= F*_200 + bound."""
    coarse = pareto_front(name, grid=200)
    fine = pareto_front(name)
    w = np.linspace(0, 1, 41)
    diff = fine.best_total(w) - coarse.best_total(w)
    assert np.all(diff >= -1e-9)
    assert np.all(diff <= coarse.best_total_error(w))


@pytest.mark.parametrize(("name", "w"), [("scenario1", 0.5), ("scenario2", 0.3), ("scenario3_2", 0.8)])
def test_continuous_local_optimum_is_within_the_bound(name: str, w: float) -> None:
    """A continuous optimiser started from the grid solution cannot beat F*_grid by more than
    the error bound, and does not lose anything."""
    scen, front = make_scenario(name), pareto_front(name)
    x0 = front.genomes[front.argbest(w)]

    def neg_total(x: np.ndarray) -> float:
        return -((1 - w) * scen.f(x).sum() + w * 20 * scen.g(np.array([x.mean()]))[0])

    res = minimize(neg_total, x0, bounds=[(0, 1)] * 20, method="L-BFGS-B")
    grid_best = front.best_total(w)
    assert -res.fun >= grid_best - 1e-9
    assert -res.fun <= grid_best + front.best_total_error(w)


def test_best_total_vectorised_and_optimality_gap() -> None:
    w = np.array([[0.0, 0.25], [0.5, 1.0]])
    arr = best_total("scenario1", w)
    assert arr.shape == (2, 2)
    assert arr[0, 1] == best_total("scenario1", 0.25)
    assert isinstance(best_total("scenario1", 0.25), float)
    gap = optimality_gap("scenario1", np.array([0.0, 0.5]), np.array([19.0, 15.0]))
    np.testing.assert_allclose(gap, best_total("scenario1", np.array([0.0, 0.5])) - [19.0, 15.0])
    assert optimality_gap("scenario1", 0.5, best_total("scenario1", 0.5)) == 0.0
    # the noisy twin has the same (noise-free) front
    assert best_total("scenario1_noisy", 0.5) == best_total("scenario1", 0.5)


def test_user_defined_scenario_end_to_end() -> None:
    mine = Scenario("mine", f=lambda x: 1.0 - (x - 0.25) ** 2, g=lambda m: np.sin(np.pi * m))
    front = pareto_front(mine, n_robots=6, grid=400)
    # w = 0: every robot at 0.25 gives 6; w = 1: mean 0.5 gives 6 sin(pi/2) = 6
    assert front.best_total(0.0) == pytest.approx(6.0, abs=1e-12)  # 0.25 = 100/400 on the grid
    assert front.best_total(1.0) == pytest.approx(6.0, abs=1e-12)
    assert best_total(mine, 0.5, n_robots=6, grid=400) == front.best_total(0.5)
    # the point between is a real trade-off: strictly below both extremes' sum
    assert front.best_total(0.5) < 6.0


def test_bad_arguments_name_the_value() -> None:
    scen = make_scenario("scenario1")
    with pytest.raises(ValueError, match=r"grid must be an integer in \[1, 100000\], got 0"):
        exact_front(scen, 20, 0)
    with pytest.raises(ValueError, match=r"n_robots .* got 0"):
        exact_front(scen, 0)
    with pytest.raises(ValueError, match=r"w must be .* got 1.5"):
        best_total("scenario1", 1.5)
    with pytest.raises(ValueError, match="method must be one of"):
        best_total("scenario1", 0.5, method="simplex")
    nan_f = Scenario("bad", f=lambda x: np.full_like(x, np.nan), g=lambda m: m)
    with pytest.raises(ValueError, match="finite"):
        exact_front(nan_f, 3, 10)


def test_exact_front_takes_seconds() -> None:
    scen = make_scenario("scenario2")
    t0 = time.perf_counter()
    exact_front(scen, 20, 1000)
    # ~0.2 s measured alone; 10 s leaves room for a loaded CI machine
    assert time.perf_counter() - t0 < 10.0
