"""Fixtures of the learned-policy tests: one torch thread (reproducible and, for tiny networks
on a loaded 2-core machine, faster) and a short sync-mode world."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

from swarm_ta_env import WorldConfig  # noqa: E402


@pytest.fixture(autouse=True)
def _one_torch_thread() -> Iterator[None]:
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


@pytest.fixture
def short_sync() -> WorldConfig:
    """2 s episodes in sync mode: 20 loops, so 19 transitions per robot and episode."""
    return WorldConfig(control="sync", control_period_s=0.1, duration_s=2.0)
