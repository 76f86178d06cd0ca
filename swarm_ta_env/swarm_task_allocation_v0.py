"""``swarm_task_allocation_v0``: task allocation in a robot swarm as a PettingZoo environment.

``parallel_env(**kwargs)`` gives the ParallelEnv (:class:`SwarmTaskAllocationEnv`, whose
docstring is the manual: spaces, arguments, rewards); ``env(**kwargs)`` / ``raw_env(**kwargs)``
give its AEC version; ``decode_observation(obs, n_robots)`` splits one flat observation into
named parts::

    from swarm_ta_env import swarm_task_allocation_v0
    par = swarm_task_allocation_v0.parallel_env(n_robots=20, scenario="scenario2", w=0.5)
    obs, infos = par.reset(seed=0)

Version History:
    v0: initial release (one physics tick per step; observation 6 + 5 (N - 1) float64;
        action [x, y, rho]; reward Pi for robots whose control loop fires).
"""

from swarm_ta_env.envs.swarm_task_allocation import (
    SwarmTaskAllocationEnv,
    decode_observation,
    env,
    parallel_env,
    raw_env,
)

__all__ = ["SwarmTaskAllocationEnv", "decode_observation", "env", "parallel_env", "raw_env"]
