"""A trained MAPPO / IPPO actor as a :class:`agents.base.Policy` of the common loop.

``make_policy("torchrl:MODEL.pt")`` (so ``swarm-ta run --algorithm torchrl:MODEL.pt`` and
experiment definitions) returns :func:`load_torchrl_policy`. At every tick the firing robots'
observations are rebuilt from the :class:`~agents.base.LoopView` in the env's layout
(:func:`agents.learned.marl.loop_env.raw_observation`, the same float32 values the training
env gives) and sent through the trained actor network in one call; only the actor is loaded
(the critic and the global state play no part in acting).

Mean action (default) = tanh(loc), TanhNormal's deterministic sample. Sampled
(``deterministic=False``) = tanh(loc + std * eps), eps ~ N(0, 1) drawn from one numpy stream
per environment seeded by the episode seed (reproducible, independent of the batch size).
Agent-conditioned models (``code_dim`` > 0) draw each robot's code at reset from a stream of
the episode seed, of the kind they were trained with (:func:`agents.learned.codes.draw_codes`).
An actor without parameter sharing acts on all N robots of an env at once (robot n through
its own parameters) and keeps the firing robots' actions.

A model file is loaded with ``torch.load(weights_only=True)`` (tensors and plain values only;
no code runs), but it still decides what the robots do: load only models you trust.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from agents.base import LoopView, Policy
from agents.learned.codes import draw_codes
from agents.learned.marl.features import FeatureSettings, LocalFeatures
from agents.learned.marl.loop_env import raw_observation
from agents.learned.marl.networks import ActionToEnv, ActorNet, NetSettings
from swarm_ta_env.envs.contract import normalized_to_raw

NOISE_STREAM = 0x7A11  # second seed word of the action-noise streams
CODE_STREAM = 0xC0DE  # second seed word of the code streams


class TorchRLPolicy(Policy):
    """Drive every firing robot with a trained actor (see the module docstring).

    Args:
        actor: an :class:`ActorNet` with trained weights.
        rho_scale: the env's rho for a normalised a2 = 1. n_slots: message slots per observation.
        deterministic: mean action (True) or sampled (False).
    """

    def __init__(self, actor: ActorNet, rho_scale: float, n_slots: int | None = None, *,
                 name: str = "torchrl", deterministic: bool = True,
                 describe_extra: dict[str, Any] | None = None) -> None:
        self.actor = actor.eval()
        self.rho_scale = float(rho_scale)
        self.n_slots = n_slots
        self.name = name
        self.deterministic = bool(deterministic)
        self.describe_extra = dict(describe_extra or {})
        self.features = LocalFeatures(actor.settings)
        self.code_dim = actor.settings.code_dim
        self._noise: list[np.random.Generator] = []
        self.codes = np.zeros((0, 0, self.code_dim), dtype=np.float32)
        self._shape: tuple[int, int] = (0, 0)

    def reset(self, n_envs: int, n_robots: int, seeds: Sequence[int]) -> None:
        if len(seeds) != n_envs:
            raise ValueError(f"policy reset needs {n_envs} seeds, got {len(seeds)}")
        self._shape = (n_envs, n_robots)
        self._noise = [np.random.default_rng([int(s), NOISE_STREAM]) for s in seeds]
        kind = self.actor.settings.code_kind if self.code_dim else "none"
        self.codes = np.stack([draw_codes(kind, np.random.default_rng([int(s), CODE_STREAM]), n_robots,
                                          self.code_dim) for s in seeds]) \
            if n_envs else np.zeros((0, n_robots, self.code_dim), dtype=np.float32)

    def normalised_actions(self, obs: np.ndarray, code: np.ndarray | None = None,
                           noise: np.ndarray | None = None) -> np.ndarray:
        """Env actions float32[..., 3] in [-1, 1] of observations float32[..., D] (mean action,
        or tanh(loc + std * noise) with ``noise`` float[..., A]); [B, N, D] for an actor
        without parameter sharing."""
        with torch.no_grad():
            feats = self.features(torch.from_numpy(obs), None if code is None else torch.from_numpy(code))
            loc, scale = self.actor(feats)
            pre = loc if noise is None else loc + scale * torch.from_numpy(noise.astype(np.float32))
            return ActionToEnv()(torch.tanh(pre)).numpy()

    def act(self, view: LoopView) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        shape = view.genomes.shape
        if shape != self._shape:
            raise RuntimeError(f"policy was reset for {self._shape} robots, called with {shape}")
        x = np.array(view.genomes, dtype=np.float64)
        y = np.array(view.msg_y, dtype=np.float64)
        rho = np.array(view.msg_rho, dtype=np.float64)
        fires = np.asarray(view.fires)
        if not fires.any():
            return x, y, rho
        slots = shape[1] - 1 if self.n_slots is None else self.n_slots
        obs = raw_observation(fires, view.genomes, view.pi, view.msg_y, view.msg_rho,
                              view.inbox_count, view.inbox_messages, slots)
        code = self.codes if self.code_dim else None
        noise = None
        if not self.deterministic:
            A = self.actor.n_actions
            noise = np.zeros((*shape, A))
            for b in np.flatnonzero(fires.any(axis=1)):  # one draw per firing robot and dim
                noise[b, fires[b]] = self._noise[b].standard_normal((int(fires[b].sum()), A))
        if self.actor.shared:  # only the firing robots go through the network
            obs, code = obs[fires], None if code is None else code[fires]
            noise = None if noise is None else noise[fires]
            actions = self.normalised_actions(obs, code, noise)
        else:  # robot n's parameters act on robot n: the whole [B, N] batch, then the firing ones
            actions = self.normalised_actions(obs, code, noise)[fires]
        nx, ny, nrho = normalized_to_raw(actions, self.rho_scale)
        x[fires], y[fires], rho[fires] = nx, ny, nrho
        return x, y, rho

    def describe(self) -> dict[str, object]:
        """Parameters for results tables."""
        return {"algorithm": self.name, "deterministic": self.deterministic, **self.describe_extra}


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The checkpoint dict saved by :func:`agents.learned.marl.train.train_marl`."""
    from agents.learned.marl.train import FORMAT

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"model file {str(path)!r} does not exist")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # any unpickling failure means a bad file
        raise ValueError(f"{path} is not a torchrl swarm model: {exc}") from exc
    if not isinstance(ckpt, dict) or ckpt.get("format") != FORMAT:
        raise ValueError(f"{path} is not a torchrl swarm model (format {FORMAT!r}); train it with "
                         "agents.learned.marl.train.train_marl")
    return ckpt


