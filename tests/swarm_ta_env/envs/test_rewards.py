"""Reward modes (swarm_ta_env.envs.rewards): the team reward is the mean local reward, the difference
reward equals a brute-force G - G_{-n}, and the envs pay them at the robots' loop ticks."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env import swarm_task_allocation_v0
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.envs import rewards as R
from swarm_ta_env.scenarios import make_scenario
from swarm_ta_env.sim.engine import SwarmEngine

SCEN = make_scenario("scenario2")


def _f(x, env):
    return SCEN.f(x)


def _g(x, env):
    return SCEN.g(x)


def brute_force(pos: np.ndarray, x: np.ndarray, radius: float, w: float) -> tuple[np.ndarray, np.ndarray]:
    """P_m and D_n of one swarm recomputed from scratch: every neighbour mean rebuilt by hand,
    and G_{-n} by deleting robot n and rebuilding every mean again."""

    def objective(p: np.ndarray, g: np.ndarray) -> np.ndarray:
        out = []
        for m in range(len(g)):
            near = [j for j in range(len(g)) if np.hypot(*(p[j] - p[m])) <= radius]
            xbar = sum(g[j] for j in near) / len(near)
            out.append((1 - w) * SCEN.f(np.array([g[m]]))[0] + w * SCEN.g(np.array([xbar]))[0])
        return np.array(out)

    P = objective(pos, x)
    D = np.array([P.sum() - objective(np.delete(pos, n, 0), np.delete(x, n)).sum() for n in range(len(x))])
    return P, D


# a hand-built swarm of 6 robots, radius 0.5 m: robots 0-1-2 form a chain (0 hears 1, 1 hears
# 0 and 2, 2 hears 1 and 3), 3 sits 0.4 m from 2, 4 and 5 are a pair far away, genomes spread
POS = np.array([[0.1, 0.1], [0.5, 0.1], [0.9, 0.1], [0.9, 0.5], [1.8, 1.8], [1.8, 1.45]])
GENOMES = np.array([0.3, 0.95, 0.6, 0.1, 1.0, 0.3])


@pytest.mark.parametrize("dense", [True, False])
@pytest.mark.parametrize("w", [0.0, 0.5, 1.0])
def test_difference_reward_equals_brute_force(dense: bool, w: float, monkeypatch) -> None:
    if not dense:
        monkeypatch.setattr(R, "DENSE_MAX_ROBOTS", 0)  # the k-d tree path
    P, D = R.team_terms(POS[None], GENOMES[None], 0.5, np.array([w]), _f, _g)
    P_bf, D_bf = brute_force(POS, GENOMES, 0.5, w)
    np.testing.assert_allclose(P[0], P_bf, rtol=0, atol=1e-12)
    np.testing.assert_allclose(D[0], D_bf, rtol=0, atol=1e-12)
    if w > 0:  # robot 1 hears two robots: its removal moves both their means, so D_1 != P_1
        assert abs(D[0, 1] - P[0, 1]) > 1e-3


def test_random_swarms_dense_and_sparse_agree(monkeypatch) -> None:
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 2, (3, 30, 2))
    x = rng.uniform(0, 1, (3, 30))
    w = np.array([0.2, 0.5, 0.8])
    P, D = R.team_terms(pos, x, 0.5, w, _f, _g)
    for b in range(3):
        P_bf, D_bf = brute_force(pos[b], x[b], 0.5, w[b])
        np.testing.assert_allclose(P[b], P_bf, atol=1e-12)
        np.testing.assert_allclose(D[b], D_bf, atol=1e-12)
    monkeypatch.setattr(R, "DENSE_MAX_ROBOTS", 0)
    P2, D2 = R.team_terms(pos, x, 0.5, w, _f, _g)
    np.testing.assert_allclose(P2, P, atol=1e-12)
    np.testing.assert_allclose(D2, D, atol=1e-12)


def test_team_reward_is_the_mean_of_pi_in_sync_mode() -> None:
    """In sync mode every robot measures at the same tick from the current state; with no
    noise its Pi is its local reward P, so T = mean(Pi) (summation order aside)."""
    e = SwarmEngine(WorldConfig(control="sync"), "scenario2", 0.5, n_envs=4)
    e.reset([0, 1, 2, 3])
    fires = e.begin_tick()
    assert fires.all()
    team = R.cooperative_rewards(e, "team", fires)
    mean_pi = np.broadcast_to(e.pi.mean(axis=1, keepdims=True), team.shape)
    np.testing.assert_allclose(team, mean_pi, atol=1e-12)
    assert np.all(team == team[:, :1])  # the same for every robot of an env
    np.testing.assert_array_equal(R.cooperative_rewards(e, "individual", fires), e.pi)


def test_pettingzoo_pays_the_mode_to_firing_robots_only() -> None:
    rng = np.random.default_rng(0)
    envs = {m: swarm_task_allocation_v0.parallel_env(n_robots=12, scenario="scenario2", reward=m,
                                                     action_mode="raw", dtype=np.float64)
            for m in R.REWARD_MODES}
    for env in envs.values():
        env.reset(seed=5)
    paid_any = False
    for _ in range(60):
        acts = {f"robot_{i}": np.array([rng.uniform(), 1.0, 0.0]) for i in range(12)}
        out = {m: env.step(acts) for m, env in envs.items()}
        e = envs["team"].engine
        fires = e.state.fires[0]
        w, f, g = R.engine_landscapes(e)
        P, D = R.team_terms(e.positions, e.genomes, 0.5, w, f, g)
        got = {m: np.array([out[m][1][f"robot_{i}"] for i in range(12)]) for m in R.REWARD_MODES}
        np.testing.assert_array_equal(got["individual"], np.where(fires, e.pi[0], 0.0))
        np.testing.assert_allclose(got["team"], np.where(fires, P[0].mean(), 0.0), atol=1e-12)
        np.testing.assert_allclose(got["difference"], np.where(fires, D[0], 0.0), atol=1e-12)
        paid_any |= bool(fires.any())
    assert paid_any
    # the three envs ran the same episode: the reward mode does not change the dynamics
    np.testing.assert_array_equal(envs["individual"].engine.genomes, envs["difference"].engine.genomes)


def test_bad_reward_mode_is_named() -> None:
    with pytest.raises(ValueError, match=r"reward must be one of .*got 'selfish'"):
        swarm_task_allocation_v0.parallel_env(reward="selfish")
