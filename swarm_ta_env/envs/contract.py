"""The parts of the env contract shared by the PettingZoo and the native TorchRL env: action
modes, the Gymnasium-style episode-seed stream, and the float32 / float64 spaces.

Action modes (per robot, three components):

==============  ======================================  =========================================
mode            space                                   meaning (applied when the loop fires)
==============  ======================================  =========================================
``normalized``  [-1, 1]^3 (the default)                 x = (a_x + 1) / 2, y = +1 if a_y >= 0 else
                                                        -1, rho = a_rho * rho_scale, computed in
                                                        float64 from the given values
``raw``         [0, 1] x [-1, 1] x [-rho_limit,         x = a_x, y = +1 if a_y >= 0 else -1,
                rho_limit]                              rho = a_rho (today's [x, y, rho])
==============  ======================================  =========================================

``rho_scale`` defaults to :data:`DEFAULT_RHO_SCALE` = 5.0: over 7 scenarios (1, 2, 3.1-3.3, and
1, 2 noisy) x w in {0.2, 0.5, 0.8} x async / sync x 16 seeds of 60 s with N = 20 at the default
0.5 m communication range, Algorithm 4 (``biobjective_ee``) produced |rho| <= 4.35 (99.9%
quantile <= 2); rho grows with the number of neighbours M (rho = Delta Pi_mean y y_Mode M), so
with a 3 m range (every robot in range) it reached 15: pass a larger ``rho_scale`` there.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numba import njit

from swarm_ta_env.config import WorldConfig, check_choice, check_range
from swarm_ta_env.envs import encoding as E
from swarm_ta_env.scenarios import Scenario

ACTION_MODES = ("normalized", "raw")
ACTION_FIELDS = ("x", "y", "rho")
DEFAULT_RHO_SCALE = 5.0
DEFAULT_RHO_LIMIT = 1e6
DTYPES = (np.float32, np.float64)
_NORMALIZED_OFFSET = np.array([0.5, 0.0, 0.0])
_STREAM_KEY = 0x5EED_E915  # mixes the episode-seed stream apart from the engine's own streams


def check_dtype(dtype) -> type:
    """np.float32 or np.float64 (as a numpy scalar type); ValueError naming the bad value."""
    try:
        dt = np.dtype(dtype).type
    except TypeError:
        dt = None
    if dt not in DTYPES:
        raise ValueError(f"dtype must be np.float32 or np.float64, got {dtype!r}")
    return dt


def action_bounds(action_mode: str, rho_limit: float) -> tuple[np.ndarray, np.ndarray]:
    """float64 (low, high) of one robot's action in ``action_mode``."""
    check_choice("action_mode", action_mode, ACTION_MODES)
    if action_mode == "normalized":
        return -np.ones(3), np.ones(3)
    return np.array([0.0, -1.0, -rho_limit]), np.array([1.0, 1.0, rho_limit])


def raw_affine(action_mode: str, rho_scale: float) -> tuple[np.ndarray, np.ndarray] | None:
    """float64[3] (scale, offset) with raw = float64(a) * scale + offset (two roundings, in
    that order) for ``"normalized"`` actions; None for ``"raw"`` ones (raw = a). The mode is
    not checked here (:class:`Contract` does)."""
    if action_mode == "raw":
        return None
    # a / 2 + 1 / 2 rounds exactly like (a + 1) / 2 (halving is exact); y: a * 1 + 0 = a
    return np.array([0.5, 1.0, float(rho_scale)]), _NORMALIZED_OFFSET


def actions_to_raw(A: np.ndarray, action_mode: str, rho_scale: float) -> np.ndarray:
    """float64 [..., 3] of raw (x, y, rho) from in-space actions ``A`` [..., 3] (see the table
    in the module docstring; y keeps its value, the engine reads only its sign)."""
    A = np.asarray(A, dtype=np.float64)
    affine = raw_affine(action_mode, rho_scale)
    if affine is None:
        return A
    out = A * affine[0]
    out += affine[1]
    return out


@njit(cache=True)
def _clip_to_raw(A: np.ndarray, low: np.ndarray, high: np.ndarray, scale: np.ndarray,
                 offset: np.ndarray, affine: bool, out: np.ndarray) -> None:
    """out[k, m] = A[m, k] widened to float64, clipped into [low[k], high[k]] (a zero at a
    zero bound becomes that bound's zero, as ``np.clip`` with array bounds returns it), then
    (``affine``) times scale[k] plus offset[k], two roundings in that order."""
    for m in range(A.shape[0]):
        for k in range(3):
            v = np.float64(A[m, k])
            lo = low[k]
            hi = high[k]
            if v < lo:
                v = lo
            elif v > hi:
                v = hi
            elif v == 0.0 and (lo == 0.0 or hi == 0.0):
                v = lo if lo == 0.0 else hi
            if affine:
                v = v * scale[k] + offset[k]
            out[k, m] = v


