"""MAPPO and IPPO (TorchRL) on the swarm env: learned messages, agent-conditioned policies.

:mod:`.features` (the actor's local, symmetric input), :mod:`.networks` (actor, critics),
:mod:`.envs` + :mod:`.loop_env` (the sync training env), :mod:`.train` (the PPO loop),
:mod:`.policy` (a trained model as a common-loop policy, ``torchrl:MODEL.pt``).
"""
