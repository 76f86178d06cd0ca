"""Shared fixtures of the policy and loop tests (test_rule_based, test_loop, test_emergent).

``cell(algorithm, scenario, w, seeds, **kw)`` runs :func:`agents.loop.run_episodes` once per
distinct argument set and session (the emergent-behaviour tests share their 20-seed cells).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import pytest

from agents.loop import EpisodeResults, run_episodes
from swarm_ta_env import WorldConfig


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
