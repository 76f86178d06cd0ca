"""metrics.two_groups: the one definition of "the genomes split into two groups" that every table uses."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env.sim.metrics import two_groups


def _brute_best_split(x: np.ndarray) -> tuple[float, float, float, float]:
    """(explained variance, smaller share, separation, larger group std) of the best split, by
    trying every one."""
    x = np.sort(x)
    n = x.size
    best = max(range(1, n), key=lambda k: (k / n) * (1 - k / n) * (x[k:].mean() - x[:k].mean()) ** 2)
    between = (best / n) * (1 - best / n) * (x[best:].mean() - x[:best].mean()) ** 2
    return (between / x.var(), min(best, n - best) / n, x[best:].mean() - x[:best].mean(),
            max(x[:best].std(), x[best:].std()))


@pytest.mark.parametrize("seed", range(6))
def test_matches_a_brute_force_split(seed):
    rng = np.random.default_rng(seed)
    rows = [rng.random(40), np.r_[rng.normal(0.3, 0.05, 15), rng.normal(0.9, 0.05, 25)],
            rng.normal(0.5, 0.2, 40), np.r_[rng.normal(0.1, 0.01, 3), rng.normal(0.8, 0.01, 37)],
            np.r_[rng.normal(0.2, 0.12, 20), rng.normal(0.9, 0.02, 20)]]  # one loose group
    got = two_groups(np.vstack(rows))
    for row, g in zip(rows, got, strict=True):
        ratio, share, sep, std = _brute_best_split(row)
        assert g == (ratio >= 0.8 and share >= 0.1 and sep >= 0.2 and std <= 0.1)


def test_known_shapes():
    rng = np.random.default_rng(7)
    n = 5000
    split = np.r_[rng.normal(0.3, 0.02, 1500), rng.normal(1.0, 0.02, 3500)]
    # uniform explains 75% with its best split, a normal 2/pi = 64%: neither is two groups
    assert two_groups(split[None])[0]
    assert not two_groups(rng.random((5, n))).any()
    assert not two_groups(rng.normal(0.5, 0.1, (5, n))).any()
    # a consensus with a faint second cluster (5% of robots) is one group
    assert not two_groups(np.r_[rng.normal(0.3, 0.01, 4750), rng.normal(0.9, 0.01, 250)][None])[0]
    # two groups only 0.05 apart are too close to count
    assert not two_groups(np.r_[np.full(10, 0.40), np.full(10, 0.45)][None])[0]
    assert not two_groups(np.full((2, 30), 0.5)).any()  # no variance at all
    assert two_groups(np.array([[0.0, 1.0]]))[0] and not two_groups(np.array([[0.3]]))[0]


def test_twenty_robots_cases_of_the_paper_scale():
    # N = 20: two tight clusters on f's two peaks, the smallest group allowed (2 of 20), a lone
    # outlier, two groups on one bump (0.19 apart), and the same at the bump width (0.2)
    assert two_groups(np.r_[np.full(10, 0.3), np.full(10, 1.0)])
    assert two_groups(np.r_[np.full(2, 0.3), np.full(18, 0.9)])
    assert not two_groups(np.r_[0.1, np.full(19, 0.9)])
    assert not two_groups(np.r_[np.full(10, 0.3), np.full(10, 0.49)])
    assert two_groups(np.r_[np.full(10, 0.3), np.full(10, 0.5)])
    assert not two_groups(np.linspace(0.3, 0.9, 20))  # evenly spread: explains 75%
    # 20 uniform draws (the individual random walk's end state): the best split explains
    # >= 80% in ~27% of draws, but its halves are loose (std ~0.14); 0.6% of 4,000 draws pass
    # all four tests, so "< 3%" over 1,000 draws is ~4 binomial sd of room
    rng = np.random.default_rng(0)
    assert np.mean(two_groups(rng.uniform(0, 1, (1000, 20)))) < 0.03
    assert not two_groups(np.r_[0.0, 0.2, 0.25, 0.6, np.full(16, 0.9)])  # a gap, a loose side


def test_leading_axes_are_kept():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 1, (3, 4, 20))
    x[1, 2] = np.r_[np.full(10, 0.3), np.full(10, 1.0)]
    got = two_groups(x)
    assert got.shape == (3, 4) and got[1, 2]
    assert np.array_equal(got, two_groups(x.reshape(12, 20)).reshape(3, 4))
