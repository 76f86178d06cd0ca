"""The batched engine: B independent environments of N robots, stepped tick by tick.

:class:`SwarmEngine` owns the packed state arrays (:class:`EngineState`) and drives the
compiled kernels of :mod:`swarm_ta_env.kernels`. A tick is split where the controller acts::

    engine.reset(seeds)                    # one seed per environment
    while not engine.done:
        fires = engine.begin_tick()        # bool[B, N]: robots whose loop fires now
        x, y, rho = my_policy(engine)      # read engine.genomes, engine.pi, engine.inbox_...
        engine.end_tick(x, y, rho)         # float[B, N]; only the firing entries are read
    results = engine.episode_metrics()

Every adapter (PettingZoo, SB3, the rule-based runner) is a thin layer on these calls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_ta_env import batch_kernels as K
from swarm_ta_env import layout as L
from swarm_ta_env.config import WorldConfig, check_range
from swarm_ta_env.metrics import episode_metrics
from swarm_ta_env.rng import seed_states
from swarm_ta_env.scenarios import GaussianMixture, Scenario, make_scenario

_EMPTY_TABLE = np.zeros((1, 3), dtype=np.float64)


def build_params(world: WorldConfig, scenario: Scenario, w: float) -> np.ndarray:
    """The float64 parameter vector the kernels read (indices in :mod:`layout`)."""
    P = np.zeros(L.N_PARAMS, dtype=np.float64)
    P[L.P_SIDE] = world.arena_side_m
    P[L.P_SPEED] = world.speed_m_s
    P[L.P_OMEGA] = world.turn_rate_rad_s
    P[L.P_SENSE_R] = world.sense_range_m
    P[L.P_SENSE_COS] = math.cos(math.radians(world.sense_half_angle_deg))
    P[L.P_FWD_MEAN] = world.forward_mean_s
    P[L.P_TURN_MAX] = world.turn_max_s
    P[L.P_COMM_R] = world.comm_range_m
    P[L.P_DT] = world.dt_s
    P[L.P_LOOP_MEAN] = world.loop_mean_s
    P[L.P_SYNC] = 1.0 if world.control == "sync" else 0.0
    P[L.P_PERIOD_TICKS] = world.control_period_ticks
    P[L.P_SNAPSHOT] = 1.0 if world.message_model == "snapshot" else 0.0
    P[L.P_NOISE] = scenario.noise_std
    P[L.P_W] = w
    P[L.P_INIT_LO], P[L.P_INIT_HI] = world.init_genome_low, world.init_genome_high
    reach = max(world.comm_range_m, world.sense_range_m)
    max_cells = 2 * math.ceil(math.sqrt(world.n_robots)) + 1
    ncx = max_cells if reach <= 0 else int(min(max(1, math.floor(world.arena_side_m / reach)), max_cells))
    P[L.P_NCX] = ncx
    P[L.P_CELL_W] = world.arena_side_m / ncx
    return P


@dataclass
class EngineState:
    """All arrays of a batch (B environments, N robots, C inbox slots, T = ticks + 1).

    robots: float64[B, N_FIELDS, N], fields named in :mod:`layout`; fires: bool[B, N];
    rng: uint64[B, 4] engine streams; inbox_n: int32[B, N] messages held (M);
    inbox_src: int32[B, N, C] sender of each slot; inbox_msg: float64[B, N, C, 4] (x, Pi, y, rho);
    last_bcast: float64[B, N, 4]; has_bcast: bool[B, N]; metrics: float64[B, N_METRICS];
    series: float64[B, S, T] (F, and L, G, xbar when recorded); traj: float64[B, T or 0, N];
    cell_start / cell_items / cell_of / buf: neighbour-grid scratch.
    """

    robots: np.ndarray
    fires: np.ndarray
    rng: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    cell_of: np.ndarray
    inbox_n: np.ndarray
    inbox_src: np.ndarray
    inbox_msg: np.ndarray
    last_bcast: np.ndarray
    has_bcast: np.ndarray
    buf: np.ndarray
    metrics: np.ndarray
    series: np.ndarray
    traj: np.ndarray

    @classmethod
    def allocate(cls, n_envs: int, world: WorldConfig, ncell: int, n_cols: int,
                 record_series: bool, record_genomes: bool) -> EngineState:
        B, N, C = n_envs, world.n_robots, world.resolved_inbox_capacity
        return cls(
            robots=np.zeros((B, L.N_FIELDS, N)),
            fires=np.zeros((B, N), dtype=np.bool_),
            rng=np.zeros((B, 4), dtype=np.uint64),
            cell_start=np.zeros((B, ncell + 1), dtype=np.int32),
            cell_items=np.zeros((B, N), dtype=np.int32),
            cell_of=np.zeros((B, N), dtype=np.int32),
            inbox_n=np.zeros((B, N), dtype=np.int32),
            inbox_src=np.zeros((B, N, C), dtype=np.int32),
            inbox_msg=np.zeros((B, N, C, L.N_MSG)),
            last_bcast=np.zeros((B, N, L.N_MSG)),
            has_bcast=np.zeros((B, N), dtype=np.bool_),
            buf=np.zeros((B, N), dtype=np.int32),
            metrics=np.zeros((B, L.N_METRICS)),
            series=np.zeros((B, 4 if record_series else 1, n_cols)),
            traj=np.zeros((B, n_cols if record_genomes else 0, N)),
        )


class SwarmEngine:
    """B independent swarms stepped in lockstep by the compiled kernels.

    Args:
        world: arena, motion, control loops and messages (:class:`WorldConfig`).
        scenario: a built-in name (see :func:`make_scenario`) or a :class:`Scenario`.
        w: weight of the global objective in Pi_n = (1 - w) f + w g, in [0, 1].
        n_envs: batch size B (>= 1).
        record_series: keep L(t), G(t), xbar(t) as well as F(t) for every tick.
        record_genomes: keep every genome at every tick (``traj``, for Fig. 8-style plots).
    """

    def __init__(self, world: WorldConfig | None = None, scenario: str | Scenario = "scenario1",
                 w: float = 0.5, n_envs: int = 1, *, record_series: bool = False,
                 record_genomes: bool = False) -> None:
        self.world = world if world is not None else WorldConfig()
        if not isinstance(self.world, WorldConfig):
            raise ValueError(f"world must be a WorldConfig, got {type(self.world).__name__}")
        self.scenario = make_scenario(scenario)
        check_range("w", w, 0, 1)
        check_range("n_envs", n_envs, 1, integer=True)
        self.w = float(w)
        self.n_envs = int(n_envs)
        self.n_robots = self.world.n_robots
        self.n_ticks = self.world.n_ticks
        self.params = build_params(self.world, self.scenario, self.w)
        self.compiled = self.scenario.compiled
        f, g = self.scenario.f, self.scenario.g
        self.ftab = f.table if isinstance(f, GaussianMixture) else _EMPTY_TABLE
        self.gtab = g.table if isinstance(g, GaussianMixture) else _EMPTY_TABLE
        ncx = int(self.params[L.P_NCX])
        self.state = EngineState.allocate(self.n_envs, self.world, ncx * ncx, self.n_ticks + 1,
                                          record_series, record_genomes)
        self._g_buf = np.zeros(self.n_envs)
        one = self.n_envs == 1  # serial kernels: a parallel launch costs more than one env's tick
        self._reset_k = K.reset_one if one else K.reset_batch
        self._begin_k = K.begin_tick_one if one else K.begin_tick_batch
        self._broadcast_k = K.broadcast_one if one else K.broadcast_batch
        self._apply_k = K.apply_one if one else K.apply_batch
        self._record_k = K.record_one if one else K.record_batch
        self._end_k = K.end_tick_one if one else K.end_tick_batch
        self.tick = 0
        self.seeds: list[int] = []
        self._in_tick = False
        self._ready = False

    # ------------------------------------------------------------------ stepping
    def reset(self, seeds: int | list[int] | np.ndarray) -> None:
        """Start new episodes; ``seeds`` has one non-negative integer per environment."""
        seeds = [int(seeds)] if np.isscalar(seeds) else [int(s) for s in seeds]
        if len(seeds) != self.n_envs:
            raise ValueError(f"reset needs {self.n_envs} seeds (one per environment), got {len(seeds)}")
        s = self.state
        s.rng[:], _ = seed_states(seeds)
        self.seeds = seeds
        self._reset_k(s.robots, self.params, s.rng, s.cell_start, s.cell_items, s.cell_of,
                      s.inbox_n, s.has_bcast, s.metrics, self.ftab, self.compiled)
        if not self.compiled:
            s.robots[:, L.F_CACHE, :] = self._f(s.robots[:, L.GENOME, :])
        s.series[:] = 0.0
        s.fires[:] = False
        self.tick = 0
        self._in_tick = False
        self._ready = True
        self._record()

    def begin_tick(self) -> np.ndarray:
        """Move the robots, fire control loops, measure Pi and deliver messages; return the
        bool[B, N] mask of robots whose loop fires (a view, valid until :meth:`end_tick`)."""
        if not self._ready or self._in_tick or self.done:
            raise RuntimeError("begin_tick needs a reset engine, an ended previous tick and ticks left")
        s = self.state
        self._begin_k(s.robots, self.params, self.tick, s.fires, s.rng, s.cell_start,
                           s.cell_items, s.cell_of, s.inbox_n, s.inbox_src, s.inbox_msg,
                           s.last_bcast, s.has_bcast, s.buf, self.ftab, self.gtab, self.compiled,
                           s.metrics)
        if not self.compiled:
            self._measure_in_python()
            self._broadcast_k(s.robots, self.params, s.fires, s.cell_start, s.cell_items,
                              s.inbox_n, s.inbox_src, s.inbox_msg, s.last_bcast, s.has_bcast,
                              s.buf, s.metrics)
        self._in_tick = True
        return s.fires

    def end_tick(self, new_x: np.ndarray, new_y: np.ndarray, new_rho: np.ndarray) -> None:
        """Apply the firing robots' new genome x in [0, 1], message sign y (>= 0 means +1) and
        rho; clear their inboxes; record L, G, F. Arrays are float64[B, N]."""
        if not self._in_tick:
            raise RuntimeError("end_tick called without begin_tick")
        s = self.state
        shape = (self.n_envs, self.n_robots)
        new_x = np.ascontiguousarray(new_x, dtype=np.float64)
        new_y = np.ascontiguousarray(new_y, dtype=np.float64)
        new_rho = np.ascontiguousarray(new_rho, dtype=np.float64)
        if new_x.shape != shape or new_y.shape != shape or new_rho.shape != shape:
            raise ValueError(f"end_tick needs arrays of shape {shape}, got {new_x.shape}, "
                             f"{new_y.shape}, {new_rho.shape}")
        if self.compiled:  # apply and record in one kernel launch
            self._end_k(s.robots, self.params, s.fires, new_x, new_y, new_rho, s.inbox_n, self.ftab,
                        self.gtab, self.tick + 1, s.metrics, s.series, s.traj)
            self.tick += 1
        else:
            self._apply_k(s.robots, s.fires, new_x, new_y, new_rho, s.inbox_n, self.ftab, False)
            fc = s.robots[:, L.F_CACHE, :]  # a view: assigning through it writes the state
            fc[s.fires] = self._f(s.robots[:, L.GENOME, :][s.fires])
            self.tick += 1
            self._record()
        self._in_tick = False

    def _record(self) -> None:
        s = self.state
        if not self.compiled:
            # summed in index order, as record_env sums it for xbar(t) (numpy's sum is pairwise)
            xbar = np.cumsum(s.robots[:, L.GENOME, :], axis=1)[:, -1] / self.n_robots
            self._g_buf[:] = self._g(xbar)
        self._record_k(s.robots, self.params, self.gtab, self.compiled, self._g_buf, self.tick,
                       s.metrics, s.series, s.traj)

    def _measure_in_python(self) -> None:
        s = self.state
        R = s.robots
        fires = s.fires
        fv = self._f(R[:, L.GENOME, :][fires]) + R[:, L.NOISE_F, :][fires]
        gv = self._g(R[:, L.XBAR_LOCAL, :][fires]) + R[:, L.NOISE_G, :][fires]
        pi = R[:, L.PI, :]  # a view
        pi[fires] = (1.0 - self.w) * fv + self.w * gv

    def _f(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.scenario.f(np.asarray(x, dtype=np.float64)), dtype=np.float64)

    def _g(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(self.scenario.g(np.asarray(x, dtype=np.float64)), dtype=np.float64)

    def mark_ticks_run(self, tick: int) -> None:
        """Tell the engine that an external fused kernel (see :mod:`agents.loop`) has run the
        episode up to ``tick`` on its arrays."""
        if self._in_tick or not self._ready or not self.tick <= tick <= self.n_ticks:
            raise RuntimeError(f"cannot mark ticks run up to {tick} from tick {self.tick}")
        self.tick = int(tick)

    @property
    def done(self) -> bool:
        """True once the episode's ticks have all run."""
        return self.tick >= self.n_ticks

    @property
    def time_s(self) -> float:
        """Simulated time of the completed ticks."""
        return self.tick * self.world.dt_s

    # ------------------------------------------------------------------ views [B, N]
    @property
    def genomes(self) -> np.ndarray:
        """x_n, float64[B, N] (a view)."""
        return self.state.robots[:, L.GENOME, :]

    @property
    def pi(self) -> np.ndarray:
        """Pi_n measured at each robot's last loop, float64[B, N]."""
        return self.state.robots[:, L.PI, :]

    @property
    def msg_y(self) -> np.ndarray:
        """y_n, +1 / -1, float64[B, N]."""
        return self.state.robots[:, L.MSG_Y, :]

    @property
    def msg_rho(self) -> np.ndarray:
        """rho_n, float64[B, N]."""
        return self.state.robots[:, L.MSG_RHO, :]

    @property
    def positions(self) -> np.ndarray:
        """Robot centres in metres, float64[B, N, 2] (a copy)."""
        return np.stack([self.state.robots[:, L.POS_X, :], self.state.robots[:, L.POS_Y, :]], -1)

    @property
    def headings(self) -> np.ndarray:
        """Headings in radians, float64[B, N]."""
        return self.state.robots[:, L.HEADING, :]

    @property
    def inbox_count(self) -> np.ndarray:
        """M, messages (distinct senders) in each robot's inbox, int32[B, N]."""
        return self.state.inbox_n

    @property
    def inbox_messages(self) -> np.ndarray:
        """float64[B, N, C, 4] of (x, Pi, y, rho); slots >= M are stale."""
        return self.state.inbox_msg

    @property
    def inbox_senders(self) -> np.ndarray:
        """int32[B, N, C] sender index of each slot; slots >= M are stale."""
        return self.state.inbox_src

    @property
    def n_in_range(self) -> np.ndarray:
        """Robots within range (itself included) at each robot's last loop, float64[B, N]."""
        return self.state.robots[:, L.N_IN_RANGE, :]

    def episode_metrics(self) -> dict[str, np.ndarray]:
        """SPEC section 5 metrics of every environment (arrays of length B)."""
        s = self.state
        return episode_metrics(s.metrics, s.series[:, L.S_F, : self.tick + 1], self.genomes,
                               self.world.dt_s, self.tick, self.n_robots)

    def config_dict(self) -> dict[str, Any]:
        """World fields plus scenario name, noise and w (for results tables)."""
        return {**self.world.to_dict(), "scenario": self.scenario.name,
                "noise_std": self.scenario.noise_std, "w": self.w}
