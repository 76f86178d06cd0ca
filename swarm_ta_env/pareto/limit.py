"""The large-N limit of the per-robot optimum F*(w) / N (SPEC section 9, beyond the paper).

For N robots with genomes x_n, F / N = (1 - w) (1/N) sum_n f(x_n) + w g(xbar). The empirical
distribution of the genomes is a probability measure mu on [0, 1] with mean xbar, so

    F*(w) / N <= phi(w) = sup_mu (1 - w) E_mu[f] + w g(E_mu[x])
               = max_m (1 - w) f^(m) + w g(m),

where f^ is the concave envelope of f (for a fixed mean m the best E_mu[f] is f^(m), reached by
a mixture of at most two genomes, Caratheodory in one dimension). The bound holds for EVERY N
(not only in the limit), and mixtures whose weights are multiples of 1/N reach it as N grows:
phi(w) is the per-robot optimum of an infinite swarm, a continuous mixture of genomes that is in
fact a two-atom mixture (a, b) with weights (lam, 1 - lam).

Computation on a grid x_k = k / R (default R = 100 000, about 0.1 s): f^ of the piecewise
linear interpolation of the grid values is their upper convex hull; phi_R(w) = max_k (1 - w)
hull[k] + w g(k / R) is ACHIEVED by a grid mixture (a lower bound of phi), and with Lip(f),
Lip(g) the Lipschitz constants (|f - f_lin| <= Lip(f) / (2R), f^ is Lip(f)-Lipschitz too, and
the optimal mean is within 1 / (2R) of a grid point):

    phi_R(w) <= phi(w) <= phi_R(w) + (1 - w) Lip(f) / R + w Lip(g) / (2R).

Finite N: k = round(lam N) robots at a and N - k at b (a, b rounded to the DP grid 1 / R_dp)
is a genome vector on the max-plus DP's grid, so its per-robot value :func:`mixture_at_n`
bounds the DP's F*_grid(w) / N from below; together:
mixture_at_n <= F*_grid(w) / N <= F*(w) / N <= phi(w).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_ta_env.config import check_range
from swarm_ta_env.pareto.exact import lipschitz_estimate
from swarm_ta_env.scenarios import Scenario, make_scenario

LIMIT_GRID = 100_000  # genome grid of the limit (step 1e-5)
_MEMO: dict[tuple[str, int], tuple[np.ndarray, np.ndarray, np.ndarray, float, float]] = {}


@dataclass(frozen=True)
class LimitOptimum:
    """The per-robot optimum of an infinite swarm at one weight w (dimensionless, per robot).

    Attributes:
        w: weight of the global objective.
        per_robot: phi_R(w), achieved by the mixture below (a lower bound of the true limit).
        error: phi(w) - per_robot lies in [0, error].
        atoms: genomes (a, b) of the optimal mixture, a <= b (equal for a pure swarm).
        weights: their shares (lam, 1 - lam) of the robots.
        mean: the swarm mean genome lam a + (1 - lam) b.
        local: per-robot local fitness lam f(a) + (1 - lam) f(b).
        global_: g(mean).
    """

    w: float
    per_robot: float
    error: float
    atoms: tuple[float, float]
    weights: tuple[float, float]
    mean: float
    local: float
    global_: float


def concave_envelope(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Upper concave envelope of the points (k, y[k]), k = 0..len(y) - 1 (uniform abscissae):
    (envelope values at every k, indices of the hull vertices ascending)."""
    y = np.asarray(y, dtype=np.float64)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)):
        raise ValueError(f"concave_envelope needs a non-empty 1-D finite array, got shape {y.shape}")
    hull = [0]
    for k in range(1, y.size):  # Andrew's monotone chain, upper part
        while len(hull) >= 2:
            i, j = hull[-2], hull[-1]
            # drop j when it lies on or below the chord from i to k
            if (y[j] - y[i]) * (k - i) <= (y[k] - y[i]) * (j - i):
                hull.pop()
            else:
                break
        hull.append(k)
    idx = np.asarray(hull, dtype=np.int64)
    env = np.interp(np.arange(y.size), idx, y[idx])
    return env, idx


def _tables(scen: Scenario, grid: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
    key = (scen.key(), grid)
    if key not in _MEMO:
        x = np.arange(grid + 1) / grid
        f = np.asarray(scen.f(x), dtype=np.float64)
        g = np.asarray(scen.g(x), dtype=np.float64)
        if f.shape != x.shape or g.shape != x.shape or not np.all(np.isfinite(f) & np.isfinite(g)):
            raise ValueError(f"scenario {scen.name!r}: f and g must return finite values of the "
                             "input's shape")
        env, hull = concave_envelope(f)
        _MEMO[key] = (f, g, env, hull, lipschitz_estimate(scen.f), lipschitz_estimate(scen.g))
    return _MEMO[key]  # type: ignore[return-value]


def limit_optimum(scenario: str | Scenario, w: float, grid: int = LIMIT_GRID) -> LimitOptimum:
    """The large-N per-robot optimum phi(w) and the two-genome mixture reaching it."""
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    check_range("grid", grid, 1, 10_000_000, integer=True)
    grid = int(grid)
    f, g, env, hull, lip_f, lip_g = _tables(scen, grid)
    k = int(np.argmax((1.0 - w) * env + w * g))
    j = int(np.searchsorted(hull, k))
    if hull[j] == k:  # a hull vertex: a pure swarm at k / R
        lo = hi = k
        lam = 1.0
    else:
        lo, hi = int(hull[j - 1]), int(hull[j])
        lam = (hi - k) / (hi - lo)  # share at the lower atom; mean = k exactly
    local = lam * f[lo] + (1.0 - lam) * f[hi]
    return LimitOptimum(
        w=float(w), per_robot=float((1.0 - w) * env[k] + w * g[k]),
        error=float((1.0 - w) * lip_f / grid + w * lip_g / (2.0 * grid)),
        atoms=(lo / grid, hi / grid), weights=(lam, 1.0 - lam), mean=k / grid,
        local=float(local), global_=float(g[k]))


def limit_best_total(scenario: str | Scenario, w: float | np.ndarray,
                     grid: int = LIMIT_GRID) -> float | np.ndarray:
    """phi_R(w) per robot for a weight or an array of weights (same shape returned)."""
    w_arr = np.asarray(w, dtype=np.float64)
    out = np.array([limit_optimum(scenario, float(v), grid).per_robot for v in w_arr.ravel()])
    out = out.reshape(w_arr.shape)
    return float(out) if out.ndim == 0 else out


def mixture_at_n(scenario: str | Scenario, w: float, n_robots: int, dp_grid: int,
                 limit: LimitOptimum | None = None) -> float:
    """Per-robot F of the limit's mixture realised with ``n_robots`` robots on the DP's genome
    grid (step 1 / dp_grid): round(lam N) robots at a, the rest at b, both rounded to the grid.
    A genome vector of the DP's search space, so a lower bound of the DP's F*(w) / N."""
    scen = make_scenario(scenario)
    check_range("n_robots", n_robots, 1, integer=True)
    opt = limit if limit is not None else limit_optimum(scen, w)
    a, b = (round(v * dp_grid) / dp_grid for v in opt.atoms)
    k = round(opt.weights[0] * n_robots)
    share = k / n_robots
    local = share * float(scen.f(np.array([a]))[0]) + (1.0 - share) * float(scen.f(np.array([b]))[0])
    mean = share * a + (1.0 - share) * b
    return (1.0 - w) * local + w * float(scen.g(np.array([mean]))[0])