def actor_from_checkpoint(ckpt: dict[str, Any]) -> ActorNet:
    """The trained :class:`ActorNet` of a checkpoint."""
    features = FeatureSettings(**ckpt["features"])
    net = NetSettings(**{**ckpt["net"], "hidden": tuple(ckpt["net"]["hidden"])})
    actor = ActorNet(features, net)
    actor.load_state_dict(ckpt["actor_net"])
    return actor


def load_torchrl_policy(path: str | Path, deterministic: bool = True) -> TorchRLPolicy:
    """A model saved by :func:`~agents.learned.marl.train.train_marl` as a common-loop policy."""
    ckpt = read_checkpoint(path)
    n_slots = (int(ckpt["obs_dim"]) - 6) // 5
    return TorchRLPolicy(actor_from_checkpoint(ckpt), ckpt["rho_scale"],
                         n_slots if n_slots != ckpt["n_robots"] - 1 else None,
                         name=f"torchrl:{Path(path).name}", deterministic=deterministic,
                         describe_extra={"model": str(path), "marl_algo": ckpt["algo"],
                                         "trained_on": ckpt["trained_on"],
                                         "messages": ckpt["features"]["messages"],
                                         "code_dim": ckpt["features"]["code_dim"],
                                         "code_kind": ckpt["features"].get("code_kind", "random"),
                                         "reward": ckpt.get("reward", "individual"),
                                         "share_params": ckpt["net"].get("share_params", True)})
