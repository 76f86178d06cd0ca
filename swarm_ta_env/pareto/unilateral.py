"""Unilateral moves: what one robot changes by moving, and the allocations it moves from.

Pure mathematics on a scenario's f and g; the model, units and formulas are in
:mod:`swarm_ta_env.pareto.deviation`, which builds its table from these pieces:

* :func:`one_robot_change` / :func:`mean_field_change`: Delta Pi_n (per robot), Delta G, Delta T
  = Delta G / N and Delta D_n = Delta G (totals over the robots) of one robot moving x -> x';
* :func:`consensus_point`: x_c = argmax_x (1 - w) f(x) + w g(x);
* :class:`Allocation` and :func:`best_split`: robots grouped by genome, and the best two-group
  allocation of the metric F = (1 - w) sum_n f(x_n) + w N g(mean);
* :func:`best_moves`: the best unilateral move out of an allocation, for Pi_n and for G;
* :func:`individual_equilibria`: Nash equilibria (<= 2 genomes) of the individual-reward game.

Searches are on grids refined by zooms (1-D: 20 001 points on [0, 1], then three zooms of 201
points, final step ~5e-10; 2-D: 201 x 201, then 14 zooms of 11 x 11), so results are exact to far
below the printed digits for the smooth built-in landscapes.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarm_ta_env.config import check_range
from swarm_ta_env.scenarios import Scenario, make_scenario

GAIN_TOL = 1e-6                          # a change counts as a gain above this (fitness units)
_MERGE = 1e-6                            # genomes closer than this form one group
SEARCH_POINTS = 20_001                   # 1-D search grid on [0, 1] (step 5e-5) ...
_ZOOMS, _ZOOM_POINTS = 3, 201            # ... then 3 zooms of 201 points (step ~5e-10)
_SPLIT_GRID = 200                        # 2-D split search grid (step 0.005), then zooms
_SPLIT_ZOOMS, _SPLIT_ZOOM_POINTS = 14, 11
_NASH_ITER = 30                          # best-response sweeps per start
_NASH_STEP = 1e-7                        # converged when no genome moves more than this


class RewardChange(NamedTuple):
    """What a one-robot move changes: ``own`` = Delta Pi_n (per robot), ``team_objective`` =
    Delta G (a total), ``team`` = Delta G / N (per robot, the team reward), ``difference`` =
    Delta D_n = Delta G (a total). Arrays shaped like ``x_to``."""

    own: np.ndarray
    team_objective: np.ndarray
    team: np.ndarray
    difference: np.ndarray


def one_robot_change(scenario: str | Scenario, w: float, x_from: np.ndarray | float,
                     x_to: np.ndarray | float, hearer_means: np.ndarray | Sequence[float],
                     hearer_counts: np.ndarray | Sequence[float], n_robots: int,
                     hearer_weights: np.ndarray | Sequence[float] | None = None) -> RewardChange:
    """The changes of the module docstring when one robot moves from ``x_from`` to ``x_to``.

    Args:
        x_from, x_to: genomes before and after the move (arrays broadcast together).
        hearer_means: xbar_m before the move of every robot m that hears the deviator, along
            the last axis (entry 0: the deviator's own neighbourhood); leading axes broadcast
            with ``x_to``.
        hearer_counts: k_m, robots in range of each m (m included), >= 1, along the last axis.
        n_robots: N (for the team reward Delta G / N).
        hearer_weights: how many robots each entry stands for (default 1 each; the mean field
            uses one entry of weight k).
    """
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    check_range("n_robots", n_robots, 1, integer=True)
    means = np.atleast_1d(np.asarray(hearer_means, dtype=np.float64))
    counts = np.atleast_1d(np.asarray(hearer_counts, dtype=np.float64))
    weights = np.ones(means.shape[-1]) if hearer_weights is None else np.atleast_1d(
        np.asarray(hearer_weights, dtype=np.float64))
    if means.shape[-1] == 0 or counts.shape[-1] != means.shape[-1] or weights.shape[-1] != means.shape[-1]:
        raise ValueError(f"hearer_means, hearer_counts (and hearer_weights) need one entry per hearer "
                         f"(>= 1, entry 0 the deviator), got {means.shape[-1]}, {counts.shape[-1]}, "
                         f"{weights.shape[-1]}")
    if np.any(counts < 1):
        raise ValueError(f"hearer_counts must be >= 1 (the hearer itself is in range), got {counts}")
    x_from = np.asarray(x_from, dtype=np.float64)
    x_to = np.asarray(x_to, dtype=np.float64)
    shift = (x_to - x_from)[..., None] / counts
    dg = scen.g(means + shift) - scen.g(means)
    d_f = (1.0 - w) * (scen.f(x_to) - scen.f(x_from))
    own = d_f + w * dg[..., 0]
    team_objective = d_f + w * np.sum(weights * dg, axis=-1)
    return RewardChange(own, team_objective, team_objective / n_robots, team_objective)


def mean_field_change(scenario: str | Scenario, w: float, x_from: np.ndarray | float,
                      x_to: np.ndarray | float, mean: np.ndarray | float, k: float,
                      n_robots: int) -> RewardChange:
    """:func:`one_robot_change` when every local mean is ``mean`` and k robots (the deviator
    included) hear the deviator, each with k in range (k = N: the well-mixed swarm)."""
    return one_robot_change(scenario, w, x_from, x_to, np.asarray(mean, dtype=np.float64)[..., None],
                            [k], n_robots, [k])


def _argmax_rows(fn: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray,
                 points: int = SEARCH_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Row by row, (x, fn(x)) maximising fn over [lo_j, hi_j]: ``fn`` maps float64[J, P] of
    candidates to their values; a grid of ``points``, then zooms around each row's best."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    rows = np.arange(lo.size)
    t = np.linspace(0.0, 1.0, points)
    best_x, best_v = lo.copy(), np.full(lo.size, -np.inf)
    a, b = lo, hi
    for _ in range(_ZOOMS + 1):
        xs = a[:, None] + (b - a)[:, None] * t
        vals = fn(xs)
        i = np.argmax(vals, axis=1)
        better = vals[rows, i] > best_v
        best_x = np.where(better, xs[rows, i], best_x)
        best_v = np.where(better, vals[rows, i], best_v)
        step = (b - a) / (t.size - 1)
        a, b = np.maximum(lo, best_x - step), np.minimum(hi, best_x + step)
        t = np.linspace(0.0, 1.0, _ZOOM_POINTS)
    return best_x, best_v


def argmax_1d(fn: Callable[[np.ndarray], np.ndarray], lo: float, hi: float,
               points: int = SEARCH_POINTS) -> tuple[float, float]:
    """(x, fn(x)) maximising an elementwise vectorised ``fn`` on [lo, hi]: a grid of ``points``,
    then zooms (:func:`_argmax_rows`); the first maximiser on ties."""
    x, v = _argmax_rows(fn, np.array([lo]), np.array([hi]), points)
    return float(x[0]), float(v[0])


def consensus_point(scenario: str | Scenario, w: float) -> tuple[float, float]:
    """x_c = argmax_x c(x), c(x) = (1 - w) f(x) + w g(x) (every robot at x), and c(x_c) per
    robot (the consensus total is N c(x_c))."""
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    return argmax_1d(lambda x: (1.0 - w) * scen.f(x) + w * scen.g(x), 0.0, 1.0)


def f_peaks(scenario: str | Scenario, grid: int = 2001) -> list[float]:
    """The local maxima of the scenario's f on [0, 1] (genome units, an end counts when f falls
    away from it), highest first, on a grid of ``grid`` points."""
    scen = make_scenario(scenario)
    xs = np.linspace(0.0, 1.0, grid)
    fx = scen.f(xs)
    inner = np.flatnonzero((fx[1:-1] > fx[:-2]) & (fx[1:-1] >= fx[2:])) + 1
    ends = [i for i, ok in ((0, fx[0] > fx[1]), (grid - 1, fx[-1] > fx[-2])) if ok]
    return [float(xs[i]) for i in sorted([*inner.tolist(), *ends], key=lambda i: -fx[i])]


@dataclass(frozen=True)
class Allocation:
    """Robots grouped by genome: ``counts[i]`` robots at ``genomes[i]`` (ascending), ``total`` =
    F = (1 - w) sum_i counts_i f(genome_i) + w N g(mean), ``mean`` the swarm mean genome."""

    counts: tuple[int, ...]
    genomes: tuple[float, ...]
    total: float
    mean: float

    def label(self) -> str:
        """E.g. ``6@0.303+14@1.000``."""
        return "+".join(f"{c}@{x:.3f}" for c, x in zip(self.counts, self.genomes, strict=True))


def allocation(scenario: Scenario, w: float, counts: Sequence[int], genomes: Sequence[float]) -> Allocation:
    """The :class:`Allocation` of these groups (equal genomes merged, empty groups dropped);
    ``counts`` integers >= 0 with a positive sum, ``genomes`` in [0, 1]."""
    if len(counts) != len(genomes) or not counts:
        raise ValueError(f"counts and genomes need one entry per group, got {len(counts)} and {len(genomes)}")
    for c, x in zip(counts, genomes, strict=True):
        check_range("count", c, 0, integer=True)
        check_range("genome", x, 0, 1)
    if sum(counts) < 1:
        raise ValueError(f"an allocation needs at least one robot, got counts {list(counts)}")
    merged: dict[float, int] = {}
    for x, c in sorted(zip(genomes, counts, strict=True)):
        if c > 0:
            key = next((v for v in merged if abs(v - x) <= _MERGE), float(x))
            merged[key] = merged.get(key, 0) + int(c)
    xs = np.array(list(merged), dtype=np.float64)
    ns = np.array(list(merged.values()), dtype=np.float64)
    n, mean = ns.sum(), float(ns @ xs / ns.sum())
    total = (1.0 - w) * float(ns @ scenario.f(xs)) + w * n * float(scenario.g(np.array([mean]))[0])
    return Allocation(tuple(int(v) for v in ns), tuple(float(v) for v in xs), float(total), mean)


def best_split(scenario: str | Scenario, w: float, n_robots: int = 20) -> Allocation:
    """The best allocation of K robots at a and N - K at b (K = 0..N, a, b in [0, 1]) for the
    metric F: a 201 x 201 grid of (a, b) per K, then zooms; the consensus when no split beats it
    by more than ``GAIN_TOL``."""
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    check_range("n_robots", n_robots, 1, integer=True)
    n = int(n_robots)
    x_c, _ = consensus_point(scen, w)
    best = allocation(scen, w, [n], [x_c])
    grid = np.linspace(0.0, 1.0, _SPLIT_GRID + 1)
    f_grid = scen.f(grid)
    for k in range(1, n):
        def total(a: np.ndarray, b: np.ndarray, fa: np.ndarray, fb: np.ndarray, k: int = k) -> np.ndarray:
            return (1.0 - w) * (k * fa + (n - k) * fb) + w * n * scen.g((k * a + (n - k) * b) / n)

        vals = total(grid[:, None], grid[None, :], f_grid[:, None], f_grid[None, :])
        i, j = np.unravel_index(int(np.argmax(vals)), vals.shape)
        a, b, h = float(grid[i]), float(grid[j]), 1.0 / _SPLIT_GRID
        for _ in range(_SPLIT_ZOOMS):
            av = np.clip(np.linspace(a - h, a + h, _SPLIT_ZOOM_POINTS), 0.0, 1.0)
            bv = np.clip(np.linspace(b - h, b + h, _SPLIT_ZOOM_POINTS), 0.0, 1.0)
            vals = total(av[:, None], bv[None, :], scen.f(av)[:, None], scen.f(bv)[None, :])
            i, j = np.unravel_index(int(np.argmax(vals)), vals.shape)
            a, b, h = float(av[i]), float(bv[j]), h * 0.3
        cand = allocation(scen, w, [k, n - k], [a, b])
        if cand.total > best.total + GAIN_TOL:
            best = cand
    return best


class Move(NamedTuple):
    """The best unilateral move out of an allocation: ``gain`` (per robot for Pi_n, a total for
    G), from genome ``x_from`` to ``x_to``."""

    gain: float
    x_from: float
    x_to: float


def best_moves(scenario: Scenario, w: float, alloc: Allocation, k: float, team: bool = True,
               min_step: float = 0.0) -> tuple[Move, Move | None]:
    """(best Delta Pi_n, best Delta G or None when not ``team``) over every robot of ``alloc``
    and every x' in [0, 1] with |x' - x_n| >= ``min_step`` (genome units; 0: every x'), in the
    mean field with k robots in range (k = N: well-mixed). A gain of -inf: no such move."""
    n = sum(alloc.counts)
    g = np.array(alloc.genomes)
    if min_step > 0:  # one row per robot group and side: [0, x - step] and [x + step, 1]
        src = np.concatenate((g, g))
        lo = np.concatenate((np.zeros_like(g), g + min_step))
        hi = np.concatenate((g - min_step, np.ones_like(g)))
        keep = hi >= lo
        src, lo, hi = src[keep], lo[keep], hi[keep]
    else:
        src, lo, hi = g, np.zeros_like(g), np.ones_like(g)
    if not src.size:
        return Move(-np.inf, g[0], g[0]), (Move(-np.inf, g[0], g[0]) if team else None)
    xs = src[:, None]

    def best(field: str) -> Move:
        to, gain = _argmax_rows(
            lambda v: getattr(mean_field_change(scenario, w, xs, v, alloc.mean, k, n), field), lo, hi)
        i = int(np.argmax(gain))
        return Move(float(gain[i]), float(src[i]), float(to[i]))

    return best("own"), best("team_objective") if team else None


def individual_equilibria(scenario: str | Scenario, w: float, n_robots: int = 20,
                          k: float | None = None) -> list[Allocation]:
    """Nash equilibria of the individual-reward game with at most two genomes: allocations in
    which no robot raises its own Pi_n by any unilateral move (gain <= ``GAIN_TOL``), k robots in
    range (default N, well-mixed; mean field otherwise). Found by best-response sweeps (each
    group's genome replaced by one robot's best response, group by group) from every K = 1..N
    and every pair of starts among f's local maxima, 0, 1 and x_c (starts that cycle, e.g. between
    tied best responses, or do not settle in 30 sweeps are dropped); best total first. Not an
    exhaustive search: equilibria with three or more genomes are not looked for."""
    scen = make_scenario(scenario)
    check_range("w", w, 0, 1)
    check_range("n_robots", n_robots, 1, integer=True)
    n = int(n_robots)
    k = float(n if k is None else k)
    check_range("k", k, 1, n)
    starts = sorted({0.0, 1.0, consensus_point(scen, w)[0], *f_peaks(scen, 1001)})

    # every start at once: job j has genomes[j] (two columns; a single group repeats its genome)
    jobs = [(n, a, a) for a in starts]
    jobs += [(m, a, b) for m in range(1, n) for a in starts for b in starts if a < b]
    counts = np.array([[m, n - m] for m, _, _ in jobs], dtype=np.float64)
    genomes = np.array([[a, b] for _, a, b in jobs], dtype=np.float64)
    converged = np.zeros(len(jobs), dtype=bool)
    active = np.arange(len(jobs))
    before = genomes.copy()  # the genomes two sweeps ago, to drop 2-cycles (tied best responses)
    for _ in range(_NASH_ITER):
        moved = np.zeros(active.size)
        last = genomes[active].copy()
        for i in range(2):
            c, gen = counts[active], genomes[active]
            x, m = gen[:, i:i + 1], (np.sum(c * gen, axis=1) / n)[:, None]
            new, _ = _argmax_rows(lambda v, x=x, m=m: mean_field_change(scen, w, x, v, m, k, n).own,
                                  np.zeros(active.size), np.ones(active.size), points=201)
            new = np.where(c[:, i] > 0, new, gen[:, i])
            moved = np.maximum(moved, np.abs(new - gen[:, i]))
            genomes[active, i] = new
        done = moved <= _NASH_STEP
        cycling = ~done & np.all(np.abs(genomes[active] - before[active]) <= _NASH_STEP, axis=1)
        converged[active[done]] = True
        before[active] = last
        active = active[~done & ~cycling]
        if not active.size:
            break
    found: dict[tuple, Allocation] = {}
    for j in np.flatnonzero(converged):
        alloc = allocation(scen, w, [int(c) for c in counts[j]], [float(x) for x in genomes[j]])
        found.setdefault((alloc.counts, tuple(round(x, 4) for x in alloc.genomes)), alloc)
    # verify all candidates at once: one row per (candidate, group), its best Delta Pi_n
    cands = list(found.values())
    owner = np.array([i for i, a in enumerate(cands) for _ in a.genomes], dtype=np.int64)
    x = np.array([x for a in cands for x in a.genomes])[:, None]
    m = np.array([a.mean for a in cands for _ in a.genomes])[:, None]
    _, gain = _argmax_rows(lambda v: mean_field_change(scen, w, x, v, m, k, n).own,
                           np.zeros(owner.size), np.ones(owner.size), points=2001)
    worst = np.full(len(cands), -np.inf)
    np.maximum.at(worst, owner, gain)
    nash = [a for a, g in zip(cands, worst, strict=True) if g <= GAIN_TOL]
    return sorted(nash, key=lambda a: (-round(a.total, 9), len(a.counts)))
