"""The neighbour grid: robots bucketed into square cells at least as wide as the
communication and sensing ranges, so a range query visits a 3 x 3 block of cells and the cost
per robot does not grow with N at fixed density. The serial tick keeps the grid up to date
with :func:`refresh_grid` (robots rarely change cell) and, in a swarm of at most
:data:`SCAN_MAX` robots and cells, queries it with :func:`gather_scan` (every robot tested,
without branches); the results are those of :func:`build_grid` and :func:`gather`.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import trailing_zeros

from swarm_ta_env.sim.state import Grid, Params, Robots


@njit(cache=True, inline="always", _nrt=False)
def cell_xy(p: Params, x: float, y: float) -> tuple[int, int]:
    """The grid column and row of position (x, y) m (the last ones take the arena's far edges)."""
    ncx = p.ncx
    return min(int(x / p.cell_w), ncx - 1), min(int(y / p.cell_w), ncx - 1)


@njit(cache=True, inline="always", _nrt=False)
def cell_index(p: Params, x: float, y: float) -> int:
    """The grid cell of position (x, y) m, as :func:`build_grid` assigns it."""
    ix, iy = cell_xy(p, x, y)
    return ix * p.ncx + iy


STAY_MARGIN = 1e-9
"""m per m of arena side (plus 1 m): how much closer than its measured distance
:func:`cell_stay` takes a robot to be to its cell's nearest edge, so that the rounding of the
moves and of the cell index (ulps of the positions, ~1e-13 m) can never make it leave early."""

STAY_NEVER = 2**31 - 1
"""The cell horizon (a tick number, int32) of robots that do not move."""


@njit(cache=True, inline="always", _nrt=False)
def cell_stay(p: Params, x: float, y: float, tick: int) -> tuple[int, int]:
    """The cell of position (x, y) m (the same number as :func:`cell_index`) and the first
    tick whose positions may lie in another cell: a robot moves at most ``speed x dt`` m per
    tick along each axis (a FORWARD step is ``speed x dt x (cos, sin)``, clamped to the arena;
    a TURN does not move), so from its distance d to the nearest edge of its cell it stays
    in it for at least ``floor((d - margin) / step) - 1`` more ticks (:data:`STAY_MARGIN`).
    ``tick + 1`` when it may leave at once; :data:`STAY_NEVER` when robots do not move."""
    w = p.cell_w
    ix, iy = cell_xy(p, x, y)
    c = ix * p.ncx + iy
    step = p.speed * p.dt
    if step <= 0.0:
        return c, STAY_NEVER
    d = min(min(x - ix * w, (ix + 1) * w - x), min(y - iy * w, (iy + 1) * w - y))
    j = (d - STAY_MARGIN * (1.0 + p.side)) / (step * (1.0 + STAY_MARGIN)) - 1.0
    return c, tick + 1 + int(min(max(j, 0.0), STAY_NEVER / 2))


@njit(cache=True, inline="always", _nrt=False)
def cell_if_due(p: Params, px: np.ndarray, py: np.ndarray, stay: np.ndarray, k: int,
                tick: int) -> int:
    """The cell of entry k of the positions ``px``, ``py`` (robot or slot k) at tick ``tick``,
    or -1 when its horizon ``stay[k]`` (:func:`cell_stay`, renewed here) says it cannot have
    left its cell yet (a zero horizon: look now)."""
    if tick < stay[k]:
        return -1
    c, stay[k] = cell_stay(p, px[k], py[k], tick)
    return c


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
    cell_of, px, py = g.cell_of, r.pos_x, r.pos_y
    for i in range(px.shape[0]):
        cell_of[i] = cell_index(p, px[i], py[i])
    sort_into_cells(px, py, g.start, g.items, cell_of, g.x, g.y, p.ncx * p.ncx)


@njit(cache=True, inline="always", _nrt=False)
def count_sort_cells(cell_of: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
                     ncell: int) -> None:
    """``cell_start`` / ``cell_items`` of the robots whose cells are ``cell_of`` (a counting
    sort: robots stay in index order inside a cell)."""
    n = cell_of.shape[0]
    for c in range(ncell + 1):
        cell_start[c] = 0
    for i in range(n):
        cell_start[cell_of[i] + 1] += 1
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


@njit(cache=True, _nrt=False)
def sort_into_cells(px: np.ndarray, py: np.ndarray, cell_start: np.ndarray,
                    cell_items: np.ndarray, cell_of: np.ndarray, cell_x: np.ndarray,
                    cell_y: np.ndarray, ncell: int) -> None:
    """The rest of :func:`build_grid` once ``cell_of`` holds every robot's cell: the counting
    sort into ``cell_start`` / ``cell_items`` and the positions in cell order (plain arrays:
    a call passing the robots' record would copy its 20 arrays)."""
    n = px.shape[0]
    count_sort_cells(cell_of, cell_start, cell_items, ncell)
    for t in range(n):  # sequential writes (scattered ones would cost twice as much)
        i = cell_items[t]
        cell_x[t] = px[i]
        cell_y[t] = py[i]


@njit(cache=True, inline="always", _nrt=False)
def refresh_grid(r: Robots, p: Params, g: Grid) -> None:
    """:func:`build_grid` for a grid that :func:`build_grid` (or this) built for earlier
    positions of the same robots: the same ``start``, ``items``, ``cell_of``, ``x``, ``y``,
    bit for bit. When no robot changed cell (at the paper's speed a robot crosses a 0.5 m
    cell about every 390 ticks: at N = 20 no robot does in 96 % of the ticks) the cells and
    their lists are kept and only the positions in cell order are copied; otherwise the
    counting sort runs again. Inlined: a call would pass the 20 arrays of ``r`` on the
    stack, which at N = 20 costs more than the update itself."""
    cell_of, items, cell_x, cell_y = g.cell_of, g.items, g.x, g.y
    px, py = r.pos_x, r.pos_y
    n = px.shape[0]
    moved = False
    for i in range(n):
        c = cell_index(p, px[i], py[i])
        moved |= c != cell_of[i]
        cell_of[i] = c
    if moved:
        sort_into_cells(px, py, g.start, items, cell_of, cell_x, cell_y, p.ncx * p.ncx)
    else:
        for t in range(n):
            i = items[t]
            cell_x[t] = px[i]
            cell_y[t] = py[i]


@njit(cache=True, _nrt=False)
def gather(px: np.ndarray, py: np.ndarray, cell_x: np.ndarray, cell_y: np.ndarray, p: Params,
           cell_start: np.ndarray, cell_items: np.ndarray, i: int, radius: float,
           buf: np.ndarray) -> int:
    """:func:`gather_inlined` as a function of its own (for the callers that count
    references: inlined into them, its array arguments would be counted at every call)."""
    return gather_inlined(px, py, cell_x, cell_y, p, cell_start, cell_items, i, radius, buf)


@njit(cache=True, inline="always", _nrt=False)
def gather_inlined(px: np.ndarray, py: np.ndarray, cell_x: np.ndarray, cell_y: np.ndarray,
                   p: Params, cell_start: np.ndarray, cell_items: np.ndarray, i: int,
                   radius: float, buf: np.ndarray) -> int:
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
    y0 = max(cy - 1, 0)
    y1 = min(cy + 2, ncx)
    # the block's columns gx0 .. gx0 + 2 (two at the arena's edge), each one run of slots
    # a_c .. e_c - 1, scanned as ONE loop over their n_0 + n_1 + n_2 slots (one loop exit
    # to mispredict instead of three)
    gx0 = max(cx - 1, 0)
    cols = min(cx + 2, ncx) - gx0
    c0 = gx0 * ncx
    a0 = cell_start[c0 + y0]
    e0 = cell_start[c0 + y1]
    a1 = e1 = a2 = e2 = 0
    if cols > 1:
        a1 = cell_start[c0 + ncx + y0]
        e1 = cell_start[c0 + ncx + y1]
        if cols > 2:
            a2 = cell_start[c0 + 2 * ncx + y0]
            e2 = cell_start[c0 + 2 * ncx + y1]
    n0 = e0 - a0
    n01 = n0 + e1 - a1
    jump1 = a1 - e0
    jump2 = a2 - e1
    k = 0
    for u in range(n01 + e2 - a2):
        t = np.uint64(a0 + u + (jump1 if u >= n0 else 0) + (jump2 if u >= n01 else 0))
        dx = cell_x[t] - xi
        dy = cell_y[t] - yi
        buf[k] = cell_items[t]  # kept if in range (no branch to mispredict)
        k += dx * dx + dy * dy <= r2
    sort_ascending(buf, k)
    return k


SCAN_MAX = 64  # robots and grid cells up to which :func:`gather_scan` replaces :func:`gather`


@njit(cache=True, inline="always", _nrt=False)
def gather_scan(px: np.ndarray, py: np.ndarray, cell_of: np.ndarray, p: Params, i: int,
                radius: float, buf: np.ndarray) -> int:
    """:func:`gather` for a small swarm on a small grid (at most :data:`SCAN_MAX` robots and
    cells), by testing every robot in index order (so ``buf`` comes out sorted): in robot i's
    3 x 3 cell block (a bit mask of the block's cells, looked up at each robot's
    ``cell_of``) and within ``radius``; the same robots as :func:`gather`, which reads them
    cell by cell and sorts them. The tests make a bit mask of robots (a loop without
    branches, which the compiler vectorises), then ``buf`` is read off its set bits."""
    ncx = p.ncx
    cw = p.cell_w
    xi = px[i]
    yi = py[i]
    cx = min(int(xi / cw), ncx - 1)  # robot i's cell, as gather finds it
    cy = min(int(yi / cw), ncx - 1)
    y0 = max(cy - 1, 0)
    gx0 = max(cx - 1, 0)
    cols = min(cx + 2, ncx) - gx0
    rows = min(cy + 2, ncx) - y0
    run = ((np.uint64(1) << np.uint64(rows)) - np.uint64(1)) << np.uint64(gx0 * ncx + y0)
    block = run  # bit c: cell c is in the block (its columns: runs of cells ncx apart)
    if cols > 1:
        block |= run << np.uint64(ncx)
    if cols > 2:
        block |= run << np.uint64(2 * ncx)
    r2 = radius * radius
    word = np.uint64(0)
    for j in range(px.shape[0]):
        dx = px[j] - xi
        dy = py[j] - yi
        inb = (block >> np.uint64(cell_of[j])) & np.uint64(1)
        word |= (inb & np.uint64(dx * dx + dy * dy <= r2)) << np.uint64(j)
    k = 0
    while word != 0:
        buf[k] = trailing_zeros(word)
        word &= word - np.uint64(1)
        k += 1
    return k


@njit(cache=True, _nrt=False)
def update_grid(r: Robots, p: Params, g: Grid, movers: np.ndarray, old_cells: np.ndarray,
                cells: np.ndarray, items2: np.ndarray, stay: np.ndarray, tick: int) -> None:
    """:func:`build_grid` for a grid that was built for the previous positions: the same
    ``start``, ``items`` and ``cell_of``, bit for bit, from the few robots that changed cell
    (at the paper's speed a robot crosses a 0.5 m cell about every 390 ticks), but NOT the
    positions ``x``, ``y`` (:func:`copy_positions`). The unaffected runs of ``items`` are
    copied whole; only the cells a robot left or entered are merged, keeping index order. Falls back to
    :func:`build_grid` when many robots moved. Scratch: ``movers``, ``old_cells``, ``items2``
    int32[N], ``cells`` int32[2 N] (:func:`merge_movers`). ``stay`` int32[N]: robot i cannot
    have left its cell before tick ``stay[i]`` (:func:`cell_stay`; zeros at the start of a run,
    or after robots were placed by hand), kept up to date here for the positions of tick
    ``tick``."""
    cell_start, cell_items, cell_of = g.start, g.items, g.cell_of
    px, py = r.pos_x, r.pos_y
    n = cell_of.shape[0]
    ncell = p.ncx * p.ncx
    nm = 0
    for i in range(n):  # movers in index order
        c = cell_if_due(p, px, py, stay, i, tick)
        if c >= 0 and c != cell_of[i]:
            movers[nm] = i
            old_cells[nm] = cell_of[i]
            cell_of[i] = c
            nm += 1
    if nm > n // 16:
        build_grid(r, p, g)
        return
    if nm > 0:
        for a in range(1, nm):  # movers by new cell, index order within a cell (stable)
            v = movers[a]
            cv = cell_of[v]
            b = a - 1
            while b >= 0 and cell_of[movers[b]] > cv:
                movers[b + 1] = movers[b]
                b -= 1
            movers[b + 1] = v
        none = movers[:0]  # no slots to carry
        merge_movers(cell_start, cell_items, cell_of, movers, old_cells, cells, items2, nm, ncell,
                     none, none, none)


@njit(cache=True, _nrt=False)
def copy_positions(r: Robots, g: Grid, lo: int, hi: int) -> None:
    """The grid's positions in cell order, slots lo .. hi - 1 (the last step of
    :func:`build_grid`)."""
    px, py, items, cell_x, cell_y = r.pos_x, r.pos_y, g.items, g.x, g.y
    for t in range(lo, hi):
        i = items[t]
        cell_x[t] = px[i]
        cell_y[t] = py[i]


@njit(cache=True, inline="always", _nrt=False)
def _carry_run(cell_items: np.ndarray, items2: np.ndarray, slot_items: np.ndarray,
               slots2: np.ndarray, carry: bool, lo: int, hi: int, shift: int) -> None:
    """Entries lo .. hi - 1 of the old items (and slots), written ``shift`` places on."""
    for u in range(lo, hi):
        items2[u + shift] = cell_items[u]
        if carry:
            slots2[u + shift] = slot_items[u]


@njit(cache=True, _nrt=False)
def merge_movers(cell_start: np.ndarray, cell_items: np.ndarray, cell_of: np.ndarray,
                 movers: np.ndarray, old_cells: np.ndarray, cells: np.ndarray,
                 items2: np.ndarray, nm: int, ncell: int, slot_of: np.ndarray,
                 slot_items: np.ndarray, slots2: np.ndarray) -> None:
    """The new ``cell_start`` / ``cell_items`` after ``movers[:nm]`` (sorted by new cell, index
    order within a cell) left ``old_cells[:nm]`` for ``cell_of[movers]``. A grid of a swarm in
    space order (:mod:`swarm_ta_env.sim.threaded.space_order`) carries each entry's slot along
    in ``slot_items`` (a mover's from ``slot_of``; ``slots2`` scratch); pass empty arrays for
    these three otherwise. ``cells`` (int32, at least 5 x 2 nm + 2 long) holds the affected
    cells, then the ranges of ``items2`` that differ from the old items: only those are
    written and copied back (an entry between two affected cells keeps its place when as many
    robots arrived before it as left, e.g. wherever no robot moved across it along x)."""
    carry = slot_items.shape[0] > 0
    na = 0  # the affected cells, ascending and distinct
    for a in range(nm):
        cells[na] = old_cells[a]
        cells[na + 1] = cell_of[movers[a]]
        na += 2
    sort_ascending(cells, na)
    nr = na  # ranges [cells[q], cells[q + 1]) of items2 to copy back, from cells[na] on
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
        if shift != 0:  # the unaffected cells before c, moved whole
            _carry_run(cell_items, items2, slot_items, slots2, carry, src, old_start, shift)
            cells[nr] = src + shift
            cells[nr + 1] = old_start + shift
            nr += 2
            for cc in range(prev, c):
                cell_start[cc] += shift
        out += old_start - src
        cell_start[c] = out
        cells[nr] = out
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
                if carry:
                    slots2[out] = slot_of[movers[q]]
                q += 1
            else:
                items2[out] = cell_items[t]
                if carry:
                    slots2[out] = slot_items[t]
                t += 1
            out += 1
        cells[nr + 1] = out
        nr += 2
        src = old_end
        prev = c + 1
    shift = out - src  # 0: as many entries as before
    if shift != 0:
        _carry_run(cell_items, items2, slot_items, slots2, carry, src, cell_items.shape[0], shift)
        cells[nr] = src + shift
        cells[nr + 1] = cell_items.shape[0]
        nr += 2
        for cc in range(prev, ncell + 1):
            cell_start[cc] += shift
    for b in range(na, nr, 2):
        for u in range(cells[b], cells[b + 1]):
            cell_items[u] = items2[u]
            if carry:
                slot_items[u] = slots2[u]
