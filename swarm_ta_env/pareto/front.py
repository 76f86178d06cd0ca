"""The :class:`ParetoFront` of the two swarm objectives, and how to compare two fronts.

Objectives (both maximised, dimensionless, summed over robots, SPEC section 6):
L = sum_n f(x_n) ("local fitness") and G = N g(xbar) ("global fitness"), x in [0, 1]^N.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.metadata import version
from typing import Any, NamedTuple

import numpy as np

from swarm_ta_env.config import check_choice, check_range

METHODS = ("exact", "nsga2")
DEFAULT_GRID = 1000          # exact: genome grid resolution R (grid step 1/R)
MAX_GRID = 100_000
DEFAULT_POP_SIZE = 200       # NSGA-II population
DEFAULT_N_GEN = 400          # NSGA-II generations
DEFAULT_SEED = 0             # NSGA-II random seed
MAX_POP_SIZE = 100_000
MAX_N_GEN = 1_000_000


def method_settings(method: str, grid: int = DEFAULT_GRID, pop_size: int = DEFAULT_POP_SIZE,
                    n_gen: int = DEFAULT_N_GEN, seed: int = DEFAULT_SEED) -> dict[str, Any]:
    """The validated settings a front of ``method`` depends on (those of the other method
    are ignored). NSGA-II settings include the pymoo version, whose operators shape the run."""
    check_choice("method", method, METHODS)
    if method == "exact":
        check_range("grid", grid, 1, MAX_GRID, integer=True)
        return {"grid": int(grid)}
    check_range("pop_size", pop_size, 4, MAX_POP_SIZE, integer=True)
    check_range("n_gen", n_gen, 1, MAX_N_GEN, integer=True)
    check_range("seed", seed, 0, 2**32 - 1, integer=True)
    return {"pop_size": int(pop_size), "n_gen": int(n_gen), "seed": int(seed),
            "pymoo": version("pymoo")}


class ErrorBound(NamedTuple):
    """How far a front may lie below the true front, per objective (same units as L and G):
    for every point (L, G) of the true front there is a point (L', G') of this front with
    L' >= L - local and G' >= G - global_."""

    local: float
    global_: float


def non_dominated(local: np.ndarray, global_: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated points (both objectives maximised), sorted by ``local``
    ascending (so ``global_`` descending). Duplicates and weakly dominated points are dropped.
    """
    local = np.asarray(local, dtype=np.float64)
    global_ = np.asarray(global_, dtype=np.float64)
    if local.shape != global_.shape or local.ndim != 1:
        raise ValueError(f"local and global must be 1-D arrays of one length, got shapes "
                         f"{local.shape} and {global_.shape}")
    # by local descending, ties by global descending: a point survives iff its global beats
    # every global seen before it (all those have local >= its own)
    order = np.lexsort((-global_, -local))
    g_sorted = global_[order]
    best_before = np.concatenate(([-np.inf], np.maximum.accumulate(g_sorted)[:-1]))
    keep = order[g_sorted > best_before]
    return keep[::-1]


