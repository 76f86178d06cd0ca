"""The engine's state as named records that the compiled kernels read (JaxMARL's ``State``, in
numba): one environment's state is an :class:`EnvState` of named arrays, its settings a
:class:`Params` of scalars, its fitness landscape a :class:`Landscape`, so a kernel reads
``begin_tick_env(s, p, land, tick)`` and ``s.robots.pos_x[i]``.

Storage: a batch of B environments keeps each kind of array once, with a leading B axis
(:class:`EngineState` in Python, :class:`BatchArrays` in compiled code: the same arrays); the
robots' 20 fields of environment b are the rows of one block ``robots[b]`` (float64[20, N]),
so every field is contiguous over robots and one environment's fields sit together in memory.
:func:`env_of` cuts the per-environment record out of the batch (views, no copies) inside the
compiled code; Python passes the batch as plain arrays (``kernel(*state.arrays())``), which
numba's dispatcher types fast. The field order of the block is :mod:`swarm_ta_env.sim.layout`'s,
which only this module and Python-side views use.

Reference counts: the kernels of the tick (this module's record builders, kernels, grid,
comms, ticks and the per-environment batch helpers) are compiled with ``_nrt=False``, numba's
switch for its runtime. They never allocate; with it on, every array of a record passed to a
function is reference-counted on entry and exit (atomic operations), which cost more than the
physics (measured: the fused path 1.8x slower at N = 20). The arrays stay owned by Python
(:class:`EngineState`); a function that returns views of them must be compiled the same way,
or the counts it adds are never released. Called from Python, these functions return the
parent array where a view is expected, so tests call their ``py_func``.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.sim import layout as L


class Robots(NamedTuple):
    """Per-robot state of one environment, float64[N] each (views of one block)."""

    pos_x: np.ndarray  # m
    pos_y: np.ndarray  # m
    heading: np.ndarray  # rad
    motion: np.ndarray  # layout.FORWARD or layout.TURN
    motion_timer: np.ndarray  # s left in the current motion state
    turn_dir: np.ndarray  # +1 counter-clockwise, -1 clockwise
    clock: np.ndarray  # s until the next control loop (async)
    genome: np.ndarray  # x_n in [0, 1]
    msg_y: np.ndarray  # y_n, +1 or -1
    msg_rho: np.ndarray  # rho_n
    pi: np.ndarray  # Pi_n measured at the robot's last loop
    f_cache: np.ndarray  # noise-free f(x_n), kept current
    xbar_local: np.ndarray  # mean genome in range (itself included) at the last loop
    noise_f: np.ndarray  # noise added to f at the last loop
    noise_g: np.ndarray  # noise added to g at the last loop
    n_in_range: np.ndarray  # robots in range at the last loop, itself included
    ahead: np.ndarray  # scratch: obstacle ahead this tick (1.0 / 0.0)
    head_cos: np.ndarray  # cos(heading) while FORWARD (stale during a turn: layout.HEAD_COS)
    head_sin: np.ndarray  # sin(heading) while FORWARD
    safe_until: np.ndarray  # no other robot can be within sense range before this tick


class Grid(NamedTuple):
    """Neighbour grid of one environment: robots of cell c are
    ``items[start[c]:start[c + 1]]`` in index order, and ``x[t]``, ``y[t]`` are the position of
    robot ``items[t]`` (the positions in cell order: a range query then reads a few contiguous
    runs instead of one scattered robot after another); ``cell_of[i]``; ``buf`` is the scratch
    list of robots in range that :func:`swarm_ta_env.sim.grid.gather` fills."""

    start: np.ndarray  # int32[ncell + 1]
    items: np.ndarray  # int32[N]
    cell_of: np.ndarray  # int32[N]
    buf: np.ndarray  # int32[N]
    x: np.ndarray  # float64[N], m
    y: np.ndarray  # float64[N], m


class Inbox(NamedTuple):
    """Messages of one environment: ``count[n]`` senders held by robot n, their indices
    ``sender[n, :count]`` and messages ``msg[n, slot]`` = (x, Pi, y, rho) (``layout.M_*``);
    ``last[n]`` is robot n's latest broadcast, ``has_last[n]`` whether it has broadcast."""

    count: np.ndarray  # int32[N]
    sender: np.ndarray  # int32[N, C]
    msg: np.ndarray  # float64[N, C, 4]
    last: np.ndarray  # float64[N, 4]
    has_last: np.ndarray  # bool[N]


class EnvState(NamedTuple):
    """Everything that changes in one environment."""

    robots: Robots
    fires: np.ndarray  # bool[N], whose control loop fires this tick
    rng: np.ndarray  # uint64[4], the engine's xoshiro256** stream
    grid: Grid
    inbox: Inbox
    metrics: np.ndarray  # float64[N_METRICS] (layout.MT_*)
    series: np.ndarray  # float64[S, T]: F (and L, G, xbar when recorded) per tick
    traj: np.ndarray  # float64[T or 0, N]: every genome per tick when recorded


