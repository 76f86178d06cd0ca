"""Randomly drawn fitness landscapes for training policies that must not memorise one optimum.

The family (:class:`LandscapeFamily`, defaults below) draws, independently for every
environment at every episode reset, from the adapter's seeded stream:

- f: a Gaussian mixture of K ~ U{1, 2, 3} bumps G(x; c, s) = a exp(-((x - c) / s)^2) with
  centre c ~ U[0, 1], width s ~ U[0.1, 0.3] and weight a ~ U[0.5, 1];
- g: one bump with c ~ U[0, 1], s ~ U[0.1, 0.3], a ~ U[0.5, 1];
- w ~ U[0, 1], the weight of g in Pi = (1 - w) f + w g.

The policy never sees f, g or w: it has to find good genomes from its Pi feedback and its
neighbours' messages. The paper's scenarios lie inside the family's support (scenario 1: one
f bump of width 0.2; scenario 2: two bumps, weights 0.9 and 1) but are never drawn exactly.

Mixtures are stored as padded tables float64[K_max, 3] of (centre, width, weight), the
engine's representation (:attr:`swarm_ta_env.scenarios.GaussianMixture.table`); padding rows
are (0, 1, 0) and add nothing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from swarm_ta_env.config import check_range
from swarm_ta_env.scenarios import GaussianMixture, Scenario

PAD_ROW = (0.0, 1.0, 0.0)


@dataclass(frozen=True)
class LandscapeFamily:
    """Distribution of (f, g, w); ranges are closed intervals, genome units for centres and
    widths, dimensionless for weights and w.

    Attributes:
        f_bumps: (min, max) number of bumps of f. g_bumps: the same for g.
        centre: range of bump centres. width: range of bump widths. weight: range of bump weights.
        w: range of the weight of g.
        noise_std: measurement-noise std of every drawn landscape (>= 0).
    """

    f_bumps: tuple[int, int] = (1, 3)
    g_bumps: tuple[int, int] = (1, 1)
    centre: tuple[float, float] = (0.0, 1.0)
    width: tuple[float, float] = (0.1, 0.3)
    weight: tuple[float, float] = (0.5, 1.0)
    w: tuple[float, float] = (0.0, 1.0)
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        for name in ("f_bumps", "g_bumps"):
            lo, hi = getattr(self, name)
            check_range(f"{name} min", lo, 1, integer=True)
            check_range(f"{name} max", hi, lo, 16, integer=True)
        for name, lo_allowed, hi_allowed in (("centre", None, None), ("width", 0.0, None),
                                             ("weight", None, None), ("w", 0.0, 1.0)):
            lo, hi = getattr(self, name)
            check_range(f"{name} min", lo, lo_allowed, hi_allowed, lo_open=name == "width")
            check_range(f"{name} max", hi, lo, hi_allowed)
        check_range("noise_std", self.noise_std, 0)

    @property
    def max_f_bumps(self) -> int:
        """Rows of an f table."""
        return int(self.f_bumps[1])

    @property
    def max_g_bumps(self) -> int:
        """Rows of a g table."""
        return int(self.g_bumps[1])

    def _mixture(self, rng: np.random.Generator, bumps: tuple[int, int], rows: int) -> np.ndarray:
        k = int(rng.integers(bumps[0], bumps[1] + 1))
        table = np.tile(np.array(PAD_ROW), (rows, 1))
        table[:k, 0] = rng.uniform(*self.centre, size=k)
        table[:k, 1] = rng.uniform(*self.width, size=k)
        table[:k, 2] = rng.uniform(*self.weight, size=k)
        return table

    def sample(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
        """One draw: (f table float64[max_f_bumps, 3], g table float64[max_g_bumps, 3], w)."""
        ftab = self._mixture(rng, self.f_bumps, self.max_f_bumps)
        gtab = self._mixture(rng, self.g_bumps, self.max_g_bumps)
        w = float(rng.uniform(*self.w))
        return ftab, gtab, w

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (saved with a model)."""
        return asdict(self)


def pad_table(table: np.ndarray, rows: int) -> np.ndarray:
    """A mixture table padded with (0, 1, 0) rows to ``rows`` rows (or returned as a copy)."""
    table = np.asarray(table, dtype=np.float64)
    if table.shape[0] > rows:
        raise ValueError(f"mixture table has {table.shape[0]} bumps, more than the {rows} allowed")
    out = np.tile(np.array(PAD_ROW), (rows, 1))
    out[: table.shape[0]] = table
    return out


def scenario_from_tables(ftab: np.ndarray, gtab: np.ndarray, noise_std: float = 0.0,
                         name: str = "random_landscape") -> Scenario:
    """A :class:`Scenario` of a drawn landscape (padding rows dropped), e.g. to evaluate on it."""
    def mixture(table: np.ndarray) -> GaussianMixture:
        rows = [tuple(r) for r in np.asarray(table) if r[2] != 0.0] or [PAD_ROW]
        return GaussianMixture.of(*rows)

    return Scenario(name, mixture(ftab), mixture(gtab), float(noise_std),
                    description="drawn from agents.learned.landscapes.LandscapeFamily")


LANDSCAPE_FAMILIES: dict[str, LandscapeFamily] = {"random": LandscapeFamily()}
