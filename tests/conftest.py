"""Suite-wide fixtures: a Pareto-front disk cache kept out of the home folder (autouse), and
``one_numba_thread`` (opt in with ``pytestmark = pytest.mark.usefixtures("one_numba_thread")``)."""

from __future__ import annotations

import os
from collections.abc import Iterator

import numba
import pytest


@pytest.fixture(autouse=True, scope="session")
def _isolated_front_cache(tmp_path_factory: pytest.TempPathFactory):
    old = os.environ.get("SWARM_TA_CACHE")
    os.environ["SWARM_TA_CACHE"] = str(tmp_path_factory.mktemp("front-cache"))
    yield
    if old is None:
        os.environ.pop("SWARM_TA_CACHE", None)
    else:
        os.environ["SWARM_TA_CACHE"] = old


@pytest.fixture
def one_numba_thread() -> Iterator[None]:
    """Run the test's kernels on one numba thread. Tiny batches gain nothing from threads, and
    on a loaded 2-core machine every parallel launch can cost milliseconds of thread wake-up.
    Results do not depend on the thread count (environments share nothing; tested)."""
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)
