"""Counter-free, per-environment random streams that numba kernels can use.

Every environment of a batch owns two xoshiro256** states (``uint64[4]``): one for the
engine (motion, control-loop clocks, measurement noise) and one for its policy. Seeding an
environment with ``s`` fills both from ``numpy.random.SeedSequence(s)``, so environment
``i`` of a batch seeded with ``s`` draws exactly the numbers a lone environment seeded with
``s`` draws, whatever the batch size, thread count or worker.

Every draw consumes exactly one 64-bit word, so the number of words a run uses is a pure
function of its events; the non-uniform variates are all inverse-CDF transforms of one
uniform (exponential, normal, truncated normal).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_TWO_M53 = 1.0 / 9007199254740992.0  # 2**-53
_BELOW_ONE = 1.0 - _TWO_M53  # the largest float64 below 1
_SQRT2 = math.sqrt(2.0)
_SQRT2PI = math.sqrt(2.0 * math.pi)
_PHI_ONE = 8.5  # Phi(z) rounds to 1.0 from z = 8.29 on (1 - Phi(8.5) = 9.5e-18 < 2**-54)
# truncated_normal: a lower-tail mass Phi(z_a) with z_a <= _TAIL_Z (Phi <= 6.2e-39) beside an
# upper one pb >= _TAIL_PB changes no bit of pb - pa, pa + u (pb - pa) or pb - u (pb - pa)
# (pa < half an ulp of u pb >= 2**-54 pb), so it is taken as 0 without its erfc
_TAIL_Z = -13.0
_TAIL_PB = 2.0**-16


def seed_states(seeds: np.ndarray | list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(engine_states, policy_states)``, each ``uint64[len(seeds), 4]``.

    The two streams of one seed come from one ``SeedSequence`` and never overlap in practice.
    Seeds must be non-negative integers.
    """
    seeds = [int(s) for s in seeds]
    engine = np.empty((len(seeds), 4), dtype=np.uint64)
    policy = np.empty((len(seeds), 4), dtype=np.uint64)
    for i, s in enumerate(seeds):
        if s < 0:
            raise ValueError(f"seed must be a non-negative integer, got {s}")
        words = np.random.SeedSequence(s).generate_state(8, dtype=np.uint64)
        engine[i] = words[:4]
        policy[i] = words[4:]
    return engine, policy


@njit(cache=True, inline="always")
def _rotl(x: np.uint64, k: int) -> np.uint64:
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@njit(cache=True)
def next_u64(s: np.ndarray) -> np.uint64:
    """Advance the xoshiro256** state ``s`` (uint64[4], in place) and return one word."""
    s0 = s[0]
    s1 = s[1]
    s2 = s[2]
    s3 = s[3]
    result = _rotl(s1 * np.uint64(5), 7) * np.uint64(9)
    t = s1 << np.uint64(17)
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    s3 = _rotl(s3, 45)
    s[0] = s0
    s[1] = s1
    s[2] = s2
    s[3] = s3
    return result


@njit(cache=True)
def uniform_of_word(word: np.uint64) -> float:
    """The uniform in (0, 1) that :func:`uniform_open` makes of one raw word (so a draw can be
    taken from the stream in one place and turned into a value in another)."""
    k = word >> np.uint64(11)
    u = (float(k) + 0.5) * _TWO_M53
    return u if u < 1.0 else _BELOW_ONE


@njit(cache=True)
def uniform_open(s: np.ndarray) -> float:
    """One uniform draw in the open interval (0, 1): (k + 1/2) 2**-53, k in [0, 2**53), rounded
    to float64; k = 2**53 - 1 would round to 1.0 and gives the largest float below 1 instead
    (so an exponential draw is never 0 and a normal one never infinite)."""
    return uniform_of_word(next_u64(s))


@njit(cache=True)
def exponential(s: np.ndarray, mean: float) -> float:
    """One Exp(mean) draw (same units as ``mean``)."""
    return -mean * math.log(uniform_open(s))


@njit(cache=True)
def std_normal_cdf(z: float) -> float:
    """Phi(z), the standard normal CDF. Phi(0) = 0.5 exactly (erfc(0) = 1) without the call:
    every state-0 mutation of bi-objective EE asks for it (its interval ends at the centre).
    Likewise Phi(z) = 1 exactly for z >= :data:`_PHI_ONE` (erfc(-z / sqrt 2) rounds to 2)."""
    if z == 0.0:
        return 0.5
    if z >= _PHI_ONE:
        return 1.0
    return 0.5 * math.erfc(-z / _SQRT2)


