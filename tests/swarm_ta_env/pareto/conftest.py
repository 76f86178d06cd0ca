"""Every Pareto test writes its disk cache under a per-session temporary directory, never
under ~/.cache."""

from __future__ import annotations

import pytest

from swarm_ta_env.pareto.cache import ENV_VAR


@pytest.fixture(scope="session")
def session_cache_dir(tmp_path_factory: pytest.TempPathFactory):
    return tmp_path_factory.mktemp("pareto-cache")


@pytest.fixture(autouse=True)
def _cache_in_tmp(monkeypatch: pytest.MonkeyPatch, session_cache_dir) -> None:
    monkeypatch.setenv(ENV_VAR, str(session_cache_dir))
