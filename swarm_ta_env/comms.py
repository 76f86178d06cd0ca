"""Measurement and messages of a tick (steps 4a-4b of :mod:`swarm_ta_env.kernels`), per
environment: a firing robot's local mean genome and Pi, its broadcast, and the inbox or
snapshot delivery. Robots in range come from :func:`swarm_ta_env.grid.gather` (into ``s.grid.buf``), in index
order, the robot itself included.
"""

from __future__ import annotations

from numba import njit

from swarm_ta_env import layout as L
from swarm_ta_env.grid import gather
from swarm_ta_env.rng import normal
from swarm_ta_env.scenarios import mixture_value
from swarm_ta_env.state import EnvState, Landscape, Params


@njit(cache=True, inline="always")
def _measure_one(s: EnvState, p: Params, land: Landscape, i: int, k: int, compiled: bool) -> None:
    """Step 4a for firing robot i whose ``k`` robots in range (itself included) are in the
    grid's buf."""
    r, buf = s.robots, s.grid.buf
    total = 0.0
    for a in range(k):
        total += r.genome[buf[a]]
    xbar = total / k
    r.xbar_local[i] = xbar
    r.n_in_range[i] = k
    noise = p.noise
    if noise > 0.0:
        r.noise_f[i] = normal(s.rng, 0.0, noise)
        r.noise_g[i] = normal(s.rng, 0.0, noise)
    if compiled:
        w = p.w
        fv = mixture_value(land.ftab, r.genome[i]) + r.noise_f[i]
        gv = mixture_value(land.gtab, xbar) + r.noise_g[i]
        r.pi[i] = (1.0 - w) * fv + w * gv


@njit(cache=True, inline="always")
def _broadcast_one(s: EnvState, i: int, k: int, deliver: bool) -> int:
    """Step 4b for firing robot i: record its broadcast and (``deliver``, the inbox model)
    put it in the inboxes of the other robots in buf[:k]; return the messages dropped."""
    r, buf, box = s.robots, s.grid.buf, s.inbox
    last, count, sender, msg = box.last, box.count, box.sender, box.msg
    last[i, L.M_X] = r.genome[i]
    last[i, L.M_PI] = r.pi[i]
    last[i, L.M_Y] = r.msg_y[i]
    last[i, L.M_RHO] = r.msg_rho[i]
    box.has_last[i] = True
    if not deliver:
        return 0
    cap = sender.shape[1]
    dropped = 0
    for a in range(k):
        j = buf[a]
        if j == i:
            continue
        m = count[j]
        slot = m
        for q in range(m):
            if sender[j, q] == i:
                slot = q
                break
        if slot == m:
            if m >= cap:
                dropped += 1
                continue
            count[j] = m + 1
            sender[j, slot] = i
        for f in range(L.N_MSG):
            msg[j, slot, f] = last[i, f]
    return dropped


@njit(cache=True)
def _snapshot_fill(s: EnvState, p: Params) -> int:
    """"snapshot" model, after all broadcasts: each firing robot's inbox is the last
    broadcast of every robot now in range; returns the messages dropped."""
    r, fires, buf, box = s.robots, s.fires, s.grid.buf, s.inbox
    last, has_last, count, sender, msg = box.last, box.has_last, box.count, box.sender, box.msg
    cap = sender.shape[1]
    dropped = 0
    for i in range(fires.shape[0]):
        if not fires[i]:
            continue
        k = gather(r, p, s.grid, i, p.comm_r)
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


@njit(cache=True)
def measure_env(s: EnvState, p: Params, land: Landscape) -> None:
    """Step 4a alone: local mean genome, noise draws and (compiled landscapes) Pi of the
    firing robots (callable landscapes: Python computes Pi before :func:`broadcast_env`)."""
    fires = s.fires
    for i in range(fires.shape[0]):
        if fires[i]:
            k = gather(s.robots, p, s.grid, i, p.comm_r)
            _measure_one(s, p, land, i, k, land.compiled)


@njit(cache=True)
def broadcast_env(s: EnvState, p: Params) -> int:
    """Step 4b alone: broadcasts of the firing robots into the inboxes; returns messages dropped."""
    snapshot = p.snapshot
    fires = s.fires
    dropped = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            k = 0 if snapshot else gather(s.robots, p, s.grid, i, p.comm_r)
            dropped += _broadcast_one(s, i, k, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(s, p)
    return dropped


@njit(cache=True)
def measure_broadcast_env(s: EnvState, p: Params, land: Landscape) -> int:
    """Steps 4a + 4b for compiled landscapes with ONE gather per firing robot (a robot's
    message depends only on its own measurement, so measuring and broadcasting robot by robot
    equals measuring all first); returns the messages dropped."""
    snapshot = p.snapshot
    fires = s.fires
    dropped = 0
    for i in range(fires.shape[0]):
        if fires[i]:
            k = gather(s.robots, p, s.grid, i, p.comm_r)
            _measure_one(s, p, land, i, k, True)
            dropped += _broadcast_one(s, i, k, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(s, p)
    return dropped
