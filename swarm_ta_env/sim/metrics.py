"""Per-run metrics of SPEC section 5, from what the kernels record every tick.

All fitness values are noise-free and use the TRUE swarm mean xbar(t) of all N genomes:
L(t) = sum_n f(x_n(t)), G(t) = N g(xbar(t)), F(t) = (1 - w) L(t) + w G(t), sampled at
t_k = k dt for k = 0 (the reset state) .. K.
"""

from __future__ import annotations

import numpy as np

from swarm_ta_env.sim import layout as L

METRIC_NAMES = ("peak_local", "peak_global", "peak_total", "peak_time_s", "mean_total",
                "convergence_time", "final_xbar", "final_genome_std")

CONVERGENCE_FRACTION = 0.95  # SPEC section 5 (choice): first t with F >= F0 + 0.95 (F* - F0)


def convergence_times(series_f: np.ndarray, peak_f: np.ndarray, dt: float,
                      fraction: float = CONVERGENCE_FRACTION) -> np.ndarray:
    """First time (s) at which F(t) >= F(0) + fraction * (F(t*) - F(0)), per row of
    ``series_f`` (float[B, K + 1]); ``peak_f`` is F(t*) per row."""
    f0 = series_f[:, 0]
    threshold = f0 + fraction * (peak_f - f0)
    reached = series_f >= threshold[:, None]
    return np.argmax(reached, axis=1) * dt


def episode_metrics(metrics: np.ndarray, series_f: np.ndarray, genomes: np.ndarray, dt: float,
                    n_ticks: int, n_robots: int) -> dict[str, np.ndarray]:
    """Metrics of each environment of a batch after ``n_ticks`` ticks.

    Returns arrays of length B: ``peak_local`` L(t*), ``peak_global`` G(t*), ``peak_total``
    F(t*) with t* = argmax_t F(t) (first maximum), ``peak_time_s`` t*, ``mean_total`` the
    time average of F over the ticks (t_1 .. t_K), ``convergence_time`` (s),
    ``final_xbar`` and ``final_genome_std`` (population std of the final genomes),
    ``loop_rate_hz`` control loops per robot per simulated second and ``messages_dropped``.
    """
    peak_f = metrics[:, L.MT_PEAK_F].copy()
    ticks = max(n_ticks, 1)
    return {
        "peak_local": metrics[:, L.MT_PEAK_L].copy(),
        "peak_global": metrics[:, L.MT_PEAK_G].copy(),
        "peak_total": peak_f,
        "peak_time_s": metrics[:, L.MT_PEAK_TICK] * dt,
        "mean_total": metrics[:, L.MT_SUM_F] / ticks,
        "convergence_time": convergence_times(series_f, peak_f, dt),
        "final_xbar": genomes.mean(axis=1),
        "final_genome_std": genomes.std(axis=1),
        "loop_rate_hz": metrics[:, L.MT_LOOPS] / (n_robots * ticks * dt),
        "messages_dropped": metrics[:, L.MT_OVERFLOW].copy(),
    }


# THE definition of "two groups", used by every table and figure (ablations, scaling, rl-vs-ee):
# a swarm's genomes form two groups when their best two-group split explains >= 80% of the
# genome variance (a uniform spread explains 75%, a normal one 64%), the smaller group holds
# >= 10% of the robots (2 of 20), the group means are >= 0.2 apart (genome units: the width of
# every bump of the paper's f and g, so two groups on one bump are one group) and each group's
# std is <= 0.1 (half a bump: tight clusters, so that 20 uniform genomes, whose best split
# explains >= 80% in about a quarter of draws, count in under 1%)
TWO_GROUPS_EXPLAINED = 0.8
TWO_GROUPS_MIN_SHARE = 0.1
TWO_GROUPS_MIN_SEPARATION = 0.2
TWO_GROUPS_MAX_STD = 0.1
TWO_GROUPS_DEFINITION = (
    f"the genomes' best two-group split explains >= {TWO_GROUPS_EXPLAINED:.0%} of their variance, the "
    f"smaller group holds >= {TWO_GROUPS_MIN_SHARE:.0%} of the robots, the group means are >= "
    f"{TWO_GROUPS_MIN_SEPARATION:g} apart and each group's std is <= {TWO_GROUPS_MAX_STD:g}")


def two_groups(genomes: np.ndarray, explained: float = TWO_GROUPS_EXPLAINED,
               min_share: float = TWO_GROUPS_MIN_SHARE,
               min_separation: float = TWO_GROUPS_MIN_SEPARATION,
               max_std: float = TWO_GROUPS_MAX_STD) -> np.ndarray:
    """bool[...]: whether the genomes (float[..., N], last axis = robots) split into two groups
    (:data:`TWO_GROUPS_DEFINITION`); a 1-D row gives a 0-d array (use ``bool(...)``).

    The best split of the sorted genomes into a low and a high group (the 1-D 2-means optimum,
    found exactly from prefix sums in O(N log N)) maximises the between-group variance
    s (1 - s) (m_hi - m_lo)^2 (s = share of the low group); a row counts when that over the
    total variance is >= ``explained``, min(s, 1 - s) >= ``min_share``,
    m_hi - m_lo >= ``min_separation`` and both groups' std <= ``max_std`` (genome units).
    """
    arr = np.asarray(genomes, dtype=np.float64)
    lead = arr.shape[:-1]
    x = np.sort(arr.reshape(-1, arr.shape[-1]), axis=1)
    n = x.shape[1]
    if n < 2:
        return np.zeros(lead, dtype=np.bool_)
    k = np.arange(1, n)                          # robots in the low group
    prefix = np.cumsum(x, axis=1)[:, :-1]
    prefix2 = np.cumsum(x * x, axis=1)[:, :-1]
    m_lo = prefix / k
    m_hi = (x.sum(axis=1, keepdims=True) - prefix) / (n - k)
    share = k / n
    between = share * (1 - share) * (m_hi - m_lo) ** 2
    best = np.argmax(between, axis=1)
    rows = np.arange(x.shape[0])
    kb, lo, hi = k[best], m_lo[rows, best], m_hi[rows, best]
    var_lo = prefix2[rows, best] / kb - lo * lo
    var_hi = ((x * x).sum(axis=1) - prefix2[rows, best]) / (n - kb) - hi * hi
    var = x.var(axis=1)
    ratio = np.divide(between[rows, best], var, out=np.zeros_like(var), where=var > 0)
    s = share[best]
    tight = np.maximum(var_lo, var_hi) <= max_std * max_std + 1e-12
    split = ((ratio >= explained) & (np.minimum(s, 1 - s) >= min_share - 1e-12)
             & (hi - lo >= min_separation - 1e-12) & tight)
    return split.reshape(lead)
