"""The batched engine against the slow per-robot reference, bit for bit, and determinism.

STYLE.md (JaxMARL note): the fast implementation is checked against a slow, obviously-correct
one (:mod:`tests.reference_sim`), with exact equality of every state field at every tick,
under a deterministic policy that uses every message field.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import pytest

from swarm_ta_env import GaussianMixture, Scenario, SwarmEngine, WorldConfig
from swarm_ta_env.sim import layout as L
from tests.reference_sim import ReferenceSwarm

SEEDS = [3, 17, 2024]


pytestmark = pytest.mark.usefixtures("one_numba_thread")


def toy_policy(x: float, pi: float, y: float, rho: float,
               messages: list[tuple[float, float, float, float]]) -> tuple[float, float, float]:
    """Deterministic, message-driven: pulls x towards the inbox mean, sets y and rho from Pi.
    Uses every message field, so any difference in inbox content or order shows up."""
    if not messages:
        return abs(math.sin(7.0 * x + y)), -y, 0.5 * rho + pi
    m = len(messages)
    mx = sum(msg[0] for msg in messages) / m
    mpi = sum(msg[1] for msg in messages) / m
    my = sum(msg[2] for msg in messages) / m
    mrho = sum(msg[3] for msg in messages) / m
    # order-sensitive term: the first and last arrivals weigh differently
    order = messages[0][0] - messages[-1][0]
    new_x = min(max(0.5 * x + 0.5 * mx + 0.1 * math.sin(13.0 * pi + rho) + 0.01 * my + 0.01 * order,
                    0.0), 1.0)
    return new_x, pi - mpi, pi - mpi + 0.1 * math.tanh(mrho)


def engine_inbox(engine: SwarmEngine, b: int, i: int) -> list[tuple[float, float, float, float]]:
    """Messages in robot i's inbox of environment b, in slot order."""
    m = int(engine.inbox_count[b, i])
    return [tuple(float(v) for v in engine.inbox_messages[b, i, s]) for s in range(m)]


def engine_actions(engine: SwarmEngine) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """toy_policy applied to every firing robot of every environment."""
    new_x = engine.genomes.copy()
    new_y = engine.msg_y.copy()
    new_rho = engine.msg_rho.copy()
    for b, i in zip(*np.nonzero(engine.state.fires), strict=True):
        new_x[b, i], new_y[b, i], new_rho[b, i] = toy_policy(
            float(engine.genomes[b, i]), float(engine.pi[b, i]), float(engine.msg_y[b, i]),
            float(engine.msg_rho[b, i]), engine_inbox(engine, b, i))
    return new_x, new_y, new_rho


def ref_actions(ref: ReferenceSwarm) -> tuple[list[float], list[float], list[float]]:
    """toy_policy applied to every firing robot of the reference."""
    out = [[r.genome for r in ref.robots], [r.msg_y for r in ref.robots], [r.msg_rho for r in ref.robots]]
    for i, r in enumerate(ref.robots):
        if ref.fires[i]:
            out[0][i], out[1][i], out[2][i] = toy_policy(r.genome, r.pi, r.msg_y, r.msg_rho,
                                                         list(r.inbox.values()))
    return out[0], out[1], out[2]


STATE_FIELDS = {  # engine field -> reference attribute
    L.POS_X: "x", L.POS_Y: "y", L.HEADING: "heading", L.MOTION_TIMER: "timer",
    L.TURN_DIR: "turn_dir", L.GENOME: "genome", L.MSG_Y: "msg_y", L.MSG_RHO: "msg_rho",
    L.F_CACHE: "f_value",
}
LOOP_FIELDS = {L.PI: "pi", L.XBAR_LOCAL: "xbar_local", L.N_IN_RANGE: "n_in_range",
               L.NOISE_F: "noise_f", L.NOISE_G: "noise_g"}


