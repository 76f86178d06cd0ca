"""Batch entry points of the compiled dynamics: the per-environment functions of
:mod:`swarm_ta_env.sim.kernels` and :func:`swarm_ta_env.sim.ticks.run_ticks` run over the B
environments of a batch. Python passes the batch as ``*arrays`` (the arrays of
:class:`swarm_ta_env.sim.state.BatchArrays`, in order); each kernel names them again and cuts out
environment b's records. A batch of one runs serially inside the same kernel (a parallel launch
wakes every worker thread, which costs more than a tick of one environment); larger batches
run environments in parallel (``prange``; environments share nothing). Each environment's
clock is ``ticks[b]`` (completed ticks).
"""

from __future__ import annotations

from typing import Any

from numba import njit, prange, typeof
from numba.core import types

from swarm_ta_env.sim import layout as L
from swarm_ta_env.sim.kernels import (
    apply_env,
    begin_tick_env,
    broadcast_env,
    end_tick_env,
    record_env,
    start_env,
)
from swarm_ta_env.sim.state import BatchArrays, env_of, landscape_of, params_of
from swarm_ta_env.sim.threaded.parallel import begin_tick_par
from swarm_ta_env.sim.threaded.pipeline import run_ticks_par
from swarm_ta_env.sim.ticks import policy_env, run_ticks


@njit(cache=True, _nrt=False)
def _start(arrays, b, compiled):
    st = BatchArrays(*arrays)
    start_env(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, compiled))


@njit(cache=True, parallel=True)
def reset_batch(envs, compiled, *arrays):
    """Start new episodes in environments ``envs`` (int64 indices; their rng already seeded)."""
    n = envs.shape[0]
    if n == 1:
        _start(arrays, envs[0], compiled)
    else:
        for a in prange(n):
            _start(arrays, envs[a], compiled)


@njit(cache=True, _nrt=False)
def _begin(arrays, b, compiled):
    st = BatchArrays(*arrays)
    begin_tick_env(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, compiled),
                   st.ticks[b])


@njit(cache=True, parallel=True)
def begin_tick_batch(envs, compiled, *arrays):
    """Steps 1-4 of the next tick in environments ``envs``."""
    n = envs.shape[0]
    if n == 1:
        _begin(arrays, envs[0], compiled)
    else:
        for a in prange(n):
            _begin(arrays, envs[a], compiled)


@njit(cache=True, _nrt=False)
def _broadcast(arrays, b):
    st = BatchArrays(*arrays)
    st.metrics[b, L.MT_OVERFLOW] += broadcast_env(env_of(st, b), params_of(st.params[b]))


@njit(cache=True, parallel=True)
def broadcast_batch(envs, *arrays):
    """Step 4b (broadcast, deliver) in environments ``envs`` (landscapes that are not compiled)."""
    n = envs.shape[0]
    if n == 1:
        _broadcast(arrays, envs[0])
    else:
        for a in prange(n):
            _broadcast(arrays, envs[a])


@njit(cache=True, _nrt=False)
def _apply(arrays, b, compiled, new_x, new_y, new_rho):
    st = BatchArrays(*arrays)
    apply_env(env_of(st, b), landscape_of(st, b, compiled), new_x[b], new_y[b], new_rho[b])


@njit(cache=True, parallel=True)
def apply_batch(envs, compiled, new_x, new_y, new_rho, *arrays):
    """Step 6a in environments ``envs`` (float64[B, N] actions)."""
    n = envs.shape[0]
    if n == 1:
        _apply(arrays, envs[0], compiled, new_x, new_y, new_rho)
    else:
        for a in prange(n):
            _apply(arrays, envs[a], compiled, new_x, new_y, new_rho)


@njit(cache=True, _nrt=False)
def _record(arrays, b, compiled, g_values):
    st = BatchArrays(*arrays)
    record_env(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, compiled), g_values[b],
               st.ticks[b])


@njit(cache=True, parallel=True)
def record_batch(envs, compiled, g_values, *arrays):
    """Step 6b at column ticks[b] in environments ``envs`` (``g_values[b]``: g(xbar) when the
    landscape is not compiled)."""
    n = envs.shape[0]
    if n == 1:
        _record(arrays, envs[0], compiled, g_values)
    else:
        for a in prange(n):
            _record(arrays, envs[a], compiled, g_values)


