"""Drawing of one swarm with matplotlib (no physics here: it only draws the state it is given).

Left panel: the square arena (metres), robots as discs of the body radius coloured by their
genome x (colour bar), heading ticks, and thin lines between robots within communication
range. Right panel: the true swarm mean xbar(t) so far against the scenario's optimum of g.

``"rgb_array"`` draws off-screen on an Agg canvas (no pyplot, no global backend change) and
returns uint8[H, W, 3]; ``"human"`` shows a pyplot window and calls ``plt.pause`` each frame.
The figure and its artists are built once and updated in place on every frame.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.scenarios import Scenario

RENDER_MODES = ("human", "rgb_array")
FIGSIZE_IN = (9.0, 4.5)
DPI = 100
HEADING_TICK = 1.8  # heading tick length, in body radii
MIN_DRAWN_RADIUS = 0.01  # fraction of the arena side used when robot_radius_m is 0


def comm_links(positions: np.ndarray, comm_range_m: float) -> np.ndarray:
    """Segments float64[K, 2, 2] joining every pair of robots whose centres are within
    ``comm_range_m`` metres (inclusive), each pair once."""
    p = np.asarray(positions, dtype=np.float64)
    d2 = ((p[:, None, :] - p[None, :, :]) ** 2).sum(axis=-1)
    i, j = np.nonzero(np.triu(d2 <= comm_range_m**2, k=1))
    return np.stack([p[i], p[j]], axis=1)


class SwarmRenderer:
    """Keeps one figure between frames; :meth:`draw` updates it from the given state.

    Args:
        mode: ``"human"`` or ``"rgb_array"``.
        world: arena side, body radius, communication range, episode length.
        scenario: its ``g_optimum`` is drawn as the target of xbar(t).
        fps: frames per second of ``"human"`` mode (``plt.pause(1 / fps)`` per frame).
        cmap: colormap of the genomes in [0, 1].
    """

    def __init__(self, mode: str, world: WorldConfig, scenario: Scenario, fps: float = 10.0,
                 cmap: str = "viridis") -> None:
        if mode not in RENDER_MODES:
            raise ValueError(f"mode must be one of {', '.join(map(repr, RENDER_MODES))}, got {mode!r}")
        self.mode = mode
        self.world = world
        self.scenario = scenario
        self.fps = float(fps)
        self.cmap = cmap
        self.fig: Figure | None = None
        self._plt: Any = None

    # ------------------------------------------------------------------ figure
    def _build(self) -> None:
        if self.mode == "human":
            import matplotlib.pyplot as plt

            self._plt = plt
            fig = plt.figure(num="swarm_task_allocation_v0", figsize=FIGSIZE_IN, dpi=DPI)
            fig.clear()
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            fig = Figure(figsize=FIGSIZE_IN, dpi=DPI)
            FigureCanvasAgg(fig)
        self.fig = fig
        side = self.world.arena_side_m
        radius = self.world.robot_radius_m or MIN_DRAWN_RADIUS * side
        self._radius = radius
        margin = 0.03 * side

        ax = fig.add_axes((0.07, 0.1, 0.4, 0.8))
        ax.set_xlim(-margin, side + margin)
        ax.set_ylim(-margin, side + margin)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.add_patch(Rectangle((0.0, 0.0), side, side, fill=False, linewidth=1.5, edgecolor="k"))
        self._links = LineCollection([], colors="0.6", linewidths=0.5, zorder=1)
        ax.add_collection(self._links)
        n = self.world.n_robots
        self._bodies = EllipseCollection(
            widths=2 * radius, heights=2 * radius, angles=0.0, units="xy",
            offsets=np.zeros((n, 2)), offset_transform=ax.transData, cmap=self.cmap,
            norm=Normalize(0.0, 1.0), edgecolors="k", linewidths=0.5, zorder=2)
        self._bodies.set_array(np.zeros(n))
        ax.add_collection(self._bodies)
        self._ticks = LineCollection([], colors="k", linewidths=1.0, zorder=3)
        ax.add_collection(self._ticks)
        self._title = ax.set_title("t = 0.00 s")
        cax = fig.add_axes((0.48, 0.1, 0.015, 0.8))
        fig.colorbar(self._bodies, cax=cax, label="genome x")

        bx = fig.add_axes((0.64, 0.15, 0.33, 0.7))
        bx.set_xlim(0.0, self.world.duration_s)
        bx.set_ylim(0.0, 1.0)
        bx.set_xlabel("t (s)")
        bx.set_ylabel("swarm mean genome")
        opt = self.scenario.g_optimum
        if opt is not None:
            bx.axhline(opt, linestyle="--", color="C3", label=f"g optimum {opt:.3g}")
        (self._xbar_line,) = bx.plot([], [], color="C0", label="xbar(t)")
        bx.legend(loc="lower right", fontsize="small")
        bx.set_title(self.scenario.name, fontsize="small")
        if self.mode == "human":
            self._plt.show(block=False)

    def _figure_alive(self) -> bool:
        if self.fig is None:
            return False
        if self.mode == "human":
            return self._plt.fignum_exists(self.fig.number)
        return True

    # ------------------------------------------------------------------ frames
    def draw(self, positions: np.ndarray, headings: np.ndarray, genomes: np.ndarray,
             xbar: np.ndarray, time_s: float) -> np.ndarray | None:
        """Update the figure: robot centres float[N, 2] (m), headings float[N] (rad), genomes
        float[N] in [0, 1], the xbar series float[K + 1] at t = 0, dt, ..., and the time (s).
        Returns uint8[H, W, 3] in ``"rgb_array"`` mode, None in ``"human"`` mode."""
        if not self._figure_alive():
            self._build()
        p = np.asarray(positions, dtype=np.float64)
        h = np.asarray(headings, dtype=np.float64)
        self._bodies.set_offsets(p)
        self._bodies.set_array(np.asarray(genomes, dtype=np.float64))
        tip = p + HEADING_TICK * self._radius * np.stack([np.cos(h), np.sin(h)], axis=-1)
        self._ticks.set_segments(np.stack([p, tip], axis=1))
        self._links.set_segments(comm_links(p, self.world.comm_range_m))
        xbar = np.asarray(xbar, dtype=np.float64)
        self._xbar_line.set_data(np.arange(xbar.size) * self.world.dt_s, xbar)
        self._title.set_text(f"t = {time_s:.2f} s")
        fig = self.fig
        if self.mode == "human":
            fig.canvas.draw_idle()
            self._plt.figure(fig)
            self._plt.pause(1.0 / self.fps)
            return None
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        """Close the window (human) and drop the figure."""
        if self.fig is not None and self.mode == "human":
            self._plt.close(self.fig)
        self.fig = None
