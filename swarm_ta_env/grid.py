"""The neighbour grid: robots bucketed into square cells at least as wide as the
communication and sensing ranges, so a range query visits a 3 x 3 block of cells and the cost
per robot does not grow with N at fixed density.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarm_ta_env.state import Grid, Params, Robots


@njit(cache=True, _nrt=False)
def build_grid(r: Robots, p: Params, g: Grid) -> None:
    """Bucket robots into square cells of width >= max(comm, sense range) (counting sort;
    robots stay in index order inside a cell), with their positions in cell order."""
    cell_start, cell_items, cell_of, cell_x, cell_y = g.start, g.items, g.cell_of, g.x, g.y
    px, py = r.pos_x, r.pos_y
    n = px.shape[0]
    cw = p.cell_w
    ncx = p.ncx
    ncell = ncx * ncx
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        cx = min(int(px[i] / cw), ncx - 1)
        cy = min(int(py[i] / cw), ncx - 1)
        c = cx * ncx + cy
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    # fill (cell_start[c] runs to the end of cell c), then shift the starts back
    for i in range(n):
        c = cell_of[i]
        cell_items[cell_start[c]] = i
        cell_start[c] += 1
    for c in range(ncell, 0, -1):
        cell_start[c] = cell_start[c - 1]
    cell_start[0] = 0
    for t in range(n):  # sequential writes (scattered ones would cost twice as much)
        i = cell_items[t]
        cell_x[t] = px[i]
        cell_y[t] = py[i]


@njit(cache=True, _nrt=False)
def gather(px: np.ndarray, py: np.ndarray, cell_x: np.ndarray, cell_y: np.ndarray, p: Params,
           cell_start: np.ndarray, cell_items: np.ndarray, i: int, radius: float,
           buf: np.ndarray) -> int:
    """Write into ``buf`` the indices (ascending) of the robots whose centre is within
    ``radius`` (inclusive) of robot ``i``'s, ``i`` itself included; return their count.
    ``radius`` must not exceed the cell width. Arrays are one environment's positions, its
    grid's positions in cell order and its grid (plain arrays: this runs per robot, and
    passing whole records costs more than the scan). The three cells of a grid column are
    consecutive, so each column is one run of ``cell_items``."""
    cw = p.cell_w
    ncx = p.ncx
    xi = px[i]
    yi = py[i]
    cx = min(int(xi / cw), ncx - 1)
    cy = min(int(yi / cw), ncx - 1)
    r2 = radius * radius
    k = 0
    y0 = max(cy - 1, 0)
    y1 = min(cy + 2, ncx)
    for gx in range(max(cx - 1, 0), min(cx + 2, ncx)):
        for t in range(cell_start[gx * ncx + y0], cell_start[gx * ncx + y1]):
            dx = cell_x[t] - xi
            dy = cell_y[t] - yi
            if dx * dx + dy * dy <= r2:
                buf[k] = cell_items[t]
                k += 1
    for a in range(1, k):  # insertion sort: lists are short
        v = buf[a]
        b = a - 1
        while b >= 0 and buf[b] > v:
            buf[b + 1] = buf[b]
            b -= 1
        buf[b + 1] = v
    return k
