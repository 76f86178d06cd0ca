"""The atomic counter that threads hand out chunks of work with (:mod:`swarm_ta_env.sim.threaded.atomics`)."""

from __future__ import annotations

import numba
import numpy as np
import pytest
from numba import njit, prange

from swarm_ta_env.sim.threaded.atomics import fetch_add


@njit
def _add(arr, i, v):
    return fetch_add(arr, i, v)


@njit(parallel=True)
def _hand_out(counter, taken, n_workers):
    """Every worker claims indices from counter[0] until none is left and marks each one."""
    n = taken.shape[0]
    for _t in prange(n_workers):
        while True:
            k = fetch_add(counter, 0, 1)
            if k >= n:
                break
            taken[k] += 1


def test_fetch_add_returns_the_old_value_and_adds():
    a = np.array([5, 7, -3], dtype=np.int64)
    assert _add(a, 1, 4) == 7
    assert _add(a, 1, -10) == 11
    assert _add(a, 2, 0) == -3
    assert a.tolist() == [5, 1, -3]  # only element 1 changed


def test_fetch_add_rejects_anything_but_an_int64_vector():
    with pytest.raises(numba.core.errors.TypingError):
        _add(np.zeros(3), 0, 1)
    with pytest.raises(numba.core.errors.TypingError):
        _add(np.zeros((2, 2), dtype=np.int64), 0, 1)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has a single thread")
def test_two_threads_claim_every_index_exactly_once():
    # 2 million claims from two threads in a tight loop: a plain read-then-write increment
    # would hand some index to both threads (or skip none but lose counts) many times over
    n = 2_000_000
    counter = np.zeros(1, dtype=np.int64)
    taken = np.zeros(n, dtype=np.int64)
    _hand_out(counter, taken, 2)
    assert taken.min() == 1 and taken.max() == 1
    assert counter[0] == n + 2  # each worker's last claim overshoots once