class Params(NamedTuple):
    """Settings of one environment (units as in :class:`swarm_ta_env.config.WorldConfig`). A
    batch stores them as float64 rows (:func:`params_row`), in field order: a row is read and
    written through the field names only (:data:`PARAM_SLOTS`, :func:`params_of`)."""

    side: float  # arena side, m
    speed: float  # m/s
    omega: float  # turn rate, rad/s
    sense_r: float  # sensing range, m
    sense_cos: float  # cos of the sensing half-angle
    fwd_mean: float  # mean FORWARD time, s
    turn_max: float  # TURN times are U(0, turn_max), s
    comm_r: float  # communication range, m
    dt: float  # tick, s
    loop_mean: float  # mean async loop length, s
    sync: bool  # sync control loops
    period_ticks: int  # sync loop period, ticks
    message_model: float  # code of the message model (swarm_ta_env.config.MESSAGE_MODELS), a
    # whole number kept as a float: an int field here made the fused tick ~25% slower at N = 20
    noise: float  # measurement-noise std
    w: float  # weight of g in Pi
    cell_w: float  # neighbour-grid cell width, m
    ncx: int  # grid cells per side
    init_lo: float  # initial genomes are U(init_lo, init_hi)
    init_hi: float


N_PARAMS = len(Params._fields)
PARAM_SLOTS = Params(*range(N_PARAMS))
"""Each field's slot in a params row, by name: ``row[PARAM_SLOTS.w]`` (a compile-time constant
in the kernels)."""


class Landscape(NamedTuple):
    """f and g of one environment: GaussianMixture tables float64[K, 3] of (centre, width,
    weight) rows, used when ``compiled`` (else Python computes f and g)."""

    ftab: np.ndarray
    gtab: np.ndarray
    compiled: bool


class BatchArrays(NamedTuple):
    """The arrays of a batch, leading axis B, in :class:`EngineState`'s order (the compiled
    side's name for the arrays Python passes as ``*state.arrays()``)."""

    robots: np.ndarray  # float64[B, N_FIELDS, N]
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
    cell_x: np.ndarray
    cell_y: np.ndarray
    metrics: np.ndarray
    series: np.ndarray
    traj: np.ndarray
    ticks: np.ndarray  # int64[B], ticks completed in each environment's episode
    params: np.ndarray  # float64[B, N_PARAMS], rows of Params
    ftab: np.ndarray  # float64[B, K, 3]
    gtab: np.ndarray  # float64[B, K, 3]


SCRATCH_FIELDS = frozenset({"buf"})
"""EngineState fields that hold no state: ``buf`` is the grid's gather scratch (the parallel path
gathers into per-thread buffers), so what is left in it after a tick differs between two paths
that give the same run. Two runs are the same run when every other field is equal."""


class EngineState(BatchArrays):
    """All arrays of a batch (B environments, N robots, C inbox slots, T = ticks + 1): the
    :class:`BatchArrays` record itself (one list of names for Python and the kernels), with
    its allocation.

    robots: float64[B, N_FIELDS, N], environment b's fields are the rows of robots[b]
    (:class:`Robots` names them; row order in :mod:`layout`);
    fires: bool[B, N]; rng: uint64[B, 4] engine streams; inbox_n: int32[B, N] messages held
    (M); inbox_src: int32[B, N, C] sender of each slot; inbox_msg: float64[B, N, C, 4]
    (x, Pi, y, rho); last_bcast: float64[B, N, 4]; has_bcast: bool[B, N];
    metrics: float64[B, N_METRICS]; series: float64[B, S, T] (F, and L, G, xbar when
    recorded); traj: float64[B, T or 0, N]; ticks: int64[B] ticks completed per environment;
    params: float64[B, N_PARAMS] rows of Params; ftab / gtab: float64[B, K, 3] landscape
    tables; cell_start / cell_items / cell_of / buf / cell_x / cell_y: neighbour-grid scratch.
    """

    __slots__ = ()

    @classmethod
    def allocate(cls, n_envs: int, world: WorldConfig, ncell: int, n_cols: int,
                 record_series: bool, record_genomes: bool, params: np.ndarray,
                 ftab: np.ndarray, gtab: np.ndarray) -> EngineState:
        B, N, C = n_envs, world.n_robots, world.resolved_inbox_capacity
        return cls(
            robots=zeros_aligned((B, L.N_FIELDS, N)),
            fires=zeros_aligned((B, N), dtype=np.bool_),
            rng=zeros_aligned((B, 4), dtype=np.uint64),
            cell_start=zeros_aligned((B, ncell + 1), dtype=np.int32),
            cell_items=zeros_aligned((B, N), dtype=np.int32),
            cell_of=zeros_aligned((B, N), dtype=np.int32),
            inbox_n=zeros_aligned((B, N), dtype=np.int32),
            inbox_src=zeros_aligned((B, N, C), dtype=np.int32),
            inbox_msg=zeros_aligned((B, N, C, L.N_MSG)),
            last_bcast=zeros_aligned((B, N, L.N_MSG)),
            has_bcast=zeros_aligned((B, N), dtype=np.bool_),
            buf=zeros_aligned((B, N), dtype=np.int32),
            cell_x=zeros_aligned((B, N)),
            cell_y=zeros_aligned((B, N)),
            metrics=zeros_aligned((B, L.N_METRICS)),
            series=zeros_aligned((B, 4 if record_series else 1, n_cols)),
            traj=zeros_aligned((B, n_cols if record_genomes else 0, N)),
            ticks=zeros_aligned(B, dtype=np.int64),
            params=np.ascontiguousarray(np.tile(params, (B, 1))),
            ftab=np.ascontiguousarray(np.tile(ftab, (B, 1, 1))),
            gtab=np.ascontiguousarray(np.tile(gtab, (B, 1, 1))),
        )

    def arrays(self) -> tuple[np.ndarray, ...]:
        """The arrays in :class:`BatchArrays` order, as the kernels take them (``*arrays``)."""
        return tuple(self)

    def realigned(self) -> EngineState:
        """A copy whose arrays each start a cache line, as :meth:`allocate` makes them (an
        unpickled array starts wherever numpy put it)."""
        def copy(a: np.ndarray) -> np.ndarray:
            out = zeros_aligned(a.shape, a.dtype)
            out[...] = a
            return out

        return type(self)(*(copy(a) for a in self))


