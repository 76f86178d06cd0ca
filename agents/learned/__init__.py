"""Learned policies (stable-baselines3) trained and benchmarked in the same engine.

- :mod:`~agents.learned.vec_env`: :class:`SwarmVecEnv`, the SB3 VecEnv adapter (one slot per
  robot, parameter sharing, sync-mode training);
- :mod:`~agents.learned.observation`: the one observation encoder and action mapping;
- :mod:`~agents.learned.landscapes`: the random landscape family for training;
- :mod:`~agents.learned.policy`: :class:`LearnedPolicy` and :func:`load_sb3_policy` (what
  ``make_policy("sb3:MODEL.zip")`` returns), evaluated in any mode through the common loop;
- :mod:`~agents.learned.train`: :func:`train` (``swarm-ta train``).

The PPO vs EE benchmark is an experiment: :mod:`benchmarks.experiments.rl_vs_ee`
(``swarm-ta rl-vs-ee --out DIR``).

Needs the ``rl`` extra (torch 2.13.0 CPU, stable-baselines3).
"""
