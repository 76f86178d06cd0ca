"""Reward modes of the envs: the paper's own Pi_n, the team reward and the difference reward.

The paper's robots are scored by their own measured Pi_n (``"individual"``). Cooperative MARL
trains on the team's objective instead, or on each robot's share of it. The three modes, all
in the units of Pi (dimensionless fitness per robot), computed at the ticks where a robot's
control loop fires (the ticks where ``"individual"`` pays Pi_n):

==============  =============================================================================
mode            reward of robot n
==============  =============================================================================
``individual``  Pi_n, the robot's own measured (noisy) reward: (1 - w) f(x_n) + w g(xbar_n)
``team``        T = (1 / N) sum_m P_m, the same for every robot of the env
``difference``  D_n = G - G_{-n} = P_n + w sum_{m != n, n in range of m} [g(xbar_m) - g(xbar_m^{-n})]
==============  =============================================================================

where, at the current tick (positions after the motion step, genomes before the policy's
update: the state the firing robots just measured):

- xbar_m is the mean genome of the k_m robots within ``comm_range_m`` of m (inclusive, m
  itself counted: the engine's measurement neighbourhood);
- P_m = (1 - w) f(x_m) + w g(xbar_m) is m's noise-free local reward (equal to Pi_m for a
  robot that measured at this tick with no noise), defined for EVERY robot, fired or not;
- G = sum_m P_m is the team objective (N T); G_{-n} is the same sum with robot n removed:
  n's own term is gone and every robot m that hears n has its mean recomputed without n,
  xbar_m^{-n} = (k_m xbar_m - x_n) / (k_m - 1).

G uses local means, so it differs from the paper's metric F(t) = (1 - w) sum f + w N g(true
mean) by the locality of g's argument only; N T is in the units of F. Difference rewards are
"factored" (Wolpert & Tumer): G_{-n} does not depend on x_n, so a change of robot n's genome
changes D_n exactly as much as it changes G, while D_n removes the other robots' noise from
n's signal (Agogino & Tumer 2008).

The team objective is noise-free by choice (:data:`TEAM_NOISE_FREE`): it is a training
signal computed by the simulator, like the metrics, not a measurement a robot makes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

REWARD_MODES = ("individual", "team", "difference")
TEAM_NOISE_FREE = True  # documented choice: team and difference rewards use noise-free f and g
DENSE_MAX_ROBOTS = 256  # above this, neighbour pairs come from a k-d tree instead of N x N distances


def check_reward_mode(reward: Any) -> str:
    """``reward`` if it is one of :data:`REWARD_MODES`, else a ValueError naming it."""
    if not isinstance(reward, str) or reward not in REWARD_MODES:
        raise ValueError(f"reward must be one of {', '.join(map(repr, REWARD_MODES))}, got {reward!r}")
    return reward


def mixture_batch(tables: np.ndarray, x: np.ndarray, env: np.ndarray) -> np.ndarray:
    """Gaussian-mixture values sum_k a_k exp(-((x - c_k) / s_k)^2) at x (float64 array) of the
    tables (float64[B, K, 3] rows (c, s, a), zero-weight rows pad) of envs ``env`` (an int
    array broadcastable to x)."""
    env = np.broadcast_to(env, x.shape)
    t = tables[env]  # [..., K, 3]
    z = (x[..., None] - t[..., 0]) / t[..., 1]
    return (t[..., 2] * np.exp(-z * z)).sum(-1)


def _neighbour_pairs(pos: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Directed pairs (m, n), m != n, with |pos_m - pos_n| <= radius, of ONE env (float64[N, 2])."""
    from scipy.spatial import cKDTree

    pairs = cKDTree(pos).query_pairs(radius, output_type="ndarray")
    if pairs.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty
    return np.concatenate([pairs[:, 0], pairs[:, 1]]), np.concatenate([pairs[:, 1], pairs[:, 0]])


