"""The learned policies' observation encoder and action mapping (agents/learned/observation.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.base import LoopView
from agents.learned.observation import (
    ActionSettings,
    ObservationHistory,
    ObservationSettings,
    encode_batch,
)
from swarm_ta_env import SwarmEngine, WorldConfig


def _encode_one(x: float, pi: float, msgs: list[tuple[float, float, float]],
                settings: ObservationSettings | None = None,
                memory: ObservationHistory | None = None) -> dict[str, float]:
    settings = settings or ObservationSettings()
    memory = memory or ObservationHistory(1, 1, settings.history)
    inbox = np.zeros((1, 1, max(len(msgs), 1), 4))
    for s, (xm, pm, ym) in enumerate(msgs):
        inbox[0, 0, s] = (xm, pm, ym, 0.0)
    obs = encode_batch(np.ones((1, 1), bool), np.array([[x]]), np.array([[pi]]),
                       np.array([[len(msgs)]], dtype=np.int32), inbox, memory, settings)
    return dict(zip(settings.feature_names(), obs[0, 0].astype(float), strict=True))


def test_feature_names_match_size() -> None:
    for h in (0, 1, 3):
        s = ObservationSettings(history=h)
        assert len(s.feature_names()) == s.size == len(set(s.feature_names()))


def test_inbox_summary_by_hand() -> None:
    # own x = 0.4, Pi = 0.7; neighbours (x, Pi, y): (0.2, 0.5, +1), (0.6, 0.9, -1)
    f = _encode_one(0.4, 0.7, [(0.2, 0.5, 1.0), (0.6, 0.9, -1.0)])
    expected = {
        "x": 0.4, "pi": 0.7, "m_norm": 2 / 10, "has_nb": 1.0,
        "nb_pi_mean-pi": 0.7 - 0.7, "nb_pi_max-pi": 0.9 - 0.7, "nb_pi_min-pi": 0.5 - 0.7,
        "nb_x_mean-x": 0.4 - 0.4, "nb_x_std": 0.2,
        "nb_x_pi_weighted-x": (0.5 * 0.2 + 0.9 * 0.6) / 1.4 - 0.4,
        "nb_best_x-x": 0.6 - 0.4, "nb_frac_y_pos": 0.5,
        "dx_1": 0.0, "dpi_1": 0.0, "history_fill": 0.0,
    }
    for k, v in expected.items():
        assert f[k] == pytest.approx(v, abs=1e-6), k


def test_empty_inbox_gives_zero_neighbour_features() -> None:
    f = _encode_one(0.3, 0.2, [])
    nb = [k for k in f if k.startswith("nb_") or k == "has_nb" or k == "m_norm"]
    assert nb and all(f[k] == 0.0 for k in nb)


def test_best_neighbour_ties_are_averaged_and_negative_pi_falls_back_to_mean() -> None:
    f = _encode_one(0.5, 0.0, [(0.1, -0.2, 1.0), (0.3, -0.2, 1.0), (0.9, -0.5, 1.0)])
    assert f["nb_best_x-x"] == pytest.approx(0.2 - 0.5, abs=1e-6)
    assert f["nb_x_pi_weighted-x"] == pytest.approx((0.1 + 0.3 + 0.9) / 3 - 0.5, abs=1e-6)


def test_history_deltas_follow_the_robots_own_loops() -> None:
    s = ObservationSettings(history=2)
    mem = ObservationHistory(1, 1, 2)
    _encode_one(0.10, 0.30, [], s, mem)
    f2 = _encode_one(0.25, 0.50, [], s, mem)
    assert (f2["dx_1"], f2["dpi_1"], f2["dx_2"], f2["history_fill"]) == pytest.approx(
        (0.15, 0.20, 0.0, 0.5), abs=1e-6)
    f3 = _encode_one(0.20, 0.45, [], s, mem)
    assert (f3["dx_1"], f3["dpi_1"], f3["dx_2"], f3["dpi_2"], f3["history_fill"]) == pytest.approx(
        (-0.05, -0.05, 0.10, 0.15, 1.0), abs=1e-6)


def test_only_firing_robots_are_encoded_and_remembered() -> None:
    s = ObservationSettings(history=1)
    mem = ObservationHistory(1, 2, 1)
    out = np.full((1, 2, s.size), 7.0, dtype=np.float32)
    encode_batch(np.array([[True, False]]), np.array([[0.2, 0.8]]), np.array([[0.1, 0.9]]),
                 np.zeros((1, 2), np.int32), np.zeros((1, 2, 1, 4)), mem, s, out=out)
    assert out[0, 0, 0] == pytest.approx(0.2) and np.all(out[0, 1] == 7.0)
    assert mem.count.tolist() == [[1, 0]]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_permutation_invariant_over_inbox_slots(seed: int) -> None:
    rng = np.random.default_rng(seed)
    s = ObservationSettings()
    B, N, C = 2, 5, 8
    x, pi = rng.uniform(size=(B, N)), rng.normal(0.5, 0.4, size=(B, N))
    counts = rng.integers(0, C + 1, size=(B, N)).astype(np.int32)
    inbox = rng.uniform(size=(B, N, C, 4))
    inbox[..., 2] = rng.choice([-1.0, 1.0], size=(B, N, C))
    inbox[0, 0, 1, 1] = inbox[0, 0, 0, 1]  # a tie for the best Pi
    shuffled = inbox.copy()
    for b in range(B):
        for n in range(N):
            m = counts[b, n]
            shuffled[b, n, :m] = inbox[b, n, rng.permutation(m)]
    fires = np.ones((B, N), bool)
    a = encode_batch(fires, x, pi, counts, inbox, ObservationHistory(B, N, 2), s)
    b = encode_batch(fires, x, pi, counts, shuffled, ObservationHistory(B, N, 2), s)
    # float sums in another order may differ in the last bits; float32 output
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)


def test_robots_out_of_range_do_not_change_an_observation() -> None:
    """Two engines with one seed; before the first loop, change the genomes of every robot
    farther than twice the communication range (plus a tick of motion) from robot 0 in one of
    them: robot 0 hears its neighbours' Pi, which depend on THEIR neighbours, so information
    legitimately travels two hops per loop, and no farther. Robot 0's observation must not
    change, though the swarm mean does; changing a robot in range must change it (so the
    check is not vacuous)."""
    world = WorldConfig(control="sync", n_robots=30, comm_range_m=0.5)
    s = ObservationSettings()

    def obs_of_robot0(edit: str) -> tuple[np.ndarray, float]:
        e = SwarmEngine(world, "scenario1", 0.5, 1)
        e.reset([11])
        d = np.hypot(*(e.positions[0] - e.positions[0, 0]).T)
        far, near = d > 2 * world.comm_range_m + 0.01, (d > 0) & (d < world.comm_range_m - 0.01)
        assert far.any() and near.any()
        if edit == "far":
            e.genomes[0, far] = 1.0 - e.genomes[0, far]
        elif edit == "near":
            e.genomes[0, np.flatnonzero(near)[0]] += 0.3
        e.begin_tick()
        v = LoopView.from_engine(e)
        obs = encode_batch(v.fires, v.genomes, v.pi, v.inbox_count, v.inbox_messages,
                           ObservationHistory(1, world.n_robots, s.history), s)
        return obs[0, 0], float(e.genomes.mean())

    base, xbar = obs_of_robot0("none")
    far, xbar_far = obs_of_robot0("far")
    near, _ = obs_of_robot0("near")
    assert not math.isclose(xbar, xbar_far)
    np.testing.assert_array_equal(base, far)
    assert not np.allclose(base, near)


def test_action_mappings() -> None:
    x = np.array([0.0, 0.5, 0.95])
    a = np.array([-1.0, 0.5, 3.0])  # out-of-range actions are clipped to [-1, 1]
    np.testing.assert_allclose(ActionSettings().to_genomes(x, a), [0.0, 0.55, 1.0])
    np.testing.assert_allclose(ActionSettings(mode="absolute").to_genomes(x, a), [0.0, 0.75, 1.0])
    with pytest.raises(ValueError, match="action mode"):
        ActionSettings(mode="relative")
    with pytest.raises(ValueError, match="history"):
        ObservationSettings(history=-1)
