"""A trained SB3 model as a :class:`agents.base.Policy`, run by the common loop in any mode.

:class:`LearnedPolicy` keeps each robot's own (x, Pi) memory, encodes the firing robots of
every environment with :func:`agents.learned.observation.encode_batch` (the encoder the
training adapter uses) and sends them all through ONE ``model.predict(obs,
deterministic=True)`` call per tick. ``make_policy("sb3:MODEL.zip")`` (so ``swarm-ta run
--algorithm sb3:MODEL.zip`` and experiment definitions) returns :func:`load_sb3_policy`.

Mean action or sampled: by default a robot takes the policy's mean action. With
``deterministic=False`` it samples a ~ N(mean, std^2) from the trained Gaussian (PPO models),
the noise drawn from one stream per environment seeded by the episode seed, so runs stay
reproducible and independent of the batch size. Sampling is the policy's own exploration, as
mutation is EE's: a policy that adapts from Pi feedback may rely on it to probe the landscape
once the swarm has gathered. Measured on scenario 1, w = 0.5 (async, 10 seeds), a PPO model
trained on random landscapes for 3e6 timesteps drifted away from the optimum with its mean
action (mean total 8.4, sampled 13.9); after 8e6 timesteps the mean action was the better
of the two on 4 of the 6 rl_vs_ee cells (15.2 vs 14.5 there), so both are offered.
A saved model names its default (``deterministic`` in its metadata).

Saved models carry their settings inside the zip (entry ``swarm_ta_learned.json``, which SB3's
loader ignores): the algorithm, the observation and action settings and how the model was
trained, so loading rebuilds exactly the encoder the model was trained with.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from agents.base import LoopView, Policy
from agents.learned.model_file import ALGORITHM_NAMES, read_metadata, sb3_class
from agents.learned.observation import ActionSettings, ObservationHistory, ObservationSettings, encode_batch

NOISE_STREAM = 0x1EA2  # second SeedSequence word of the action-noise streams


class Predictor(Protocol):
    """Anything with SB3's ``predict`` (a model or a policy)."""

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]: ...


class LearnedPolicy(Policy):
    """A predictor (SB3 model) driving every firing robot with the shared observation encoder.

    Args:
        model: an object with SB3's ``predict``; observations float32[k, size] -> actions [k, 1].
        observation / action: the settings the model was trained with.
        name: label in results tables.
        deterministic: the mean action (True) or a sample of the model's Gaussian (False).
        describe_extra: extra fields for :meth:`describe` (e.g. the model path).
    """

    def __init__(self, model: Predictor, observation: ObservationSettings | None = None,
                 action: ActionSettings | None = None, name: str = "learned", *,
                 deterministic: bool = True, describe_extra: dict[str, Any] | None = None) -> None:
        self.model = model
        self.observation = observation or ObservationSettings()
        self.action = action or ActionSettings()
        self.name = name
        self.deterministic = bool(deterministic)
        self.describe_extra = dict(describe_extra or {})
        self.memory = ObservationHistory(0, 0, self.observation.history)
        self._obs = np.zeros((0, 0, self.observation.size), dtype=np.float32)
        self._rngs: list[np.random.Generator] = []
        self._sampler = None if self.deterministic else _gaussian_of(model)  # fails early

    def reset(self, n_envs: int, n_robots: int, seeds: Sequence[int]) -> None:
        if len(seeds) != n_envs:
            raise ValueError(f"policy reset needs {n_envs} seeds, got {len(seeds)}")
        self.memory = ObservationHistory(n_envs, n_robots, self.observation.history)
        self._obs = np.zeros((n_envs, n_robots, self.observation.size), dtype=np.float32)
        self._rngs = [np.random.default_rng([int(s), NOISE_STREAM]) for s in seeds]

    def act(self, view: LoopView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = view.genomes.shape
        if self._obs.shape[:2] != shape:
            raise RuntimeError(f"policy was reset for {self._obs.shape[:2]} robots, called with {shape}")
        out_x = np.array(view.genomes, dtype=np.float64)
        fires = np.asarray(view.fires)
        if fires.any():
            encode_batch(fires, view.genomes, view.pi, view.inbox_count, view.inbox_messages,
                         self.memory, self.observation, out=self._obs)
            obs = self._obs[fires]
            if self.deterministic:
                actions, _ = self.model.predict(obs, deterministic=True)
                actions = np.asarray(actions).reshape(-1)
            else:
                noise = np.zeros(shape)
                for b in np.flatnonzero(fires.any(axis=1)):  # one draw per firing robot
                    noise[b, fires[b]] = self._rngs[b].standard_normal(int(fires[b].sum()))
                mean, std = self._sampler(obs)
                actions = mean + std * noise[fires]
            out_x[fires] = self.action.to_genomes(out_x[fires], actions)
        return out_x, np.ones(shape), np.zeros(shape)

    def describe(self) -> dict[str, object]:
        """Parameters for results tables."""
        return {"algorithm": self.name, "deterministic": self.deterministic, **self.describe_extra,
                **{f"obs_{k}": v for k, v in self.observation.to_dict().items()},
                **{f"action_{k}": v for k, v in self.action.to_dict().items()}}


def _gaussian_of(model: Any) -> Any:
    """A function obs float32[k, size] -> (mean, std) float64[k] of a PPO-style model's
    diagonal Gaussian action distribution (one action dimension)."""
    from stable_baselines3.common.distributions import DiagGaussianDistribution

    policy = getattr(model, "policy", None)
    if policy is None or not hasattr(policy, "get_distribution") or type(
            getattr(policy, "action_dist", None)) is not DiagGaussianDistribution:
        raise ValueError("sampled (deterministic=False) actions need a PPO model with a diagonal "
                         f"Gaussian policy; got {type(model).__name__}")

    def mean_std(obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        import torch

        with torch.no_grad():
            dist = policy.get_distribution(policy.obs_to_tensor(obs)[0]).distribution
            return (dist.mean.cpu().numpy().astype(np.float64).reshape(-1),
                    dist.stddev.cpu().numpy().astype(np.float64).reshape(-1))

    return mean_std


def load_sb3_policy(path: str | Path, deterministic: bool | None = None,
                    device: str = "cpu") -> LearnedPolicy:
    """Load a model saved by :func:`agents.learned.train.train` as a :class:`LearnedPolicy`.

    Args:
        path: the model zip.
        deterministic: mean action (True) or sampled (False); None: the model's saved default
            (True unless it was trained with ``deterministic_eval=False``).
        device: torch device of the loaded network.
    """
    meta = read_metadata(path)
    algo = meta.get("algo")
    if algo not in ALGORITHM_NAMES:
        raise ValueError(f"{path}: unknown algorithm {algo!r} in its metadata; "
                         f"known: {', '.join(ALGORITHM_NAMES)}")
    model = sb3_class(algo).load(str(path), device=device)  # SB3 and torch load here, not at import
    observation = ObservationSettings(**meta["observation"])
    action = ActionSettings(**meta["action"])
    expected = (observation.size,)
    if tuple(model.observation_space.shape) != expected:
        raise ValueError(f"{path}: model observations have shape {model.observation_space.shape}, "
                         f"its settings give {expected}")
    if deterministic is None:
        deterministic = bool(meta.get("deterministic", True))
    return LearnedPolicy(model, observation, action, name=f"sb3:{Path(path).name}",
                         deterministic=deterministic,
                         describe_extra={"model": str(path), "trained_on": meta.get("trained_on", "")})
