"""The large-N limit phi(w) of the per-robot optimum (swarm_ta_env/pareto/limit.py).

The DP (exact.py) maximises over genome vectors on a grid, so every DP value is achieved by a
real genome vector: DP / N <= F*_true / N <= phi(w) <= phi_R(w) + error at EVERY N (the module
docstring's argument); the only slack in the upper-bound checks is float rounding (1e-9).
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from swarm_ta_env.pareto import EXACT_MAX_N, best_total, best_total_per_robot, optimality_gap
from swarm_ta_env.pareto.exact import exact_front, lipschitz_estimate
from swarm_ta_env.pareto.limit import concave_envelope, limit_best_total, limit_optimum, mixture_at_n
from swarm_ta_env.scenarios import Scenario, make_scenario

SCENARIOS = ("scenario1", "scenario2", "scenario3_1", "scenario3_2", "scenario3_3")
WEIGHTS = (0.0, 0.25, 0.5, 0.75, 1.0)
FLOAT = 1e-9  # float rounding of sums of ~40 terms of size <= 1


@pytest.mark.parametrize("seed", range(5))
def test_concave_envelope_matches_brute_force(seed):
    y = np.random.default_rng(seed).normal(size=40)
    env, hull = concave_envelope(y)
    n = y.size
    # brute force: the envelope at k is the max over chords (i, j), i <= k <= j, at k
    brute = np.array([max(y[i] + (y[j] - y[i]) * ((k - i) / (j - i) if j > i else 0.0)
                          for i in range(k + 1) for j in range(k, n)) for k in range(n)])
    np.testing.assert_allclose(env, brute, atol=1e-12)
    assert hull[0] == 0 and hull[-1] == n - 1 and np.all(np.diff(hull) > 0)
    np.testing.assert_allclose(env[hull], y[hull])


def test_concave_f_gives_the_closed_form():
    # f, g concave parabolas: f^ = f and the optimal mean is (1 - w) a + w b, so
    # phi(w) = 1 - w (1 - w) (a - b)^2 and the optimal swarm is pure (one atom)
    a, b = 0.25, 0.7
    mine = Scenario("parabolas", f=lambda x: 1.0 - (x - a) ** 2, g=lambda m: 1.0 - (m - b) ** 2)
    for w in WEIGHTS:
        opt = limit_optimum(mine, w)
        exact = 1.0 - w * (1.0 - w) * (a - b) ** 2
        assert opt.per_robot <= exact + FLOAT
        assert exact <= opt.per_robot + opt.error + FLOAT
        assert opt.mean == pytest.approx((1 - w) * a + w * b, abs=1e-5)


@pytest.mark.parametrize("scenario", SCENARIOS)
def test_limit_bounds_the_dp_at_every_n_and_brackets_it(scenario):
    for n in (1, 2, 3, 7, 20):
        front = exact_front(make_scenario(scenario), n, grid=200)
        for w in WEIGHTS:
            opt = limit_optimum(scenario, w)
            dp = front.best_total(w) / n
            assert dp <= opt.per_robot + opt.error + FLOAT
            assert mixture_at_n(scenario, w, n, 200, opt) <= dp + FLOAT


@pytest.mark.parametrize("scenario", ["scenario1", "scenario2", "scenario3_2"])
def test_dp_converges_to_the_limit_as_n_doubles(scenario):
    scen = make_scenario(scenario)
    grid = 200
    lip_f, lip_g = lipschitz_estimate(scen.f), lipschitz_estimate(scen.g)
    fronts = {n: exact_front(scen, n, grid=grid) for n in (5, 10, 20, 40)}
    for w in (0.25, 0.5, 0.75):
        opt = limit_optimum(scenario, w)
        gaps = [opt.per_robot - fronts[n].best_total(w) / n for n in sorted(fronts)]
        # two copies of an N-robot optimum are a 2N-robot candidate: the gap never grows
        assert all(b <= a + FLOAT for a, b in itertools.pairwise(gaps))
        # rounding the mixture's share to k / N moves E f by |f(a) - f(b)| / (2N) and the mean by
        # |a - b| / (2N); rounding the atoms to the DP grid costs Lip / (2R) on each term
        (a, b), n = opt.atoms, 40
        df = abs(float(scen.f(np.array([a]))[0] - scen.f(np.array([b]))[0]))
        bound = ((1 - w) * (df / (2 * n) + lip_f / (2 * grid))
                 + w * lip_g * (abs(b - a) / (2 * n) + 1 / (2 * grid)))
        assert -opt.error - FLOAT <= gaps[-1] <= bound + FLOAT


def test_brute_force_two_atom_mixtures_never_beat_the_limit():
    scen = make_scenario("scenario2")
    x = np.linspace(0.0, 1.0, 101)
    f, lam = scen.f(x), np.linspace(0.0, 1.0, 101)
    w = 0.5
    # every (a, b, lam) is a feasible infinite swarm: its value is a lower bound of phi
    mean = lam[:, None, None] * x[None, :, None] + (1 - lam[:, None, None]) * x[None, None, :]
    local = lam[:, None, None] * f[None, :, None] + (1 - lam[:, None, None]) * f[None, None, :]
    best = float(np.max((1 - w) * local + w * scen.g(mean.ravel()).reshape(mean.shape)))
    opt = limit_optimum(scen, w)
    assert best <= opt.per_robot + opt.error + FLOAT
    # and the 0.01 grid is close: atoms within 0.005 (Lip / 200 each), share within 0.005
    lip_f, lip_g = lipschitz_estimate(scen.f), lipschitz_estimate(scen.g)
    tol = (1 - w) * (lip_f / 200 + 0.005) + w * lip_g * (1 / 200 + 0.005)
    assert opt.per_robot - best <= tol


def test_optimality_gap_uses_the_dp_up_to_exact_max_n_and_the_limit_beyond():
    w, peak = 0.5, 15.0
    n = EXACT_MAX_N
    assert optimality_gap("scenario2", w, peak, 20) == pytest.approx(best_total("scenario2", w, 20) - peak)
    assert best_total_per_robot("scenario2", w, 20) == pytest.approx(best_total("scenario2", w, 20) / 20)
    big = 100_000
    assert optimality_gap("scenario2", w, peak * 5000, big) == pytest.approx(
        big * limit_best_total("scenario2", w) - peak * 5000)
    assert best_total_per_robot("scenario2", np.array([0.25, 0.5]), n + 1) == pytest.approx(
        [limit_optimum("scenario2", 0.25).per_robot, limit_optimum("scenario2", 0.5).per_robot])


@pytest.mark.parametrize(("kwargs", "name"), [({"w": 1.5}, "w"), ({"w": 0.5, "grid": 0}, "grid")])
def test_bad_limit_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        limit_optimum("scenario1", **kwargs)
    with pytest.raises(ValueError, match="concave_envelope"):
        concave_envelope(np.array([1.0, np.nan]))