@dataclass(frozen=True, eq=False)
class ParetoFront:
    """A non-dominated set of (L, G) points for N robots.

    Attributes:
        local: float64[K], L = sum_n f(x_n) of each point, ascending.
        global_: float64[K], G = N g(xbar) of each point, descending (``global`` is a Python
            keyword, hence the underscore).
        method: ``"exact"`` (grid max-plus convolution) or ``"nsga2"`` (pymoo NSGA-II).
        n_robots: N.
        settings: the method's parameters (JSON-able: grid, or pop_size / n_gen / seed).
        genomes: float64[K, N], one genome vector in [0, 1]^N achieving each point (robots
            sorted by genome), or None.
        error_bound: :class:`ErrorBound` on L and G (exact fronts), or None when unknown.
        scenario: the scenario's name (a label only; caches use ``Scenario.key()``).
    """

    local: np.ndarray
    global_: np.ndarray
    method: str
    n_robots: int
    settings: Mapping[str, Any] = field(default_factory=dict)
    genomes: np.ndarray | None = None
    error_bound: ErrorBound | None = None
    scenario: str = ""

    def __post_init__(self) -> None:
        local = np.asarray(self.local, dtype=np.float64)
        global_ = np.asarray(self.global_, dtype=np.float64)
        if local.ndim != 1 or local.shape != global_.shape or local.size == 0:
            raise ValueError(f"a front needs 1-D local and global arrays of one length >= 1, "
                             f"got shapes {local.shape} and {global_.shape}")
        if not (np.all(np.isfinite(local)) and np.all(np.isfinite(global_))):
            raise ValueError("front objective values must be finite")
        if local.size > 1 and not (np.all(np.diff(local) > 0) and np.all(np.diff(global_) < 0)):
            raise ValueError("front points must be non-dominated and sorted by local "
                             "(use ParetoFront.from_points)")
        object.__setattr__(self, "local", local)
        object.__setattr__(self, "global_", global_)
        object.__setattr__(self, "settings", dict(self.settings))
        if self.genomes is not None:
            genomes = np.asarray(self.genomes, dtype=np.float64)
            if genomes.shape != (local.size, self.n_robots):
                raise ValueError(f"genomes must have shape {(local.size, self.n_robots)}, "
                                 f"got {genomes.shape}")
            object.__setattr__(self, "genomes", genomes)
        if self.error_bound is not None:
            object.__setattr__(self, "error_bound", ErrorBound(*map(float, self.error_bound)))

    @classmethod
    def from_points(cls, local: np.ndarray, global_: np.ndarray, method: str, n_robots: int,
                    settings: Mapping[str, Any], genomes: np.ndarray | None = None,
                    error_bound: ErrorBound | None = None, scenario: str = "") -> ParetoFront:
        """The front of the non-dominated subset of arbitrary points (genomes row-aligned)."""
        keep = non_dominated(local, global_)
        gen = None if genomes is None else np.sort(np.asarray(genomes)[keep], axis=1)
        return cls(np.asarray(local)[keep], np.asarray(global_)[keep], method, n_robots,
                   settings, gen, error_bound, scenario)

    def __len__(self) -> int:
        return int(self.local.size)

    @property
    def points(self) -> np.ndarray:
        """float64[K, 2] of (L, G)."""
        return np.column_stack((self.local, self.global_))

    def best_total(self, w: float | np.ndarray) -> float | np.ndarray:
        """F*(w) = max over the front of (1 - w) L + w G, for a weight w in [0, 1] or an array
        of weights (same shape returned). Dimensionless, summed over robots."""
        w_arr = _check_weights(w)
        flat = w_arr.reshape(-1, 1)
        best = np.max((1.0 - flat) * self.local + flat * self.global_, axis=1).reshape(w_arr.shape)
        return float(best) if best.ndim == 0 else best

    def argbest(self, w: float) -> int:
        """Index of the front point attaining F*(w) (first one on ties)."""
        _check_weights(w)
        return int(np.argmax((1.0 - w) * self.local + w * self.global_))

    def best_total_error(self, w: float | np.ndarray) -> float | np.ndarray:
        """Bound on true F*(w) minus this front's F*(w): (1 - w) eps_L + w eps_G (inf when the
        front has no error bound)."""
        w_arr = _check_weights(w)
        if self.error_bound is None:
            out = np.full(w_arr.shape, np.inf)
        else:
            out = (1.0 - w_arr) * self.error_bound.local + w_arr * self.error_bound.global_
        return float(out) if out.ndim == 0 else out

    def meta_json(self) -> str:
        """The non-array fields as JSON (for storage)."""
        return json.dumps({"method": self.method, "n_robots": self.n_robots,
                           "settings": self.settings, "scenario": self.scenario,
                           "error_bound": None if self.error_bound is None else list(self.error_bound)},
                          sort_keys=True)


def _check_weights(w: float | np.ndarray) -> np.ndarray:
    w_arr = np.asarray(w, dtype=np.float64)
    if w_arr.size == 0 or not np.all((w_arr >= 0) & (w_arr <= 1)):
        bad = w if w_arr.size <= 1 else w_arr[~((w_arr >= 0) & (w_arr <= 1))][:3].tolist()
        raise ValueError(f"w must be a number (or array of numbers) in [0, 1], got {bad!r}")
    return w_arr


@dataclass(frozen=True)
class FrontQuality:
    """How close an approximate front is to a reference (exact) front, objectives divided by N
    (per-robot fitness, so numbers are comparable across N).

    Attributes:
        igd: inverted generational distance: mean over reference points of the Euclidean
            distance to the nearest approximate point (0 = covers the reference front).
        hv: hypervolume dominated by the approximate front, bounded by ``hv_ref``.
        hv_reference: hypervolume of the reference front with the same bound.
        hv_ref: the HV reference point (L/N, G/N), maximisation: (min(0, lowest L/N of both
            fronts), min(0, lowest G/N of both fronts)), i.e. (0, 0) whenever f, g >= 0.
    """

    igd: float
    hv: float
    hv_reference: float
    hv_ref: tuple[float, float]

    @property
    def hv_ratio(self) -> float:
        """hv / hv_reference (1 = as good as the reference)."""
        return self.hv / self.hv_reference if self.hv_reference > 0 else math.nan


def front_quality(approx: ParetoFront, reference: ParetoFront) -> FrontQuality:
    """IGD and HV (pymoo.indicators) of ``approx`` against ``reference``, per-robot units."""
    from pymoo.indicators.hv import HV
    from pymoo.indicators.igd import IGD

    if approx.n_robots != reference.n_robots:
        raise ValueError(f"fronts for different N cannot be compared: {approx.n_robots} and "
                         f"{reference.n_robots}")
    # pymoo minimises: negate the per-robot objectives
    a = -approx.points / approx.n_robots
    r = -reference.points / reference.n_robots
    ref_max = np.minimum(0.0, np.minimum(-a.max(axis=0), -r.max(axis=0)))
    hv = HV(ref_point=-ref_max, norm_ref_point=False)
    return FrontQuality(igd=float(IGD(r)(a)), hv=float(hv(a)), hv_reference=float(hv(r)),
                        hv_ref=(float(ref_max[0]), float(ref_max[1])))
