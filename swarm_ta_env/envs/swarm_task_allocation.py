"""PettingZoo ParallelEnv ``swarm_task_allocation_v0``: a thin adapter over :class:`SwarmEngine`.

The env owns no dynamics: every call translates dicts of per-robot actions into the engine's
``end_tick`` arrays and the engine's state views into per-robot observations (SPEC sections
1, 2 and 5) through the encoder shared with the native TorchRL env
(:mod:`swarm_ta_env.envs.encoding`). One env is one engine environment (``n_envs = 1``).
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.envs import contract as C
from swarm_ta_env.envs import encoding as E
from swarm_ta_env.envs.contract import ACTION_FIELDS
from swarm_ta_env.envs.encoding import N_OWN, N_SLOT, observation_size, state_size
from swarm_ta_env.envs.rewards import check_reward_mode, cooperative_rewards
from swarm_ta_env.scenarios import Scenario, make_scenario
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.engine import SwarmEngine

__all__ = ["SwarmTaskAllocationEnv", "decode_observation", "env", "observation_size", "parallel_env",
           "raw_env", "state_size"]


def decode_observation(obs: np.ndarray, n_robots: int, obs_slots: int | None = None) -> dict[str, Any]:
    """Split one robot's flat observation into named parts.

    Returns ``x`` (own genome), ``pi`` (own last Pi), ``y`` (+1 / -1), ``rho`` (floats),
    ``acting`` (bool), ``n_neighbours`` (int, M), ``messages`` float64[obs_slots, 4] of
    (x_m, Pi_m, y_m, rho_m) in inbox slot order (zero rows where not valid) and ``valid``
    bool[obs_slots] (``obs_slots`` defaults to n_robots - 1).
    """
    obs = np.asarray(obs, dtype=np.float64)
    n_robots = int(n_robots) if isinstance(n_robots, np.integer) else n_robots
    check_range("n_robots", n_robots, 1, integer=True)
    slots = int(n_robots) - 1 if obs_slots is None else int(obs_slots)
    size = observation_size(int(n_robots), slots)
    if obs.shape != (size,):
        raise ValueError(f"an observation of {n_robots} robots has shape ({size},), got {obs.shape}")
    rows = obs[N_OWN:].reshape(slots, N_SLOT)
    return {"x": float(obs[0]), "pi": float(obs[1]), "y": float(obs[2]), "rho": float(obs[3]),
            "acting": bool(obs[4] != 0.0), "n_neighbours": int(obs[5]),
            "messages": rows[:, :4], "valid": rows[:, 4] != 0.0}


class SwarmTaskAllocationEnv(ParallelEnv):
    """Task allocation in a robot swarm (SPEC; paper §4-5) as a PettingZoo ParallelEnv.

    N robots wander a square arena; each has its own control loop (async: Exp(0.1 s) loop
    lengths; sync: every ``control_period_s``). One ``step()`` is one physics tick of ``dt_s``
    seconds. At a tick, the robots whose loop fires have just measured Pi_n = (1 - w) f(x_n) +
    w g(local mean genome) and broadcast (x_n, Pi_n, y_n, rho_n); their observation shows their
    inbox, and their action sets their new genome x_n and message fields (y_n, rho_n).

    ==================  ===========================================================================
    Agents              ``robot_0`` .. ``robot_{N-1}``, all live until the episode is truncated
    Action (per robot)  ``Box(dtype, (3,))``. ``action_mode="normalized"`` (default): [-1, 1]^3,
                        x = (a_x + 1) / 2, y = sign(a_y) (>= 0 means +1), rho = a_rho rho_scale.
                        ``"raw"``: [x, y, rho] with x in [0, 1], y in [-1, 1] (>= 0 means +1), rho
                        in [-rho_limit, rho_limit]. Applied only when the robot's loop fires this
                        tick; others are read, validated, ignored.
    Observation         ``Box(dtype, (6 + 5 S,))``, S = ``obs_slots``: [0] own genome x in [0, 1], [1]
                        own last Pi, [2] own y in {-1, +1}, [3] own rho, [4] acting (1.0 if the loop
                        fires this tick), [5] M = messages in the inbox in [0, N-1], then S slots
                        (x_m, Pi_m, y_m, rho_m, valid) in inbox slot order; slots s >= M, and
                        beyond the engine's inbox capacity, are all zero.
                        :func:`decode_observation` splits it into named parts.
    Bounds              finite for Gaussian-mixture scenarios (all built-in ones): Pi within the
                        range of (1 - w) f + w g on [0, 1] +- 8.5 noise_std (the engine's normals
                        never exceed 8.3 std), and 0; rho within +-rho_limit (raw) or +-rho_scale
                        (normalized). Callable f or g: Pi unbounded. See :mod:`~.encoding`.
    State               ``state()``: ``Box(dtype, (9 N,))``, robot-major; robot n's 9 entries are
                        (x, Pi, y, rho, acting, pos_x / side, pos_y / side, cos heading, sin
                        heading), same bounds as the observation's (positions in [0, 1]).
    Reward              paid to the robots whose loop fires in the new tick, 0.0 for the others;
                        by ``reward``: ``"individual"`` (default, the paper's) Pi_n just measured
                        (the robot's own noisy fitness; SPEC section 2); ``"team"`` T = mean over
                        all N robots of the noise-free local reward P_m = (1 - w) f(x_m) +
                        w g(xbar_m), the same for every robot; ``"difference"`` D_n = G - G_{-n},
                        G = sum_m P_m, = P_n + w sum over robots m that hear n of
                        [g(xbar_m) - g(xbar_m without n)] (:mod:`swarm_ta_env.envs.rewards`).
    Termination         never; truncation for every robot after round(duration_s / dt_s) steps
                        (= ``max_cycles`` when given).
    Infos               ``acting`` (bool), ``n_neighbours`` (int, M), ``n_in_range`` (int, robots in
                        range at the robot's last loop, itself included; 0 before its first loop).
    ==================  ===========================================================================

    With ``dtype=np.float64, action_mode="raw"``, observations and rewards are exact float64
    copies of the engine's state (bit for bit what the env gave before these options existed),
    so a policy driven through this env acts exactly as the same policy driven on the engine.
    float32 observations are those values rounded to float32; rewards are Python floats.

    Arguments (``None`` for a world field keeps the value of ``world``, whose defaults are the
    SPEC's):

    ====================  ==========  ==============================================================
    ``n_robots``          20          robots N (>= 1)
    ``scenario``          scenario1   a built-in name (``scenario_names()``) or a ``Scenario``
    ``w``                 0.5         weight of the global objective, in [0, 1]
    ``comm_range_m``      0.5         communication range, metres (>= 0)
    ``noise_std``         None        measurement-noise std; None keeps the scenario's
    ``duration_s``        60.0        episode length, seconds (>= dt_s)
    ``max_cycles``        None        episode length in steps (>= 1), instead of ``duration_s``
    ``dt_s``              0.01        physics tick, seconds, in (0, 1]
    ``control``           async       ``"async"`` (Exp loop lengths) or ``"sync"``
    ``control_period_s``  0.1         loop period in sync mode, seconds (whole number of ticks)
    ``message_model``     inbox       ``"inbox"`` or ``"snapshot"`` (SPEC section 2)
    ``world``             None        a ``WorldConfig`` with every other world field
    ``dtype``             np.float32  dtype of the observation, state and action spaces (or float64)
    ``action_mode``       normalized  ``"normalized"`` or ``"raw"`` (see Action)
    ``rho_scale``         5.0         rho of a normalized a_rho = 1, > 0 (sized from Algorithm 4)
    ``rho_limit``         1e6         bound of the raw rho action, > 0
    ``obs_slots``         N - 1       message slots per observation, in [0, N - 1]
    ``render_mode``       None        None, ``"human"`` or ``"rgb_array"``
    ``reward``            individual  ``"individual"``, ``"team"`` or ``"difference"`` (see Reward)
    ``clip_actions``      False       clip out-of-space actions instead of raising
    ``record_series``     False       keep L, G, F, xbar per tick in ``env.unwrapped.engine``
    ``record_genomes``    False       keep every genome per tick (``engine.state.traj``)
    ====================  ==========  ==============================================================

    Seeding follows Gymnasium: ``reset(seed=s)`` starts the same episode for ``s`` as ever (its
    engine seed is ``s``, kept in ``last_seed``); each later ``reset()`` without a seed takes
    the next seed of a stream derived from ``s``, so a sequence of episodes is reproducible;
    ``reset()`` before any seed draws from OS entropy.
    """

    metadata: ClassVar[dict[str, Any]] = {
        "name": "swarm_task_allocation_v0", "render_modes": ["human", "rgb_array"],
        "render_fps": 10, "is_parallelizable": True}

    def __init__(self, n_robots: int | None = None, scenario: str | Scenario = "scenario1",
                 w: float = 0.5, comm_range_m: float | None = None, noise_std: float | None = None,
                 duration_s: float | None = None, dt_s: float | None = None,
                 control: str | None = None, control_period_s: float | None = None,
                 message_model: str | None = None, render_mode: str | None = None,
                 clip_actions: bool = False, rho_limit: float = C.DEFAULT_RHO_LIMIT,
                 world: WorldConfig | None = None, record_series: bool = False,
                 record_genomes: bool = False, *, dtype: Any = np.float32,
                 action_mode: str = "normalized", rho_scale: float = C.DEFAULT_RHO_SCALE,
                 max_cycles: int | None = None, obs_slots: int | None = None,
                 reward: str = "individual") -> None:
        if world is not None and not isinstance(world, WorldConfig):
            raise ValueError(f"world must be a WorldConfig or None, got {type(world).__name__}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            allowed = ", ".join(map(repr, self.metadata["render_modes"]))
            raise ValueError(f"render_mode must be None or one of {allowed}, got {render_mode!r}")
        if not isinstance(clip_actions, bool):
            raise ValueError(f"clip_actions must be True or False, got {clip_actions!r}")
        self.world = C.resolve_world(world, n_robots=n_robots, comm_range_m=comm_range_m,
                                   duration_s=duration_s, dt_s=dt_s, control=control,
                                   control_period_s=control_period_s, message_model=message_model,
                                   max_cycles=max_cycles)
        self.scenario = make_scenario(scenario, C.checked_noise(noise_std))
        self.contract = C.Contract(self.world, self.scenario, w, dtype=dtype, action_mode=action_mode,
                                 rho_scale=rho_scale, rho_limit=rho_limit, obs_slots=obs_slots)
        self.engine = SwarmEngine(self.world, self.scenario, w, n_envs=1,
                                  record_series=record_series or render_mode is not None,
                                  record_genomes=record_genomes)
        self.render_mode = render_mode
        self.reward_mode = check_reward_mode(reward)
        self.clip_actions = clip_actions
        self.rho_limit = self.contract.rho_limit
        self.dtype = self.contract.dtype
        self.action_mode = self.contract.action_mode
        self.last_seed: int | None = None
        self._seeds = C.EpisodeSeeds()

        N = self.world.n_robots
        self.possible_agents = [f"robot_{i}" for i in range(N)]
        self.agents = self.possible_agents[:]
        self._agent_set = frozenset(self.possible_agents)
        self._observation_spaces = {a: self.contract.observation_space() for a in self.possible_agents}
        self._action_spaces = {a: self.contract.action_space() for a in self.possible_agents}
        self.state_space = self.contract.state_space()
        self._act_low, self._act_high = self.contract.space_low, self.contract.space_high

        self._obs_buf = np.zeros((1, N, self.contract.obs_size), dtype=self.dtype)  # filled in place
        self._fires = np.zeros((1, N), dtype=np.bool_)
        self._started = False
        self._renderer: Any = None

    def observation_space(self, agent: str) -> spaces.Box:
        """The (cached) observation space of ``agent``."""
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The (cached) action space of ``agent``."""
        return self._action_spaces[agent]

    def state(self) -> np.ndarray:
        """The global state (layout in the class docstring), a fresh ``dtype`` array."""
        if not self._started:
            raise RuntimeError("call reset() before state()")
        out = np.empty((1, self.contract.state_size), dtype=self.dtype)
        return E.encode_state(self.engine, self._fires, self.world.arena_side_m, out)[0]

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Start an episode (``options`` is accepted and ignored); return observations and infos
        of tick 0. ``seed`` is a non-negative integer; None continues the seed stream (see the
        class docstring)."""
        self.last_seed = self._seeds.next(seed)
        self.engine.reset([self.last_seed])
        self._fires[:] = self.engine.begin_tick()
        self.agents = self.possible_agents[:]
        self._started = True
        return self._observations(), self._infos()

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, float],
                                                   dict[str, bool], dict[str, bool], dict[str, dict]]:
        """Apply the acting robots' actions, run the next tick; see the class docstring."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        if not self.agents:
            raise RuntimeError("step() called after the episode ended (every robot is truncated); "
                               "call reset() to start a new episode")
        At = self.contract.clip_to_raw(self._parse_actions(actions))  # float64[3, N]
        self.engine.end_tick(At[0:1], At[1:2], At[2:3])
        agents = self.agents
        if self.engine.done:
            self._fires[:] = False
            obs, infos = self._observations(), self._infos()
            rewards = dict.fromkeys(agents, 0.0)
            terminations = dict.fromkeys(agents, False)
            truncations = dict.fromkeys(agents, True)
            self.agents = []
            return obs, rewards, terminations, truncations, infos
        fires = self._fires
        fires[:] = self.engine.begin_tick()
        paid = cooperative_rewards(self.engine, self.reward_mode, fires)[0]
        rewards = dict(zip(agents, paid.tolist(), strict=True))
        return (self._observations(), rewards, dict.fromkeys(agents, False),
                dict.fromkeys(agents, False), self._infos())

    # ------------------------------------------------------------------ translation
    def _parse_actions(self, actions: dict[str, Any]) -> np.ndarray:
        """float64[N, 3] of the actions in agent order, validated: finite, and inside the space
        unless ``clip_actions`` (then :meth:`Contract.clip_to_raw` clips them)."""
        agents = self.possible_agents
        if not isinstance(actions, dict):
            raise ValueError(f"actions must be a dict from agent name to a 3-vector "
                             f"({self.action_mode} [x, y, rho]), got {type(actions).__name__}")
        if actions.keys() != self._agent_set:
            missing = [a for a in agents if a not in actions]
            if missing:
                raise ValueError(f"action of {missing[0]} is missing: step() needs an action for every "
                                 f"live robot ({len(missing)} missing)")
            extra = sorted(str(a) for a in actions if a not in self._agent_set)
            raise ValueError(f"action given for unknown agent {extra[0]!r}; agents are robot_0 .. "
                             f"robot_{len(agents) - 1}")
        try:
            A = np.array([actions[a] for a in agents], dtype=np.float64)
        except (ValueError, TypeError):
            A = None
        if A is None or A.shape != (len(agents), 3):
            self._raise_bad_shape(actions)
        ok = (A >= self._act_low) & (A <= self._act_high)  # False for NaN
        if not ok.all():
            finite = np.isfinite(A).all(axis=1)
            if not finite.all():
                i = int(np.argmin(finite))
                raise ValueError(f"action of {agents[i]} must be finite, got {A[i].tolist()}")
            if not self.clip_actions:
                i, j = (int(v) for v in np.argwhere(~ok)[0])
                raise ValueError(
                    f"action of {agents[i]} has {ACTION_FIELDS[j]} = {float(A[i, j])!r} outside "
                    f"[{self._act_low[j]:g}, {self._act_high[j]:g}] ({self.action_mode} action "
                    "[x, y, rho]); pass clip_actions=True to clip actions into the space")
        return A  # out-of-space entries (clip_actions) are clipped by Contract.clip_to_raw

    def _raise_bad_shape(self, actions: dict[str, Any]) -> None:
        for a in self.possible_agents:
            try:
                v = np.asarray(actions[a], dtype=np.float64)
            except (ValueError, TypeError) as exc:
                raise ValueError(f"action of {a} must be 3 numbers [x, y, rho], got {actions[a]!r}") from exc
            if v.shape != (3,):
                raise ValueError(f"action of {a} must have shape (3,) [x, y, rho], got shape {v.shape}")
        raise ValueError("actions must each have shape (3,) [x, y, rho]")

    def _observations(self) -> dict[str, np.ndarray]:
        """Fill the [1, N, D] buffer from the engine, hand out rows of one fresh copy."""
        E.encode_observations(self.engine, self._fires, self.contract.n_slots, self._obs_buf)
        return dict(zip(self.agents, self._obs_buf[0].copy(), strict=True))

    def _infos(self) -> dict[str, dict[str, Any]]:
        e = self.engine
        rows = zip(self.possible_agents, self._fires[0].tolist(), e.inbox_count[0].tolist(),
                   e.n_in_range[0].astype(np.int64).tolist(), strict=True)
        return {a: {"acting": f, "n_neighbours": m, "n_in_range": r} for a, f, m, r in rows}

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """Draw the arena (see :mod:`swarm_ta_env.envs.render`): ``"rgb_array"`` returns uint8[H, W, 3],
        ``"human"`` updates a window and returns None."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called with render_mode=None; pass render_mode="
                                  "'human' or 'rgb_array' to the env")
            return None
        if not self._started:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from swarm_ta_env.envs.render import SwarmRenderer

            self._renderer = SwarmRenderer(self.render_mode, self.world, self.scenario,
                                           fps=self.metadata["render_fps"])
        e = self.engine
        tick = e.tick
        return self._renderer.draw(
            positions=e.positions[0], headings=e.headings[0], genomes=e.genomes[0],
            xbar=e.state.series[0, L.S_XBAR, : tick + 1], time_s=e.time_s)

    def close(self) -> None:
        """Close the render window / figure, if any."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def parallel_env(**kwargs: Any) -> SwarmTaskAllocationEnv:
    """The ParallelEnv; keyword arguments as :class:`SwarmTaskAllocationEnv`."""
    return SwarmTaskAllocationEnv(**kwargs)


def raw_env(**kwargs: Any) -> AECEnv:
    """The AEC version (``parallel_to_aec`` of :func:`parallel_env`)."""
    return parallel_to_aec(parallel_env(**kwargs))


def env(**kwargs: Any) -> AECEnv:
    """The AEC version, with PettingZoo's order-enforcing wrapper (same as :func:`raw_env`)."""
    return raw_env(**kwargs)
