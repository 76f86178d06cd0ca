"""Per-run metrics of SPEC section 5, from what the kernels record every tick.

All fitness values are noise-free and use the TRUE swarm mean xbar(t) of all N genomes:
L(t) = sum_n f(x_n(t)), G(t) = N g(xbar(t)), F(t) = (1 - w) L(t) + w G(t), sampled at
t_k = k dt for k = 0 (the reset state) .. K.
"""

from __future__ import annotations

import numpy as np

from swarm_ta_env import layout as L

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
