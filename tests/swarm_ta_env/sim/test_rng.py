"""The random streams (swarm_ta_env.sim.rng) against a pure-Python xoshiro256** and scipy.

Statistical tests use fixed seeds, so they are deterministic; each threshold is the one a
correct implementation would fail with probability <= 1e-3 on a fresh seed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats
from scipy.special import ndtr, ndtri

from swarm_ta_env.sim.rng import (
    exponential,
    next_u64,
    normal,
    randint,
    seed_states,
    std_normal_cdf,
    std_normal_icdf,
    truncated_normal,
    uniform_open,
)

N_DRAWS = 20_000
P_MIN = 1e-3  # KS / chi-square p-value below which a test fails


def stream(seed: int = 0, which: int = 0) -> np.ndarray:
    """A fresh uint64[4] state: the engine (0) or policy (1) stream of ``seed``."""
    return seed_states([seed])[which][0].copy()


def xoshiro_reference(state: list[int], count: int) -> list[int]:
    """xoshiro256** (Blackman and Vigna 2018) on Python integers."""
    mask = (1 << 64) - 1

    def rotl(x: int, k: int) -> int:
        return ((x << k) | (x >> (64 - k))) & mask

    s = list(state)
    out = []
    for _ in range(count):
        out.append(rotl((s[1] * 5) & mask, 7) * 9 & mask)
        t = (s[1] << 17) & mask
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
    return out


def test_generator_is_xoshiro256starstar() -> None:
    s = stream(7)
    want = xoshiro_reference([int(v) for v in s], 1000)
    assert [int(next_u64(s)) for _ in range(1000)] == want


def test_uniform_open_is_inside_the_open_interval_with_mean_half() -> None:
    s = stream(1)
    u = np.array([uniform_open(s) for _ in range(N_DRAWS)])
    assert u.min() > 0.0 and u.max() < 1.0
    assert stats.kstest(u, "uniform").pvalue > P_MIN


@pytest.mark.parametrize("mean", [0.1, 40.0])
def test_exponential_mean_and_shape(mean: float) -> None:
    s = stream(2)
    x = np.array([exponential(s, mean) for _ in range(N_DRAWS)])
    # sd of the sample mean: mean / sqrt(n) (0.7%); 4 sd
    assert abs(x.mean() - mean) < 4 * mean / math.sqrt(N_DRAWS)
    assert stats.kstest(x, stats.expon(scale=mean).cdf).pvalue > P_MIN


def test_normal_matches_scipy() -> None:
    s = stream(3)
    x = np.array([normal(s, 0.3, 0.1) for _ in range(N_DRAWS)])
    assert stats.kstest(x, stats.norm(0.3, 0.1).cdf).pvalue > P_MIN


def test_std_normal_cdf_matches_ndtr() -> None:
    z = np.linspace(-37.0, 9.0, 4001)  # scipy flushes Phi(z < -37.5) to 0
    got = np.array([std_normal_cdf(v) for v in z])
    want = ndtr(z)
    # rounding the argument z / sqrt(2) costs a relative error ~ z^2 eps (eps = 1.1e-16) in the tail
    assert np.all(np.abs(got - want) <= 4e-16 * (4.0 + z**2) * want)  # both sides: 2 z^2 eps


def _icdf_error(p: np.ndarray) -> np.ndarray:
    got = np.array([std_normal_icdf(v) for v in p])
    want = ndtri(p)
    return np.abs(got - want) / np.maximum(1.0, np.abs(want))


def test_std_normal_icdf_lower_half_accuracy() -> None:
    # the docstring promises relative error near 1e-15; measured <= 1.6e-15
    p = np.concatenate([np.geomspace(1e-300, 0.5, 20_000), np.linspace(2**-54, 0.5, 20_000)])
    assert _icdf_error(p).max() < 4e-15
    assert std_normal_icdf(0.0) == -math.inf and std_normal_icdf(1.0) == math.inf


def test_std_normal_icdf_upper_half_accuracy() -> None:
    p = np.concatenate([1.0 - np.geomspace(2**-53, 0.5, 20_000), np.linspace(0.5, 1 - 2**-53, 20_000)])
    assert _icdf_error(p).max() < 4e-15


TRUNC_CASES = {  # name: (centre, std, lo, hi)
    "interior": (0.5, 0.02, 0.0, 1.0),
    "wide": (0.5, 0.5, 0.0, 1.0),
    "centre_at_lower_end": (0.3, 0.05, 0.3, 1.0),
    "centre_at_upper_end": (0.3, 0.05, 0.0, 0.3),
    "tiny_at_zero_centre_at_end": (0.0, 0.02, 0.0, 1e-3),
    "tiny_near_zero_centre_inside": (5e-4, 0.02, 0.0, 1e-3),
    "tiny_at_one_centre_at_end": (1.0, 0.02, 1.0 - 1e-3, 1.0),
    "interval_2_sd_above_centre": (0.2, 0.05, 0.3, 0.5),
    "interval_4_sd_below_centre": (0.6, 0.05, 0.1, 0.4),
}


@pytest.mark.parametrize("case", list(TRUNC_CASES))
def test_truncated_normal_matches_scipy_truncnorm(case: str) -> None:
    centre, std, lo, hi = TRUNC_CASES[case]
    s = stream(4)
    x = np.array([truncated_normal(s, centre, std, lo, hi, False) for _ in range(N_DRAWS)])
    assert x.min() >= lo and x.max() <= hi
    law = stats.truncnorm((lo - centre) / std, (hi - centre) / std, loc=centre, scale=std)
    assert stats.kstest(x, law.cdf).pvalue > P_MIN


def test_truncated_normal_far_above_centre() -> None:
    centre, std, lo, hi = 0.5, 0.02, 0.7, 1.0  # 10 sd above
    s = stream(4)
    x = np.array([truncated_normal(s, centre, std, lo, hi, False) for _ in range(N_DRAWS)])
    law = stats.truncnorm((lo - centre) / std, (hi - centre) / std, loc=centre, scale=std)
    assert stats.kstest(x, law.cdf).pvalue > P_MIN


def _one_word_later(s: np.ndarray) -> np.ndarray:
    t = s.copy()
    next_u64(t)
    return t


@pytest.mark.parametrize("args, want", [
    ((0.5, 0.1, 0.4, 0.4), 0.4),  # degenerate interval: its only point
    ((0.5, 0.1, 0.6, 0.4), 0.6),  # reversed interval: lo
    ((0.7, 0.0, 0.0, 0.5), 0.5),  # std 0: the centre clipped into the interval
    ((0.3, 0.0, 0.0, 0.5), 0.3),
])
def test_truncated_normal_degenerate_cases_consume_one_word(args: tuple, want: float) -> None:
    for clip in (False, True):
        s = stream(5)
        after = _one_word_later(s)
        assert truncated_normal(s, *args, clip) == want
        assert np.array_equal(s, after)


def test_every_draw_consumes_exactly_one_word() -> None:
    s = stream(6)
    for draw in (lambda t: uniform_open(t), lambda t: exponential(t, 0.1), lambda t: normal(t, 0, 1),
                 lambda t: truncated_normal(t, 0.5, 0.1, 0.0, 1.0, False),
                 lambda t: truncated_normal(t, 0.5, 0.1, 0.0, 1.0, True), lambda t: randint(t, 7)):
        after = _one_word_later(s)
        draw(s)
        assert np.array_equal(s, after)


def test_clip_mode_is_a_clipped_normal() -> None:
    centre, std, lo, hi = 0.5, 0.5, 0.0, 1.0
    s = stream(8)
    x = np.array([truncated_normal(s, centre, std, lo, hi, True) for _ in range(N_DRAWS)])
    # mass at each end is Phi(-1) = 0.1587; binomial sd sqrt(p (1 - p) / n) = 0.0026; 4 sd
    sd = math.sqrt(0.1587 * 0.8413 / N_DRAWS)
    assert abs(np.mean(x == lo) - ndtr(-1.0)) < 4 * sd
    assert abs(np.mean(x == hi) - ndtr(-1.0)) < 4 * sd
    inner = x[(x > lo) & (x < hi)]
    assert stats.kstest(inner, stats.truncnorm(-1.0, 1.0, loc=centre, scale=std).cdf).pvalue > P_MIN


def test_randint_is_uniform_on_its_range() -> None:
    s = stream(9)
    k = np.array([randint(s, 7) for _ in range(70_000)])
    assert k.min() == 0 and k.max() == 6
    assert stats.chisquare(np.bincount(k, minlength=7)).pvalue > P_MIN
    assert all(randint(s, 1) == 0 for _ in range(100))


def test_seed_states_are_deterministic_and_batch_independent() -> None:
    e1, p1 = seed_states([5])
    e2, p2 = seed_states([9, 5, 1])
    assert np.array_equal(e1[0], e2[1]) and np.array_equal(p1[0], p2[1])
    e3, _ = seed_states([5])
    assert np.array_equal(e1, e3)
    with pytest.raises(ValueError, match="non-negative"):
        seed_states([-1])


def test_streams_of_different_seeds_and_roles_are_independent() -> None:
    engine, policy = seed_states(list(range(200)))
    rows = np.concatenate([engine, policy])
    assert len({tuple(r) for r in rows}) == 400  # no two streams start alike
    n = 10_000
    draws = {}
    for name, s in (("s0", stream(0)), ("s1", stream(1)), ("s0_policy", stream(0, 1))):
        draws[name] = np.array([uniform_open(s) for _ in range(n)])
    # correlation of independent uniforms has sd 1 / sqrt(n) = 0.01; 4 sd
    for a, b in (("s0", "s1"), ("s0", "s0_policy"), ("s1", "s0_policy")):
        assert abs(np.corrcoef(draws[a], draws[b])[0, 1]) < 4 / math.sqrt(n)
    # lag-1 autocorrelation within a stream, same bound
    assert abs(np.corrcoef(draws["s0"][:-1], draws["s0"][1:])[0, 1]) < 4 / math.sqrt(n)


def test_uniform_open_stays_below_one_for_the_top_word() -> None:
    # craft a xoshiro256** state whose next output has its top 53 bits set (k = 2**53 - 1),
    # the one word for which (k + 1/2) 2**-53 rounds to 1.0 in float64
    from swarm_ta_env.sim.rng import exponential, uniform_open

    mask, target = 2**64 - 1, 2**64 - 1  # output = rotl(s1 * 5, 7) * 9
    y = target * pow(9, -1, 2**64) & mask
    s1 = ((y >> 7) | (y << 57)) & mask
    s1 = s1 * pow(5, -1, 2**64) & mask
    state = np.array([1, s1, 2, 3], dtype=np.uint64)
    u = uniform_open(state.copy())
    assert 0.0 < u < 1.0 and u == 1.0 - 2.0**-53
    assert exponential(state.copy(), 1.0) > 0.0


def test_std_normal_cdf_is_one_where_the_erfc_rounds_to_two() -> None:
    z = np.linspace(7.0, 60.0, 20001)  # Phi(z) = 1.0 is taken without erfc from z = 8.5 on
    got = np.array([std_normal_cdf(v) for v in z])
    assert np.array_equal(got, [0.5 * math.erfc(-v / math.sqrt(2.0)) for v in z])
    assert got[-1] == 1.0 and got[0] < 1.0


def _truncated_normal_in_full(u: float, centre: float, std: float, lo: float, hi: float) -> float:
    """truncated_normal(clip=False) of a valid interval from its uniform u, both tail masses
    computed with erfc (what the kernel skips where it cannot change a bit)."""
    def phi(z: float) -> float:
        return 0.5 * math.erfc(-z / math.sqrt(2.0)) if z != 0.0 else 0.5

    if lo > centre:
        pa, pb = phi((centre - hi) / std), phi((centre - lo) / std)
        v = centre - std * std_normal_icdf(pb - u * (pb - pa))
    else:
        pa, pb = phi((lo - centre) / std), phi((hi - centre) / std)
        v = centre + std * std_normal_icdf(pa + u * (pb - pa))
    return min(max(v, lo), hi)


@pytest.mark.parametrize("std", [0.02, 0.05, 0.003])
def test_truncated_normal_skips_only_tail_masses_that_change_no_bit(std: float) -> None:
    s = stream(11, 1)
    g = np.random.default_rng(5)
    for c in g.uniform(0.0, 1.0, 400):  # the rule-based intervals: [0, 1], [0, c], [c, 1]
        for lo, hi in ((0.0, 1.0), (0.0, c), (c, 1.0), (c + 0.1 * std, c + 30 * std)):
            for _ in range(5):
                u = uniform_open(s.copy())
                got = truncated_normal(s, c, std, lo, hi, False)
                assert got == _truncated_normal_in_full(u, c, std, lo, hi), (c, lo, hi, u)
