"""Fitness landscapes: the local objective f(x_n) and the global objective g(xbar).

A :class:`Scenario` holds ``f`` and ``g`` (both dimensionless, defined on genomes / means in
[0, 1]) and ``noise_std``, the standard deviation of the N(0, noise_std^2) measurement noise
added independently to each of a robot's two measurements (SPEC section 2).

``f`` and ``g`` are either :class:`GaussianMixture` objects (evaluated inside the compiled
engine, the fast path, which every built-in scenario uses) or any vectorised numpy callable
``float64[k] -> float64[k]`` (evaluated in Python once per tick on the robots that act; the
same engine, somewhat slower). Define your own without editing the package::

    from swarm_ta_env import Scenario, GaussianMixture
    mine = Scenario("mine", f=GaussianMixture.of((0.1, 0.1, 1.0), (0.9, 0.1, 1.0)),
                    g=lambda xbar: 1.0 - (xbar - 0.3) ** 2)

Built-in names (``make_scenario``): ``scenario1``, ``scenario2``, ``scenario3_1``,
``scenario3_2``, ``scenario3_3``, and each with ``_noisy`` appended (noise_std = 0.1).
Scenarios 3.x are *reconstructions*: the paper's Table 3 is missing; only their optimal
proportions 1:1, 2:5 and 1:4 survive (SPEC section 3).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

Landscape = Callable[[np.ndarray], np.ndarray]

PAPER_NOISE_STD = 0.1


@dataclass(frozen=True)
class GaussianMixture:
    """sum_k weight_k exp(-((x - centre_k) / width_k)^2); the paper's Gaussian bump G(x; c, s)
    has weight 1. Dimensionless; ``x`` in [0, 1]."""

    centres: tuple[float, ...]
    widths: tuple[float, ...]
    weights: tuple[float, ...]

    def __post_init__(self) -> None:
        k = len(self.centres)
        if k == 0 or len(self.widths) != k or len(self.weights) != k:
            raise ValueError(
                "GaussianMixture needs at least one bump and equally many centres, widths and "
                f"weights; got {len(self.centres)}, {len(self.widths)}, {len(self.weights)}"
            )
        for wdt in self.widths:
            if not (wdt > 0 and math.isfinite(wdt)):
                raise ValueError(f"GaussianMixture width must be a finite number > 0, got {wdt}")
        for v in (*self.centres, *self.weights):
            if not math.isfinite(v):
                raise ValueError(f"GaussianMixture centres and weights must be finite, got {v}")

    @classmethod
    def of(cls, *bumps: tuple[float, float, float]) -> GaussianMixture:
        """Build from ``(centre, width, weight)`` triples."""
        return cls(tuple(float(b[0]) for b in bumps), tuple(float(b[1]) for b in bumps),
                   tuple(float(b[2]) for b in bumps))

    @property
    def table(self) -> np.ndarray:
        """float64[K, 3] of (centre, width, weight), the engine's compiled representation."""
        return np.array([self.centres, self.widths, self.weights], dtype=np.float64).T.copy()

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        flat = x.reshape(-1)
        out = np.empty_like(flat)
        _mixture_many(self.table, flat, out)
        return out.reshape(x.shape)


@njit(cache=True)
def mixture_value(table: np.ndarray, x: float) -> float:
    """Evaluate a mixture table (float64[K, 3]) at one point; the engine's only evaluator."""
    total = 0.0
    for k in range(table.shape[0]):
        z = (x - table[k, 0]) / table[k, 1]
        total += table[k, 2] * math.exp(-z * z)
    return total


@njit(cache=True)
def _mixture_many(table: np.ndarray, xs: np.ndarray, out: np.ndarray) -> None:
    for i in range(xs.shape[0]):
        out[i] = mixture_value(table, xs[i])


