"""Neuroevolution: CMA-ES evolving one small MLP shared by every robot, on team fitness.

:mod:`.network` (settings, parameter layout, the batched forward pass), :mod:`.policy`
(:class:`~.policy.NeuroevoPolicy`, a population or one network as a common-loop policy;
:func:`~.policy.load_cmaes_policy`, what ``make_policy("cmaes:MODEL.npz")`` returns),
:mod:`.train` (:func:`~.train.train_cmaes`, a population evaluated in one batch of the engine),
:mod:`.model_file` (the ``.npz`` format, loaded without pickle); the command is
``swarm-ta train-cmaes``. Needs the ``marl`` extra (torch, torchrl: the features and the
observation layout are the MAPPO actor's) and ``cma``.
"""
