"""Per-environment clocks (SwarmEngine.reset(seeds, envs=...), ticks, dones): an environment
reset alone mid-batch runs exactly the episode of its seed run alone, and the others keep
running undisturbed."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env import GaussianMixture, Scenario, SwarmEngine, WorldConfig
from swarm_ta_env.sim.ticks import Actions

pytestmark = pytest.mark.usefixtures("one_numba_thread")
WORLD = WorldConfig(duration_s=0.6, n_robots=10)  # 60 ticks
USER = Scenario("user", f=GaussianMixture.of((0.3, 0.2, 1.0)), g=lambda xb: 1.0 - (xb - 0.5) ** 2)


def toy_actions(e: SwarmEngine) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A policy that depends only on each environment's own state."""
    x = (e.genomes + 0.37 * e.pi + 0.01 * e.inbox_count) % 1.0
    return x, np.where(e.pi > 0.5, 1.0, -1.0), e.pi - 0.5


def run_alone(scenario: Scenario | str, seed: int) -> SwarmEngine:
    e = SwarmEngine(WORLD, scenario, 0.4, 1, record_series=True)
    e.reset([seed])
    while not e.done:
        e.begin_tick()
        e.end_tick(*toy_actions(e))
    return e


def same_env(batch: SwarmEngine, b: int, alone: SwarmEngine) -> None:
    for name in ("robots", "inbox_n", "metrics", "series", "rng", "ticks"):
        assert np.array_equal(getattr(batch.state, name)[b], getattr(alone.state, name)[0]), name
    held = np.arange(batch.inbox_messages.shape[2]) < batch.inbox_count[b][:, None]  # slots >= M are stale
    assert np.array_equal(batch.inbox_messages[b][held], alone.inbox_messages[0][held])
    assert np.array_equal(batch.inbox_senders[b][held], alone.inbox_senders[0][held])
    got, want = batch.episode_metrics(), alone.episode_metrics()
    for k in want:
        assert got[k][b] == want[k][0], k


@pytest.mark.parametrize("scenario", ["scenario2_noisy", USER], ids=["compiled", "callables"])
def test_env_reset_mid_batch_runs_its_seed_alone(scenario: Scenario | str) -> None:
    e = SwarmEngine(WORLD, scenario, 0.4, 3, record_series=True)
    e.reset([0, 1, 2])
    for _ in range(25):
        e.begin_tick()
        e.end_tick(*toy_actions(e))
    e.reset([9], envs=[1])
    assert e.ticks.tolist() == [25, 0, 25] and not e.dones.any()
    while not e.done:
        fires = e.begin_tick()
        assert not fires[~(e.ticks < WORLD.n_ticks)].any()  # ended episodes sit out
        e.end_tick(*toy_actions(e))
        if e.ticks[0] == WORLD.n_ticks:
            assert e.dones.tolist() == [True, e.ticks[1] == WORLD.n_ticks, True]
    assert e.ticks.tolist() == [WORLD.n_ticks] * 3
    for b, seed in ((0, 0), (1, 9), (2, 2)):
        same_env(e, b, run_alone(scenario, seed))


def test_run_with_a_compiled_policy_after_a_partial_reset() -> None:
    hold = Actions(*(np.full((2, 10), v) for v in (0.3, 1.0, 0.0)))
    e = SwarmEngine(WORLD, "scenario1", 0.4, 2)
    e.reset([4, 5])
    e.run(hold, until=30)
    e.reset([6], envs=[0])
    e.run(hold)  # env 0 runs 60 ticks from its reset, env 1 its last 30
    assert e.done and e.ticks.tolist() == [60, 60]
    for b, seed in ((0, 6), (1, 5)):
        alone = SwarmEngine(WORLD, "scenario1", 0.4, 1)
        alone.reset([seed])
        alone.run(Actions(*(a[:1] for a in hold)))
        assert np.array_equal(e.state.robots[b], alone.state.robots[0])
        assert np.array_equal(e.state.metrics[b], alone.state.metrics[0])


def test_partial_reset_checks_its_arguments() -> None:
    e = SwarmEngine(WORLD, "scenario1", 0.4, 2)
    with pytest.raises(RuntimeError, match="partial reset needs a reset engine"):
        e.reset([1], envs=[0])
    e.reset([0, 1])
    with pytest.raises(ValueError, match="envs must be distinct indices in \\[0, 1\\]"):
        e.reset([1], envs=[2])
    with pytest.raises(ValueError, match="needs 2 seeds"):
        e.reset([1], envs=[0, 1])


@pytest.mark.parametrize("scenario", ["scenario2_noisy", USER])
def test_partial_reset_inside_a_tick_begins_the_restarted_episode_there(scenario) -> None:
    # TorchRL resets a done env while the others wait for their actions (inside a tick): the
    # restarted env begins its tick 0 there, and still runs exactly its seed's lone episode
    e = SwarmEngine(WORLD, scenario, 0.4, 2, record_series=True)
    e.reset([0, 1])
    for _ in range(17):
        e.begin_tick()
        e.end_tick(*toy_actions(e))
    e.begin_tick()
    e.reset([3], envs=[1])
    assert e.in_tick and e.ticks.tolist() == [17, 0]
    while not e.dones[1]:
        e.end_tick(*toy_actions(e))
        if not e.dones[1]:
            e.begin_tick()
    alone, other = run_alone(scenario, 3), run_alone(scenario, 0)
    assert np.array_equal(e.genomes[1], alone.genomes[0])
    assert np.array_equal(e.state.series[1], alone.state.series[0])
    assert e.episode_metrics()["peak_total"][1] == alone.episode_metrics()["peak_total"][0]
    assert np.array_equal(e.state.series[0], other.state.series[0])  # env 0 ended undisturbed