@dataclass(frozen=True)
class Scenario:
    """A fitness landscape (f, g) with its measurement noise.

    Attributes:
        name: label used in results tables.
        f: local objective f(x_n), genome in [0, 1] -> fitness (dimensionless).
        g: global objective g(xbar), mean genome in [0, 1] -> fitness (dimensionless).
        noise_std: std of the additive Gaussian noise on each measured f and g (>= 0).
        description: where the functions come from.
        reconstructed: True where the functions are not stated in the paper.
    """

    name: str
    f: Landscape
    g: Landscape
    noise_std: float = 0.0
    description: str = ""
    reconstructed: bool = False
    g_optimum: float | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Scenario name must be a non-empty string, got {self.name!r}")
        if not callable(self.f) or not callable(self.g):
            raise ValueError("Scenario f and g must be vectorised callables (or GaussianMixture)")
        if not (math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(f"noise_std must be a finite number >= 0, got {self.noise_std}")
        if self.g_optimum is None:
            grid = np.linspace(0.0, 1.0, 10001)
            object.__setattr__(self, "g_optimum", float(grid[int(np.argmax(self.g(grid)))]))

    @property
    def compiled(self) -> bool:
        """True when both f and g run inside the compiled engine."""
        return isinstance(self.f, GaussianMixture) and isinstance(self.g, GaussianMixture)

    def with_noise(self, noise_std: float) -> Scenario:
        """The same landscape with another measurement-noise std."""
        if noise_std == 0:
            suffix = ""
        else:
            suffix = "_noisy" if noise_std == PAPER_NOISE_STD else f"_noise{noise_std:g}"
        base = self.name.removesuffix("_noisy")
        return Scenario(base + suffix, self.f, self.g, float(noise_std), self.description,
                        self.reconstructed, self.g_optimum)

    def key(self) -> str:
        """A stable text key of everything the scenario's values depend on (for caches)."""
        def part(fn: Landscape) -> str:
            if isinstance(fn, GaussianMixture):
                return repr(fn.table.round(15).tolist())
            grid = np.linspace(0.0, 1.0, 257)
            return "callable:" + repr(np.asarray(fn(grid), dtype=np.float64).round(12).tolist())
        return f"f={part(self.f)};g={part(self.g)};noise={self.noise_std!r}"


def _bump(c: float, s: float = 0.2, a: float = 1.0) -> tuple[float, float, float]:
    return (c, s, a)


_S3_F = GaussianMixture.of(_bump(0.2), _bump(0.8))
_BUILTIN: dict[str, Scenario] = {
    "scenario1": Scenario(
        "scenario1", GaussianMixture.of(_bump(0.6)), GaussianMixture.of(_bump(0.8)),
        description="paper eq. 5-6: unimodal f (optimum 0.6), g optimum 0.8", g_optimum=0.8),
    "scenario2": Scenario(
        "scenario2", GaussianMixture.of(_bump(1.0, a=0.9), _bump(0.3)), GaussianMixture.of(_bump(0.8)),
        description="paper eq. 7: bimodal f (0.3 and 1.0), g optimum 0.8", g_optimum=0.8),
    "scenario3_1": Scenario(
        "scenario3_1", _S3_F, GaussianMixture.of(_bump(0.5)), reconstructed=True, g_optimum=0.5,
        description="reconstruction: f peaks at 0.2 and 0.8, g optimum for a 1:1 split"),
    "scenario3_2": Scenario(
        "scenario3_2", _S3_F, GaussianMixture.of(_bump(0.2 + 0.6 * 5 / 7)), reconstructed=True,
        g_optimum=0.2 + 0.6 * 5 / 7,
        description="reconstruction: f peaks at 0.2 and 0.8, g optimum for a 2:5 split"),
    "scenario3_3": Scenario(
        "scenario3_3", _S3_F, GaussianMixture.of(_bump(0.68)), reconstructed=True, g_optimum=0.68,
        description="reconstruction: f peaks at 0.2 and 0.8, g optimum for a 1:4 split"),
}


def scenario_names() -> list[str]:
    """Every built-in scenario name, noise-free and noisy."""
    return [*_BUILTIN, *(n + "_noisy" for n in _BUILTIN)]


def make_scenario(name: str | Scenario, noise_std: float | None = None) -> Scenario:
    """A built-in scenario by name (``"scenario2"``, ``"scenario2_noisy"``, ...), or pass a
    :class:`Scenario` through. ``noise_std`` overrides the name's noise level."""
    if isinstance(name, Scenario):
        scen = name
    else:
        base, noisy = (name[: -len("_noisy")], True) if str(name).endswith("_noisy") else (name, False)
        if base not in _BUILTIN:
            raise ValueError(f"unknown scenario {name!r}; known: {', '.join(scenario_names())}")
        scen = _BUILTIN[base].with_noise(PAPER_NOISE_STD) if noisy else _BUILTIN[base]
    if noise_std is not None:
        if not (math.isfinite(noise_std) and noise_std >= 0):
            raise ValueError(f"noise_std must be a finite number >= 0, got {noise_std}")
        scen = scen.with_noise(float(noise_std))
    return scen