def assert_same_state(engine: SwarmEngine, b: int, ref: ReferenceSwarm, where: str) -> None:
    """Exact equality of every robot field, the fire mask and all inboxes."""
    R = engine.state.robots[b]
    fields = dict(STATE_FIELDS)
    if engine.world.control == "async":
        fields[L.CLOCK] = "clock"
    for idx, name in fields.items():
        want = np.array([getattr(r, name) for r in ref.robots], dtype=np.float64)
        assert np.array_equal(R[idx], want), f"{where}: field {name} differs"
    motion = np.array([L.FORWARD if r.forward else L.TURN for r in ref.robots])
    assert np.array_equal(R[L.MOTION], motion), f"{where}: motion state differs"
    assert np.array_equal(engine.state.fires[b], np.array(ref.fires)), f"{where}: fires differ"
    fired = np.array(ref.fires)
    for idx, name in LOOP_FIELDS.items():  # the values set by the loops of this tick
        want = np.array([getattr(r, name) for r in ref.robots], dtype=np.float64)
        assert np.array_equal(R[idx][fired], want[fired]), f"{where}: loop field {name} differs"
    for i, r in enumerate(ref.robots):
        m = int(engine.inbox_count[b, i])
        assert list(engine.inbox_senders[b, i, :m]) == list(r.inbox), f"{where}: inbox senders of {i}"
        assert engine_inbox(engine, b, i) == list(r.inbox.values()), f"{where}: inbox of {i}"


def run_agreement(world: WorldConfig, scenario: str | Scenario, w: float = 0.5,
                  seeds: list[int] = SEEDS,
                  **engine_options: Any) -> tuple[SwarmEngine, list[ReferenceSwarm]]:
    """Step a batched engine and one reference per seed side by side, comparing every tick
    (``engine_options``: more SwarmEngine arguments)."""
    engine = SwarmEngine(world, scenario, w, n_envs=len(seeds), record_series=True, **engine_options)
    refs = [ReferenceSwarm(world, scenario, w) for _ in seeds]
    engine.reset(seeds)
    for ref, s in zip(refs, seeds, strict=True):
        ref.reset(s)
    for b, ref in enumerate(refs):
        assert_same_state(engine, b, ref, "reset")
    while not engine.done:
        engine.begin_tick()
        for ref in refs:
            ref.begin_tick()
        where = f"tick {engine.tick}"
        for b, ref in enumerate(refs):
            assert_same_state(engine, b, ref, where + " (after begin_tick)")
        engine.end_tick(*engine_actions(engine))
        for ref in refs:
            ref.end_tick(*ref_actions(ref))
        for b, ref in enumerate(refs):
            assert_same_state(engine, b, ref, where + " (after end_tick)")
            k = engine.tick
            series = engine.state.series[b]
            assert series[L.S_F, k] == ref.series_f[k], f"{where}: F differs"
            assert series[L.S_L, k] == ref.series_l[k], f"{where}: L differs"
            assert series[L.S_G, k] == ref.series_g[k], f"{where}: G differs"
            assert series[L.S_XBAR, k] == ref.series_xbar[k], f"{where}: xbar differs"
    assert all(ref.done for ref in refs)
    metrics = engine.episode_metrics()
    for b, ref in enumerate(refs):
        for name, value in ref.episode_metrics().items():
            assert metrics[name][b] == value, f"env {b}: metric {name} differs"
    return engine, refs


def _user_scenario(noise_std: float = 0.0) -> Scenario:
    return Scenario("user", f=lambda x: 1.0 - (x - 0.3) ** 2,
                    g=lambda xb: np.exp(-(((xb - 0.7) / 0.3) ** 2)), noise_std=noise_std)


DENSE = WorldConfig(arena_side_m=0.6, duration_s=3.0)  # 20 robots in 0.36 m^2
AGREEMENT_CASES = {
    "default": (WorldConfig(duration_s=3.0), "scenario1"),
    "dense": (DENSE, "scenario2"),
    "dense_small_inbox": (DENSE.replace(inbox_capacity=3), "scenario1"),
    "snapshot": (WorldConfig(duration_s=3.0, message_model="snapshot"), "scenario1"),
    "dense_snapshot_small_inbox": (DENSE.replace(message_model="snapshot", inbox_capacity=4), "scenario3_2"),
    "sync": (WorldConfig(duration_s=3.0, control="sync", control_period_s=0.05), "scenario3_1"),
    "noisy": (WorldConfig(duration_s=3.0), "scenario2_noisy"),
    "user_callable": (WorldConfig(duration_s=3.0), _user_scenario()),
    "user_callable_noisy_dense": (DENSE, _user_scenario(0.1)),
    "mixture_user": (WorldConfig(duration_s=3.0), Scenario(
        "mix", GaussianMixture.of((0.1, 0.1, 1.0), (0.9, 0.3, 0.5)), GaussianMixture.of((0.4, 0.5, 2.0)))),
    "sparse_coarse_dt": (WorldConfig(n_robots=40, comm_range_m=0.1, dt_s=0.05, duration_s=6.0), "scenario1"),
    "one_robot": (WorldConfig(n_robots=1, duration_s=3.0), "scenario1_noisy"),
}


