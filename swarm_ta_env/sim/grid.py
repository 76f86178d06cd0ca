"""The neighbour grid: robots bucketed into square cells at least as wide as the
communication and sensing ranges, so a range query visits a 3 x 3 block of cells and the cost
per robot does not grow with N at fixed density.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from swarm_ta_env.sim.state import Grid, Params, Robots


@njit(cache=True, inline="always", _nrt=False)
def cell_index(p: Params, x: float, y: float) -> int:
    """The grid cell of position (x, y) m, as :func:`build_grid` assigns it."""
    ncx = p.ncx
    return min(int(x / p.cell_w), ncx - 1) * ncx + min(int(y / p.cell_w), ncx - 1)


@njit(cache=True, inline="always", _nrt=False)
def sort_ascending(a: np.ndarray, n: int) -> None:
    """Sort a[:n] in place, ascending (insertion sort: the lists here are short)."""
    for u in range(1, n):
        v = a[u]
        b = u - 1
        while b >= 0 and a[b] > v:
            a[b + 1] = a[b]
            b -= 1
        a[b + 1] = v


@njit(cache=True, _nrt=False)
def build_grid(r: Robots, p: Params, g: Grid) -> None:
    """Bucket robots into square cells of width >= max(comm, sense range) (counting sort;
    robots stay in index order inside a cell), with their positions in cell order."""
    cell_start, cell_items, cell_of, cell_x, cell_y = g.start, g.items, g.cell_of, g.x, g.y
    px, py = r.pos_x, r.pos_y
    n = px.shape[0]
    ncx = p.ncx
    ncell = ncx * ncx
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        c = cell_index(p, px[i], py[i])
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
    sort_ascending(buf, k)
    return k


@njit(cache=True, _nrt=False)
def update_grid(r: Robots, p: Params, g: Grid, movers: np.ndarray, old_cells: np.ndarray,
                cells: np.ndarray, items2: np.ndarray) -> None:
    """:func:`build_grid` for a grid that was built for the previous positions: the same
    ``start``, ``items`` and ``cell_of``, bit for bit, from the few robots that changed cell
    (at the paper's speed a robot crosses a 0.5 m cell about every 390 ticks), but NOT the
    positions ``x``, ``y`` (:func:`copy_positions`). The unaffected runs of ``items`` are
    copied whole; only the cells a robot left or entered are merged, keeping index order. Falls back to
    :func:`build_grid` when many robots moved. Scratch: ``movers``, ``old_cells``, ``items2``
    int32[N], ``cells`` int32[2 N]."""
    cell_start, cell_items, cell_of = g.start, g.items, g.cell_of
    px, py = r.pos_x, r.pos_y
    n = cell_of.shape[0]
    ncell = p.ncx * p.ncx
    nm = 0
    for i in range(n):  # movers in index order
        c = cell_index(p, px[i], py[i])
        if c != cell_of[i]:
            movers[nm] = i
            old_cells[nm] = cell_of[i]
            cell_of[i] = c
            nm += 1
    if nm > n // 16:
        build_grid(r, p, g)
        return
    if nm > 0:
        _merge_movers(cell_start, cell_items, cell_of, movers, old_cells, cells, items2, nm, ncell)


@njit(cache=True, _nrt=False)
def copy_positions(r: Robots, g: Grid, lo: int, hi: int) -> None:
    """The grid's positions in cell order, slots lo .. hi - 1 (the last step of
    :func:`build_grid`)."""
    px, py, items, cell_x, cell_y = r.pos_x, r.pos_y, g.items, g.x, g.y
    for t in range(lo, hi):
        i = items[t]
        cell_x[t] = px[i]
        cell_y[t] = py[i]


@njit(cache=True, _nrt=False)
def _merge_movers(cell_start: np.ndarray, cell_items: np.ndarray, cell_of: np.ndarray,
                  movers: np.ndarray, old_cells: np.ndarray, cells: np.ndarray,
                  items2: np.ndarray, nm: int, ncell: int) -> None:
    """The new ``cell_start`` / ``cell_items`` after ``movers[:nm]`` (index order) left
    ``old_cells[:nm]`` for ``cell_of[movers]``."""
    for a in range(1, nm):  # movers by new cell, index order within a cell (stable)
        v = movers[a]
        cv = cell_of[v]
        b = a - 1
        while b >= 0 and cell_of[movers[b]] > cv:
            movers[b + 1] = movers[b]
            b -= 1
        movers[b + 1] = v
    na = 0  # the affected cells, ascending and distinct
    for a in range(nm):
        cells[na] = old_cells[a]
        cells[na + 1] = cell_of[movers[a]]
        na += 2
    sort_ascending(cells, na)
    src = 0  # next unread slot of the old items
    out = 0  # next slot of the new items
    prev = 0  # first cell not yet renumbered
    q = 0  # next mover (by new cell)
    for a in range(na):
        c = cells[a]
        if a > 0 and c == cells[a - 1]:
            continue
        old_start = cell_start[c]
        old_end = cell_start[c + 1]
        shift = out - src
        for u in range(src, old_start):  # the unaffected cells before c, moved whole
            items2[u + shift] = cell_items[u]
        for cc in range(prev, c):
            cell_start[cc] += shift
        out += old_start - src
        cell_start[c] = out
        t = old_start
        while True:  # merge the stayers and the arrivals of c, by index
            while t < old_end and cell_of[cell_items[t]] != c:
                t += 1
            has_old = t < old_end
            has_new = q < nm and cell_of[movers[q]] == c
            if not has_old and not has_new:
                break
            if has_new and (not has_old or movers[q] < cell_items[t]):
                items2[out] = movers[q]
                q += 1
            else:
                items2[out] = cell_items[t]
                t += 1
            out += 1
        src = old_end
        prev = c + 1
    shift = out - src
    for u in range(src, cell_items.shape[0]):
        items2[u + shift] = cell_items[u]
    for cc in range(prev, ncell + 1):
        cell_start[cc] += shift
    for u in range(cell_items.shape[0]):
        cell_items[u] = items2[u]
