"""swarm-ta-env: task allocation in robot swarms by (bi-objective) embodied evolution.

The batched engine (:class:`SwarmEngine`) is the one implementation of the dynamics;
``swarm_ta_env.swarm_task_allocation_v0`` is its PettingZoo adapter.

The names below load on first use (PEP 562), so that importing a light submodule such as
``swarm_ta_env.config`` does not import numba and the compiled kernels. Importing the package
first points numba's cache at a folder named by a hash of the kernels' sources
(:mod:`swarm_ta_env.kernel_cache`), so an edit never runs stale compiled code.
"""

from __future__ import annotations

import importlib
from typing import Any

from swarm_ta_env import kernel_cache as _kernel_cache

_kernel_cache.configure()

_LAZY = {"WorldConfig": "swarm_ta_env.config", "SwarmEngine": "swarm_ta_env.sim.engine",
         "GaussianMixture": "swarm_ta_env.scenarios", "Scenario": "swarm_ta_env.scenarios",
         "make_scenario": "swarm_ta_env.scenarios", "scenario_names": "swarm_ta_env.scenarios"}
__all__ = sorted(_LAZY)
__version__ = "0.1.0"


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'swarm_ta_env' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
