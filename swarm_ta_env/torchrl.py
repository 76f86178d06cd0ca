"""``swarm_ta_env.torchrl``: the native batched TorchRL env, the public import path.

``make_env(num_envs, n_robots, ...)`` gives a :class:`SwarmTorchRLEnv` (a ``torchrl.envs.EnvBase``
laid out like VMAS's envs); the implementation and its manual are in
:mod:`swarm_ta_env.envs.torchrl`::

    from swarm_ta_env.torchrl import make_env
    env = make_env(num_envs=64, n_robots=20, scenario="scenario2", w=0.5)
    td = env.rollout(100)
"""

from swarm_ta_env.envs.torchrl import SwarmTorchRLEnv, make_env

__all__ = ["SwarmTorchRLEnv", "make_env"]
