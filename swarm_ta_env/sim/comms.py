"""Measurement and messages of a tick (steps 4a-4b of :mod:`swarm_ta_env.sim.kernels`), per
environment: a firing robot's local mean genome and Pi, its broadcast, and the inbox or
snapshot delivery. Robots in range come from :func:`swarm_ta_env.sim.grid.gather` (into
``s.grid.buf``), in index order, the robot itself included.

Records are taken apart once per environment and tick (``r = s.robots`` ...): the per-robot
helpers get the sub-records, since taking a record of 20 arrays out of ``s`` inside a robot
loop costs 20 reference counts each time.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarm_ta_env.scenarios import mixture_value
from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.grid import gather
from swarm_ta_env.sim.rng import normal
from swarm_ta_env.sim.state import EnvState, Inbox, Landscape, Params, Robots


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
def _broadcast_one(r: tuple, box: Inbox, buf: np.ndarray, i: int, k: int, deliver: bool) -> int:
    """Step 4b for firing robot i: record its broadcast and (``deliver``, the inbox model)
    put it in the inboxes of the other robots in buf[:k]; return the messages dropped."""
    genome, pi, msg_y, msg_rho = r
    count, sender, msg, last, has_last = box
    last[i, L.M_X] = genome[i]
    last[i, L.M_PI] = pi[i]
    last[i, L.M_Y] = msg_y[i]
    last[i, L.M_RHO] = msg_rho[i]
    has_last[i] = True
    if not deliver:
        return 0
    dropped = 0
    for a in range(k):
        j = buf[a]
        if j != i:
            dropped += deliver_to(count, sender, msg, j, i, last[i, L.M_X], last[i, L.M_PI],
                                  last[i, L.M_Y], last[i, L.M_RHO])
    return dropped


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


@njit(cache=True, _nrt=False)
def _snapshot_fill(s: EnvState, p: Params) -> int:
    """"snapshot" model, after all broadcasts: each firing robot's inbox is the last
    broadcast of every robot now in range; returns the messages dropped."""
    r, fires, g, box = s.robots, s.fires, s.grid, s.inbox
    px, py, buf = r.pos_x, r.pos_y, g.buf
    last, has_last, count, sender, msg = box.last, box.has_last, box.count, box.sender, box.msg
    cap = sender.shape[1]
    dropped = 0
    for i in range(fires.shape[0]):
        if not fires[i]:
            continue
        k = gather(px, py, g.x, g.y, p, g.start, g.items, i, p.comm_r, buf)
        m = 0
        for a in range(k):
            j = buf[a]
            if j == i or not has_last[j]:
                continue
            if m >= cap:
                dropped += 1
                continue
            sender[i, m] = j
            for f in range(L.N_MSG):
                msg[i, m, f] = last[j, f]
            m += 1
        count[i] = m
    return dropped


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
    """Step 4b alone: broadcasts of the firing robots into the inboxes; returns messages dropped."""
    snapshot = p.snapshot
    r, fires, g, box = s.robots, s.fires, s.grid, s.inbox
    px, py, cs, ci, buf, mfields = r.pos_x, r.pos_y, g.start, g.items, g.buf, _message(r)
    dropped = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            k = 0 if snapshot else gather(px, py, g.x, g.y, p, cs, ci, i, p.comm_r, buf)
            dropped += _broadcast_one(mfields, box, buf, i, k, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(s, p)
    return dropped


@njit(cache=True, _nrt=False)
def measure_broadcast_env(s: EnvState, p: Params, land: Landscape) -> int:
    """Steps 4a + 4b for compiled landscapes with ONE gather per firing robot (a robot's
    message depends only on its own measurement, so measuring and broadcasting robot by robot
    equals measuring all first); returns the messages dropped."""
    snapshot = p.snapshot
    r, fires, g, box, rng = s.robots, s.fires, s.grid, s.inbox, s.rng
    px, py, cs, ci, buf = r.pos_x, r.pos_y, g.start, g.items, g.buf
    meas, mfields = _measured(r), _message(r)
    dropped = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            k = gather(px, py, g.x, g.y, p, cs, ci, i, p.comm_r, buf)
            _measure_one(meas, p, land, rng, buf, i, k, True)
            dropped += _broadcast_one(mfields, box, buf, i, k, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(s, p)
    return dropped
