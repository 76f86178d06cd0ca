"""The batched engine: B independent environments of N robots, stepped tick by tick.

:class:`SwarmEngine` owns the state arrays (:class:`swarm_ta_env.sim.state.EngineState`, named
per environment by :mod:`swarm_ta_env.sim.state`) and drives the compiled kernels. A tick is split where the
controller acts::

    engine.reset(seeds)                    # one seed per environment
    while not engine.done:
        fires = engine.begin_tick()        # bool[B, N]: robots whose loop fires now
        x, y, rho = my_policy(engine)      # read engine.genomes, engine.pi, engine.inbox_...
        engine.end_tick(x, y, rho)         # float[B, N]; only the firing entries are read
    results = engine.episode_metrics()

or, for a compiled policy (:mod:`swarm_ta_env.sim.ticks`), whole ticks in one kernel:
``engine.run(policy_record)``. Every adapter (PettingZoo, SB3, the rule-based runner) is a
thin layer on these calls.

An engine pickles (pickle, cloudpickle) in any state, inside a tick too: its arrays travel, the
kernels' compiled entry points do not (they are looked up again on load), and the copy goes on
with the same run bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np

from swarm_ta_env.config import MESSAGE_MODELS, WorldConfig, check_range
from swarm_ta_env.scenarios import GaussianMixture, Scenario, make_scenario
from swarm_ta_env.sim import batch_kernels as BK
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.metrics import episode_metrics
from swarm_ta_env.sim.rng import seed_states
from swarm_ta_env.sim.state import PARAM_SLOTS, EngineState, Params, params_row
from swarm_ta_env.sim.threaded.space_order import (
    SORT_EVERY_TICKS,
    SPACE_ORDER_MIN_ROBOTS,
    SPACE_ORDER_MIN_RUN_TICKS,
)
from swarm_ta_env.sim.ticks import check_policy

_EMPTY_TABLE = np.zeros((1, 3), dtype=np.float64)


def build_params(world: WorldConfig, scenario: Scenario, w: float) -> np.ndarray:
    """The float64 row of :class:`swarm_ta_env.sim.state.Params` the kernels read."""
    reach = max(world.comm_range_m, world.sense_range_m)
    max_cells = 2 * math.ceil(math.sqrt(world.n_robots)) + 1
    ncx = max_cells if reach <= 0 else int(min(max(1, math.floor(world.arena_side_m / reach)), max_cells))
    return params_row(Params(
        side=world.arena_side_m, speed=world.speed_m_s, omega=world.turn_rate_rad_s,
        sense_r=world.sense_range_m, sense_cos=math.cos(math.radians(world.sense_half_angle_deg)),
        fwd_mean=world.forward_mean_s, turn_max=world.turn_max_s, comm_r=world.comm_range_m,
        dt=world.dt_s, loop_mean=world.loop_mean_s, sync=world.control == "sync",
        period_ticks=world.control_period_ticks,
        message_model=MESSAGE_MODELS[world.message_model].code,
        noise=scenario.noise_std, w=w, cell_w=world.arena_side_m / ncx, ncx=ncx,
        init_lo=world.init_genome_low, init_hi=world.init_genome_high))


# see SwarmEngine's intra_env_min_robots. One swarm, bi-objective EE, threaded (2 threads) /
# serial (1 thread) wall time, alternated in one process after the in-cache kernels got faster
# (issue 24): 1.49 at N = 2,000, 1.03 at 5,000, 0.94 at 10,000, 0.84 at 20,000, 0.72 at 50,000
INTRA_ENV_MIN_ROBOTS = 10_000


def splits_over_threads(n_envs: int, n_robots: int, threads: int,
                        min_robots: int = INTRA_ENV_MIN_ROBOTS) -> bool:
    """Whether a tick splits one environment's robots over ``threads`` numba threads (the
    engine's :attr:`SwarmEngine.intra_env`): a batch of one, at least ``min_robots`` robots,
    more than one thread. Otherwise each environment runs on one thread."""
    return n_envs == 1 and n_robots >= min_robots and threads > 1


class SwarmEngine:
    """B independent swarms stepped in lockstep by the compiled kernels.

    Args:
        world: arena, motion, control loops and messages (:class:`WorldConfig`).
        scenario: a built-in name (see :func:`make_scenario`) or a :class:`Scenario`.
        w: weight of the global objective in Pi_n = (1 - w) f + w g, in [0, 1].
        n_envs: batch size B (>= 1).
        record_series: keep L(t), G(t), xbar(t) as well as F(t) for every tick.
        record_genomes: keep every genome at every tick (``traj``, for Fig. 8-style plots).
        intra_env_min_robots: a batch of ONE environment with at least this many robots
            splits its robots over numba's threads (:mod:`swarm_ta_env.sim.threaded.parallel`) when more
            than one thread is set. Results are bit-identical either way; this only chooses
            the faster path (below about 10,000 robots the thread launches and the serial
            parts cost more than they save: :data:`INTRA_ENV_MIN_ROBOTS`).
        sort_every_ticks: on that threaded path, :meth:`run` keeps the robots' motion fields
            in space order (cell order), re-sorted every this many ticks
            (:mod:`swarm_ta_env.sim.threaded.space_order`); 0 keeps index order. Default
            (None): :data:`~swarm_ta_env.sim.threaded.space_order.SORT_EVERY_TICKS` from
            :data:`~swarm_ta_env.sim.threaded.space_order.SPACE_ORDER_MIN_ROBOTS` robots on, 0
            below; a run of fewer than
            :data:`~swarm_ta_env.sim.threaded.space_order.SPACE_ORDER_MIN_RUN_TICKS` ticks
            stays in index order. Results are bit-identical either way, and every view stays
            in robot-index order (the fields are back in index order when :meth:`run`
            returns).
    """

    def __init__(self, world: WorldConfig | None = None, scenario: str | Scenario = "scenario1",
                 w: float = 0.5, n_envs: int = 1, *, record_series: bool = False,
                 record_genomes: bool = False,
                 intra_env_min_robots: int = INTRA_ENV_MIN_ROBOTS,
                 sort_every_ticks: int | None = None) -> None:
        self.world = world if world is not None else WorldConfig()
        if not isinstance(self.world, WorldConfig):
            raise ValueError(f"world must be a WorldConfig, got {type(self.world).__name__}")
        self.scenario = make_scenario(scenario)
        check_range("w", w, 0, 1)
        check_range("n_envs", n_envs, 1, integer=True)
        check_range("intra_env_min_robots", intra_env_min_robots, 0, integer=True)
        self.w = float(w)
        self.n_envs = int(n_envs)
        self.intra_env_min_robots = int(intra_env_min_robots)
        self.n_robots = self.world.n_robots
        if sort_every_ticks is None:
            sort_every_ticks = SORT_EVERY_TICKS if self.n_robots >= SPACE_ORDER_MIN_ROBOTS else 0
        check_range("sort_every_ticks", sort_every_ticks, 0, integer=True)
        self.sort_every_ticks = int(sort_every_ticks)
        self.n_ticks = self.world.n_ticks
        self.compiled = self.scenario.compiled
        f, g = self.scenario.f, self.scenario.g
        params = build_params(self.world, self.scenario, self.w)
        ncx = int(params[PARAM_SLOTS.ncx])
        self.state = EngineState.allocate(
            self.n_envs, self.world, ncx * ncx, self.n_ticks + 1, record_series, record_genomes,
            params, f.table if isinstance(f, GaussianMixture) else _EMPTY_TABLE,
            g.table if isinstance(g, GaussianMixture) else _EMPTY_TABLE)
        self._args = self.state.arrays()
        self._begin_k = BK.Launcher(BK.begin_tick_batch)  # the two calls of every tick
        self._end_k = BK.Launcher(BK.end_tick_batch)
        self._all = np.arange(self.n_envs, dtype=np.int64)
        self._g_buf = np.zeros(self.n_envs)
        self._out = np.zeros((self.n_envs, 3, self.n_robots))
        self.seeds: list[int] = []
        self._tick_envs = self._all  # environments stepped by the tick begun last
        self._lockstep = True  # every environment on the same tick (no partial reset since)
        self._tick = 0  # that tick, while in lockstep (a Python int: read every tick)
        self._in_tick = False
        self._ready = False

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, Any]:
        """Everything but the kernels' argument tuple (rebuilt on load from the state); the
        launchers pickle as their kernels' names (compiled code is never pickled)."""
        state = self.__dict__.copy()
        del state["_args"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state.setdefault("sort_every_ticks", 0)  # pickled before space order existed
        self.__dict__.update(state)
        self.state = self.state.realigned()
        self._args = self.state.arrays()

    # ------------------------------------------------------------------ stepping
    def reset(self, seeds: int | list[int] | np.ndarray, envs: list[int] | np.ndarray | None = None) -> None:
        """Start new episodes: in every environment (``seeds`` has one non-negative integer
        per environment), or only in environments ``envs`` (distinct indices, one seed each;
        the others keep running, on their own clocks: see :attr:`ticks` and :attr:`dones`)."""
        seeds = [int(seeds)] if np.isscalar(seeds) else [int(s) for s in seeds]
        if envs is None:
            idx = self._all
            if len(seeds) != self.n_envs:
                raise ValueError(f"reset needs {self.n_envs} seeds (one per environment), got {len(seeds)}")
        else:
            idx = np.asarray(envs, dtype=np.int64).reshape(-1)
            if idx.size == 0 or np.unique(idx).size != idx.size or idx.min() < 0 or idx.max() >= self.n_envs:
                raise ValueError(f"envs must be distinct indices in [0, {self.n_envs - 1}], got {list(envs)}")
            if len(seeds) != idx.size:
                raise ValueError(f"reset of {idx.size} environments needs {idx.size} seeds, got {len(seeds)}")
            if not self._ready:
                raise RuntimeError("a partial reset needs a reset engine")
        s = self.state
        s.rng[idx], _ = seed_states(seeds)
        if envs is None:
            self.seeds = seeds
        else:
            for b, seed in zip(idx.tolist(), seeds, strict=True):
                self.seeds[b] = seed
        BK.reset_batch(idx, self.compiled, *self._args)
        if not self.compiled:
            s.robots[idx, L.F_CACHE, :] = self._f(s.robots[idx, L.GENOME, :])
        s.series[idx] = 0.0
        s.fires[idx] = False
        s.ticks[idx] = 0
        self._lockstep = envs is None or bool(np.all(s.ticks == s.ticks[0]))
        self._tick = int(s.ticks[0])
        self._ready = True
        self._record(idx)
        if envs is not None and self._in_tick:
            # the others are inside a tick: the restarted ones begin their tick 0 now, so that
            # the next end_tick ends it for all (each environment on its own clock)
            self._begin_k(idx, self.compiled, arrays=self._args)
            if not self.compiled:
                self._measure_in_python()  # recomputes the others' Pi from unchanged inputs
                BK.broadcast_batch(idx, *self._args)
            self._tick_envs = np.union1d(self._tick_envs, idx)
        else:
            self._in_tick = False

    def begin_tick(self) -> np.ndarray:
        """Move the robots, fire control loops, measure Pi and deliver messages; return the
        bool[B, N] mask of robots whose loop fires (a view, valid until :meth:`end_tick`)."""
        if not self._ready or self._in_tick or self.done:
            raise RuntimeError("begin_tick needs a reset engine, an ended previous tick and ticks left")
        idx = self._all
        if not self._lockstep:  # environments whose episode has ended sit this tick out
            s = self.state
            running = s.ticks < self.n_ticks
            s.fires[~running] = False
            idx = np.flatnonzero(running)
        self._tick_envs = idx
        if self.intra_env:
            BK.begin_tick_one_par(0, self.compiled, numba.get_num_threads(), *self._args)
        else:
            self._begin_k(idx, self.compiled, arrays=self._args)
        if not self.compiled:
            self._measure_in_python()
            BK.broadcast_batch(idx, *self._args)
        self._in_tick = True
        return self.state.fires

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
        idx = self._tick_envs
        if self.compiled:  # apply and record in one kernel launch
            self._end_k(idx, new_x, new_y, new_rho, arrays=self._args)
        else:
            BK.apply_batch(idx, False, new_x, new_y, new_rho, *self._args)
            fc = s.robots[:, L.F_CACHE, :]  # a view: assigning through it writes the state
            fc[s.fires] = self._f(s.robots[:, L.GENOME, :][s.fires])
            s.ticks[idx] += 1
            self._record(idx)
        self._tick += 1  # meaningful in lockstep only
        self._in_tick = False

    def run(self, policy: Any, until: int | None = None) -> None:
        """Run whole ticks up to tick ``until`` (default: the episode's end) in one compiled
        kernel, with a compiled policy: a NamedTuple registered by
        :func:`swarm_ta_env.sim.ticks.register_policy` (e.g. ``ticks.Actions(x, y, rho)``).
        Needs a compiled landscape and no tick begun."""
        check_policy(policy)
        stop = self.n_ticks if until is None else int(until)
        if not self.compiled:
            raise ValueError("run needs a scenario whose f and g are GaussianMixture objects")
        low = self.tick if self._lockstep else 0  # environments already past ``stop`` wait
        if self._in_tick or not self._ready or not low <= stop <= self.n_ticks:
            raise RuntimeError(f"cannot run from tick {self.tick} to {stop} (in a tick, not reset, "
                               f"or past the episode's {self.n_ticks} ticks)")
        if self.intra_env:
            sort = self.sort_every_ticks if stop - low >= SPACE_ORDER_MIN_RUN_TICKS else 0
            BK.run_one_par(0, policy, stop, self._out, numba.get_num_threads(), sort,
                           *self._args)
        else:
            BK.run_batch(self._all, policy, stop, self._out, *self._args)
        self._tick = max(self._tick, stop)

    def set_landscapes(self, f_tables: np.ndarray, g_tables: np.ndarray, w: np.ndarray) -> None:
        """Give every environment its own f, g (GaussianMixture tables float64[B, K, 3] of
        (centre, width, weight) rows; zero-weight rows pad) and weight w (float64[B] in
        [0, 1]); used from the next :meth:`reset` or tick. Needs a compiled scenario."""
        B = self.n_envs
        f_tables = np.ascontiguousarray(f_tables, dtype=np.float64)
        g_tables = np.ascontiguousarray(g_tables, dtype=np.float64)
        w = np.asarray(w, dtype=np.float64)
        if not self.compiled:
            raise ValueError("set_landscapes needs an engine built on a compiled scenario")
        for name, t in (("f_tables", f_tables), ("g_tables", g_tables)):
            if t.ndim != 3 or t.shape[0] != B or t.shape[2] != 3:
                raise ValueError(f"{name} must have shape ({B}, K, 3), got {t.shape}")
        if w.shape != (B,) or not np.all((w >= 0) & (w <= 1)):
            raise ValueError(f"w must be {B} numbers in [0, 1], got {w}")
        s = self.state
        if s.ftab.shape != f_tables.shape or s.gtab.shape != g_tables.shape:  # new table sizes
            s = self.state = s._replace(ftab=f_tables.copy(), gtab=g_tables.copy())
        else:
            s.ftab[:] = f_tables
            s.gtab[:] = g_tables
        s.params[:, PARAM_SLOTS.w] = w
        self._args = s.arrays()

    def _record(self, idx: np.ndarray) -> None:
        s = self.state
        if not self.compiled:
            # summed in index order, as record_env sums it for xbar(t) (numpy's sum is pairwise)
            xbar = np.cumsum(s.robots[idx, L.GENOME, :], axis=1)[:, -1] / self.n_robots
            self._g_buf[idx] = self._g(xbar)
        BK.record_batch(idx, self.compiled, self._g_buf, *self._args)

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

    @property
    def intra_env(self) -> bool:
        """Whether a tick splits one environment's robots over the threads (a batch of one,
        at least ``intra_env_min_robots`` robots, more than one numba thread)."""
        return splits_over_threads(self.n_envs, self.n_robots, numba.get_num_threads(),
                                   self.intra_env_min_robots)

    @property
    def ticks(self) -> np.ndarray:
        """Ticks completed in each environment's current episode, int64[B] (a copy)."""
        return self.state.ticks.copy()

    @property
    def tick(self) -> int:
        """Ticks completed in the current episodes (the largest, once partial resets have put
        environments on different clocks)."""
        return self._tick if self._lockstep else int(self.state.ticks.max())

    @property
    def in_tick(self) -> bool:
        """True between :meth:`begin_tick` and :meth:`end_tick` (the firing robots wait for
        their actions)."""
        return self._in_tick

    @property
    def dones(self) -> np.ndarray:
        """bool[B]: True for each environment whose episode's ticks have all run."""
        return self.state.ticks >= self.n_ticks

    @property
    def done(self) -> bool:
        """True once every environment's episode has run all its ticks."""
        return self._tick >= self.n_ticks if self._lockstep else bool(self.dones.all())

    @property
    def time_s(self) -> float:
        """Simulated time of the completed ticks (of :attr:`tick`)."""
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
        if self._lockstep:
            return episode_metrics(s.metrics, s.series[:, L.S_F, : self.tick + 1], self.genomes,
                                   self.world.dt_s, self.tick, self.n_robots)
        rows = [episode_metrics(s.metrics[b:b + 1], s.series[b:b + 1, L.S_F, : k + 1],
                                self.genomes[b:b + 1], self.world.dt_s, k, self.n_robots)
                for b, k in enumerate(s.ticks.tolist())]
        return {name: np.concatenate([r[name] for r in rows]) for name in rows[0]}

    def config_dict(self) -> dict[str, Any]:
        """World fields plus scenario name, noise and w (for results tables)."""
        return {**self.world.to_dict(), "scenario": self.scenario.name,
                "noise_std": self.scenario.noise_std, "w": self.w}
