"""The named state records (swarm_ta_env/sim/state.py): the names the kernels read are the arrays
Python holds, in the same order, with the same values."""

from __future__ import annotations

import numpy as np

from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import EngineState
from swarm_ta_env.sim.state import N_PARAMS, BatchArrays, Params, params_of, params_row, robots_of


def test_engine_state_lists_the_kernels_arrays_in_their_order() -> None:
    from swarm_ta_env import WorldConfig

    assert issubclass(EngineState, BatchArrays) and EngineState._fields == BatchArrays._fields
    world = WorldConfig(n_robots=3)
    st = EngineState.allocate(2, world, 4, 5, True, True, np.zeros(N_PARAMS), np.zeros((1, 3)),
                              np.zeros((1, 3)))
    arrays = st.arrays()
    assert len(arrays) == len(BatchArrays._fields)
    for name, a in zip(BatchArrays._fields, arrays, strict=True):
        assert a is getattr(st, name) and a.shape[0] == 2  # every array has the batch axis first


def test_params_row_round_trips_through_the_compiled_reader() -> None:
    # distinct values per field, so a swapped pair of fields would show
    p = Params(side=2.5, speed=0.13, omega=4.87, sense_r=0.11, sense_cos=0.5, fwd_mean=2.1,
               turn_max=0.7, comm_r=0.5, dt=0.01, loop_mean=0.1, sync=True, period_ticks=10,
               message_model=1.0, noise=0.1, w=0.3, cell_w=0.51, ncx=4, init_lo=0.25, init_hi=0.75)
    row = params_row(p)
    assert row.shape == (N_PARAMS,)
    back = params_of(row)
    assert back == p
    assert isinstance(back.ncx, int) and isinstance(back.sync, bool)


def test_robot_names_are_views_of_the_layout_rows() -> None:
    block = np.arange(L.N_FIELDS * 3, dtype=np.float64).reshape(L.N_FIELDS, 3)
    r = robots_of.py_func(block)  # compiled without numba's runtime it cannot box views
    assert np.array_equal(r.genome, block[L.GENOME]) and np.array_equal(r.safe_until, block[L.SAFE_UNTIL])
    r.pos_y[1] = -7.0  # a write through a name lands in the block
    assert block[L.POS_Y, 1] == -7.0
    assert [np.array_equal(getattr(r, name), block[i]) for i, name in enumerate(r._fields)] == [True] * 20


def test_zeros_aligned_starts_a_cache_line_and_is_a_plain_zero_array() -> None:
    from swarm_ta_env.sim.state import CACHE_LINE, zeros_aligned

    for shape, dtype in (((3, 5, 28, 4), np.float64), ((7,), np.int32), (9, np.bool_),
                         ((2, 0, 4), np.float64), ((3, 1), np.uint64)):
        a = zeros_aligned(shape, dtype)
        want = np.zeros(shape, dtype)
        assert a.shape == want.shape and a.dtype == want.dtype and not a.any()
        assert a.size == 0 or a.ctypes.data % CACHE_LINE == 0  # an empty array holds no line
        assert a.flags.c_contiguous and a.flags.writeable
    # the arrays of two calls never overlap (each has its own buffer)
    a, b = zeros_aligned((4, 4)), zeros_aligned((4, 4))
    a[:] = 1.0
    assert not b.any()


def test_every_inbox_row_starts_a_cache_line_so_no_slot_straddles_two() -> None:
    # a slot is 4 float64 (32 bytes); with an even capacity every robot's row starts a line
    from swarm_ta_env import WorldConfig
    from swarm_ta_env.sim.state import CACHE_LINE

    world = WorldConfig(n_robots=5, inbox_capacity=6)
    st = EngineState.allocate(3, world, 4, 5, True, False, np.zeros(N_PARAMS), np.zeros((1, 3)),
                              np.zeros((1, 3)))
    for a in st.arrays()[:-3]:  # params and the landscape tables are copies of their inputs
        assert a.size == 0 or a.ctypes.data % CACHE_LINE == 0
    m = st.inbox_msg
    assert m.shape[2] == 6
    for b in range(3):
        for i in range(5):
            assert m[b, i].ctypes.data % CACHE_LINE == 0
