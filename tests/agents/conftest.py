"""Shared fixtures of the policy and loop tests (test_rule_based, test_loop, test_emergent).

``cell(algorithm, scenario, w, seeds, **kw)`` runs :func:`agents.loop.run_episodes` once per
distinct argument set and session (the emergent-behaviour tests share their 20-seed cells).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numba
import pytest

from agents.loop import EpisodeResults, run_episodes
from swarm_ta_env import WorldConfig


@pytest.fixture
def one_numba_thread() -> Iterator[None]:
    """(Used by this folder's policy and loop tests, not autouse: sub-folders have their own
    needs.) Tiny batches gain nothing from threads, and on a loaded 2-core machine every parallel
    launch can cost milliseconds of thread wake-up (the engine path launches several per tick).
    Results do not depend on the thread count (environments share nothing)."""
    old = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(old)


@pytest.fixture(scope="session")
def cell() -> Callable[..., EpisodeResults]:
    """Memoised ``run_episodes`` over hashable arguments (``world`` is a frozen dataclass)."""
    cache: dict[tuple[Any, ...], EpisodeResults] = {}

    def run(algorithm: str, scenario: str = "scenario1", w: float = 0.5, seeds: int = 20,
            world: WorldConfig | None = None, **kw: Any) -> EpisodeResults:
        key = (algorithm, scenario, w, seeds, world, tuple(sorted(kw.items())))
        if key not in cache:
            cache[key] = run_episodes(algorithm, scenario, w, seeds, world, optimality_gap=False, **kw)
        return cache[key]

    return run
