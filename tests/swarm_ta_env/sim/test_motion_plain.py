"""The motion step's two passes (:func:`swarm_ta_env.sim.kernels.motion_plain_range`, then
:func:`~swarm_ta_env.sim.kernels.motion_step` for the robots it lists) write what the one-pass
step writes, bit for bit, and list exactly the robots whose step is not plain, in index order.

The robots are hand-placed so that every branch of the state machine occurs: FORWARD robots
with the probe point inside and outside the arena, with the ``safe_until`` horizon holding and
run out, with the timer running and run out; TURN robots whose turn goes on or ends, with and
without another robot ahead."""

from __future__ import annotations

import numpy as np
from numba import njit

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.grid import build_grid
from swarm_ta_env.sim.kernels import NO_DRAW, motion_arrays, motion_plain_range, motion_step
from swarm_ta_env.sim.state import BatchArrays, env_of, params_of

MOTION_ROWS = (L.POS_X, L.POS_Y, L.HEADING, L.MOTION, L.MOTION_TIMER, L.TURN_DIR, L.AHEAD,
               L.HEAD_COS, L.HEAD_SIN, L.SAFE_UNTIL)


@njit(_nrt=False)
def _one_pass(arrays, tick, codes):
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    ra, ga = motion_arrays(s.robots, s.grid)
    for i in range(codes.shape[0]):
        codes[i] = motion_step(ra, params_of(st.params[0]), ga, i, tick)


@njit(_nrt=False)
def _two_passes(arrays, tick, codes, rest):
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    p = params_of(st.params[0])
    ra, ga = motion_arrays(s.robots, s.grid)
    for i in range(codes.shape[0]):
        codes[i] = NO_DRAW
    k = motion_plain_range(ra, p, tick, 0, codes.shape[0], rest)
    for a in range(k):
        codes[rest[a]] = motion_step(ra, p, ga, rest[a], tick)
    return k


def _hand_built(seed: int) -> tuple[SwarmEngine, int]:
    """A 4 m arena of 40 robots, a quarter of them pressed against the walls, a mix of states."""
    engine = SwarmEngine(WorldConfig(n_robots=40, arena_side_m=4.0), "scenario1", 0.5)
    engine.reset([seed])
    rng = np.random.default_rng(seed)
    r = engine.state.robots[0]
    n = 40
    x = rng.uniform(0.0, 4.0, n)
    x[:10] = rng.choice([0.0, 0.03, 3.97, 4.0], 10)  # the probe (0.1 m ahead) may leave the arena
    y = rng.uniform(0.0, 4.0, n)
    y[30:34] = x[30:34] + 0.05  # pairs close enough to see each other
    heading = rng.uniform(0.0, 2 * np.pi, n)
    r[L.POS_X], r[L.POS_Y], r[L.HEADING] = x, y, heading
    r[L.HEAD_COS], r[L.HEAD_SIN] = np.cos(heading), np.sin(heading)
    r[L.MOTION] = np.where(rng.random(n) < 0.4, L.TURN, L.FORWARD)
    dt = engine.world.dt_s
    r[L.MOTION_TIMER] = rng.choice([-dt, 0.0, 0.5 * dt, dt, 1.5 * dt, 3.0], n)
    r[L.TURN_DIR] = rng.choice([-1.0, 1.0], n)
    tick = 7
    r[L.SAFE_UNTIL] = rng.choice([-1.0, tick - 0.5, float(tick), tick + 0.5, 100.0], n)
    r[L.AHEAD] = rng.choice([0.0, 1.0], n)
    _regrid(engine.state.arrays())
    return engine, tick


@njit(_nrt=False)
def _regrid(arrays):
    st = BatchArrays(*arrays)
    s = env_of(st, 0)
    build_grid(s.robots, params_of(st.params[0]), s.grid)


def _plain(r: np.ndarray, tick: int, p: dict[str, float]) -> np.ndarray:
    """Which robots take a plain step, from the rules in numpy (not from the kernel)."""
    fwd = r[L.MOTION] == L.FORWARD
    qx = r[L.POS_X] + p["sense_r"] * r[L.HEAD_COS]
    qy = r[L.POS_Y] + p["sense_r"] * r[L.HEAD_SIN]
    inside = (qx >= 0) & (qx <= p["side"]) & (qy >= 0) & (qy <= p["side"])
    move = fwd & inside & (tick < r[L.SAFE_UNTIL]) & (r[L.MOTION_TIMER] > 0)
    rotate = ~fwd & (r[L.MOTION_TIMER] - p["dt"] > 0)
    return move | rotate


def test_two_passes_write_what_one_pass_writes_and_list_the_rest_in_order() -> None:
    listed_total = 0
    for seed in range(6):
        a, tick = _hand_built(seed)
        b, _ = _hand_built(seed)
        before = a.state.robots[0].copy()
        n = a.n_robots
        codes_a, codes_b = np.zeros(n, np.int8), np.zeros(n, np.int8)
        rest = np.full(n, -1, np.int32)
        _one_pass(a.state.arrays(), tick, codes_a)
        k = _two_passes(b.state.arrays(), tick, codes_b, rest)
        for row in MOTION_ROWS:
            assert np.array_equal(a.state.robots[0, row], b.state.robots[0, row]), row
        assert np.array_equal(codes_a, codes_b)
        w = a.world
        plain = _plain(before, tick, {"sense_r": w.sense_range_m, "side": w.arena_side_m,
                                      "dt": w.dt_s})
        assert list(rest[:k]) == list(np.flatnonzero(~plain))  # the others, in index order
        # every robot the plain pass took needs no draw, and it did change its timer
        assert np.all(codes_a[plain] == NO_DRAW)
        assert np.all(b.state.robots[0, L.MOTION_TIMER][plain] != before[L.MOTION_TIMER][plain])
        listed_total += k
    assert 0 < listed_total < 6 * 40  # both passes had work in these hand-built swarms
