"""The statistics the ablation verdicts share: 95% half-widths, "significantly above", Wilson
intervals, Fisher's exact test, and their text."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from scipy import stats

Z95 = 1.959964  # two-sided 95% normal quantile


def mean_half(v: Any) -> tuple[float, float]:
    """Mean and 95% Student-t half-width (NaN for fewer than two values), NaNs dropped."""
    a = np.asarray(v, dtype=np.float64)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return math.nan, math.nan
    if a.size < 2:
        return float(a.mean()), math.nan
    return float(a.mean()), float(stats.t.ppf(0.975, a.size - 1) * a.std(ddof=1) / math.sqrt(a.size))


def above(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """True when mean a exceeds mean b by more than the root sum of squares of their CIs."""
    return bool(a[0] - b[0] > math.hypot(a[1], b[1]))


def wilson(k: int, n: int) -> tuple[float, float]:
    """Wilson 95% interval of a proportion k / n."""
    if n == 0:
        return math.nan, math.nan
    z, p = 1.959964, k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return c - h, c + h


def fisher_greater(k1: int, n1: int, k2: int, n2: int) -> float:
    """One-sided Fisher exact p-value that proportion 1 exceeds proportion 2."""
    return float(stats.fisher_exact([[k1, n1 - k1], [k2, n2 - k2]], alternative="greater")[1])


def pm(m: tuple[float, float], digits: int = 2) -> str:
    """"mean ± half"."""
    return f"{m[0]:.{digits}f} ± {m[1]:.{digits}f}"


def frac_text(k: int, n: int) -> str:
    """"k/n (lo-hi)" with the Wilson interval in percent."""
    lo, hi = wilson(k, n)
    return f"{k}/{n} ({100 * lo:.0f}-{100 * hi:.0f}%)"
