"""Batch entry points of the compiled dynamics: the per-environment functions of
:mod:`swarm_ta_env.kernels` run over B environments, in parallel (``*_batch``, ``prange`` over
environments, which share nothing) or serially for a batch of one (``*_one``).
"""

from __future__ import annotations

from numba import njit, prange

from swarm_ta_env import layout as L
from swarm_ta_env.kernels import (
    apply_env,
    begin_tick_env,
    broadcast_env,
    record_env,
    start_env,
)


@njit(cache=True, parallel=True)
def reset_batch(robots, P, rng, cell_start, cell_items, cell_of, inbox_n, has_bcast, metrics,
                ftab, compiled):
    for b in prange(robots.shape[0]):
        start_env(robots[b], P, rng[b], cell_start[b], cell_items[b], cell_of[b], inbox_n[b],
                  has_bcast[b], metrics[b], ftab, compiled)


@njit(cache=True, parallel=True)
def begin_tick_batch(robots, P, tick, fires, rng, cell_start, cell_items, cell_of, inbox_n,
                     inbox_src, inbox_msg, last_bcast, has_bcast, buf, ftab, gtab, compiled,
                     metrics):
    for b in prange(robots.shape[0]):
        begin_tick_env(robots[b], P, tick, fires[b], rng[b], cell_start[b], cell_items[b],
                       cell_of[b], inbox_n[b], inbox_src[b], inbox_msg[b], last_bcast[b],
                       has_bcast[b], buf[b], ftab, gtab, compiled, metrics[b])


@njit(cache=True, parallel=True)
def broadcast_batch(robots, P, fires, cell_start, cell_items, inbox_n, inbox_src, inbox_msg,
                    last_bcast, has_bcast, buf, metrics):
    for b in prange(robots.shape[0]):
        metrics[b, L.MT_OVERFLOW] += broadcast_env(robots[b], P, cell_start[b], cell_items[b],
                                                   fires[b], inbox_n[b], inbox_src[b],
                                                   inbox_msg[b], last_bcast[b], has_bcast[b], buf[b])


@njit(cache=True, parallel=True)
def apply_batch(robots, fires, new_x, new_y, new_rho, inbox_n, ftab, compiled):
    for b in prange(robots.shape[0]):
        apply_env(robots[b], fires[b], new_x[b], new_y[b], new_rho[b], inbox_n[b], ftab, compiled)


@njit(cache=True, parallel=True)
def end_tick_batch(robots, P, fires, new_x, new_y, new_rho, inbox_n, ftab, gtab, col, metrics,
                   series, traj):
    """apply + record (compiled landscapes) in one launch."""
    for b in prange(robots.shape[0]):
        apply_env(robots[b], fires[b], new_x[b], new_y[b], new_rho[b], inbox_n[b], ftab, True)
        record_env(robots[b], P, gtab, True, 0.0, col, metrics[b], series[b], traj[b])


@njit(cache=True, parallel=True)
def record_batch(robots, P, gtab, compiled, g_values, col, metrics, series, traj):
    for b in prange(robots.shape[0]):
        record_env(robots[b], P, gtab, compiled, g_values[b], col, metrics[b], series[b], traj[b])


# Serial twins for a batch of one (the PettingZoo env, animations): a parallel launch wakes
# every worker thread each call, which costs more than a tick of one environment.


@njit(cache=True)
def reset_one(robots, P, rng, cell_start, cell_items, cell_of, inbox_n, has_bcast, metrics, ftab,
              compiled):
    start_env(robots[0], P, rng[0], cell_start[0], cell_items[0], cell_of[0], inbox_n[0],
              has_bcast[0], metrics[0], ftab, compiled)


@njit(cache=True)
def begin_tick_one(robots, P, tick, fires, rng, cell_start, cell_items, cell_of, inbox_n,
                   inbox_src, inbox_msg, last_bcast, has_bcast, buf, ftab, gtab, compiled, metrics):
    begin_tick_env(robots[0], P, tick, fires[0], rng[0], cell_start[0], cell_items[0], cell_of[0],
                   inbox_n[0], inbox_src[0], inbox_msg[0], last_bcast[0], has_bcast[0], buf[0],
                   ftab, gtab, compiled, metrics[0])


@njit(cache=True)
def broadcast_one(robots, P, fires, cell_start, cell_items, inbox_n, inbox_src, inbox_msg,
                  last_bcast, has_bcast, buf, metrics):
    metrics[0, L.MT_OVERFLOW] += broadcast_env(robots[0], P, cell_start[0], cell_items[0], fires[0],
                                               inbox_n[0], inbox_src[0], inbox_msg[0],
                                               last_bcast[0], has_bcast[0], buf[0])


@njit(cache=True)
def apply_one(robots, fires, new_x, new_y, new_rho, inbox_n, ftab, compiled):
    apply_env(robots[0], fires[0], new_x[0], new_y[0], new_rho[0], inbox_n[0], ftab, compiled)


@njit(cache=True)
def end_tick_one(robots, P, fires, new_x, new_y, new_rho, inbox_n, ftab, gtab, col, metrics,
                 series, traj):
    apply_env(robots[0], fires[0], new_x[0], new_y[0], new_rho[0], inbox_n[0], ftab, True)
    record_env(robots[0], P, gtab, True, 0.0, col, metrics[0], series[0], traj[0])


@njit(cache=True)
def record_one(robots, P, gtab, compiled, g_values, col, metrics, series, traj):
    record_env(robots[0], P, gtab, compiled, g_values[0], col, metrics[0], series[0], traj[0])
