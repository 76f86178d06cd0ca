"""The global state's heading columns: the engine's cached cos / sin for FORWARD robots must be
the very bits of cos / sin of the heading (the state encoder reads them instead of computing
them), and the state must equal its definition, cos / sin computed for every robot, bit for
bit, with robots turning, after partial resets and in both dtypes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numba import njit

from agents.registry import make_policy
from swarm_ta_env.config import WorldConfig
from swarm_ta_env.envs.encoding import N_STATE, encode_state, state_size
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine


@njit(cache=False)
def _definition(R, fires, side, out):
    """The state by its definition (module docstring of encoding), one robot at a time."""
    for b in range(R.shape[0]):
        for i in range(R.shape[2]):
            row = out[b, N_STATE * i:N_STATE * (i + 1)]
            row[0] = R[b, L.GENOME, i]
            row[1] = R[b, L.PI, i]
            row[2] = R[b, L.MSG_Y, i]
            row[3] = R[b, L.MSG_RHO, i]
            row[4] = 1.0 if fires[b, i] else 0.0
            row[5] = R[b, L.POS_X, i] / side
            row[6] = R[b, L.POS_Y, i] / side
            row[7] = math.cos(R[b, L.HEADING, i])
            row[8] = math.sin(R[b, L.HEADING, i])


def _ran(n_envs: int, ticks: int) -> SwarmEngine:
    # short forward runs (mean 2 s) so that many robots are turning at any tick
    world = WorldConfig(n_robots=30, forward_mean_s=2.0, duration_s=60.0)
    engine = SwarmEngine(world, "scenario1", 0.5, n_envs)
    seeds = list(range(4, 4 + n_envs))
    engine.reset(seeds)
    policy = make_policy("biobjective_ee")
    policy.reset(n_envs, world.n_robots, seeds)
    engine.run(policy.compiled(), ticks)
    return engine


@pytest.mark.parametrize("n_envs", [1, 3])  # the serial kernel and the batch kernel
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_state_equals_its_definition_with_robots_turning(n_envs: int, dtype) -> None:
    engine = _ran(n_envs, 700)
    R = engine.state.robots
    turning = R[:, L.MOTION] == L.TURN
    assert turning.any() and (~turning).any()  # both branches are exercised
    if n_envs > 1:
        engine.reset([99], envs=np.array([1]))  # a partial reset: fresh headings in env 1
        engine.run(make_policy("static").compiled(), engine.ticks.max() + 3)
    fires = np.zeros((n_envs, engine.n_robots), dtype=np.bool_)
    fires[:, ::3] = True
    side = engine.world.arena_side_m
    got = encode_state(engine, fires, side, np.zeros((n_envs, state_size(engine.n_robots)), dtype))
    want64 = np.zeros((n_envs, state_size(engine.n_robots)))
    _definition(R, fires, side, want64)
    want = want64.astype(dtype)
    assert np.array_equal(got.view(np.uint8), want.view(np.uint8))


def test_forward_robots_cache_the_bits_of_their_heading() -> None:
    engine = _ran(2, 900)
    R = engine.state.robots
    fwd = R[:, L.MOTION] == L.FORWARD
    heading = R[:, L.HEADING][fwd]
    cos = np.array([math.cos(h) for h in heading])
    sin = np.array([math.sin(h) for h in heading])
    assert np.array_equal(R[:, L.HEAD_COS][fwd].view(np.uint64), cos.view(np.uint64))
    assert np.array_equal(R[:, L.HEAD_SIN][fwd].view(np.uint64), sin.view(np.uint64))
    # and turning robots' cache is stale: the encoder must not read it for them
    turning = ~fwd
    assert turning.any()
    stale = R[:, L.HEAD_COS][turning] != np.cos(R[:, L.HEADING][turning])
    assert stale.any()