CACHE_LINE = 64  # bytes


def zeros_aligned(shape: int | tuple[int, ...], dtype: Any = np.float64) -> np.ndarray:
    """``np.zeros(shape, dtype)`` whose first element starts a cache line (numpy aligns to 16
    bytes). An inbox row of C slots of 32 bytes then starts a line whenever C is even, and no
    slot straddles two lines: a delivery writes one line, not two (at N = 100,000 the inboxes
    are 90 MB, so each of those lines is a trip to memory). An empty array holds no line and
    may start anywhere."""
    dt = np.dtype(dtype)
    nbytes = int(np.prod(shape, dtype=np.int64)) * dt.itemsize
    raw = np.zeros(nbytes + CACHE_LINE, dtype=np.uint8)
    start = (-raw.ctypes.data) % CACHE_LINE
    return raw[start:start + nbytes].view(dt).reshape(shape)


def params_row(p: Params) -> np.ndarray:
    """float64[N_PARAMS]: ``p`` in field order (bools as 0 / 1), as :func:`params_of` reads it."""
    return np.array([float(v) for v in p], dtype=np.float64)


@njit(cache=True, _nrt=False)
def params_of(row: np.ndarray) -> Params:
    """The :class:`Params` of a row written by :func:`params_row` (bools from 0 / 1, ints
    from whole numbers)."""
    k = PARAM_SLOTS
    return Params(side=row[k.side], speed=row[k.speed], omega=row[k.omega],
                  sense_r=row[k.sense_r], sense_cos=row[k.sense_cos], fwd_mean=row[k.fwd_mean],
                  turn_max=row[k.turn_max], comm_r=row[k.comm_r], dt=row[k.dt],
                  loop_mean=row[k.loop_mean], sync=row[k.sync] != 0.0,
                  period_ticks=int(row[k.period_ticks]), message_model=row[k.message_model],
                  noise=row[k.noise], w=row[k.w], cell_w=row[k.cell_w], ncx=int(row[k.ncx]),
                  init_lo=row[k.init_lo], init_hi=row[k.init_hi])


@njit(cache=True, _nrt=False)
def robots_of(R: np.ndarray) -> Robots:
    """Named views of one environment's block ``R`` (float64[N_FIELDS, N])."""
    return Robots(pos_x=R[L.POS_X], pos_y=R[L.POS_Y], heading=R[L.HEADING], motion=R[L.MOTION],
                  motion_timer=R[L.MOTION_TIMER], turn_dir=R[L.TURN_DIR], clock=R[L.CLOCK],
                  genome=R[L.GENOME], msg_y=R[L.MSG_Y], msg_rho=R[L.MSG_RHO], pi=R[L.PI],
                  f_cache=R[L.F_CACHE], xbar_local=R[L.XBAR_LOCAL], noise_f=R[L.NOISE_F],
                  noise_g=R[L.NOISE_G], n_in_range=R[L.N_IN_RANGE], ahead=R[L.AHEAD],
                  head_cos=R[L.HEAD_COS], head_sin=R[L.HEAD_SIN], safe_until=R[L.SAFE_UNTIL])


@njit(cache=True, _nrt=False)
def env_of(st: BatchArrays, b: int) -> EnvState:
    """Environment ``b``'s :class:`EnvState` (views into the batch arrays)."""
    return EnvState(robots=robots_of(st.robots[b]), fires=st.fires[b], rng=st.rng[b],
                    grid=Grid(st.cell_start[b], st.cell_items[b], st.cell_of[b], st.buf[b],
                              st.cell_x[b], st.cell_y[b]),
                    inbox=Inbox(st.inbox_n[b], st.inbox_src[b], st.inbox_msg[b], st.last_bcast[b],
                                st.has_bcast[b]),
                    metrics=st.metrics[b], series=st.series[b], traj=st.traj[b])


@njit(cache=True, _nrt=False)
def landscape_of(st: BatchArrays, b: int, compiled: bool) -> Landscape:
    """Environment ``b``'s :class:`Landscape`."""
    return Landscape(st.ftab[b], st.gtab[b], compiled)
