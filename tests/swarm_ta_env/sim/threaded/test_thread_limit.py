"""swarm_ta_env/sim/threaded/limit.py: the one thread-count helper (numba's and torch's counts
set for a block, then restored)."""

from __future__ import annotations

import subprocess
import sys

import numba
import pytest

from swarm_ta_env.sim.threaded.limit import thread_limit

needs_two = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="numba has a single thread")


@needs_two
def test_numba_count_is_set_inside_and_restored_after_even_on_an_exception() -> None:
    before = numba.get_num_threads()
    with thread_limit(1, torch_threads=None) as used:
        assert numba.get_num_threads() == 1 and used["numba_threads"] == 1
    assert numba.get_num_threads() == before
    with pytest.raises(RuntimeError, match="boom"), thread_limit(1, torch_threads=None):
        raise RuntimeError("boom")
    assert numba.get_num_threads() == before


def test_a_count_beyond_numbas_pool_is_capped_and_none_leaves_it() -> None:
    top = numba.config.NUMBA_NUM_THREADS
    with thread_limit(top + 5, torch_threads=None) as used:
        assert used["numba_threads"] == numba.get_num_threads() == top
    now = numba.get_num_threads()
    with thread_limit(None) as used:
        assert used["numba_threads"] == now


@pytest.mark.parametrize("kwargs", [{"threads": 0}, {"threads": 1, "torch_threads": 0}])
def test_counts_below_one_are_rejected(kwargs: dict) -> None:
    with pytest.raises(ValueError, match="threads"), thread_limit(**kwargs):
        pass


def test_torch_follows_the_numba_count_by_default_or_its_own_and_is_restored() -> None:
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    other = 2 if before == 1 else 1
    with thread_limit(1) as used:  # "same": both libraries on one thread
        assert torch.get_num_threads() == 1 and used["torch_threads"] == 1
    with thread_limit(1, torch_threads=other) as used:
        assert torch.get_num_threads() == other == used["torch_threads"]
        assert numba.get_num_threads() == 1
    with thread_limit(1, torch_threads=None) as used:  # torch left alone
        assert torch.get_num_threads() == before == used["torch_threads"]
    assert torch.get_num_threads() == before


def test_a_numba_only_block_does_not_import_torch() -> None:
    code = ("import sys\nfrom swarm_ta_env.sim.threaded.limit import thread_limit\n"
            "with thread_limit(1, torch_threads=None) as used:\n    pass\n"
            "print('torch' in sys.modules, used['torch_threads'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["False", "None"]
