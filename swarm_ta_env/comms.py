"""Measurement and messages of a tick (steps 4a-4b of :mod:`swarm_ta_env.kernels`), per
environment: a firing robot's local mean genome and Pi, its broadcast, and the inbox or
snapshot delivery. Robots in range come from :func:`swarm_ta_env.kernels.gather`, in index
order, the robot itself included.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarm_ta_env import layout as L
from swarm_ta_env.grid import gather
from swarm_ta_env.rng import normal
from swarm_ta_env.scenarios import mixture_value


@njit(cache=True, inline="always")
def _measure_one(R, P, i, k, buf, ftab, gtab, compiled, rng) -> None:
    """Step 4a for firing robot i whose ``k`` robots in range (itself included) are in buf."""
    s = 0.0
    for a in range(k):
        s += R[L.GENOME, buf[a]]
    xbar = s / k
    R[L.XBAR_LOCAL, i] = xbar
    R[L.N_IN_RANGE, i] = k
    noise = P[L.P_NOISE]
    if noise > 0.0:
        R[L.NOISE_F, i] = normal(rng, 0.0, noise)
        R[L.NOISE_G, i] = normal(rng, 0.0, noise)
    if compiled:
        w = P[L.P_W]
        fv = mixture_value(ftab, R[L.GENOME, i]) + R[L.NOISE_F, i]
        gv = mixture_value(gtab, xbar) + R[L.NOISE_G, i]
        R[L.PI, i] = (1.0 - w) * fv + w * gv


@njit(cache=True, inline="always")
def _broadcast_one(R, i, k, buf, inbox_n, inbox_src, inbox_msg, last_bcast, has_bcast,
                   deliver) -> int:
    """Step 4b for firing robot i: record its broadcast and (``deliver``, the inbox model)
    put it in the inboxes of the other robots in buf[:k]; return the messages dropped."""
    last_bcast[i, L.M_X] = R[L.GENOME, i]
    last_bcast[i, L.M_PI] = R[L.PI, i]
    last_bcast[i, L.M_Y] = R[L.MSG_Y, i]
    last_bcast[i, L.M_RHO] = R[L.MSG_RHO, i]
    has_bcast[i] = True
    if not deliver:
        return 0
    cap = inbox_src.shape[1]
    dropped = 0
    for a in range(k):
        j = buf[a]
        if j == i:
            continue
        m = inbox_n[j]
        slot = m
        for q in range(m):
            if inbox_src[j, q] == i:
                slot = q
                break
        if slot == m:
            if m >= cap:
                dropped += 1
                continue
            inbox_n[j] = m + 1
            inbox_src[j, slot] = i
        for f in range(L.N_MSG):
            inbox_msg[j, slot, f] = last_bcast[i, f]
    return dropped


@njit(cache=True)
def _snapshot_fill(R, P, cell_start, cell_items, fires, inbox_n, inbox_src, inbox_msg,
                   last_bcast, has_bcast, buf) -> int:
    """"snapshot" model, after all broadcasts: each firing robot's inbox is the last
    broadcast of every robot now in range; returns the messages dropped."""
    cap = inbox_src.shape[1]
    dropped = 0
    for i in range(R.shape[1]):
        if not fires[i]:
            continue
        k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
        m = 0
        for a in range(k):
            j = buf[a]
            if j == i or not has_bcast[j]:
                continue
            if m >= cap:
                dropped += 1
                continue
            inbox_src[i, m] = j
            for f in range(L.N_MSG):
                inbox_msg[i, m, f] = last_bcast[j, f]
            m += 1
        inbox_n[i] = m
    return dropped


@njit(cache=True)
def measure_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                fires: np.ndarray, ftab: np.ndarray, gtab: np.ndarray, compiled: bool,
                rng: np.ndarray, buf: np.ndarray) -> None:
    """Step 4a alone: local mean genome, noise draws and (compiled landscapes) Pi of the
    firing robots (callable landscapes: Python computes Pi before :func:`broadcast_env`)."""
    for i in range(R.shape[1]):
        if fires[i]:
            k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
            _measure_one(R, P, i, k, buf, ftab, gtab, compiled, rng)


@njit(cache=True)
def broadcast_env(R: np.ndarray, P: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                  fires: np.ndarray, inbox_n: np.ndarray, inbox_src: np.ndarray,
                  inbox_msg: np.ndarray, last_bcast: np.ndarray, has_bcast: np.ndarray,
                  buf: np.ndarray) -> int:
    """Step 4b alone: broadcasts of the firing robots into the inboxes; returns messages dropped."""
    snapshot = P[L.P_SNAPSHOT] != 0.0
    dropped = 0
    for i in range(R.shape[1]):
        if fires[i]:
            k = 0 if snapshot else gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
            dropped += _broadcast_one(R, i, k, buf, inbox_n, inbox_src, inbox_msg, last_bcast,
                                      has_bcast, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(R, P, cell_start, cell_items, fires, inbox_n, inbox_src,
                                  inbox_msg, last_bcast, has_bcast, buf)
    return dropped


@njit(cache=True)
def measure_broadcast_env(R, P, cell_start, cell_items, fires, ftab, gtab, rng, buf, inbox_n,
                          inbox_src, inbox_msg, last_bcast, has_bcast) -> int:
    """Steps 4a + 4b for compiled landscapes with ONE gather per firing robot (a robot's
    message depends only on its own measurement, so measuring and broadcasting robot by robot
    equals measuring all first); returns the messages dropped."""
    snapshot = P[L.P_SNAPSHOT] != 0.0
    dropped = 0
    for i in range(R.shape[1]):
        if fires[i]:
            k = gather(R, P, cell_start, cell_items, i, P[L.P_COMM_R], buf)
            _measure_one(R, P, i, k, buf, ftab, gtab, True, rng)
            dropped += _broadcast_one(R, i, k, buf, inbox_n, inbox_src, inbox_msg, last_bcast,
                                      has_bcast, not snapshot)
    if snapshot:
        dropped += _snapshot_fill(R, P, cell_start, cell_items, fires, inbox_n, inbox_src,
                                  inbox_msg, last_bcast, has_bcast, buf)
    return dropped
