"""The one thread-count helper: run a block with numba's (and torch's) thread counts set, then
restore them.

numba's and torch's OpenMP pools spin-wait for work; on 2 cores a loop that calls both (a
network per tick, a parallel kernel per tick) runs up to 10x slower with 2 + 2 threads, so
trainers run on one thread of each, and benchmarks pin the counts they report. torch is
imported only when a torch count is asked for (or it is already imported), so a numba-only
block never pays torch's import.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Literal

from swarm_ta_env.config import check_range

SAME = "same"  # torch_threads: the same count as numba's


@contextmanager
def thread_limit(threads: int | None = 1, *,
                 torch_threads: int | Literal["same"] | None = SAME) -> Iterator[dict[str, int | None]]:
    """Run the block on ``threads`` numba threads and ``torch_threads`` torch intra-op threads
    (``"same"``, the default: ``threads`` for both; None: leave that library's count alone);
    both are restored afterwards, also on an exception.

    numba cannot run more threads than it started with (``NUMBA_NUM_THREADS``): a larger count
    is capped there. Yields the counts in force inside the block, ``{"numba_threads",
    "torch_threads"}`` (``torch_threads`` None when torch is not imported). Raises ValueError
    for a count below 1."""
    import numba

    torch_n = threads if torch_threads == SAME else torch_threads
    for name, value in (("threads", threads), ("torch_threads", torch_n)):
        if value is not None:
            check_range(name, value, 1, integer=True)
    torch = None
    if torch_n is not None or "torch" in sys.modules:
        import torch
    old_numba = numba.get_num_threads()
    old_torch = torch.get_num_threads() if torch is not None else None
    try:
        if threads is not None:
            numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))
        if torch_n is not None and torch is not None:
            torch.set_num_threads(int(torch_n))
        yield {"numba_threads": numba.get_num_threads(),
               "torch_threads": torch.get_num_threads() if torch is not None else None}
    finally:
        numba.set_num_threads(old_numba)
        if torch is not None and old_torch is not None:
            torch.set_num_threads(old_torch)
