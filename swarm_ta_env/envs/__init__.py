"""Multi-agent environment adapters over :class:`swarm_ta_env.SwarmEngine` (no dynamics here).

The public, versioned entry point is :mod:`swarm_ta_env.swarm_task_allocation_v0`; the
implementation is :mod:`swarm_ta_env.envs.swarm_task_allocation`. :mod:`.encoding` (observation and
state layouts, bounds) and :mod:`.contract` (action modes, seeding, spaces) are shared with the
native TorchRL env :mod:`swarm_ta_env.torchrl`.
"""
