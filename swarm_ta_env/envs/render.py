"""Drawing of one swarm with matplotlib (no physics here: it only draws the state it is given).

Left panel: the square arena (metres), robots as discs of the body radius coloured by their
genome x (colour bar), heading ticks, and thin lines between robots within communication
range. Right panel: the true swarm mean xbar(t) so far against the scenario's optimum of g.

``"rgb_array"`` draws off-screen on an Agg canvas (no pyplot, no global backend change) and
returns uint8[H, W, 3]; ``"human"`` shows a pyplot window and calls ``plt.pause`` each frame.
The figure and its artists are built once and updated in place on every frame. In
``"rgb_array"`` mode the static parts (axes, ticks, labels, colour bar, legend, arena) are
rendered once into a background that each frame restores before drawing only the moving
artists (blitting): a frame of 20 robots then costs a few ms instead of a whole figure's
redraw (about 0.16 s, most of it tick labels and text layout). Links come from a k-d tree
(:func:`comm_links`) and are drawn, like the heading ticks, as one path
(:func:`segments_path`), so a frame's cost grows with the robots and links drawn, not with N^2
nor with Python objects per robot; the xbar(t) line is cut to four points per half pixel
(:func:`column_envelope`), so its cost stops growing with the episode's ticks.

A renderer pickles without its figure (rebuilt at the next :meth:`SwarmRenderer.draw`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.collections import EllipseCollection
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import PathPatch, Rectangle
from matplotlib.path import Path

from swarm_ta_env.config import WorldConfig
from swarm_ta_env.scenarios import Scenario

RENDER_MODES = ("human", "rgb_array")
FIGSIZE_IN = (9.0, 4.5)
DPI = 100
HEADING_TICK = 1.8  # heading tick length, in body radii
MIN_DRAWN_RADIUS = 0.01  # fraction of the arena side used when robot_radius_m is 0


def comm_links(positions: np.ndarray, comm_range_m: float) -> np.ndarray:
    """Segments float64[K, 2, 2] joining every pair of robots whose centres are within
    ``comm_range_m`` metres (inclusive), each pair once, in order of (i, j) with i < j.
    A k-d tree finds the pairs (O(N log N + K), not the N^2 distances of every pair)."""
    from scipy.spatial import cKDTree

    p = np.asarray(positions, dtype=np.float64).reshape(-1, 2)
    if p.shape[0] < 2 or comm_range_m < 0:
        return np.zeros((0, 2, 2))
    pairs = cKDTree(p).query_pairs(float(comm_range_m), output_type="ndarray")
    if pairs.shape[0] == 0:
        return np.zeros((0, 2, 2))
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    return np.stack([p[pairs[:, 0]], p[pairs[:, 1]]], axis=1)


def segments_path(segments: np.ndarray) -> Path:
    """One matplotlib Path of the line segments float[K, 2, 2] (a move to each start, a line to
    its end): drawn in one call, where a LineCollection builds one Path object per segment in
    Python (at 2,000 robots that cost more than the drawing)."""
    seg = np.asarray(segments, dtype=np.float64).reshape(-1, 2)
    codes = np.tile(np.array([Path.MOVETO, Path.LINETO], dtype=Path.code_type), seg.shape[0] // 2)
    return Path(seg, codes)


def column_envelope(x: np.ndarray, y: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """A polyline of at most 4 ``buckets`` points that rasterises like (x, y) when each bucket
    is at most half a pixel wide: per bucket of consecutive points its first, lowest, highest
    and last y, at the bucket's first x (the M4 reduction). Series of at most 4 ``buckets``
    points come back unchanged. x, y: float[K], x increasing."""
    n = y.size
    if n <= 4 * buckets:
        return x, y
    starts = np.unique((np.arange(buckets) * n) // buckets)
    last = np.append(starts[1:], n) - 1
    ys = np.stack([y[starts], np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts),
                   y[last]], axis=1).ravel()
    return np.repeat(x[starts], 4), ys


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
        self._background: Any = None  # the static parts, rgb_array mode (blitting)
        self._legend_pixels: Any = None
        self._dynamic: list[Artist] = []

    def __getstate__(self) -> dict[str, Any]:
        """The settings only: the figure, its canvas and pyplot are rebuilt by the next draw."""
        keep = ("mode", "world", "scenario", "fps", "cmap")
        return {k: self.__dict__[k] for k in keep}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self.fig, self._plt, self._background, self._legend_pixels = None, None, None, None
        self._dynamic = []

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
        self._links = PathPatch(segments_path(np.zeros((0, 2, 2))), fill=False, edgecolor="0.6",
                                linewidth=0.5, capstyle="butt", zorder=1)
        ax.add_patch(self._links)
        n = self.world.n_robots
        self._bodies = EllipseCollection(
            widths=2 * radius, heights=2 * radius, angles=0.0, units="xy",
            offsets=np.zeros((n, 2)), offset_transform=ax.transData, cmap=self.cmap,
            norm=Normalize(0.0, 1.0), edgecolors="k", linewidths=0.5, zorder=2)
        self._bodies.set_array(np.zeros(n))
        ax.add_collection(self._bodies)
        self._ticks = PathPatch(segments_path(np.zeros((0, 2, 2))), fill=False, edgecolor="k",
                                linewidth=1.0, capstyle="butt", zorder=3)
        ax.add_patch(self._ticks)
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
        self._line_buckets = max(1, int(2 * bx.bbox.width))  # two per pixel column of the panel
        self._legend = bx.legend(loc="lower right", fontsize="small")
        bx.set_title(self.scenario.name, fontsize="small")
        if self.mode == "human":
            self._plt.show(block=False)
            return
        # blitting: render everything but the moving artists once, restore it every frame
        self._dynamic = [self._links, self._bodies, self._ticks, self._title, self._xbar_line]
        for artist in self._dynamic:
            artist.set_animated(True)
        fig.canvas.draw()
        self._background = fig.canvas.copy_from_bbox(fig.bbox)
        # the legend stays on top of xbar(t), as in a full redraw: its pixels are put back
        # after the line (drawing it again costs more than the rest of the frame)
        self._legend_pixels = fig.canvas.copy_from_bbox(self._legend.get_window_extent())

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
        if self.mode == "human":
            self._update(positions, headings, genomes, xbar, time_s)
            fig = self.fig
            fig.canvas.draw_idle()
            self._plt.figure(fig)
            self._plt.pause(1.0 / self.fps)
            return None
        return self.draw_rgba(positions, headings, genomes, xbar, time_s)[:, :, :3].copy()

    def draw_rgba(self, positions: np.ndarray, headings: np.ndarray, genomes: np.ndarray,
                  xbar: np.ndarray, time_s: float) -> np.ndarray:
        """:meth:`draw` in ``"rgb_array"`` mode, returning the canvas's own uint8[H, W, 4]
        RGBA buffer (a view, valid until the next frame): no copy, for writers that encode
        it at once."""
        if self.mode != "rgb_array":
            raise ValueError(f"draw_rgba needs mode 'rgb_array', got {self.mode!r}")
        self._update(positions, headings, genomes, xbar, time_s)
        fig = self.fig
        canvas = fig.canvas
        canvas.restore_region(self._background)
        for artist in self._dynamic:
            fig.draw_artist(artist)
        canvas.restore_region(self._legend_pixels)
        return np.asarray(canvas.buffer_rgba())

    def _update(self, positions: np.ndarray, headings: np.ndarray, genomes: np.ndarray,
                xbar: np.ndarray, time_s: float) -> None:
        if not self._figure_alive():
            self._build()
        p = np.asarray(positions, dtype=np.float64)
        h = np.asarray(headings, dtype=np.float64)
        self._bodies.set_offsets(p)
        self._bodies.set_array(np.asarray(genomes, dtype=np.float64))
        tip = p + HEADING_TICK * self._radius * np.stack([np.cos(h), np.sin(h)], axis=-1)
        self._ticks.set_path(segments_path(np.stack([p, tip], axis=1)))
        self._links.set_path(segments_path(comm_links(p, self.world.comm_range_m)))
        xbar = np.asarray(xbar, dtype=np.float64)
        self._xbar_line.set_data(*column_envelope(np.arange(xbar.size) * self.world.dt_s, xbar,
                                                  self._line_buckets))
        self._title.set_text(f"t = {time_s:.2f} s")

    def close(self) -> None:
        """Close the window (human) and drop the figure."""
        if self.fig is not None and self.mode == "human":
            self._plt.close(self.fig)
        self.fig, self._background, self._dynamic = None, None, []
