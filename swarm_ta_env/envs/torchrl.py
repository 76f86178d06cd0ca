"""A native batched TorchRL env over :class:`~swarm_ta_env.sim.engine.SwarmEngine` (no PettingZoo in
between): :func:`make_env` returns an ``EnvBase`` with ``batch_size=[num_envs]`` laid out like
TorchRL's ``VmasEnv``::

    from swarm_ta_env.torchrl import make_env
    env = make_env(256, n_robots=20, scenario="scenario1", w=0.5, seed=0)
    td = env.rollout(100)            # ("robots", "observation") [256, 100, 20, 101], ...

Keys (B = num_envs, N = robots, D = 6 + 5 obs_slots, S = 9 N; layouts in
:mod:`swarm_ta_env.envs.encoding`, actions in :mod:`swarm_ta_env.envs.contract`):

=================================  =========  ============================================
key                                shape      value
=================================  =========  ============================================
``("robots", "observation")``      [B, N, D]  the PettingZoo env's observation, same encoder
``("robots", "action")``           [B, N, 3]  normalized (default) or raw actions, clipped
                                              into the space; used by the robots whose
                                              loop fires
``("robots", "reward")``           [B, N, 1]  by ``reward`` (``"individual"``: Pi; ``"team"``:
                                              the swarm mean of the local reward, the same
                                              for every robot, as VMAS's shared reward;
                                              ``"difference"``: D_n; see
                                              :mod:`swarm_ta_env.envs.rewards`) of each robot whose
                                              loop fires, else 0, summed over the step's
                                              ``ticks_per_step``
``"state"``                        [B, S]     the global state (PettingZoo ``state()``)
``"done"``, ``"terminated"``,      [B, 1]     truncation at the episode's end (terminated
``"truncated"``                               is always False); all envs end together
=================================  =========  ============================================

``env.group_map`` is ``{"robots": ["robot_0", ...]}`` (BenchMARL reads it), ``env.n_agents`` is N.

A step is ``ticks_per_step`` physics ticks (default 1, like the PettingZoo env): the action is
held for those ticks (applied by whichever robots fire at any of them), rewards are summed, and
only the last tick is encoded. In ``control="sync"`` mode ``ticks_per_step =
world.control_period_ticks`` (10 at the defaults) gives exactly one decision per control loop,
every robot acting at every step. It gives the same data as TorchRL's ``FrameSkipTransform(10)``
(tested) about 2.5x faster, since only the last tick is encoded (4.7e5 vs 1.7-1.9e5
robot-decisions/s at 256 envs x 20 robots, ``benchmarks/throughput/envs.py``); FrameSkip also steps
past the episode's end when the episode's ticks are not a multiple of its skip.

Seeding (Gymnasium-like): ``set_seed(s)`` makes env b's next episode the PettingZoo env's
``reset(seed=s + b)`` episode, and every auto-reset after it continues env b's seed stream
exactly as that PettingZoo env's unseeded ``reset()`` would; before any seed, OS entropy.

A NaN or infinite action raises ValueError naming the env, the robot and the value (one
``isfinite`` over the actions per step; ``swarm-ta bench`` measures its share of a step), and
nothing is stepped. The env pickles in any state (see :class:`SwarmEngine`'s pickling).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.envs import contract as C
from swarm_ta_env.envs import encoding as E
from swarm_ta_env.envs.rewards import check_reward_mode, cooperative_rewards
from swarm_ta_env.scenarios import Scenario, make_scenario
from swarm_ta_env.sim.engine import SwarmEngine

__all__ = ["SwarmTorchRLEnv", "make_env"]

_TORCH_DTYPE = {np.float32: torch.float32, np.float64: torch.float64}
_WORLD_FIELDS = frozenset(WorldConfig.__dataclass_fields__)


class SwarmTorchRLEnv(EnvBase):
    """The batched env (see the module docstring); build it with :func:`make_env`."""

    def __init__(self, num_envs: int, n_robots: int = 20, scenario: str | Scenario = "scenario1",
                 w: float = 0.5, *, seed: int | None = None, device: str | torch.device = "cpu",
                 dtype: Any = np.float32, action_mode: str = "normalized",
                 rho_scale: float = C.DEFAULT_RHO_SCALE, rho_limit: float = C.DEFAULT_RHO_LIMIT,
                 obs_slots: int | None = None, ticks_per_step: int = 1, group: str = "robots",
                 noise_std: float | None = None, max_cycles: int | None = None,
                 world: WorldConfig | None = None, reward: str = "individual",
                 **world_fields: Any) -> None:
        check_range("num_envs", num_envs, 1, integer=True)
        reward = check_reward_mode(reward)
        check_range("ticks_per_step", ticks_per_step, 1, integer=True)
        if not isinstance(group, str) or not group:
            raise ValueError(f"group must be a non-empty string, got {group!r}")
        unknown = sorted(set(world_fields) - _WORLD_FIELDS)
        if unknown:
            raise ValueError(f"unknown world field {unknown[0]!r}; WorldConfig fields are "
                             f"{', '.join(sorted(_WORLD_FIELDS))}")
        super().__init__(device=device, batch_size=torch.Size([int(num_envs)]))
        self.reward_mode = reward
        self.world = C.resolve_world(world, n_robots=n_robots, max_cycles=max_cycles, **world_fields)
        self.scenario = make_scenario(scenario, C.checked_noise(noise_std))
        self.contract = C.Contract(self.world, self.scenario, w, dtype=dtype, action_mode=action_mode,
                                   rho_scale=rho_scale, rho_limit=rho_limit, obs_slots=obs_slots)
        self.num_envs = int(num_envs)
        self.engine = SwarmEngine(self.world, self.scenario, w, n_envs=self.num_envs)
        self.ticks_per_step = int(ticks_per_step)
        self.group = group
        self.agent_names = [f"robot_{i}" for i in range(self.world.n_robots)]
        self.agent_names_to_indices_map = {a: i for i, a in enumerate(self.agent_names)}
        self.group_map = {group: list(self.agent_names)}
        self._np_dtype = self.contract.dtype
        self._dtype = _TORCH_DTYPE[self._np_dtype]
        self._seeds = [C.EpisodeSeeds() for _ in range(self.num_envs)]
        self._pending: list[int | None] = [None] * self.num_envs
        self._fires = np.zeros((self.num_envs, self.world.n_robots), dtype=np.bool_)
        self._group_batch = torch.Size([self.num_envs, self.world.n_robots])
        self.last_seeds: list[int] = []
        self._started = False
        self._rand_bounds: tuple = (None,)  # rand_action's (spec, low, high - low, high)
        self._make_specs()
        if seed is not None:
            self.set_seed(seed)

    @property
    def n_agents(self) -> int:
        """Robots per environment, N."""
        return self.world.n_robots

    def _make_specs(self) -> None:
        B, N, c = self.num_envs, self.world.n_robots, self.contract
        dt, dev, g = self._dtype, self.device, self.group

        def bounded(low: np.ndarray, high: np.ndarray, shape: tuple[int, ...]) -> Bounded:
            lo = torch.as_tensor(low.astype(self._np_dtype), device=dev).expand(shape).clone()
            hi = torch.as_tensor(high.astype(self._np_dtype), device=dev).expand(shape).clone()
            return Bounded(low=lo, high=hi, shape=shape, dtype=dt, device=dev)

        self.full_observation_spec = Composite(
            {g: Composite({"observation": bounded(c.obs_low, c.obs_high, (B, N, c.obs_size))},
                          shape=(B, N), device=dev),
             "state": bounded(c.state_low, c.state_high, (B, c.state_size))},
            shape=(B,), device=dev)
        self.full_action_spec = Composite(
            {g: Composite({"action": bounded(c.action_low, c.action_high, (B, N, 3))},
                          shape=(B, N), device=dev)}, shape=(B,), device=dev)
        self.full_reward_spec = Composite(
            {g: Composite({"reward": Unbounded(shape=(B, N, 1), dtype=dt, device=dev)},
                          shape=(B, N), device=dev)}, shape=(B,), device=dev)
        flag = Categorical(n=2, shape=(B, 1), dtype=torch.bool, device=dev)
        self.full_done_spec = Composite({"done": flag.clone(), "terminated": flag.clone(),
                                         "truncated": flag.clone()}, shape=(B,), device=dev)

    # ------------------------------------------------------------------ seeding
    def _set_seed(self, seed: int | None) -> None:
        """Env b's next episode gets seed ``seed + b`` and restarts its stream there; None
        restarts every stream from OS entropy."""
        if seed is None:
            self._seeds = [C.EpisodeSeeds() for _ in range(self.num_envs)]
            self._pending = [None] * self.num_envs
            return
        if isinstance(seed, np.integer):
            seed = int(seed)
        check_range("seed", seed, 0, integer=True)
        self._pending = [int(seed) + b for b in range(self.num_envs)]

    # ------------------------------------------------------------------ episode
    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        envs = None
        if tensordict is not None and "_reset" in tensordict.keys():
            mask = tensordict.get("_reset").reshape(self.num_envs).cpu().numpy()
            if self._started and not mask.any():  # nothing to reset: the current frame
                return self._output(reward=None, done=self.engine.dones)
            if not mask.all():
                envs = np.flatnonzero(mask)
        todo = range(self.num_envs) if envs is None else envs.tolist()
        seeds = [self._seeds[b].next(self._pending[b]) for b in todo]
        for b in todo:
            self._pending[b] = None
        e = self.engine
        if envs is None:
            e.reset(seeds)
            self.last_seeds = seeds
        else:
            # the others keep running on their own clocks; a restarted env begins its tick 0
            # inside the others' current tick (or here, if no tick is under way)
            e.reset(seeds, envs=envs)
            for b, s in zip(envs.tolist(), seeds, strict=True):
                self.last_seeds[b] = s
        self._fires[:] = e.state.fires if e.in_tick else e.begin_tick()
        self._started = True
        return self._output(reward=None, done=e.dones)

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        if not self._started or self.engine.done:
            raise RuntimeError("step() needs a running episode: call reset() first (every env's "
                               "episode ended at the last step, or none was started)")
        a = tensordict.get((self.group, "action")).detach()
        A = a.cpu().numpy() if a.device.type != "cpu" else a.numpy()
        C.check_finite_actions(A)  # NaN / inf: ValueError naming the env, the robot, the value
        x, y, rho = self._raw_actions(A)
        e = self.engine
        reward = np.zeros((self.num_envs, self.world.n_robots), dtype=np.float64)
        for _ in range(self.ticks_per_step):
            e.end_tick(x, y, rho)
            if e.done:
                self._fires[:] = False
                break
            fires = e.begin_tick()
            self._fires[:] = fires
            reward += cooperative_rewards(e, self.reward_mode, fires)
        return self._output(reward=reward, done=e.dones)

    def _output(self, reward: np.ndarray | None, done: np.ndarray | bool) -> TensorDictBase:
        B, c = self.num_envs, self.contract
        obs = np.empty((B, self.world.n_robots, c.obs_size), dtype=self._np_dtype)
        E.encode_observations(self.engine, self._fires, c.n_slots, obs)
        state = np.empty((B, c.state_size), dtype=self._np_dtype)
        E.encode_state(self.engine, self._fires, self.world.arena_side_m, state)
        agents = {"observation": torch.from_numpy(obs)}
        if reward is not None:
            agents["reward"] = torch.from_numpy(reward.astype(self._np_dtype)[..., None])
        flag = torch.from_numpy(np.broadcast_to(np.asarray(done, dtype=np.bool_), (B,)).reshape(B, 1).copy())
        dev = self.device
        if dev.type == "cpu":  # fresh CPU tensors of their specs' shapes: skip the constructor's
            # checks, as TorchRL's own GymLikeEnv._step does
            make, agents_td = TensorDict._new_unsafe, TensorDict._new_unsafe(agents, self._group_batch, dev)
        else:  # the checked constructor moves the CPU tensors over
            make, agents_td = TensorDict, TensorDict(agents, batch_size=self._group_batch, device=dev)
        return make({self.group: agents_td, "state": torch.from_numpy(state), "done": flag,
                     "terminated": torch.zeros_like(flag), "truncated": flag.clone()},
                    batch_size=self.batch_size, device=dev)

    def rand_action(self, tensordict: TensorDictBase | None = None) -> TensorDictBase:
        """A uniform random action for every robot of every env, written at ``(group,
        "action")`` into ``tensordict`` (or a new TensorDict of the action spec's layout).

        The values are exactly those of ``self.full_action_spec.rand()`` for the same state of
        torch's generator (one ``uniform_`` draw of the action's shape, scaled into [low, high]
        and clamped there, as ``Bounded.rand`` does); TorchRL's generic ``EnvBase.rand_action``
        walks the nested specs on every call, about a fifth of an ``env.step`` at 256 envs x 20
        robots. Used by ``env.rollout()`` without a policy and ``env.rand_step()``. As with any
        env that overrides it (TorchRL's ``TicTacToeEnv``), a ``TransformedEnv`` whose
        transforms change the action spec refuses to call it: draw from that env's own
        ``full_action_spec.rand()`` (or a ``RandomPolicy``) there."""
        spec = self.full_action_spec[self.group, "action"]
        if self._rand_bounds[0] is not spec:  # the box's low / high copy themselves on each read
            self._rand_bounds = (spec, spec.space.low, spec.space.high - spec.space.low, spec.space.high)
        _, low, span, high = self._rand_bounds
        draw = torch.zeros(spec.shape, dtype=spec.dtype, device=spec.device).uniform_()
        action = torch.clamp(draw * span + low, low, high)
        dev = self.device
        out = TensorDict._new_unsafe(
            {self.group: TensorDict._new_unsafe({"action": action}, self._group_batch, dev)},
            self.batch_size, dev)
        if tensordict is None:
            return out
        return tensordict.update(out)

    def _raw_actions(self, A: np.ndarray) -> np.ndarray:
        """float64[3, B, N] raw (x, y, rho) of the actions ``A`` [B, N, 3] clipped into the space
        (:meth:`swarm_ta_env.envs.contract.Contract.clip_to_raw`, shared with the PettingZoo
        env)."""
        return self.contract.clip_to_raw(A)


def make_env(num_envs: int, n_robots: int = 20, scenario: str | Scenario = "scenario1",
             w: float = 0.5, seed: int | None = None, device: str | torch.device = "cpu",
             **kwargs: Any) -> SwarmTorchRLEnv:
    """The native batched TorchRL env (module docstring).

    Args:
        num_envs: batch size B (>= 1). n_robots: N (>= 1). scenario: a built-in name or a
            ``Scenario``. w: weight of the global objective in [0, 1].
        seed: when given, ``set_seed(seed)`` (env b's first episode uses seed + b).
        device: where the output tensors live (the simulation runs on the CPU).
        **kwargs: ``dtype`` (np.float32 or np.float64), ``action_mode`` (``"normalized"`` or
            ``"raw"``), ``rho_scale``, ``rho_limit``, ``obs_slots``, ``ticks_per_step``,
            ``group`` (the agent group's key, default ``"robots"``), ``noise_std``,
            ``max_cycles`` (episode length in ticks), ``world`` (a ``WorldConfig``),
            ``reward`` (``"individual"``, ``"team"`` or ``"difference"``), and any
            ``WorldConfig`` field (``duration_s``, ``control``, ``comm_range_m``, ...).
    """
    return SwarmTorchRLEnv(num_envs, n_robots, scenario, w, seed=seed, device=device, **kwargs)