@njit(cache=True)
def std_normal_icdf(p: float) -> float:
    """Phi^-1(p) for p in (0, 1): Acklam's rational approximation plus one Halley step
    (relative error near 1e-15). Returns -inf / +inf at p <= 0 / p >= 1."""
    if p <= 0.0:
        return -math.inf
    if p >= 1.0:
        return math.inf
    if p > 0.5:  # 1 - p is exact here; the upper tail would lose accuracy in Phi(x) - p
        return -std_normal_icdf(1.0 - p)
    plow = 0.02425
    if p < plow:
        q = math.sqrt(-2.0 * math.log(p))
        x = (((((-7.784894002430293e-03 * q - 3.223964580411365e-01) * q - 2.400758277161838e00) * q
               - 2.549732539343734e00) * q + 4.374664141464968e00) * q + 2.938163982698783e00) / (
            (((7.784695709041462e-03 * q + 3.224671290700398e-01) * q + 2.445134137142996e00) * q
             + 3.754408661907416e00) * q + 1.0)
    elif p <= 1.0 - plow:
        q = p - 0.5
        r = q * q
        x = (((((-3.969683028665376e01 * r + 2.209460984245205e02) * r - 2.759285104469687e02) * r
               + 1.383577518672690e02) * r - 3.066479806614716e01) * r + 2.506628277459239e00) * q / (
            ((((-5.447609879822406e01 * r + 1.615858368580409e02) * r - 1.556989798598866e02) * r
              + 6.680131188771972e01) * r - 1.328068155288572e01) * r + 1.0)
    else:
        q = math.sqrt(-2.0 * math.log(1.0 - p))
        x = -(((((-7.784894002430293e-03 * q - 3.223964580411365e-01) * q - 2.400758277161838e00) * q
                - 2.549732539343734e00) * q + 4.374664141464968e00) * q + 2.938163982698783e00) / (
            (((7.784695709041462e-03 * q + 3.224671290700398e-01) * q + 2.445134137142996e00) * q
             + 3.754408661907416e00) * q + 1.0)
    e = std_normal_cdf(x) - p
    u = e * _SQRT2PI * math.exp(0.5 * x * x)
    return x - u / (1.0 + 0.5 * x * u)


@njit(cache=True)
def normal(s: np.ndarray, mean: float, std: float) -> float:
    """One N(mean, std^2) draw."""
    return mean + std * std_normal_icdf(uniform_open(s))


@njit(cache=True, inline="always")
def _lower_mass(za: float, pb: float) -> float:
    """Phi(za), the mass below a truncated normal's interval, or 0.0 where it cannot change a
    bit of the draw beside the mass ``pb`` below its other end (see :data:`_TAIL_Z`)."""
    if za <= _TAIL_Z and pb >= _TAIL_PB:
        return 0.0
    return std_normal_cdf(za)


@njit(cache=True)
def truncated_normal(s: np.ndarray, centre: float, std: float, lo: float, hi: float, clip: bool) -> float:
    """One draw of N(centre, std^2) restricted to [lo, hi].

    ``clip=False`` (default reading of the paper): conditioned on the interval, by inverse
    CDF, so it never loops. ``clip=True``: an unrestricted draw clipped to the interval.
    A degenerate interval (hi <= lo) or std == 0 returns the centre clipped to [lo, hi].
    Always consumes exactly one word of ``s``.
    """
    u = uniform_open(s)
    if hi <= lo:
        return lo
    if std <= 0.0:
        return min(max(centre, lo), hi)
    if clip:
        v = centre + std * std_normal_icdf(u)
    elif lo > centre:  # interval above the centre: mirror it into the lower tail, where Phi
        pb = std_normal_cdf((centre - lo) / std)  # keeps its relative precision
        pa = _lower_mass((centre - hi) / std, pb)
        v = centre - std * std_normal_icdf(pb - u * (pb - pa))
    else:
        pb = std_normal_cdf((hi - centre) / std)
        pa = _lower_mass((lo - centre) / std, pb)
        v = centre + std * std_normal_icdf(pa + u * (pb - pa))
    return min(max(v, lo), hi)


@njit(cache=True)
def randint(s: np.ndarray, n: int) -> int:
    """Uniform integer in [0, n), n >= 1 (multiply-shift on 53 bits; bias < n 2**-53)."""
    k = next_u64(s) >> np.uint64(11)
    return min(int(float(k) * _TWO_M53 * n), n - 1)
