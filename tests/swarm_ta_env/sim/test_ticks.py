"""The one tick sequence (swarm_ta_env/sim/ticks.py): SwarmEngine.run with a compiled policy runs
exactly the ticks that begin_tick / end_tick run with the same actions."""

from __future__ import annotations

import numpy as np
import pytest

from swarm_ta_env import SwarmEngine, WorldConfig
from swarm_ta_env.sim.ticks import Actions

pytestmark = pytest.mark.usefixtures("one_numba_thread")
WORLD = WorldConfig(duration_s=1.0, n_robots=12)


@pytest.mark.parametrize("n_envs", [1, 3])
def test_run_with_held_actions_equals_the_tick_by_tick_loop(n_envs: int) -> None:
    rng = np.random.default_rng(0)
    x, y, rho = (rng.uniform(0, 1, (n_envs, 12)), rng.uniform(-1, 1, (n_envs, 12)),
                 rng.normal(0, 1, (n_envs, 12)))
    a, b = (SwarmEngine(WORLD, "scenario2", 0.3, n_envs, record_series=True) for _ in range(2))
    a.reset(list(range(n_envs)))
    b.reset(list(range(n_envs)))
    a.run(Actions(x, y, rho), until=40)
    while b.tick < 40:
        b.begin_tick()
        b.end_tick(x, y, rho)
    assert a.tick == b.tick == 40
    for name in ("robots", "inbox_n", "inbox_msg", "metrics", "series", "rng"):
        assert np.array_equal(getattr(a.state, name), getattr(b.state, name)), name
    a.run(Actions(x, y, rho))  # then to the end
    assert a.done and a.tick == WORLD.n_ticks


def test_run_refuses_a_begun_tick_and_a_past_stop() -> None:
    e = SwarmEngine(WORLD, "scenario1", 0.5, 1)
    e.reset(0)
    act = Actions(*(np.zeros((1, 12)) for _ in range(3)))
    e.run(act, until=5)
    with pytest.raises(RuntimeError, match="cannot run from tick 5 to 4"):
        e.run(act, until=4)
    e.begin_tick()
    with pytest.raises(RuntimeError, match="in a tick"):
        e.run(act)