def clip_to_raw(A: np.ndarray, low: np.ndarray, high: np.ndarray,
                affine: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
    """float64[3, ...] raw x, y and rho of actions ``A`` [..., 3] (float32 or float64, finite)
    clipped into float64[3] [``low``, ``high``], then mapped by ``affine`` (:func:`raw_affine`;
    None: raw actions). Equals ``actions_to_raw(np.clip(A, low, high), ...)`` moved to
    component-major, bit for bit (a -0.0 at a zero bound becomes +0.0), in one compiled pass
    (at 256 envs x 20 robots 27 against 47 us for the per-component numpy ops). The one action
    mapping of the envs (:meth:`Contract.clip_to_raw`) and of the learned policies' own
    training env and plug-in policy (:func:`normalized_to_raw`)."""
    A = np.asarray(A)
    lead = A.shape[:-1]
    flat = np.ascontiguousarray(A.reshape(-1, 3))
    out = np.empty((3, flat.shape[0]))
    scale, offset = affine if affine is not None else (np.ones(3), np.zeros(3))
    _clip_to_raw(flat, np.asarray(low, dtype=np.float64), np.asarray(high, dtype=np.float64),
                 scale, offset, affine is not None, out)
    return out.reshape((3, *lead))


def normalized_to_raw(A: np.ndarray, rho_scale: float = DEFAULT_RHO_SCALE) -> np.ndarray:
    """float64[3, ...] raw (x, y, rho) of ``"normalized"`` actions ``A`` [..., 3] clipped into
    [-1, 1]^3 (:func:`clip_to_raw` with that mode's bounds and mapping: x = (a_x + 1) / 2, y =
    a_y, whose sign the engine reads, rho = a_rho rho_scale)."""
    low, high = action_bounds("normalized", DEFAULT_RHO_LIMIT)
    return clip_to_raw(A, low, high, raw_affine("normalized", rho_scale))


def box(low: np.ndarray, high: np.ndarray, dtype: type) -> spaces.Box:
    """A Box of ``dtype`` whose bounds are ``low`` / ``high`` rounded to that dtype (rounding
    to nearest is monotonic, so every value inside the float64 bounds stays inside)."""
    return spaces.Box(low.astype(dtype), high.astype(dtype), dtype=dtype)


class EpisodeSeeds:
    """Gymnasium's seeding rule for a sequence of episodes.

    ``next(seed)`` with an integer returns that very seed (so ``reset(seed=s)`` gives the same
    episode as it always did) and restarts a stream derived from it; ``next(None)`` returns the
    stream's next seed, so the episodes after ``reset(seed=s)`` are reproducible too. Before any
    seed the stream comes from OS entropy.
    """

    def __init__(self) -> None:
        self._rng: np.random.Generator | None = None

    def next(self, seed: int | None = None) -> int:
        """The seed of the next episode (a non-negative integer below 2**63)."""
        if seed is not None:
            if isinstance(seed, np.integer):
                seed = int(seed)
            check_range("seed", seed, 0, integer=True)
            seed = int(seed)
            self._rng = np.random.default_rng(np.random.SeedSequence([seed, _STREAM_KEY]))
            return seed
        if self._rng is None:
            self._rng = np.random.default_rng()
        return int(self._rng.integers(0, 2**63))


def check_finite_actions(actions: np.ndarray) -> None:
    """Raise ValueError naming the first env and robot of a batch of actions [B, N, 3] that
    holds a NaN or an infinity, and its value (a diverging policy is then caught at the step
    where it started, not by the non-finite observations that follow). One ``isfinite`` over
    the batch: its cost per step is measured by ``swarm-ta bench`` (the guard row)."""
    finite = np.isfinite(actions)
    if finite.all():
        return
    b, n = (int(v) for v in np.argwhere(~finite.all(axis=-1))[0])
    raise ValueError(f"action of robot_{n} in env {b} must be finite, got {actions[b, n].tolist()}")


def checked_noise(noise_std: float | None) -> float | None:
    """``noise_std`` validated (None passes)."""
    if noise_std is not None:
        check_range("noise_std", noise_std, 0)
    return noise_std


def resolve_world(world: WorldConfig | None, *, max_cycles: int | None = None,
                  **overrides: Any) -> WorldConfig:
    """``world`` (default ``WorldConfig()``) with the non-None ``overrides`` applied; with
    ``max_cycles``, the episode lasts exactly that many ticks (duration_s = max_cycles dt_s)."""
    if world is not None and not isinstance(world, WorldConfig):
        raise ValueError(f"world must be a WorldConfig or None, got {type(world).__name__}")
    base = world if world is not None else WorldConfig()
    changes = {k: v for k, v in overrides.items() if v is not None}
    if max_cycles is not None:
        check_range("max_cycles", max_cycles, 1, integer=True)
        if changes.get("duration_s") is not None:
            raise ValueError(f"pass duration_s or max_cycles, not both (got duration_s = "
                             f"{changes['duration_s']!r}, max_cycles = {max_cycles!r})")
        dt = changes.get("dt_s", base.dt_s)
        check_range("dt_s", dt, 0, 1.0, lo_open=True)
        changes["duration_s"] = int(max_cycles) * float(dt)
    out = base.replace(**changes)
    if max_cycles is not None and out.n_ticks != int(max_cycles):
        raise ValueError(f"max_cycles = {max_cycles!r} is not representable with dt_s = {out.dt_s!r}")
    return out


class Contract:
    """Spaces and action mapping of one env configuration (shared by both envs).

    Args:
        world, scenario, w: the world (``n_robots``, inbox capacity), landscape and weight.
        dtype: np.float32 (default) or np.float64 for observations, state and actions.
        action_mode: ``"normalized"`` or ``"raw"`` (module docstring).
        rho_scale: rho of a normalized a_rho = 1 (> 0). rho_limit: bound of the raw rho (> 0).
        obs_slots: message slots per observation, in [0, N - 1] (default N - 1).
    """

    def __init__(self, world: WorldConfig, scenario: Scenario, w: float, *, dtype: Any = np.float32,
                 action_mode: str = "normalized", rho_scale: float = DEFAULT_RHO_SCALE,
                 rho_limit: float = DEFAULT_RHO_LIMIT, obs_slots: int | None = None) -> None:
        check_range("w", w, 0, 1)
        self.dtype = check_dtype(dtype)
        check_choice("action_mode", action_mode, ACTION_MODES)
        check_range("rho_scale", rho_scale, 0, lo_open=True)
        check_range("rho_limit", rho_limit, 0, lo_open=True)
        N = world.n_robots
        if obs_slots is None:
            obs_slots = N - 1
        check_range("obs_slots", obs_slots, 0, N - 1, integer=True)
        self.n_robots = N
        self.action_mode = action_mode
        self.rho_scale = float(rho_scale)
        self.rho_limit = float(rho_limit)
        self.obs_slots = int(obs_slots)
        self.n_slots = min(world.resolved_inbox_capacity, self.obs_slots)  # slots ever filled
        self.obs_size = E.observation_size(N, self.obs_slots)
        self.state_size = E.state_size(N)
        rho_bound = self.rho_scale if action_mode == "normalized" else self.rho_limit
        self.obs_low, self.obs_high = E.observation_bounds(scenario, w, N, self.obs_slots, rho_bound)
        self.state_low, self.state_high = E.state_bounds(scenario, w, N, rho_bound)
        self.action_low, self.action_high = action_bounds(action_mode, self.rho_limit)
        # the action space's bounds as its Box holds them (rounded to dtype: float32(0.1) is
        # above 0.1): what both envs validate and clip actions against, so that every action
        # the space holds is accepted
        self.space_low = self.action_low.astype(self.dtype)
        self.space_high = self.action_high.astype(self.dtype)
        self._affine = raw_affine(action_mode, self.rho_scale)
        self._clip_low = self.space_low.astype(np.float64)
        self._clip_high = self.space_high.astype(np.float64)

    def observation_space(self) -> spaces.Box:
        """A fresh Box of one robot's observation."""
        return box(self.obs_low, self.obs_high, self.dtype)

    def state_space(self) -> spaces.Box:
        """A fresh Box of the global state."""
        return box(self.state_low, self.state_high, self.dtype)

    def action_space(self) -> spaces.Box:
        """A fresh Box of one robot's action."""
        return box(self.action_low, self.action_high, self.dtype)

    def to_raw(self, A: np.ndarray) -> np.ndarray:
        """float64 [..., 3] raw (x, y, rho) of in-space actions ``A`` [..., 3]."""
        return actions_to_raw(A, self.action_mode, self.rho_scale)

    def clip_to_raw(self, A: np.ndarray) -> np.ndarray:
        """float64[3, ...] raw x, y and rho of actions ``A`` [..., 3] (float32 or float64,
        finite) clipped into the action space (its own bounds, ``space_low`` / ``space_high``):
        what both envs apply (:func:`clip_to_raw`)."""
        return clip_to_raw(A, self._clip_low, self._clip_high, self._affine)
