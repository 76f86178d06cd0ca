"""``swarm_task_allocation_v0``: task allocation in a robot swarm as a PettingZoo environment.

``parallel_env(**kwargs)`` gives the ParallelEnv (:class:`SwarmTaskAllocationEnv`, whose
docstring is the manual: spaces, arguments, rewards, seeding); ``env(**kwargs)`` /
``raw_env(**kwargs)`` give its AEC version; ``decode_observation(obs, n_robots)`` splits one
flat observation into named parts::

    from swarm_ta_env import swarm_task_allocation_v0
    par = swarm_task_allocation_v0.parallel_env(n_robots=20, scenario="scenario2", w=0.5)
    obs, infos = par.reset(seed=0)

The native batched TorchRL env with the same observations, state and actions is
:func:`swarm_ta_env.torchrl.make_env`.

Version History:
    v0: initial release (one physics tick per step; observation 6 + 5 (N - 1) float64;
        action [x, y, rho]; reward Pi for robots whose control loop fires).
    v0 (issue 10, same dynamics): ``state()`` / ``state_space`` (9 N values); Gymnasium seeding
        (``reset()`` after ``reset(seed=s)`` continues a stream derived from s instead of
        drawing from OS entropy; ``reset(seed=s)`` itself is unchanged); float32 spaces by
        default (``dtype=np.float64`` keeps the old ones); ``action_mode="normalized"`` by
        default ([-1, 1]^3; ``action_mode="raw"`` keeps [x, y, rho]); finite observation bounds;
        ``max_cycles`` and ``obs_slots``. ``dtype=np.float64, action_mode="raw"`` reproduces the
        initial release's observations and rewards bit for bit (golden digests in the tests).
"""

from swarm_ta_env.envs.swarm_task_allocation import (
    SwarmTaskAllocationEnv,
    decode_observation,
    env,
    parallel_env,
    raw_env,
)

__all__ = ["SwarmTaskAllocationEnv", "decode_observation", "env", "parallel_env", "raw_env"]
