"""The evolved controller: one small MLP on a robot's local features, as a common-loop policy.

Every robot runs the same network (parameter sharing, as in the swarm-robotics tradition of
evolving one controller for a homogeneous swarm). At each of its control loops a robot maps
its observation to features and sets only its genome::

    feats = LocalFeatures(FeatureSettings(messages=False, code_dim=len(code)))(obs, code)
    z     = atanh(clip(2 x - 1, -0.995, 0.995))                   # own genome, unbounded
    d     = w2 . tanh(W1^T feats + b1) + b2                          # the MLP, one hidden layer
    x_new = (tanh(z + d) + 1) / 2                                    # y = +1, rho = 0

so the network is a residual on the robot's own genome: all-zero weights keep x (clipped
into [0.0025, 0.9975]). ``obs`` is the PettingZoo layout built by
:func:`agents.learned.marl.loop_env.raw_observation` from the :class:`~agents.base.LoopView`
(float32, all N - 1 slots, as the MAPPO actor sees it) and the features are the MAPPO actor's
own (:class:`agents.learned.marl.features.LocalFeatures`, no learned weights, genome-only:
x2, pi, M / 10, has_nb and seven neighbour summaries), plus the robot's code
(:func:`agents.learned.codes.draw_codes`, kinds ``none`` / ``even`` / ``random``, drawn at
each reset from ``np.random.default_rng([episode_seed, 0xC0DE])``). No action noise: the
policy is deterministic given the episode seed.

:class:`NeuroevoPolicy` holds P parameter vectors (a CMA-ES population) and runs env b with
candidate b // episodes_per_candidate, so a whole population is evaluated in one batch of the
common loop; the MLP of every firing robot is one batched ``einsum`` over its candidate's
weights (numpy, float64; :mod:`.network`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.base import LoopView, Policy
from agents.learned.codes import draw_codes
from agents.learned.marl.features import LocalFeatures
from agents.learned.neuroevo.network import NetworkSettings, genome_update, unpack
from swarm_ta_env.config import check_choice, check_range

CODE_STREAM = 0xC0DE  # second seed word of the code streams (as the TorchRL policy's)


class NeuroevoPolicy(Policy):
    """One MLP per candidate, shared by every robot of that candidate's environments.

    Args:
        weights: float[P, n_params] (or [n_params]: one network for every environment).
        settings: the network's shape and code.
        episodes_per_candidate: environments per candidate when P > 1: env b runs candidate
            b // episodes_per_candidate, and a reset needs exactly P x episodes_per_candidate
            environments. With P = 1 every environment runs the one network.
        n_slots: message slots per observation (None: N - 1, the env's layout).
        name: the policy's name in results. describe_extra: added to :meth:`describe`.
    """

    def __init__(self, weights: np.ndarray, settings: NetworkSettings | None = None, *,
                 episodes_per_candidate: int = 1, n_slots: int | None = None, name: str = "cmaes",
                 describe_extra: dict[str, Any] | None = None) -> None:
        self.settings = settings if settings is not None else NetworkSettings()
        w = np.array(weights, dtype=np.float64)
        self.weights = w[None] if w.ndim == 1 else w
        self.params = unpack(self.weights, self.settings)
        check_range("episodes_per_candidate", episodes_per_candidate, 1, integer=True)
        if n_slots is not None:
            check_range("n_slots", n_slots, 0, integer=True)
        self.episodes_per_candidate = int(episodes_per_candidate)
        self.n_slots = n_slots
        self.name = name
        self.describe_extra = dict(describe_extra or {})
        self.features = LocalFeatures(self.settings.features())
        self.candidate = np.zeros((0, 0), dtype=np.int64)
        self.codes = np.zeros((0, 0, self.settings.code_dim), dtype=np.float32)
        self._shape: tuple[int, int] = (0, 0)

    @property
    def n_candidates(self) -> int:
        """P, the number of parameter vectors held."""
        return int(self.weights.shape[0])

    def reset(self, n_envs: int, n_robots: int, seeds: Sequence[int]) -> None:
        if len(seeds) != n_envs:
            raise ValueError(f"policy reset needs {n_envs} seeds, got {len(seeds)}")
        P, epc = self.n_candidates, self.episodes_per_candidate
        if P > 1 and n_envs != P * epc:
            raise ValueError(f"a population of {P} candidates x {epc} episodes needs n_envs = {P * epc} "
                             f"environments in one batch, got {n_envs}")
        per_env = np.arange(n_envs) // epc if P > 1 else np.zeros(n_envs, dtype=np.int64)
        self.candidate = np.repeat(per_env[:, None], n_robots, axis=1)
        self._shape = (n_envs, n_robots)
        dim = self.settings.code_dim
        self.codes = (np.stack([draw_codes(self.settings.code, np.random.default_rng([int(s), CODE_STREAM]),
                                           n_robots) for s in seeds]) if n_envs and dim
                      else np.zeros((n_envs, n_robots, dim), dtype=np.float32))

    def local_features(self, view: LoopView, fires: np.ndarray) -> np.ndarray:
        """float64[k, F] features of the k robots where ``fires`` [B, N] is True."""
        from agents.learned.marl.loop_env import raw_observation  # pulls torchrl: only when acting

        N = view.genomes.shape[1]
        slots = N - 1 if self.n_slots is None else self.n_slots

        def sel(a: np.ndarray) -> np.ndarray:  # the firing robots as a batch of one, [1, k, ...]
            return np.asarray(a)[fires][None]

        obs = raw_observation(sel(fires), sel(view.genomes), sel(view.pi), sel(view.msg_y), sel(view.msg_rho),
                              sel(view.inbox_count), sel(view.inbox_messages), slots)[0]
        code = torch.from_numpy(self.codes[fires]) if self.settings.code_dim else None
        with torch.no_grad():
            return self.features(torch.from_numpy(obs), code).numpy().astype(np.float64)

    def act(self, view: LoopView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = view.genomes.shape
        if shape != self._shape:
            raise RuntimeError(f"policy was reset for {self._shape} robots, called with {shape}")
        x = np.array(view.genomes, dtype=np.float64)
        y = np.ones(shape)
        rho = np.zeros(shape)
        fires = np.asarray(view.fires)
        if fires.any():
            x[fires] = genome_update(x[fires], self.local_features(view, fires), self.params,
                                     self.candidate[fires])
        return x, y, rho

    def describe(self) -> dict[str, object]:
        """Parameters for results tables."""
        return {"algorithm": self.name, "code": self.settings.code, "hidden": self.settings.hidden,
                **self.describe_extra}


def load_cmaes_policy(path: str | Path, weights: str = "best") -> NeuroevoPolicy:
    """A model saved by :func:`agents.learned.neuroevo.train.train_cmaes` as a common-loop policy
    (what ``make_policy("cmaes:PATH.npz")`` returns), every robot running the same network.

    ``weights="best"`` (default) runs the best candidate evaluated during training;
    ``"mean"`` the final CMA-ES distribution mean (pycma's "current best estimate of the
    optimum"). The best candidate's training fitness is the maximum of popsize x generations
    noisy estimates and so flatters it, but at the budgets used here the mean lags behind its
    best samples: on held-out episodes of Scenario 1, w = 0 (N = 20, 10 s), the best beat or
    matched the mean in 8 of 9 runs (popsize 8 x 5 generations: 17.7, 18.9, 17.8, 12.9, 16.4
    against 18.1, 10.1, 10.5, 12.6, 14.0; popsize 16 x 10: 18.8, 19.4, 17.8, 18.1 against 16.2,
    19.4, 17.4, 17.8; optimum 20).
    """
    from agents.learned.neuroevo.model_file import WEIGHT_KINDS, read_model

    check_choice("weights", weights, WEIGHT_KINDS)
    model = read_model(path)
    s = model["settings"]
    try:
        network = NetworkSettings(**s["network"])
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{path}: the saved network settings are unreadable: {exc}") from exc
    theta = model[f"{weights}_weights"]
    if theta.shape != (network.n_params,):
        raise ValueError(f"{path}: {weights}_weights has shape {list(theta.shape)}, the network "
                         f"{network.to_dict()} needs [{network.n_params}]")
    return NeuroevoPolicy(theta, network, name=f"cmaes:{Path(path).name}",
                          describe_extra={"model": str(path), "weights": weights,
                                          "trained_on": s.get("trained_on"),
                                          "fitness": s.get("fitness"),
                                          "robot_transitions": s.get("robot_transitions")})
