"""ParetoFront, non-dominated filtering and front quality (swarm_ta_env/pareto/front.py)."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env.pareto import ParetoFront, front_quality, method_settings, non_dominated


def brute_force_front(local: np.ndarray, global_: np.ndarray) -> set[tuple[float, float]]:
    pts = list(zip(local.tolist(), global_.tolist(), strict=True))
    return {p for p in pts
            if not any(q[0] >= p[0] and q[1] >= p[1] and q != p for q in pts)}


@pytest.mark.parametrize("seed", range(5))
def test_non_dominated_matches_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # integers make ties and exact duplicates likely
    local, global_ = rng.integers(0, 8, size=(2, 60)).astype(float)
    keep = non_dominated(local, global_)
    got = list(zip(local[keep].tolist(), global_[keep].tolist(), strict=True))
    assert set(got) == brute_force_front(local, global_)
    assert len(got) == len(set(got))  # duplicates kept once
    assert np.all(np.diff(local[keep]) > 0)


def test_from_points_filters_and_post_init_validates() -> None:
    front = ParetoFront.from_points(np.array([3.0, 1.0, 2.0, 2.0]), np.array([1.0, 3.0, 2.0, 1.5]),
                                    "exact", 2, {"grid": 4})
    np.testing.assert_array_equal(front.points, [[1, 3], [2, 2], [3, 1]])
    with pytest.raises(ValueError, match="non-dominated and sorted"):
        ParetoFront(np.array([1.0, 2.0]), np.array([1.0, 2.0]), "exact", 2, {})
    with pytest.raises(ValueError, match="genomes must have shape"):
        ParetoFront(np.array([1.0]), np.array([1.0]), "exact", 2, {}, genomes=np.zeros((1, 3)))


def test_best_total_is_max_of_weighted_sum() -> None:
    front = ParetoFront(np.array([1.0, 2.0, 3.0]), np.array([3.0, 2.5, 1.0]), "exact", 3, {})
    assert front.best_total(0.0) == 3.0
    assert front.best_total(1.0) == 3.0
    assert front.best_total(0.5) == 2.25  # (2 + 2.5) / 2 beats (1 + 3) / 2 and (3 + 1) / 2
    np.testing.assert_array_equal(front.best_total(np.array([0.0, 0.5, 1.0])), [3.0, 2.25, 3.0])
    assert front.argbest(0.5) == 1
    assert front.best_total_error(0.5) == np.inf  # no bound known for this front
    with pytest.raises(ValueError, match=r"w must be .* \[0, 1\], got -0.1"):
        front.best_total(-0.1)


def test_quality_of_a_front_against_itself_and_a_worse_one() -> None:
    ref = ParetoFront(np.array([1.0, 10.0]), np.array([10.0, 1.0]), "exact", 10, {})
    q = front_quality(ref, ref)
    assert q.igd == 0.0 and q.hv_ratio == 1.0
    assert q.hv_ref == (0.0, 0.0)
    # per-robot units: ref is (0.1, 1), (1, 0.1), HV w.r.t. (0, 0) = 0.1 + 0.1 - 0.01 = 0.19;
    # one point (0.5, 0.5) has HV 0.25 and IGD = mean distance of ref points to it
    mid = ParetoFront(np.array([5.0]), np.array([5.0]), "nsga2", 10, {})
    q = front_quality(mid, ref)
    assert q.hv == pytest.approx(0.25) and q.hv_reference == pytest.approx(0.19)
    assert q.igd == pytest.approx(np.sqrt(0.41))
    with pytest.raises(ValueError, match="different N"):
        front_quality(ParetoFront(np.array([5.0]), np.array([5.0]), "nsga2", 9, {}), ref)


def test_method_settings() -> None:
    assert method_settings("exact", grid=50) == {"grid": 50}
    s = method_settings("nsga2", pop_size=10, n_gen=3, seed=4)
    assert s["pop_size"] == 10 and s["n_gen"] == 3 and s["seed"] == 4 and s["pymoo"]
    with pytest.raises(ValueError, match=r"pop_size must be an integer in .* got 2"):
        method_settings("nsga2", pop_size=2)
    with pytest.raises(ValueError, match=r"seed .* got -1"):
        method_settings("nsga2", seed=-1)
