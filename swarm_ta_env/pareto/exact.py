"""Exact reference Pareto front by max-plus convolution on a genome grid (beyond the paper).

Method (SPEC section 6). Robots are identical, so for a fixed mean xbar = m the best local
fitness is max sum_n f(x_n) subject to sum_n x_n = N m, and the global fitness N g(m) does not
depend on how the total is split. On the grid x_k = k / R, k = 0..R:

* h_1[k] = f(k / R);
* (a (+) b)[s] = max_{i + j = s} a[i] + b[j] (max-plus convolution), so h_{a+b} = h_a (+) h_b;
* h_N is built by repeated doubling h_{2a} = h_a (+) h_a and the binary digits of N;
* h_N[s], s = 0..N R, is the max of sum_n f(x_n) over grid genomes whose indices sum to s;
  its point is (L, G) = (h_N[s], N g(s / (N R))), and the front is the non-dominated set.

Error bound. Let Lip(f), Lip(g) be Lipschitz constants of f, g on [0, 1]. Any continuous
x in [0, 1]^N rounds robot by robot to a grid genome x' with |x_n - x'_n| <= 1 / (2R). Then
|sum f(x_n) - sum f(x'_n)| <= N Lip(f) / (2R) and |mean x - mean x'| <= 1 / (2R), so
|N g(mean x) - N g(mean x')| <= N Lip(g) / (2R). Every true front point (L, G) is therefore
weakly dominated, up to eps = (N Lip(f) / (2R), N Lip(g) / (2R)), by a grid point, and so by
a point of the grid front. Conversely every grid-front point is achieved by a genome vector
(``front.genomes``), so the grid front is a valid LOWER bound of the true front, within eps
of it: F*_grid(w) <= F*_true(w) <= F*_grid(w) + (1 - w) eps_L + w eps_G. The Lipschitz
constants are estimated as the largest slope of f, g on a 100 001-point grid (exact up to
~1e-5 max|f''|; the worst case is pessimistic: at a smooth interior optimum the rounding
error is second order, O(1/R^2)).

Cost: the doubling convolutions take O((N R)^2) scalar operations in ~N R vectorised numpy
steps (about a second at N = 20, R = 1000).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_ta_env.config import check_range
from swarm_ta_env.pareto.front import DEFAULT_GRID, ErrorBound, ParetoFront, method_settings, non_dominated
from swarm_ta_env.scenarios import Landscape, Scenario

_LIP_POINTS = 100_001


def max_plus_convolve(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Max-plus convolution c[s] = max_{i + j = s} a[i] + b[j], s = 0..len(a) + len(b) - 2.

    Returns ``(c, arg)`` with ``arg[s]`` the index i into ``a`` attaining the max (the
    smallest index into the shorter input on ties). Vectorised: one numpy pass over the longer
    array per element of the shorter one.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    if a.ndim != 1 or b.ndim != 1 or a.size == 0 or b.size == 0:
        raise ValueError(f"max_plus_convolve needs two non-empty 1-D arrays, got shapes "
                         f"{a.shape} and {b.shape}")
    swapped = b.size > a.size
    long_, short = (b, a) if swapped else (a, b)
    n = long_.size
    out = np.full(a.size + b.size - 1, -np.inf)
    arg_short = np.zeros(out.size, dtype=np.int64)
    for j, value in enumerate(short):
        seg = out[j:j + n]
        cand = long_ + value
        better = cand > seg
        seg[better] = cand[better]
        arg_short[j:j + n][better] = j
    # arg_short indexes the shorter input; convert to an index into ``a``
    arg = arg_short if swapped else np.arange(out.size) - arg_short
    return out, arg


@dataclass(frozen=True)
class _Node:
    """h_count on the grid; ``left`` (+) ``right`` with ``arg`` the split, or a leaf (count 1)."""

    values: np.ndarray
    count: int
    left: _Node | None = None
    right: _Node | None = None
    arg: np.ndarray | None = None

    def combine(self, other: _Node) -> _Node:
        values, arg = max_plus_convolve(self.values, other.values)
        return _Node(values, self.count + other.count, self, other, arg)

    def split(self, s: np.ndarray) -> np.ndarray:
        """int[K, count]: grid indices of the robots achieving values[s] for each total s."""
        if self.left is None or self.right is None or self.arg is None:
            return s[:, None]
        i = self.arg[s]
        return np.concatenate((self.left.split(i), self.right.split(s - i)), axis=1)


def best_local_sums(f_grid: np.ndarray, n_robots: int) -> _Node:
    """The node of h_N, N = ``n_robots``, from h_1 = ``f_grid`` by doubling + binary digits."""
    power = _Node(np.asarray(f_grid, dtype=np.float64), 1)
    result: _Node | None = None
    remaining = int(n_robots)
    while True:
        if remaining & 1:
            result = power if result is None else result.combine(power)
        remaining >>= 1
        if not remaining:
            break
        power = power.combine(power)
    assert result is not None
    return result


def lipschitz_estimate(fn: Landscape, n_points: int = _LIP_POINTS) -> float:
    """Largest |slope| of ``fn`` between neighbours of an ``n_points`` grid on [0, 1]
    (fitness per unit genome)."""
    x = np.linspace(0.0, 1.0, n_points)
    y = np.asarray(fn(x), dtype=np.float64)
    return float(np.max(np.abs(np.diff(y))) * (n_points - 1))


def grid_error_bound(scenario: Scenario, n_robots: int, grid: int) -> ErrorBound:
    """(N Lip(f) / (2R), N Lip(g) / (2R)): how far the grid front may lie below the true one."""
    half_step = 1.0 / (2.0 * grid)
    return ErrorBound(n_robots * lipschitz_estimate(scenario.f) * half_step,
                      n_robots * lipschitz_estimate(scenario.g) * half_step)


def exact_front(scenario: Scenario, n_robots: int = 20, grid: int = DEFAULT_GRID) -> ParetoFront:
    """The grid-exact front (a lower bound within ``front.error_bound`` of the true front).

    Args:
        scenario: the landscape (f, g); its noise is irrelevant (fronts are noise-free).
        n_robots: N >= 1.
        grid: R, genome grid resolution (grid step 1/R), in [1, 100000].
    """
    check_range("n_robots", n_robots, 1, integer=True)
    return _exact_front(scenario, int(n_robots), method_settings("exact", grid=grid)["grid"])


def _exact_front(scenario: Scenario, n_robots: int, grid: int) -> ParetoFront:
    x = np.arange(grid + 1) / grid
    f_grid = np.asarray(scenario.f(x), dtype=np.float64)
    if f_grid.shape != x.shape or not np.all(np.isfinite(f_grid)):
        raise ValueError(f"scenario {scenario.name!r}: f must return finite values of the input's shape")
    node = best_local_sums(f_grid, n_robots)
    totals = np.arange(node.values.size)
    mean = totals / (n_robots * grid)
    g_vals = np.asarray(scenario.g(mean), dtype=np.float64)
    if g_vals.shape != mean.shape or not np.all(np.isfinite(g_vals)):
        raise ValueError(f"scenario {scenario.name!r}: g must return finite values of the input's shape")
    local = node.values
    global_ = n_robots * g_vals
    keep = non_dominated(local, global_)
    genomes = np.sort(node.split(totals[keep]), axis=1) / grid
    return ParetoFront(local[keep], global_[keep], "exact", n_robots, {"grid": grid}, genomes,
                       grid_error_bound(scenario, n_robots, grid), scenario.name)
