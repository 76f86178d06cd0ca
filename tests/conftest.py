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


# ---------------------------------------------------------------------------- plug-in policies
USER_PLUGIN_SOURCE = '''
"""A user's plug-in module, as a user would write it (tests of agents/plugins.py)."""
from agents.base import Policy
from agents.registry import make_policy


def wrapped_biobjective():
    return make_policy("biobjective_ee")


def with_sigma(sigma_exp=0.05):
    return make_policy("baseline_ee", sigma_exp=sigma_exp)


class Builders:
    @staticmethod
    def irw():
        return make_policy("individual_random_walk")


class Delegating(Policy):
    """Not a RuleBasedPolicy, so the loop takes the tick-by-tick engine path."""

    name = "delegating"

    def __init__(self):
        self.inner = make_policy("biobjective_ee")

    def reset(self, n_envs, n_robots, seeds):
        self.inner.reset(n_envs, n_robots, seeds)

    def act(self, view):
        return self.inner.act(view)


def not_a_policy():
    return "biobjective_ee"


def raises():
    raise RuntimeError("factory exploded")


NOT_CALLABLE = 3
'''


@pytest.fixture
def user_plugin(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """The name of a fresh plug-in module (USER_PLUGIN_SOURCE) importable from a temporary
    folder on sys.path (spawned worker processes inherit sys.path)."""
    import sys

    folder = tmp_path_factory.mktemp("plugin")
    name = "swarm_user_policies"
    (folder / f"{name}.py").write_text(USER_PLUGIN_SOURCE)
    monkeypatch.syspath_prepend(str(folder))
    monkeypatch.delitem(sys.modules, name, raising=False)
    yield name
    sys.modules.pop(name, None)