def team_terms(positions: np.ndarray, genomes: np.ndarray, radius: float, w: np.ndarray,
               f: Any, g: Any, difference: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
    """(P float64[B, N], D float64[B, N]): every robot's noise-free local reward P_m and its
    difference reward D_n (module docstring) for positions float64[B, N, 2] (m), genomes
    float64[B, N], communication range ``radius`` (m), w float64[B], and f, g callables
    ``f(x, env)`` of genomes x and their env indices (see :func:`engine_landscapes`).
    ``difference=False`` skips D (None): the team reward needs P only."""
    B, N = genomes.shape
    w = np.asarray(w, dtype=np.float64).reshape(B, 1)
    if N <= DENSE_MAX_ROBOTS:
        d = positions[:, :, None, :] - positions[:, None, :, :]
        near = (d * d).sum(-1) <= radius * radius  # [B, m, n], diagonal True
        k = near.sum(-1)
        sums = np.einsum("bmn,bn->bm", near.astype(np.float64), genomes)
        xbar = sums / k
        e2, e3 = np.arange(B)[:, None], np.arange(B)[:, None, None]
        P = (1.0 - w) * f(genomes, e2) + w * g(xbar, e2)
        if not difference:
            return P, None
        other = near & ~np.eye(N, dtype=np.bool_)
        k1 = np.maximum(k - 1, 1)[:, :, None]
        without = (sums[:, :, None] - genomes[:, None, :]) / k1  # xbar_m without n, [B, m, n]
        gain = (g(xbar, e2)[:, :, None] - g(without, e3)) * other
        D = P + w * gain.sum(axis=1)
        return P, D
    P = np.empty((B, N))
    D = np.empty((B, N))
    for b in range(B):
        m, n = _neighbour_pairs(positions[b], radius)
        k = 1.0 + np.bincount(m, minlength=N)
        sums = genomes[b] + np.bincount(m, weights=genomes[b][n], minlength=N)
        xbar = sums / k
        eb = np.full(1, b)
        gx = g(xbar, eb)
        Pb = (1.0 - w[b, 0]) * f(genomes[b], eb) + w[b, 0] * gx
        P[b] = Pb
        if not difference:
            continue
        without = (sums[m] - genomes[b][n]) / (k[m] - 1.0)
        gain = np.bincount(n, weights=gx[m] - g(without, eb), minlength=N)
        D[b] = Pb + w[b, 0] * gain
    return P, (D if difference else None)


def engine_landscapes(engine: Any) -> tuple[np.ndarray, Any, Any]:
    """(w float64[B], f, g) of a :class:`~swarm_ta_env.sim.engine.SwarmEngine`; ``f(x, env)``
    evaluates env ``env``'s own landscape (its table after ``set_landscapes``) at x."""
    from swarm_ta_env.sim.state import Params

    B = engine.n_envs
    if engine.compiled:
        s = engine.state
        w = s.params[:, Params._fields.index("w")].astype(np.float64).copy()
        ftab, gtab = s.ftab, s.gtab
        return w, (lambda x, env: mixture_batch(ftab, x, env)), (lambda x, env: mixture_batch(gtab, x, env))
    return np.full(B, engine.w), (lambda x, env: engine._f(x)), (lambda x, env: engine._g(x))


def cooperative_rewards(engine: Any, reward: str, fires: np.ndarray) -> np.ndarray:
    """float64[B, N] rewards of mode ``reward`` for the robots that fire in the engine's current
    tick (0 elsewhere), read after ``begin_tick``: ``individual`` Pi_n, ``team`` T,
    ``difference`` D_n (module docstring)."""
    check_reward_mode(reward)
    if reward == "individual":
        return np.where(fires, engine.pi, 0.0)
    out = np.zeros(fires.shape)
    envs = np.flatnonzero(fires.any(axis=1))
    if envs.size == 0:
        return out
    w, f, g = engine_landscapes(engine)
    P, D = team_terms(engine.positions, engine.genomes, engine.world.comm_range_m, w, f, g,
                      difference=reward == "difference")
    value = np.broadcast_to(P.mean(axis=1, keepdims=True), P.shape) if D is None else D
    return np.where(fires, value, 0.0)
