"""Pareto fronts of the swarm's two objectives and the optimal total fitness F*(w).

Objectives (maximised, dimensionless, summed over the N robots; SPEC section 6):
L = sum_n f(x_n) and G = N g(xbar), x in [0, 1]^N.

* ``method="exact"``: grid max-plus convolution (:mod:`.exact`), a lower bound within
  ``front.error_bound`` of the true front, in well under a second at N = 20, R = 1000.
* ``method="nsga2"``: pymoo NSGA-II on the N-variable problem, as in the paper (:mod:`.nsga2`).
* the large-N limit of the per-robot optimum, F*(w) / N -> phi(w) (:mod:`.limit`): an upper
  bound of F*(w) / N at every N, used by :func:`optimality_gap` beyond ``EXACT_MAX_N`` robots,
  where the DP's O((N R)^2) cost is too large.

Fronts are cached on disk and in memory (:mod:`.cache`). Typical use::

    from swarm_ta_env.pareto import best_total, optimality_gap, pareto_front
    front = pareto_front("scenario2")                 # ParetoFront, exact, N = 20
    best_total("scenario2", [0.0, 0.5, 1.0])          # F*(w) array
    optimality_gap("scenario2", 0.5, peak_total=17.2) # F*(0.5) - 17.2
"""

from __future__ import annotations

import numpy as np

from swarm_ta_env.config import check_range
from swarm_ta_env.pareto import cache as _cache
from swarm_ta_env.pareto import exact as _exact
from swarm_ta_env.pareto.exact import max_plus_convolve
from swarm_ta_env.pareto.front import (
    DEFAULT_GRID,
    DEFAULT_N_GEN,
    DEFAULT_POP_SIZE,
    DEFAULT_SEED,
    METHODS,
    ErrorBound,
    FrontQuality,
    ParetoFront,
    front_quality,
    method_settings,
    non_dominated,
)
from swarm_ta_env.pareto.limit import LimitOptimum, limit_best_total, limit_optimum
from swarm_ta_env.scenarios import Scenario, make_scenario

EXACT_MAX_N = 50  # optimality_gap: the max-plus DP up to this N (~2 s at R = 1000), the limit beyond

__all__ = [
    "DEFAULT_GRID",
    "DEFAULT_N_GEN",
    "DEFAULT_POP_SIZE",
    "DEFAULT_SEED",
    "EXACT_MAX_N",
    "METHODS",
    "ErrorBound",
    "FrontQuality",
    "LimitOptimum",
    "ParetoFront",
    "best_total",
    "best_total_per_robot",
    "front_quality",
    "limit_best_total",
    "limit_optimum",
    "max_plus_convolve",
    "method_settings",
    "non_dominated",
    "optimality_gap",
    "pareto_front",
]


def pareto_front(scenario: str | Scenario, n_robots: int = 20, method: str = "exact", *,
                 grid: int = DEFAULT_GRID, pop_size: int = DEFAULT_POP_SIZE, n_gen: int = DEFAULT_N_GEN,
                 seed: int = DEFAULT_SEED, use_disk_cache: bool = True) -> ParetoFront:
    """The Pareto front of (L, G) for ``n_robots`` robots, cached.

    Args:
        scenario: a built-in name (``"scenario1"``; ``_noisy`` twins share the noise-free
            front) or a :class:`Scenario` with your own vectorised f and g.
        n_robots: N >= 1.
        method: ``"exact"`` or ``"nsga2"``.
        grid: genome grid resolution R of the exact front (step 1/R).
        pop_size, n_gen, seed: NSGA-II population, generations and random seed.
        use_disk_cache: read and write the on-disk cache (the in-process memo is always used).
    """
    scen = make_scenario(scenario)
    check_range("n_robots", n_robots, 1, integer=True)
    n_robots = int(n_robots)
    settings = method_settings(method, grid, pop_size, n_gen, seed)
    key = _cache.front_key(scen, n_robots, method, settings)

    def compute() -> ParetoFront:
        if method == "exact":
            return _exact.exact_front(scen, n_robots, settings["grid"])
        from swarm_ta_env.pareto import nsga2  # imports pymoo: only when asked for

        return nsga2.nsga2_front(scen, n_robots, settings["pop_size"], settings["n_gen"], settings["seed"])

    return _cache.cached_front(key, compute, use_disk=use_disk_cache)


def best_total(scenario: str | Scenario, w: float | np.ndarray, n_robots: int = 20,
               method: str = "exact", *, grid: int = DEFAULT_GRID, pop_size: int = DEFAULT_POP_SIZE,
               n_gen: int = DEFAULT_N_GEN, seed: int = DEFAULT_SEED) -> float | np.ndarray:
    """F*(w) = max over the (cached) front of (1 - w) L + w G, dimensionless, summed over robots.

    ``w`` is a weight in [0, 1] or an array of them (an array of the same shape is returned).
    With the exact front, the true F*(w) lies in [F*, F* + (1 - w) eps_L + w eps_G] (eps =
    ``pareto_front(...).error_bound``; about 0.05 for the built-in scenarios at R = 1000).
    """
    front = pareto_front(scenario, n_robots, method, grid=grid, pop_size=pop_size, n_gen=n_gen, seed=seed)
    return front.best_total(w)


def best_total_per_robot(scenario: str | Scenario, w: float | np.ndarray,
                         n_robots: int = 20) -> float | np.ndarray:
    """F*(w) / N: the exact front's up to ``EXACT_MAX_N`` robots, the large-N limit phi(w)
    beyond (an upper bound of F*(w) / N at every N; :mod:`.limit`)."""
    check_range("n_robots", n_robots, 1, integer=True)
    if n_robots <= EXACT_MAX_N:
        return best_total(scenario, w, int(n_robots)) / int(n_robots)
    return limit_best_total(scenario, w)


def optimality_gap(scenario: str | Scenario, w: float | np.ndarray, peak_total: float | np.ndarray,
                   n_robots: int = 20) -> float | np.ndarray:
    """N F*(w) / N - peak_total (broadcast over arrays of w and peak_total), with
    :func:`best_total_per_robot`: the exact front up to ``EXACT_MAX_N`` robots, N phi(w) beyond.

    ``peak_total`` is a run's F(t*) = (1 - w) L(t*) + w G(t*). The gap is >= 0 up to the grid
    error bound (a run may beat the grid front by at most (1 - w) eps_L + w eps_G; with the
    limit, by N times :attr:`LimitOptimum.error`, about 1e-4 per robot).
    """
    peak = np.asarray(peak_total, dtype=np.float64)
    gap = int(n_robots) * np.asarray(best_total_per_robot(scenario, w, n_robots), dtype=np.float64) - peak
    return float(gap) if gap.ndim == 0 else gap
