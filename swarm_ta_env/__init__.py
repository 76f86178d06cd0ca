"""swarm-ta-env: task allocation in robot swarms by (bi-objective) embodied evolution.

The batched engine (:class:`SwarmEngine`) is the one implementation of the dynamics;
``swarm_ta_env.swarm_task_allocation_v0`` is its PettingZoo adapter.
"""

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.engine import SwarmEngine
from swarm_ta_env.scenarios import GaussianMixture, Scenario, make_scenario, scenario_names

__all__ = ["GaussianMixture", "Scenario", "SwarmEngine", "WorldConfig", "make_scenario",
           "scenario_names"]
__version__ = "0.1.0"
