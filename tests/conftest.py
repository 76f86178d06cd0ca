"""Suite-wide fixtures: keep the Pareto-front disk cache of test runs out of the home folder."""

from __future__ import annotations

import os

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