@njit(cache=True, _nrt=False)
def _end(arrays, b, new_x, new_y, new_rho):
    st = BatchArrays(*arrays)
    end_tick_env(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, True), new_x[b],
                 new_y[b], new_rho[b], st.ticks[b])
    st.ticks[b] += 1


@njit(cache=True, parallel=True)
def end_tick_batch(envs, new_x, new_y, new_rho, *arrays):
    """Step 6 (apply + record, compiled landscapes) in environments ``envs``; ticks[b] += 1."""
    n = envs.shape[0]
    if n == 1:
        _end(arrays, envs[0], new_x, new_y, new_rho)
    else:
        for a in prange(n):
            _end(arrays, envs[a], new_x, new_y, new_rho)


@njit(cache=True, _nrt=False)
def _run(arrays, b, pol, stop, out):
    st = BatchArrays(*arrays)
    run_ticks(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, True), st.ticks[b], stop,
              policy_env(pol, b), out[b])
    st.ticks[b] = max(st.ticks[b], stop)


@njit(cache=True, parallel=True)
def run_batch(envs, pol, stop, out, *arrays):
    """Whole ticks up to ``stop`` in environments ``envs`` with compiled policy ``pol``
    (compiled landscapes); ``out`` is float64[B, 3, N] action scratch."""
    n = envs.shape[0]
    if n == 1:
        _run(arrays, envs[0], pol, stop, out)
    else:
        for a in prange(n):
            _run(arrays, envs[a], pol, stop, out)


@njit(cache=True, _nrt=False)
def _begin_par(arrays, b, compiled, n_threads):
    st = BatchArrays(*arrays)
    begin_tick_par(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, compiled),
                   st.ticks[b], n_threads)


@njit(cache=True)
def begin_tick_one_par(b, compiled, n_threads, *arrays):
    """:func:`begin_tick_batch` for environment ``b`` alone, its robots split over
    ``n_threads`` threads (:mod:`swarm_ta_env.sim.threaded.parallel`; the same results)."""
    _begin_par(arrays, b, compiled, n_threads)


@njit(cache=True, _nrt=False)
def _run_par(arrays, b, pol, stop, out, n_threads, sort_every):
    st = BatchArrays(*arrays)
    run_ticks_par(env_of(st, b), params_of(st.params[b]), landscape_of(st, b, True), st.ticks[b],
                  stop, policy_env(pol, b), out[b], n_threads, sort_every)
    st.ticks[b] = max(st.ticks[b], stop)


@njit(cache=True)
def run_one_par(b, pol, stop, out, n_threads, sort_every, *arrays):
    """:func:`run_batch` for environment ``b`` alone, its robots split over ``n_threads``
    threads (:mod:`swarm_ta_env.sim.threaded.parallel`; the same results), the motion fields in
    space order re-sorted every ``sort_every`` ticks (0: index order;
    :mod:`swarm_ta_env.sim.threaded.space_order`)."""
    _run_par(arrays, b, pol, stop, out, n_threads, sort_every)


class Launcher:
    """Calls one batch kernel with an engine's arrays, skipping numba's per-call typing once
    the kernel is compiled for their types (an engine's arrays never change type). Typing the
    19 arrays of a batch costs about 2 us per call, more than a tick of 20 robots; the
    compiled entry point takes the arrays as one tuple.

    Pickles as the kernel's name in this module: the compiled entry point (a numba closure)
    cannot be pickled, and is looked up again on the first call after loading."""

    def __init__(self, kernel: Any) -> None:
        name = getattr(getattr(kernel, "py_func", None), "__name__", None)
        if name is None or globals().get(name) is not kernel:
            raise ValueError(f"Launcher needs a kernel of {__name__}, got {kernel!r}")
        self.kernel = kernel
        self.entry: Any = None

    def __getstate__(self) -> dict[str, str]:
        return {"kernel": self.kernel.py_func.__name__}

    def __setstate__(self, state: dict[str, str]) -> None:
        self.kernel = globals()[state["kernel"]]
        self.entry = None

    def __call__(self, *args: Any, arrays: tuple) -> None:
        """``kernel(*args, *arrays)``."""
        if self.entry is not None:
            self.entry(*args, arrays)
            return
        self.kernel(*args, *arrays)  # compiles or loads from the cache, and runs
        sig = (*(typeof(a) for a in args), types.BaseTuple.from_types([typeof(a) for a in arrays]))
        result = self.kernel.overloads.get(sig)
        self.entry = None if result is None else result.entry_point
