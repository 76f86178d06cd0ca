"""Figures of one run, drawn off-screen with matplotlib's Agg canvas (no display needed).

:func:`plot_genome_trajectories` draws the paper's Fig. 8 and Fig. 9 in one figure: every
robot's genome x_n(t) (top) and the true swarm mean xbar(t) against the optimum of g
(bottom). No pyplot: the figure is a plain :class:`matplotlib.figure.Figure` on an Agg canvas,
so nothing global (backend, open windows) changes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

TRAJECTORY_FIGSIZE_IN = (8.0, 7.0)
TRAJECTORY_DPI = 120
ROBOT_LINE_WIDTH = 0.7


def robot_colours(n: int) -> list[tuple[float, float, float, float]]:
    """One distinct RGBA colour per robot (tab20 up to 20 robots, else evenly spaced hues)."""
    from matplotlib import colormaps

    if n <= 20:
        cmap = colormaps["tab20"]
        return [cmap(i) for i in range(n)]
    cmap = colormaps["hsv"]
    return [cmap(i / n) for i in range(n)]


def plot_genome_trajectories(times_s: np.ndarray, genomes: np.ndarray, xbar: np.ndarray,
                             g_optimum: float | None, title: str,
                             path: str | Path | None = None) -> Figure:
    """Genomes and their mean over one episode (paper Fig. 8 above Fig. 9).

    Args:
        times_s: float[T], simulated time of each sample, in seconds.
        genomes: float[T, N], genome x_n(t) of every robot (dimensionless, in [0, 1]).
        xbar: float[T], true swarm mean genome xbar(t).
        g_optimum: argmax of the scenario's g (drawn dashed, value in the legend); None
            draws no line.
        title: figure title (algorithm, scenario, w, seed).
        path: where to save the figure (format from the extension); None saves nothing.

    Returns:
        The figure: ``axes[0]`` holds one line per robot (x = times_s, y = genomes[:, n]),
        ``axes[1]`` the xbar(t) line and, when given, the horizontal optimum line.
    """
    t = np.asarray(times_s, dtype=np.float64)
    x = np.asarray(genomes, dtype=np.float64)
    m = np.asarray(xbar, dtype=np.float64)
    if t.ndim != 1 or x.ndim != 2 or m.ndim != 1 or x.shape[0] != t.size or m.size != t.size:
        raise ValueError(f"plot_genome_trajectories needs times_s[T], genomes[T, N], xbar[T]; got "
                         f"shapes {t.shape}, {x.shape}, {m.shape}")
    fig = Figure(figsize=TRAJECTORY_FIGSIZE_IN, dpi=TRAJECTORY_DPI, layout="constrained")
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    for n, colour in enumerate(robot_colours(x.shape[1])):
        top.plot(t, x[:, n], color=colour, linewidth=ROBOT_LINE_WIDTH)
    top.set_ylim(0.0, 1.0)
    top.set_ylabel("genome $x_n(t)$")
    top.set_title(f"genomes of the {x.shape[1]} robots", fontsize="medium")
    bottom.plot(t, m, color="C0", linewidth=1.5, label=r"$\bar{x}(t)$")
    if g_optimum is not None:
        bottom.axhline(g_optimum, color="C3", linestyle="--", linewidth=1.2,
                       label=f"optimum of g: {g_optimum:.3g}")
    bottom.set_ylim(0.0, 1.0)
    bottom.set_xlim(float(t[0]), float(t[-1]) if t.size > 1 else float(t[0]) + 1.0)
    bottom.set_xlabel("t (s)")
    bottom.set_ylabel(r"swarm mean $\bar{x}(t)$")
    bottom.legend(loc="lower right")
    fig.suptitle(title)
    if path is not None:
        fig.savefig(path)
    return fig
