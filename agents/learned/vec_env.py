"""SB3 VecEnv adapter over the batched engine, with parameter sharing.

Every robot of every environment is one VecEnv slot (slot i = env i // N, robot i % N), and
all slots share one policy. Training runs in ``sync`` control mode (every robot's loop fires
every ``control_period_s``, default 0.1 s = 10 ticks), so a VecEnv step is one control loop
of every robot::

    obs (at loop t) -> action -> genome; engine runs the ticks up to loop t + 1 (the
    in-between ticks keep the genomes) and measures -> reward = Pi(t + 1), obs (at loop t + 1)

An episode has ceil(n_ticks / period) loops and one transition fewer (599 for 60 s). At the
last loop the step returns done=True with ``infos[i]["terminal_observation"]`` (that loop's
observation), ``infos[i]["TimeLimit.truncated"] = True`` (every end is a time limit) and the
episode's swarm metrics ``mean_total`` / ``peak_total`` (the robots keep their genomes over
the last ticks); the returned obs is then the first loop of a fresh episode (auto-reset).

Why sync: a VecEnv steps every slot at once, while in the paper's ``async`` mode loops fire
at random times. Sync training gives every robot a transition at every step with no padding;
the trained policy is then evaluated in async mode through :func:`agents.loop.run_episodes`
(:class:`agents.learned.policy.LearnedPolicy`), with the SAME observation encoder
(:mod:`agents.learned.observation`). Consequence: in sync mode all robots in range broadcast
at the same tick, so a robot hears every robot in range (M = in range - 1); in async mode it
hears about half of them, and its neighbours' Pi are up to one loop old: the policy meets a
shifted M distribution at evaluation.

Seeding: :meth:`SwarmVecEnv.seed` stores a seed that the next reset applies: it restarts the
adapter's episode stream (``numpy.random.default_rng(seed)``), from which each episode draws
one engine seed per environment (and, with a :class:`LandscapeFamily`, each environment's f,
g and w, given to the engine by :meth:`SwarmEngine.set_landscapes`). A VecEnv step is three
engine calls: ``end_tick`` with the new genomes, ``run`` with those actions held over the
ticks between loops (:class:`swarm_ta_env.sim.ticks.Actions`, one compiled kernel), and
``begin_tick`` of the next loop; on a fixed scenario the adapter's trajectory equals a
:class:`SwarmEngine` loop's (tested).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices, VecEnvStepReturn

from agents.learned.landscapes import LandscapeFamily
from agents.learned.observation import (
    ActionSettings,
    ObservationHistory,
    ObservationSettings,
    encode_batch,
)
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.envs.rewards import check_reward_mode, cooperative_rewards
from swarm_ta_env.scenarios import Scenario, make_scenario
from swarm_ta_env.sim.engine import SwarmEngine
from swarm_ta_env.sim.ticks import Actions

SEED_LIMIT = 2**62
TRAIN_WORLD = WorldConfig(control="sync", control_period_s=0.1)


class SwarmVecEnv(VecEnv):
    """B environments x N robots as B * N VecEnv slots sharing one policy (sync mode).

    Args:
        scenario: a built-in name or a :class:`Scenario` whose f and g are GaussianMixture
            objects (ignored when ``landscapes`` is given).
        w: weight of g in Pi, in [0, 1] (ignored when ``landscapes`` is given).
        n_envs: environments B (>= 1); the VecEnv has B * world.n_robots slots.
        world: a sync-mode world (default: 60 s, 20 robots, loops every 0.1 s).
        observation / action: the encoder and action mapping (saved with trained models).
        landscapes: draw f, g, w per environment at every reset from this family.
        seed: seed of the episode stream until :meth:`seed` sets another (None: fresh entropy).
        reward_scale: reward = reward_scale * (the reward of mode ``reward``) at the robot's next loop.
        reward: ``"individual"`` (Pi_n, the paper's), ``"team"`` or ``"difference"``
            (:mod:`swarm_ta_env.envs.rewards`).
    """

    render_mode = None

    def __init__(self, scenario: str | Scenario = "scenario1", w: float = 0.5, n_envs: int = 8,
                 world: WorldConfig | None = None, *, observation: ObservationSettings | None = None,
                 action: ActionSettings | None = None, landscapes: LandscapeFamily | None = None,
                 seed: int | None = None, reward_scale: float = 1.0, reward: str = "individual") -> None:
        world = TRAIN_WORLD if world is None else world
        self.reward_mode = check_reward_mode(reward)
        if not isinstance(world, WorldConfig) or world.control != "sync":
            raise ValueError("the SB3 adapter needs a WorldConfig with control='sync' (got "
                             f"{getattr(world, 'control', world)!r}); evaluate in async mode "
                             "through agents.loop.run_episodes")
        check_range("n_envs", n_envs, 1, integer=True)
        check_range("reward_scale", reward_scale, 0, lo_open=True)
        scen = make_scenario("scenario1" if landscapes is not None else scenario)
        if not scen.compiled:
            raise ValueError("the SB3 adapter needs a scenario whose f and g are GaussianMixture "
                             f"objects; {scen.name!r} uses Python callables")
        self.world = world
        self.scenario = scen
        self.w = float(w)
        self.landscapes = landscapes
        self.observation = observation or ObservationSettings()
        self.action = action or ActionSettings()
        self.reward_scale = float(reward_scale)
        engine_scen = scen if landscapes is None else scen.with_noise(landscapes.noise_std)
        self.engine = SwarmEngine(world, engine_scen, w, int(n_envs))
        self.n_envs, self.n_robots = self.engine.n_envs, self.engine.n_robots
        self.period = world.control_period_ticks
        self.n_loops = math.ceil(world.n_ticks / self.period)
        if self.n_loops < 2:
            raise ValueError(f"an episode needs at least two control loops; duration_s "
                             f"{world.duration_s:g} with control_period_s {world.control_period_s:g} has "
                             f"{self.n_loops}")
        B = self.n_envs
        self._w = np.full(B, self.w)
        if landscapes is None:
            self.ftab = np.tile(scen.f.table, (B, 1, 1))
            self.gtab = np.tile(scen.g.table, (B, 1, 1))
        else:
            self.ftab = np.zeros((B, landscapes.max_f_bumps, 3))
            self.gtab = np.zeros((B, landscapes.max_g_bumps, 3))
        self.memory = ObservationHistory(B, self.n_robots, self.observation.history)
        self._y = np.ones((B, self.n_robots))
        self._rho = np.zeros((B, self.n_robots))
        self.loop_index = 0
        self.episode_seeds: list[int] = []
        self._stream = np.random.default_rng(self._fresh_seed() if seed is None else int(seed))
        self._pending_seed: int | None = None
        self._actions: np.ndarray | None = None
        obs_space = spaces.Box(-np.inf, np.inf, (self.observation.size,), np.float32)
        act_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        super().__init__(B * self.n_robots, obs_space, act_space)

    # ------------------------------------------------------------------ seeding
    @staticmethod
    def _fresh_seed() -> int:
        return int(np.random.SeedSequence().entropy % (2**32))

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Store ``seed`` for the next reset (None: fresh entropy); return, per slot, the engine
        seed its environment will get in the first episode after that reset."""
        seed = self._fresh_seed() if seed is None else int(seed)
        if seed < 0:
            raise ValueError(f"seed must be a non-negative integer, got {seed}")
        self._pending_seed = seed
        env_seeds = np.random.default_rng(seed).integers(0, SEED_LIMIT, size=self.n_envs)
        return [int(s) for s in np.repeat(env_seeds, self.n_robots)]

    # ------------------------------------------------------------------ episodes
    def reset(self) -> np.ndarray:
        """Start new episodes in every environment (applying a stored seed); return the first
        loop's observations, float32[B * N, size]."""
        if self._pending_seed is not None:
            self._stream = np.random.default_rng(self._pending_seed)
            self._pending_seed = None
        self._actions = None  # a pending step_async is cancelled
        self._start_episodes()
        return self._observe()

    def _start_episodes(self) -> None:
        B = self.n_envs
        seeds = self._stream.integers(0, SEED_LIMIT, size=B)
        if self.landscapes is not None:
            for b in range(B):
                ftab, gtab, w = self.landscapes.sample(self._stream)
                self.ftab[b], self.gtab[b] = ftab, gtab
                self._w[b] = w
            self.engine.set_landscapes(self.ftab, self.gtab, self._w)
        self.episode_seeds = [int(s) for s in seeds]
        self.engine.reset(self.episode_seeds)
        self.engine.begin_tick()
        self.loop_index = 0
        self.memory.reset()

    @property
    def tick(self) -> int:
        """Ticks completed in the current episodes."""
        return self.engine.tick

    def _observe(self) -> np.ndarray:
        e = self.engine
        obs = encode_batch(e.state.fires, e.genomes, e.pi, e.inbox_count, e.inbox_messages,
                           self.memory, self.observation)
        return obs.reshape(self.num_envs, -1)

    def _run_to(self, stop: int, begin_stop: bool, new_x: np.ndarray) -> None:
        """End the current tick with genomes ``new_x``, hold them over the ticks up to ``stop``
        and, when ``begin_stop``, begin tick ``stop`` (measure and broadcast: the next loop)."""
        e = self.engine
        new_x = np.ascontiguousarray(new_x, dtype=np.float64)
        e.end_tick(new_x, self._y, self._rho)
        e.run(Actions(new_x, self._y, self._rho), until=stop)
        if begin_stop:
            e.begin_tick()

    # ------------------------------------------------------------------ stepping
    def step_async(self, actions: np.ndarray) -> None:
        """Take one action per slot (float[B * N, 1] or float[B * N], in [-1, 1])."""
        a = np.asarray(actions, dtype=np.float64)
        if a.size != self.num_envs or a.ndim not in (1, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 1), got {a.shape}")
        self._actions = a.reshape(self.n_envs, self.n_robots)

    def step_wait(self) -> VecEnvStepReturn:
        """Apply the actions, run to every robot's next loop; (obs, rewards, dones, infos)."""
        if self._actions is None:
            raise RuntimeError("step_wait called without step_async")
        new_x = self.action.to_genomes(self.engine.genomes, self._actions)
        self._actions = None
        self._run_to(self.tick + self.period, True, new_x)
        self.loop_index += 1
        rewards = (self.reward_scale * self.loop_rewards()).astype(np.float32).reshape(-1)
        obs = self._observe()
        if self.loop_index < self.n_loops - 1:
            return obs, rewards, np.zeros(self.num_envs, dtype=bool), [{} for _ in range(self.num_envs)]
        self._run_to(self.world.n_ticks, False, self.engine.genomes.copy())
        m = self.episode_metrics()
        per_env = [{"mean_total": float(m["mean_total"][b]), "peak_total": float(m["peak_total"][b])}
                   for b in range(self.n_envs)]
        infos = [{"terminal_observation": obs[i], "TimeLimit.truncated": True,
                  **per_env[i // self.n_robots]} for i in range(self.num_envs)]
        self._start_episodes()
        return self._observe(), rewards, np.ones(self.num_envs, dtype=bool), infos

    def loop_rewards(self) -> np.ndarray:
        """float64[B, N] rewards of the loop just measured (every robot fires in sync mode):
        Pi itself for ``"individual"``, else :func:`swarm_ta_env.envs.rewards.cooperative_rewards`."""
        e = self.engine
        if self.reward_mode == "individual":
            return e.pi
        return cooperative_rewards(e, self.reward_mode, e.state.fires)

    def episode_metrics(self) -> dict[str, np.ndarray]:
        """SPEC section 5 metrics of each environment's episode so far (arrays of length B)."""
        return self.engine.episode_metrics()

    def current_landscapes(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """(f table, g table, w) of each environment's current episode."""
        return [(self.ftab[b].copy(), self.gtab[b].copy(), float(self._w[b]))
                for b in range(self.n_envs)]

    def close(self) -> None:
        """Nothing to release (no subprocesses)."""

    # ------------------------------------------------------------------ VecEnv attribute API
    # Slots are robots of shared environments: attributes and methods belong to the adapter,
    # so every slot reports the same value and a method runs once for all requested slots.
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        value = getattr(self, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        setattr(self, attr_name, value)

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None,
                   **method_kwargs: Any) -> list[Any]:
        result = getattr(self, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]


def measure_adapter_throughput(n_envs: int = 32, steps: int = 600, seed: int = 0,
                               landscapes: LandscapeFamily | None = None) -> dict[str, float]:
    """Robot transitions per second of the adapter alone (uniform random actions, no network):
    ``steps`` VecEnv steps of ``n_envs`` x 20 robots after one warm-up episode start."""
    check_range("steps", steps, 1, integer=True)
    env = SwarmVecEnv(n_envs=n_envs, landscapes=landscapes, seed=seed)
    rng = np.random.default_rng(seed)
    env.reset()
    env.step(rng.uniform(-1, 1, (env.num_envs, 1)))  # compile / warm up
    actions = rng.uniform(-1, 1, (steps, env.num_envs, 1)).astype(np.float32)
    t0 = time.perf_counter()
    for k in range(steps):
        env.step(actions[k])
    elapsed = time.perf_counter() - t0
    return {"transitions_per_s": steps * env.num_envs / elapsed, "slots": float(env.num_envs),
            "steps": float(steps), "seconds": elapsed}