@pytest.mark.parametrize("case", list(AGREEMENT_CASES))
def test_engine_matches_reference_exactly(case: str) -> None:
    world, scenario = AGREEMENT_CASES[case]
    run_agreement(world, scenario, w=0.5)


def test_agreement_cases_exercise_the_rare_paths() -> None:
    """The dense cases must really contain obstacle turns between robots, re-turns, inbox
    overwrites and dropped messages, or their agreement would prove little."""
    small = ReferenceSwarm(DENSE.replace(inbox_capacity=3), "scenario1", 0.5)
    small.reset(SEEDS[0])
    while not small.done:
        small.begin_tick()
        small.end_tick(*ref_actions(small))
    assert small.episode_metrics()["messages_dropped"] > 0
    ref = ReferenceSwarm(DENSE, "scenario1", 0.5)
    ref.reset(SEEDS[0])
    robot_turns = returns = overwrites = 0
    side, sense = ref.world.arena_side_m, ref.world.sense_range_m
    while not ref.done:
        before = [(r.forward, r.timer) for r in ref.robots]
        arrivals = [dict(r.inbox) for r in ref.robots]
        ref.begin_tick()
        for i, r in enumerate(ref.robots):
            was_forward, timer = before[i]
            if was_forward and not r.forward and r.ahead:
                px = r.x + sense * math.cos(r.heading)
                py = r.y + sense * math.sin(r.heading)
                robot_turns += 0.0 <= px <= side and 0.0 <= py <= side  # not the edge: a robot
            if not was_forward and not r.forward and timer - ref.world.dt_s <= 0.0:
                returns += 1
            overwrites += sum(1 for s, msg in arrivals[i].items() if r.inbox.get(s) != msg)
        ref.end_tick(*ref_actions(ref))
    assert robot_turns > 0 and returns > 0 and overwrites > 0


def _run(engine: SwarmEngine, seeds: list[int], ticks: int) -> list[np.ndarray]:
    """Run ``ticks`` ticks of toy_policy; return snapshots of the whole robot state."""
    engine.reset(seeds)
    shots = [engine.state.robots.copy()]
    for _ in range(ticks):
        engine.begin_tick()
        engine.end_tick(*engine_actions(engine))
        shots.append(engine.state.robots.copy())
    return shots


DET_WORLD = WorldConfig(duration_s=2.0)


@pytest.mark.parametrize("batch", [2, 5])
def test_batch_member_equals_lone_engine(batch: int) -> None:
    seeds = [11 + 7 * k for k in range(batch)]
    shots = _run(SwarmEngine(DET_WORLD, "scenario2_noisy", n_envs=batch), seeds, 150)
    for b in (0, batch - 1):
        lone = _run(SwarmEngine(DET_WORLD, "scenario2_noisy", n_envs=1), [seeds[b]], 150)
        for k, (a, s) in enumerate(zip(shots, lone, strict=True)):
            assert np.array_equal(a[b], s[0]), f"env {b} differs from a lone engine at tick {k}"


def test_thread_count_does_not_change_results() -> None:
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba was started with a single thread")
    seeds = [1, 2, 3, 4]
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _run(SwarmEngine(DET_WORLD, "scenario1_noisy", n_envs=4), seeds, 150)
        numba.set_num_threads(2)
        two = _run(SwarmEngine(DET_WORLD, "scenario1_noisy", n_envs=4), seeds, 150)
    finally:
        numba.set_num_threads(old)
    assert all(np.array_equal(a, b) for a, b in zip(one, two, strict=True))


def test_same_seed_identical_different_seeds_differ() -> None:
    engine = SwarmEngine(DET_WORLD, "scenario1_noisy", n_envs=2, record_series=True)
    first = _run(engine, [42, 43], 100)
    f_first = engine.state.series.copy()
    again = _run(engine, [42, 43], 100)  # the same engine object, reset again
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert np.array_equal(f_first, engine.state.series)
    other = SwarmEngine(DET_WORLD, "scenario1_noisy", n_envs=2)
    fresh = _run(other, [42, 43], 100)
    assert all(np.array_equal(a, b) for a, b in zip(first, fresh, strict=True))
    final = first[-1]
    for idx in (L.POS_X, L.POS_Y, L.HEADING, L.GENOME, L.CLOCK):
        assert not np.any(final[0, idx] == final[1, idx]), f"seeds 42 and 43 share field {idx}"
