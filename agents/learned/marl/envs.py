"""The MARL training env behind ONE function, and the per-robot random code.

:func:`make_train_env` returns a batched TorchRL env with the native env's keys (see
:mod:`agents.learned.marl.loop_env`), in sync mode with one step per control loop:

- ``backend="native"``: ``swarm_ta_env.torchrl.make_env`` (issue 10) with one decision per
  control loop, for a fixed scenario;
- ``backend="loop"``: :class:`~agents.learned.marl.loop_env.SwarmLoopEnv` over the SB3
  adapter's kernels; the only one that draws random landscapes (regime (b));
- ``backend="auto"`` (default): native for a fixed scenario when it is installed, else loop.

With ``code_dim > 0`` a :class:`RobotCode` transform adds ``("robots", "code")``: every robot
draws a code uniform in [-1, 1]^code_dim at each reset and keeps it for the episode (an
agent-conditioned policy: identical observations may still get different actions, so one
shared policy can split the swarm). With ``features`` given, a :class:`FeatureTransform`
then adds ``("robots", "features")`` (the actor's and critics' input, computed once per step
instead of once per network call).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDictBase
from torchrl.data import Bounded, Composite, Unbounded
from torchrl.envs import Compose, EnvBase, Transform, TransformedEnv

from agents.learned.codes import code_length, draw_codes
from agents.learned.landscapes import LandscapeFamily
from agents.learned.marl.features import MAX_CODE_DIM, FeatureSettings, LocalFeatures
from swarm_ta_env.config import WorldConfig, check_choice, check_range

BACKENDS = ("auto", "native", "loop")
CODE_STREAM = 0xC0DE  # second seed word of the code streams (evaluation) / torch seed offset


class RobotCode(Transform):
    """Add ``("robots", "code")`` float32[B, N, code_dim], redrawn at every reset and kept
    during the episode. ``kind="random"``: uniform in [-1, 1] from a torch generator seeded
    with ``seed``; ``"even"`` / ``"onehot"``: :func:`agents.learned.codes.draw_codes` from one
    numpy stream seeded with ``seed`` (env by env, in env order)."""

    def __init__(self, code_dim: int, n_robots: int, seed: int = 0, kind: str = "random") -> None:
        check_range("code_dim", code_dim, 1, MAX_CODE_DIM, integer=True)
        check_choice("kind", kind, ("random", "even", "onehot"))
        if code_length(kind, n_robots, code_dim) != code_dim:
            raise ValueError(f"a {kind} code of {n_robots} robots has length "
                             f"{code_length(kind, n_robots, code_dim)}, got code_dim {code_dim}")
        super().__init__(in_keys=[], out_keys=[("robots", "code")])
        self.code_dim, self.n_robots, self.kind = int(code_dim), int(n_robots), kind
        self.generator = torch.Generator().manual_seed(int(seed) * 2 + CODE_STREAM)
        self.rng = np.random.default_rng([int(seed), CODE_STREAM])
        self.codes: torch.Tensor | None = None

    def _draw(self, batch: int) -> torch.Tensor:
        if self.kind == "random":
            return torch.rand((batch, self.n_robots, self.code_dim), generator=self.generator) * 2.0 - 1.0
        return torch.from_numpy(np.stack([draw_codes(self.kind, self.rng, self.n_robots)
                                          for _ in range(batch)]))

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        batch = tensordict_reset.batch_size[0]
        fresh = self._draw(batch)
        mask = None if tensordict is None else tensordict.get("_reset", None)
        if self.codes is None or mask is None:
            self.codes = fresh
        else:
            self.codes = torch.where(mask.reshape(batch, 1, 1), fresh, self.codes)
        tensordict_reset.set(("robots", "code"), self.codes.clone())
        return tensordict_reset

    def _step(self, tensordict: TensorDictBase, next_tensordict: TensorDictBase) -> TensorDictBase:
        next_tensordict.set(("robots", "code"), self.codes.clone())
        return next_tensordict

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        robots = observation_spec["robots"]
        shape = (*robots.shape, self.code_dim)
        low = -1.0 if self.kind == "random" else 0.0
        robots["code"] = Bounded(low, 1.0, shape, dtype=torch.float32, device=robots.device)
        return observation_spec


class FeatureTransform(Transform):
    """Add ``("robots", "features")`` = :class:`LocalFeatures` of the observation (and code)."""

    def __init__(self, settings: FeatureSettings) -> None:
        super().__init__(in_keys=[], out_keys=[("robots", "features")])
        self.features = LocalFeatures(settings)
        self.settings = settings

    def _call(self, next_tensordict: TensorDictBase) -> TensorDictBase:
        code = next_tensordict.get(("robots", "code")) if self.settings.code_dim else None
        next_tensordict.set(("robots", "features"),
                            self.features(next_tensordict.get(("robots", "observation")), code))
        return next_tensordict

    def _reset(self, tensordict: TensorDictBase, tensordict_reset: TensorDictBase) -> TensorDictBase:
        return self._call(tensordict_reset)

    def transform_observation_spec(self, observation_spec: Composite) -> Composite:
        robots = observation_spec["robots"]
        robots["features"] = Unbounded((*robots.shape, self.settings.size), dtype=torch.float32,
                                       device=robots.device)
        return observation_spec


def native_available() -> bool:
    """True when ``swarm_ta_env.torchrl.make_env`` (issue 10) is importable."""
    try:
        from swarm_ta_env.envs.torchrl import make_env  # noqa: F401
    except ImportError:
        return False
    return True


def make_train_env(num_envs: int, scenario: Any = "scenario1", w: float = 0.5, *,
                   world: WorldConfig | None = None, landscapes: LandscapeFamily | None = None,
                   seed: int = 0, code_dim: int = 0, features: FeatureSettings | None = None,
                   backend: str = "auto", reward: str = "individual") -> EnvBase:
    """A sync-mode, one-step-per-control-loop batched env with the native keys (see module);
    ``features`` (its code_dim and code_kind win over ``code_dim``) adds the code and the
    features; ``reward`` is the env's reward mode (:mod:`swarm_ta_env.envs.rewards`)."""
    check_choice("backend", backend, BACKENDS)
    check_range("num_envs", num_envs, 1, integer=True)
    if backend == "auto":
        backend = "native" if landscapes is None and native_available() else "loop"
    if backend == "native":
        if landscapes is not None:
            raise ValueError("backend 'native' trains on one scenario; random landscapes need "
                             "backend 'loop'")
        env = _native_env(num_envs, scenario, w, world, seed, reward)
    else:
        from agents.learned.marl.loop_env import SwarmLoopEnv

        env = SwarmLoopEnv(num_envs, scenario, w, world, landscapes=landscapes, seed=seed, reward=reward)
    n_robots = env.observation_spec["robots", "observation"].shape[-2]
    code_dim = features.code_dim if features is not None else code_dim
    kind = features.code_kind if features is not None else "random"
    transforms: list[Transform] = [RobotCode(code_dim, n_robots, seed, kind)] if code_dim else []
    if features is not None:
        transforms.append(FeatureTransform(features))
    if transforms:
        env = TransformedEnv(env, Compose(*transforms))
    env.set_seed(seed)
    return env


def _native_env(num_envs: int, scenario: Any, w: float, world: WorldConfig | None, seed: int,
                reward: str = "individual") -> EnvBase:
    """``swarm_ta_env.torchrl.make_env`` in sync mode with one decision per control loop
    (``ticks_per_step`` = the loop period in ticks), normalised float32 actions."""
    from agents.learned.vec_env import TRAIN_WORLD
    from swarm_ta_env.envs.torchrl import make_env

    world = world or TRAIN_WORLD
    if world.control != "sync":
        raise ValueError(f"MARL training runs in sync mode; got control {world.control!r}")
    env = make_env(num_envs, n_robots=world.n_robots, scenario=scenario, w=w, seed=seed, world=world,
                   ticks_per_step=world.control_period_ticks, reward=reward)
    env.rho_scale = float(env.contract.rho_scale)
    return env
