"""The ONE tick sequence with a compiled policy: :func:`run_ticks` runs ticks of one
environment, the policy deciding between the measurement and the apply step::

    for k in t0 .. t1 - 1:
        begin_tick_env(s, p, land, k)        # motion, grid, clocks, measure, messages
        policy_act(pol, s, k, out)           # out[0], out[1], out[2] = new x, y, rho
        end_tick_env(s, p, land, out..., k)  # firing robots adopt them; L, G, F recorded

A compiled policy is a NamedTuple of its arrays (batch form, leading axis B) with two
compiled functions registered for its class by :func:`register_policy`: ``env_view(pol, b)``
(environment b's part) and ``act(pol_b, s, tick, out)``. numba resolves them from the type at
compile time, so the policy is inlined into the tick loop and caching works (a function
passed as an argument would defeat numba's cache). :class:`Actions` (given arrays, held) is
the engine's own policy; :mod:`agents.rule_based` registers the paper's algorithms.

A policy class defined outside the kernel packages (a plug-in's) is compiled into the tick
kernels but never cached on disk for them (:func:`check_policy`): the cache is keyed by the
packages' sources only, so it could not see an edit to the plug-in's ``act``, and an entry
naming the plug-in's class would break every later load of the kernel in a process that cannot
import that class.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numba.core.caching import FunctionCache
from numba.core.dispatcher import Dispatcher
from numba.extending import overload

from swarm_ta_env.kernel_cache import KERNEL_PACKAGES
from swarm_ta_env.sim.kernels import begin_tick_env, end_tick_env
from swarm_ta_env.sim.state import EnvState, Landscape, Params


def policy_env(pol: Any, b: int) -> Any:
    """Environment ``b``'s part of a batch policy (compiled only; see :func:`register_policy`)."""
    raise NotImplementedError("policy_env is compiled only")


def policy_act(pol: Any, s: EnvState, tick: int, out: np.ndarray) -> None:
    """Write new (x, y, rho) rows into ``out`` (compiled only; see :func:`register_policy`)."""
    raise NotImplementedError("policy_act is compiled only")


_REGISTERED: set[type] = set()


def register_policy(cls: type, env_view: Callable, act: Callable) -> None:
    """Make NamedTuple class ``cls`` a compiled policy: ``env_view(pol, b)`` returns
    environment b's policy record, ``act(pol_b, s, tick, out)`` fills out float64[3, N] with
    the new (x, y, rho) of environment state ``s`` at tick ``tick`` (only the firing robots'
    entries are applied). Both are ``@njit(cache=True, _nrt=False)`` functions, like every
    kernel of the tick (see :mod:`swarm_ta_env.sim.state`: a function that returns views must not
    count references when its callers do not).

    ``act`` may read the robots' genome and message fields (genome, pi, msg_y, msg_rho,
    f_cache, xbar_local, n_in_range, noise_*), ``fires`` and the inbox, and its own record;
    it must not read the motion fields (positions, headings, timers, clocks) or the grid:
    a single large swarm (:mod:`swarm_ta_env.sim.threaded.parallel`) moves its robots for the next tick
    while the policy decides (the other threads, and this one once the policy is done, share
    out those motion steps in chunks: :func:`swarm_ta_env.sim.threaded.pipeline.claim_motion_steps`)."""
    _REGISTERED.add(cls)

    @overload(policy_env, jit_options={"_nrt": False})
    def _env(pol, b):
        if getattr(pol, "instance_class", None) is cls:
            return lambda pol, b: env_view(pol, b)
        return None

    @overload(policy_act, jit_options={"_nrt": False})
    def _act(pol, s, tick, out):
        if getattr(pol, "instance_class", None) is cls:
            return lambda pol, s, tick, out: act(pol, s, tick, out)
        return None


def check_policy(pol: Any) -> None:
    """Raise TypeError unless ``pol`` is an instance of a class registered by
    :func:`register_policy` (what :meth:`swarm_ta_env.SwarmEngine.run` accepts). For a class
    from outside :data:`swarm_ta_env.kernel_cache.KERNEL_PACKAGES`, first make sure no kernel
    caches a compile for it on disk (:class:`_PackageOnlyCache`)."""
    cls = type(pol)
    if cls not in _REGISTERED:
        raise TypeError(f"{cls.__name__} is not a registered compiled policy (see "
                        "swarm_ta_env.sim.ticks.register_policy; e.g. ticks.Actions(x, y, rho) or "
                        "a policy's .compiled(), agents.base.Policy.compiled)")
    if cls.__module__.partition(".")[0] not in KERNEL_PACKAGES:
        _FOREIGN.add(cls)
        _guard_kernel_caches()


_FOREIGN: set[type] = set()  # registered policy classes from outside the kernel packages


def _names_foreign(ty: Any) -> bool:
    """True if numba type (or signature tuple) ``ty`` is or holds a foreign policy class."""
    if isinstance(ty, tuple):
        return any(_names_foreign(t) for t in ty)
    if getattr(ty, "instance_class", None) in _FOREIGN:
        return True
    inner = getattr(ty, "types", None)
    return isinstance(inner, tuple) and any(_names_foreign(t) for t in inner)


class _PackageOnlyCache:
    """A kernel's disk cache that neither loads nor saves a compile whose signature names a
    foreign policy class (:data:`_FOREIGN`); everything else goes to numba's cache as before."""

    def __init__(self, inner: FunctionCache) -> None:
        self._inner = inner

    def load_overload(self, sig: Any, target_context: Any) -> Any:
        return None if _names_foreign(sig) else self._inner.load_overload(sig, target_context)

    def save_overload(self, sig: Any, data: Any) -> None:
        if not _names_foreign(sig):
            self._inner.save_overload(sig, data)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def _guard_kernel_caches() -> None:
    """Wrap the disk cache of every kernel of the loaded kernel-package modules in a
    :class:`_PackageOnlyCache` (once each)."""
    for name, module in list(sys.modules.items()):
        if module is None or name.partition(".")[0] not in KERNEL_PACKAGES:
            continue
        for value in list(vars(module).values()):
            if isinstance(value, Dispatcher) and isinstance(value._cache, FunctionCache):
                value._cache = _PackageOnlyCache(value._cache)


class Actions(NamedTuple):
    """The policy "these actions": new x, y, rho (float64[B, N] each; [N] per environment),
    the same at every tick."""

    x: np.ndarray
    y: np.ndarray
    rho: np.ndarray


@njit(cache=True, _nrt=False)
def _actions_env(pol: Actions, b: int) -> Actions:
    return Actions(pol.x[b], pol.y[b], pol.rho[b])


@njit(cache=True, _nrt=False)
def _actions_act(pol: Actions, s: EnvState, tick: int, out: np.ndarray) -> None:
    x, y, rho = pol.x, pol.y, pol.rho
    for i in range(x.shape[0]):
        out[0, i] = x[i]
        out[1, i] = y[i]
        out[2, i] = rho[i]


register_policy(Actions, _actions_env, _actions_act)


@njit(cache=True, _nrt=False)
def run_ticks(s: EnvState, p: Params, land: Landscape, t0: int, t1: int, pol: Any,
              out: np.ndarray) -> None:
    """Run ticks t0 .. t1 - 1 of one environment (compiled landscape) with compiled policy
    ``pol`` (an environment's record, see :func:`register_policy`); ``out`` is float64[3, N]
    scratch for the actions."""
    ox, oy, orho = out[0], out[1], out[2]
    for k in range(t0, t1):
        begin_tick_env(s, p, land, k)
        policy_act(pol, s, k, out)
        end_tick_env(s, p, land, ox, oy, orho, k)
