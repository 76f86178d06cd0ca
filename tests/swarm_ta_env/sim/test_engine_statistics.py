"""Statistical semantics of the engine (SPEC sections 1-2): loop rates, motion, neighbours, M.

Every tolerance is derived in a comment next to it (Poisson counts, between-environment spread,
or the size of a modelled effect). Environments of a batch are independent, so their spread
estimates the standard error of batch means.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_ta_env import SwarmEngine, WorldConfig
from swarm_ta_env.sim import layout as L

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def keep_genomes(engine: SwarmEngine) -> None:
    """End the tick with unchanged genomes and message fields."""
    engine.end_tick(engine.genomes.copy(), engine.msg_y.copy(), engine.msg_rho.copy())


def uniform_pair_in_range(r: float, a: float) -> float:
    """P(|U - V| <= r) for U, V uniform in an a x a square, r <= a (exact, with edge effects)."""
    return (math.pi * r**2 * a**2 - 8.0 / 3.0 * r**3 * a + 0.5 * r**4) / a**4


def test_uniform_pair_formula_against_monte_carlo() -> None:
    rng = np.random.default_rng(0)
    u, v = rng.uniform(0, 2, (2, 400_000, 2))
    hit = float(np.mean(np.hypot(*(u - v).T) <= 0.5))
    # binomial standard error sqrt(p(1-p)/n) = 5.7e-4; 5 sigma
    assert abs(hit - uniform_pair_in_range(0.5, 2.0)) < 5 * math.sqrt(0.157 * 0.843 / 400_000)


@pytest.mark.parametrize("dt", [0.01, 0.05])
def test_async_loop_rate_is_10_hz(dt: float) -> None:
    world = WorldConfig(dt_s=dt, duration_s=60.0)
    engine = SwarmEngine(world, "scenario1", n_envs=4)
    engine.reset([0, 1, 2, 3])
    while not engine.done:
        engine.begin_tick()
        keep_genomes(engine)
    rate = engine.episode_metrics()["loop_rate_hz"]
    # Loops of one robot are a renewal process with Exp(0.1 s) gaps, i.e. Poisson at 10 Hz:
    # 4 x 20 x 60 s gives a count of mean 48000 and sd 219, so the pooled rate has relative
    # sd 0.46%; 4 sd = 1.8%. (At-most-one-loop-per-tick only delays loops: the backlog is
    # O(1) loops per robot, < 0.2% of 600.) Clocks that dropped their remainder would give
    # 0.01 / (1 - e^-0.1) -> 9.51 Hz at dt = 0.01 and 7.87 Hz at dt = 0.05: both caught.
    assert abs(rate.mean() - 10.0) < 0.018 * 10.0
    # one environment: relative sd 1/sqrt(12000) = 0.9%; 4.5 sd
    assert np.all(np.abs(rate - 10.0) < 0.04 * 10.0)


def test_sync_fires_exactly_every_period() -> None:
    world = WorldConfig(control="sync", control_period_s=0.25, duration_s=10.0)
    engine = SwarmEngine(world, "scenario1", n_envs=2)
    engine.reset([5, 6])
    while not engine.done:
        tick = engine.tick
        fires = engine.begin_tick()
        assert np.all(fires) if tick % 25 == 0 else not np.any(fires), f"tick {tick}"
        keep_genomes(engine)
    assert np.all(engine.episode_metrics()["loop_rate_hz"] == 4.0)


def motion_run(world: WorldConfig, seeds: list[int]) -> dict[str, float]:
    """Run with fixed genomes; check containment and the TURN -> FORWARD rule every tick, and
    count turn starts by cause and the time spent moving forward."""
    engine = SwarmEngine(world, "scenario1", n_envs=len(seeds))
    engine.reset(seeds)
    side, sense = world.arena_side_m, world.sense_range_m
    half = math.radians(world.sense_half_angle_deg)
    out = dict(turns=0.0, edge_turns=0.0, robot_turns=0.0, timer_turns=0.0, moving_s=0.0,
               min_wall_m=side)
    while not engine.done:
        R = engine.state.robots
        before = engine.positions
        motion = R[:, L.MOTION].copy()
        engine.begin_tick()
        pos = engine.positions
        assert np.all((pos >= 0.0) & (pos <= side)), "a robot left the arena"
        out["min_wall_m"] = min(out["min_wall_m"], float(np.min(np.minimum(pos, side - pos))))
        started = (motion == L.FORWARD) & (R[:, L.MOTION] == L.TURN)
        resumed = (motion == L.TURN) & (R[:, L.MOTION] == L.FORWARD)
        out["moving_s"] += float(np.sum((motion == L.FORWARD) & ~started)) * world.dt_s
        for b, i in zip(*np.nonzero(started | resumed), strict=True):
            h = R[b, L.HEADING, i]
            probe = before[b, i] + sense * np.array([math.cos(h), math.sin(h)])
            edge = bool(np.any(probe < 0.0) or np.any(probe > side))
            rel = np.delete(before[b], i, axis=0) - before[b, i]
            d = np.hypot(rel[:, 0], rel[:, 1])
            cosang = (rel[:, 0] * math.cos(h) + rel[:, 1] * math.sin(h)) / np.maximum(d, 1e-300)
            robot = bool(np.any((d > 0) & (d <= sense) & (np.arccos(np.clip(cosang, -1, 1)) <= half)))
            if resumed[b, i]:  # SPEC: FORWARD again only if nothing is in front
                assert not edge and not robot, "resumed FORWARD facing an obstacle"
                continue
            out["turns"] += 1
            out["edge_turns"] += edge
            out["robot_turns"] += robot and not edge
            out["timer_turns"] += not edge and not robot
        keep_genomes(engine)
    return out


def test_motion_default_world() -> None:
    world = WorldConfig(duration_s=60.0)
    stats = motion_run(world, seeds=list(range(6)))
    robot_minutes = 6 * 20 * 1.0
    assert stats["min_wall_m"] < 0.01  # robots do reach the walls ...
    assert stats["edge_turns"] > 0 and stats["robot_turns"] > 0  # ... and turn at them and at robots
    # The 40 s timer alone allows at most 60 / 40 = 1.5 turns per robot-minute; walls reached
    # every ~10 s of straight travel (mean chord of the 2 m square: pi A / P = 1.57 m) make
    # it several times more (the prototype: ~8.5). Require more than 3x the timer bound.
    assert stats["turns"] / robot_minutes > 3 * 1.5
    # Timer ends are memoryless: while moving, FORWARD timers expire at 1 / 40 s^-1, so the
    # timer-caused turns are Poisson with mean moving_s / 40 (~190 here, sd ~14); 4 sd.
    expected = stats["moving_s"] / world.forward_mean_s
    assert abs(stats["timer_turns"] - expected) < 4 * math.sqrt(expected)


def test_motion_dense_world_turns_more() -> None:
    dense = motion_run(WorldConfig(duration_s=30.0, arena_side_m=0.6), seeds=[0, 1, 2])
    default = motion_run(WorldConfig(duration_s=30.0), seeds=[0, 1, 2])
    robot_minutes = 3 * 20 * 0.5
    # the 40 s timer alone: <= 0.5 turns per robot in 30 s; measured ~13 per robot-minute
    assert dense["turns"] / robot_minutes > 5 * 1.5
    # measured 400 vs 260 turns and 287 vs 111 robot-caused ones (Poisson sd <= 20 each):
    # the thresholds 1.2x and 2x sit > 4 sd below what the model gives
    assert dense["turns"] > 1.2 * default["turns"]
    assert dense["robot_turns"] > 2 * default["robot_turns"]
    assert dense["edge_turns"] > 0 and dense["min_wall_m"] < 0.01  # walls still reached


def test_neighbours_at_start_match_uniform_density() -> None:
    """In sync mode every robot fires on the first tick, when positions are still the uniform
    initial ones (moved < 1.3 mm): mean robots in range = 1 + (N - 1) p_uniform."""
    world = WorldConfig(control="sync", duration_s=0.1)
    engine = SwarmEngine(world, "scenario1", n_envs=400)
    engine.reset(list(range(400)))
    engine.begin_tick()
    per_env = engine.n_in_range.mean(axis=1)
    expected = 1 + 19 * uniform_pair_in_range(0.5, 2.0)  # 3.976
    # environments are independent: their spread gives the standard error (~0.03); 4 sd
    assert abs(per_env.mean() - expected) < 4 * per_env.std(ddof=1) / math.sqrt(400)


@pytest.mark.parametrize("model", ["inbox", "snapshot"])
def test_neighbours_and_messages_during_an_episode(model: str) -> None:
    world = WorldConfig(duration_s=30.0, message_model=model)
    B = 8
    engine = SwarmEngine(world, "scenario1", n_envs=B)
    engine.reset(list(range(100, 100 + B)))
    k_loop = [[] for _ in range(B)]
    m_loop = [[] for _ in range(B)]
    k_pos = [[] for _ in range(B)]
    while not engine.done:
        fires = engine.begin_tick()
        if engine.tick >= 200:  # after 2 s every robot has looped (P(not) = e^-20 each)
            assert np.all(engine.state.has_bcast)
            P = engine.positions
            dist = np.hypot(*(P[:, :, None, :] - P[:, None, :, :]).transpose(3, 0, 1, 2))
            for b in range(B):
                in_range = (dist[b] <= world.comm_range_m).sum(axis=1)
                k_pos[b].append(in_range.mean())
                k_loop[b].extend(engine.n_in_range[b][fires[b]])
                m_loop[b].extend(engine.inbox_count[b][fires[b]])
                assert np.array_equal(engine.n_in_range[b][fires[b]], in_range[fires[b]])
                if model == "snapshot":  # SPEC: M = robots in range (minus itself)
                    assert np.array_equal(engine.inbox_count[b][fires[b]], in_range[fires[b]] - 1)
        keep_genomes(engine)
    k_loop_env = np.array([np.mean(v) for v in k_loop])
    k_pos_env = np.array([np.mean(v) for v in k_pos])
    # Loops fire independently of where a robot is, so the loop-sampled mean equals the time
    # average over positions up to sampling noise: 4 standard errors of the paired difference.
    diff = k_loop_env - k_pos_env
    assert abs(diff.mean()) < 4 * diff.std(ddof=1) / math.sqrt(B) + 1e-12
    # The random walk is not exactly uniform (robots spend their turns, 2.25 s on average,
    # within 0.1 m of the walls, where fewer robots are in range): the prototype found ~6%
    # fewer neighbours than uniform points would have. Allow 0-12% fewer.
    uniform = 1 + 19 * uniform_pair_in_range(0.5, 2.0)
    assert 0.88 * uniform < k_loop_env.mean() < 1.0 * uniform
    ratio = np.sum([np.sum(m) for m in m_loop]) / np.sum([np.sum(np.array(k) - 1) for k in k_loop])
    if model == "inbox":
        # SPEC section 2: a neighbour's loop falls in my last loop interval with probability
        # 1/2 in continuous time; ticks add the same-tick firings (Bernoulli-tick estimate
        # 0.526 at dt = 0.01) and robots leaving the range remove a little: 0.47-0.55 (the
        # sampling sd of the ratio over ~7000 loops is ~0.005).
        assert 0.47 < ratio < 0.55
    else:
        assert ratio == 1.0


def test_inbox_capacity_drops_only_when_tiny() -> None:
    tiny = SwarmEngine(WorldConfig(duration_s=5.0, inbox_capacity=1), "scenario1", n_envs=2)
    default = SwarmEngine(WorldConfig(duration_s=5.0), "scenario1", n_envs=2)
    dense = SwarmEngine(WorldConfig(duration_s=5.0, arena_side_m=0.5), "scenario1", n_envs=2)
    for engine in (tiny, default, dense):
        engine.reset([1, 2])
        while not engine.done:
            engine.begin_tick()
            assert np.all(engine.inbox_count <= engine.world.resolved_inbox_capacity)
            keep_genomes(engine)
    assert np.all(tiny.episode_metrics()["messages_dropped"] > 0)
    assert np.all(default.episode_metrics()["messages_dropped"] == 0)
    assert np.all(dense.episode_metrics()["messages_dropped"] == 0)
