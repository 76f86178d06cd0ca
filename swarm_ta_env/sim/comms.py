"""Measurement and messages of a tick (steps 4a-4b of :mod:`swarm_ta_env.sim.kernels`), per
environment: a firing robot's local mean genome and Pi, its broadcast, and the delivery by the
message model (one compiled function per model of :data:`swarm_ta_env.config.MESSAGE_MODELS`,
listed in :data:`MODEL_FUNCTIONS`; the kernels dispatch on the model's integer code, the
Params field ``message_model``). Robots in range come from
:func:`swarm_ta_env.sim.grid.gather` (into ``s.grid.buf``), in index order, the robot itself
included.

Records are taken apart once per environment and tick (``r = s.robots`` ...): the per-robot
helpers get the sub-records, since taking a record of 20 arrays out of ``s`` inside a robot
loop costs 20 reference counts each time.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numba import njit

from swarm_ta_env.config import MESSAGE_MODELS
from swarm_ta_env.scenarios import mixture_value
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.grid import SCAN_MAX, gather, gather_inlined, gather_scan
from swarm_ta_env.sim.rng import normal
from swarm_ta_env.sim.state import EnvState, Landscape, Params, Robots


@njit(cache=True, inline="always", _nrt=False)
def _measure_one(r: tuple, p: Params, land: Landscape, rng: np.ndarray, buf: np.ndarray, i: int,
                 k: int, compiled: bool) -> None:
    """Step 4a for firing robot i whose ``k`` robots in range (itself included) are in buf
    (``r``: the arrays of :func:`_measured`)."""
    genome, xbar_local, n_in_range, noise_f, noise_g, pi = r
    xbar = local_mean(genome, buf, k)
    xbar_local[i] = xbar
    n_in_range[i] = k
    noise = p.noise
    if noise > 0.0:
        noise_f[i] = normal(rng, 0.0, noise)
        noise_g[i] = normal(rng, 0.0, noise)
    if compiled:
        pi[i] = measured_pi(land, p.w, genome[i], xbar, noise_f[i], noise_g[i])


@njit(cache=True, inline="always", _nrt=False)
def local_mean(genome: np.ndarray, buf: np.ndarray, k: int) -> float:
    """Mean genome of the k robots buf[:k], summed in that (index) order."""
    total = 0.0
    for a in range(k):
        total += genome[buf[a]]
    return total / k


@njit(cache=True, inline="always", _nrt=False)
def measured_pi(land: Landscape, w: float, x: float, xbar: float, noise_f: float,
                noise_g: float) -> float:
    """Pi = (1 - w) (f(x) + noise_f) + w (g(xbar) + noise_g) for a compiled landscape."""
    fv = mixture_value(land.ftab, x) + noise_f
    gv = mixture_value(land.gtab, xbar) + noise_g
    return (1.0 - w) * fv + w * gv


@njit(cache=True, inline="always", _nrt=False)
def _record_broadcast(r: tuple, last: np.ndarray, has_last: np.ndarray, i: int) -> None:
    """Step 4b for firing robot i, before any delivery: its broadcast (x, Pi, y, rho) becomes
    ``last[i]`` (``r``: the arrays of :func:`_message`)."""
    genome, pi, msg_y, msg_rho = r
    last[i, L.M_X] = genome[i]
    last[i, L.M_PI] = pi[i]
    last[i, L.M_Y] = msg_y[i]
    last[i, L.M_RHO] = msg_rho[i]
    has_last[i] = True


@njit(cache=True, inline="always", _nrt=False)
def deliver_to(count: np.ndarray, sender: np.ndarray, msg: np.ndarray, j: int, i: int, x: float,
               pi: float, y: float, rho: float) -> int:
    """Sender i's message (x, Pi, y, rho) into robot j's inbox by the slot rule: overwrite i's
    slot, else append, else (inbox full) drop; returns 1 if dropped, else 0."""
    held = count[j]
    slot = held
    for q in range(held):
        if sender[j, q] == i:
            slot = q
            break
    if slot == held:
        if held >= sender.shape[1]:
            return 1
        count[j] = held + 1
        sender[j, slot] = i
    msg[j, slot, L.M_X] = x
    msg[j, slot, L.M_PI] = pi
    msg[j, slot, L.M_Y] = y
    msg[j, slot, L.M_RHO] = rho
    return 0


@njit(cache=True, inline="always", _nrt=False)
def _measured(r: Robots) -> tuple:
    """The arrays step 4a writes, taken out of ``r`` once per environment and tick (taking
    an array out of a record inside a robot loop costs a reference count each time)."""
    return (r.genome, r.xbar_local, r.n_in_range, r.noise_f, r.noise_g, r.pi)


@njit(cache=True, inline="always", _nrt=False)
def _message(r: Robots) -> tuple:
    """The message fields of the robots (x, Pi, y, rho), taken out once per tick."""
    return (r.genome, r.pi, r.msg_y, r.msg_rho)


# ---------------------------------------------------------------------------- message models
# Each model of swarm_ta_env.config.MESSAGE_MODELS is ONE compiled function
# model(s, p, i, k) -> messages dropped, listed in MODEL_FUNCTIONS with when it runs:
AT_BROADCAST = "at_broadcast"  # at each broadcast: sender i, its k robots in range in s.grid.buf[:k]
AFTER_BROADCASTS = "after_broadcasts"  # once after every broadcast of the tick (i = -1, k = 0)
# Delivery writes s.inbox (count, sender, msg); the broadcasts are s.inbox.last / has_last.


@njit(cache=True, inline="always", _nrt=False)
def inbox_model(s: EnvState, p: Params, i: int, k: int) -> int:
    """"inbox", at sender i's broadcast: its message ``last[i]`` into the inbox of every other
    robot of ``s.grid.buf[:k]`` by the slot rule of :func:`deliver_to`; returns the dropped."""
    buf, box = s.grid.buf, s.inbox
    count, sender, msg, last = box.count, box.sender, box.msg, box.last
    x, pi, y, rho = last[i, L.M_X], last[i, L.M_PI], last[i, L.M_Y], last[i, L.M_RHO]
    dropped = 0
    for a in range(k):
        j = buf[a]
        if j != i:
            dropped += deliver_to(count, sender, msg, j, i, x, pi, y, rho)
    return dropped


@njit(cache=True, _nrt=False)
def snapshot_model(s: EnvState, p: Params, i: int, k: int) -> int:
    """"snapshot", after all broadcasts (``i``, ``k`` unused): each firing robot's inbox is the
    last broadcast of every robot now in range, in index order; returns the messages dropped."""
    r, fires, g, box = s.robots, s.fires, s.grid, s.inbox
    px, py, buf = r.pos_x, r.pos_y, g.buf
    last, has_last, count, sender, msg = box.last, box.has_last, box.count, box.sender, box.msg
    cap = sender.shape[1]
    dropped = 0
    for n in range(fires.shape[0]):
        if not fires[n]:
            continue
        in_range = gather(px, py, g.x, g.y, p, g.start, g.items, n, p.comm_r, buf)
        m = 0
        for a in range(in_range):
            j = buf[a]
            if j == n or not has_last[j]:
                continue
            if m >= cap:
                dropped += 1
                continue
            sender[n, m] = j
            for f in range(L.N_MSG):
                msg[n, m, f] = last[j, f]
            m += 1
        count[n] = m
    return dropped


# THE registry of the models' compiled functions, by name of config.MESSAGE_MODELS (which
# gives each one's code): (when it runs, the function). A new model is its function here, one
# entry in this dict and one in config.MESSAGE_MODELS.
MODEL_FUNCTIONS: dict[str, tuple[str, Callable[..., int]]] = {
    "inbox": (AT_BROADCAST, inbox_model),
    "snapshot": (AFTER_BROADCASTS, snapshot_model),
}


def _check_models() -> tuple[bool, ...]:
    """Raise ImportError unless MODEL_FUNCTIONS and config.MESSAGE_MODELS list the same models,
    coded 0 .. n - 1, each run at_broadcast or after_broadcasts; return, by code, whether each
    delivers at broadcast."""
    names, codes = set(MODEL_FUNCTIONS), sorted(m.code for m in MESSAGE_MODELS.values())
    if names != set(MESSAGE_MODELS) or codes != list(range(len(codes))):
        raise ImportError(f"comms.MODEL_FUNCTIONS ({', '.join(MODEL_FUNCTIONS)}) and "
                          f"config.MESSAGE_MODELS ({', '.join(MESSAGE_MODELS)}, codes {codes}) must "
                          "list the same models, coded 0 .. n - 1")
    by_code = {MESSAGE_MODELS[name].code: when for name, (when, _) in MODEL_FUNCTIONS.items()}
    if set(by_code.values()) - {AT_BROADCAST, AFTER_BROADCASTS}:
        raise ImportError(f"a message model runs {AT_BROADCAST!r} or {AFTER_BROADCASTS!r}, got "
                          f"{sorted(set(by_code.values()))}")
    return tuple(by_code[c] == AT_BROADCAST for c in range(len(codes)))


DELIVERS_AT_BROADCAST = _check_models()  # by model code: gathers the robots in range at broadcast


def _dispatch(when: str) -> Callable[..., int]:
    """The compiled ``(model, s, p, i, k) -> dropped``: the function of the model coded
    ``model`` if it runs ``when``, else 0; an if-chain over MODEL_FUNCTIONS, inlined."""
    def chain(entries: list[tuple[int, Callable[..., int]]]) -> Callable[..., int]:
        if not entries:
            @njit(inline="always", _nrt=False)
            def nothing(model, s, p, i, k):
                return 0
            return nothing
        code, fn = entries[0]
        rest = chain(entries[1:])

        @njit(inline="always", _nrt=False)
        def link(model, s, p, i, k):
            if model == code:
                return fn(s, p, i, k)
            return rest(model, s, p, i, k)
        return link

    return chain([(MESSAGE_MODELS[name].code, fn) for name, (w, fn) in MODEL_FUNCTIONS.items()
                  if w == when])


deliver_at_broadcast = _dispatch(AT_BROADCAST)
deliver_after_broadcasts = _dispatch(AFTER_BROADCASTS)


@njit(cache=True, _nrt=False)
def measure_env(s: EnvState, p: Params, land: Landscape) -> None:
    """Step 4a alone: local mean genome, noise draws and (compiled landscapes) Pi of the
    firing robots (callable landscapes: Python computes Pi before :func:`broadcast_env`)."""
    r, fires, g, rng = s.robots, s.fires, s.grid, s.rng
    px, py, cs, ci, buf, meas = r.pos_x, r.pos_y, g.start, g.items, g.buf, _measured(r)
    for i in range(fires.shape[0]):
        if fires[i]:
            k = gather(px, py, g.x, g.y, p, cs, ci, i, p.comm_r, buf)
            _measure_one(meas, p, land, rng, buf, i, k, land.compiled)


@njit(cache=True, _nrt=False)
def broadcast_env(s: EnvState, p: Params) -> int:
    """Step 4b alone: broadcasts of the firing robots, delivered by the message model; returns
    the messages dropped."""
    model = p.message_model
    gathers = DELIVERS_AT_BROADCAST[int(model)]
    r, fires, g, box = s.robots, s.fires, s.grid, s.inbox
    px, py, cs, ci, buf, mfields = r.pos_x, r.pos_y, g.start, g.items, g.buf, _message(r)
    last, has_last = box.last, box.has_last
    dropped = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            k = gather(px, py, g.x, g.y, p, cs, ci, i, p.comm_r, buf) if gathers else 0
            _record_broadcast(mfields, last, has_last, i)
            dropped += deliver_at_broadcast(model, s, p, i, k)
    return dropped + deliver_after_broadcasts(model, s, p, -1, 0)


@njit(cache=True, _nrt=False)
def measure_broadcast_env(s: EnvState, p: Params, land: Landscape) -> int:
    """:func:`measure_broadcast_inlined` as a function of its own, for the callers that count
    references (inlined into them, the arrays it takes out of ``s`` would be counted)."""
    return measure_broadcast_inlined(s, p, land)


@njit(cache=True, inline="always", _nrt=False)
def measure_broadcast_inlined(s: EnvState, p: Params, land: Landscape) -> int:
    """Steps 4a + 4b for compiled landscapes with ONE gather per firing robot (a robot's
    message depends only on its own measurement, so measuring and broadcasting robot by robot
    equals measuring all first); returns the messages dropped. Inlined into the tick: a call
    passes ``s`` (some 270 words of array records) on the stack, which at N = 20 cost about
    a third of this step. A swarm of at most :data:`swarm_ta_env.sim.grid.SCAN_MAX` robots and
    cells gathers by :func:`swarm_ta_env.sim.grid.gather_scan` (the same robots)."""
    model = p.message_model
    r, fires, g, box, rng = s.robots, s.fires, s.grid, s.inbox, s.rng
    px, py, cs, ci, buf = r.pos_x, r.pos_y, g.start, g.items, g.buf
    meas, mfields, last, has_last = _measured(r), _message(r), box.last, box.has_last
    dropped = 0
    n = fires.shape[0]
    small = n <= SCAN_MAX and p.ncx * p.ncx <= SCAN_MAX
    for i in range(n):
        if fires[i]:
            if small:
                k = gather_scan(px, py, g.cell_of, p, i, p.comm_r, buf)
            else:
                k = gather_inlined(px, py, g.x, g.y, p, cs, ci, i, p.comm_r, buf)
            _measure_one(meas, p, land, rng, buf, i, k, True)
            _record_broadcast(mfields, last, has_last, i)
            dropped += deliver_at_broadcast(model, s, p, i, k)
    return dropped + deliver_after_broadcasts(model, s, p, -1, 0)
