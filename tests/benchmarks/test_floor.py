"""The phase timer of one robot-tick (:mod:`benchmarks.throughput.floor`) times the engine's own
tick: run phase by phase, it ends in the state of the plain fused run, bit for bit (serial form
for a batch, threaded form for one large swarm); and renumbering robots in space order keeps
every robot's state, only under another number, with index order then following the cells."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from benchmarks.throughput import floor
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import INTRA_ENV_MIN_ROBOTS


def _phases(rows):
    return [r["phase"] for r in rows]


def test_serial_phases_end_in_the_plain_runs_state_and_add_up():
    rows = floor.phase_rows(20, 3, "biobjective_ee", ticks=30, warm_ticks=5, threads=1)
    assert _phases(rows) == [*floor.SERIAL_PHASES, "total"]  # raises if the states differ
    parts = [r["ns_per_robot_tick"] for r in rows[:-1]]
    assert all(v > 0 for v in parts)
    assert rows[-1]["ns_per_robot_tick"] == pytest.approx(sum(parts))
    assert sum(r["share"] for r in rows[:-1]) == pytest.approx(1.0)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba was started with one thread")
def test_threaded_phases_end_in_the_plain_runs_state():
    rows = floor.phase_rows(INTRA_ENV_MIN_ROBOTS, 1, "biobjective_ee", ticks=20, warm_ticks=5,
                            threads=2)  # the smallest swarm the engine splits over threads
    assert _phases(rows) == [*floor.THREADED_PHASES, "total"]
    assert rows[0]["name"].startswith("floor/threaded/")


def test_cycle_counter_runs_at_a_plausible_rate():
    assert 0.1 < floor.cycles_per_ns(0.02) < 10.0  # GHz


def test_relabel_keeps_every_robot_and_puts_index_order_in_cell_order():
    engine, policy = floor._engine(3000, 1, "biobjective_ee", seed=3)
    pol = policy.compiled()
    engine.run(pol, 30)
    s = engine.state
    before = {k: np.array(v, copy=True) for k, v in s._asdict().items()}
    ps_before = pol.ps.copy()
    perm = floor.relabel_in_space_order(engine, pol.ps)
    assert np.all(np.diff(before["cell_of"][0][perm]) >= 0)  # new numbers follow the cells
    new = np.empty_like(perm)
    new[perm] = np.arange(perm.size)
    for old_i in (0, 17, 2999):  # robot old_i is now robot new[old_i], with all its state
        j = new[old_i]
        assert np.array_equal(s.robots[0][:, j], before["robots"][0][:, old_i])
        assert np.array_equal(pol.ps[0][:, j], ps_before[0][:, old_i])
        m = s.inbox_n[0, j]
        assert m == before["inbox_n"][0, old_i]
        # the same messages, their senders renumbered: sender q's number maps back to the old one
        assert np.array_equal(perm[s.inbox_src[0, j, :m]], before["inbox_src"][0, old_i, :m])
        assert np.array_equal(s.inbox_msg[0, j, :m], before["inbox_msg"][0, old_i, :m])
    assert np.array_equal(np.sort(s.robots[0, L.GENOME]), np.sort(before["robots"][0, L.GENOME]))
