"""Verlet neighbour list built on a cell grid (cells >= cut-off + skin).

The list holds every pair of active pedestrians closer than ``reach = cutoff + skin`` once
(j > i, so that each pair force is computed once and applied with Newton's third law), in
CSR form: the neighbours of i are ``index[ptr[i]:ptr[i+1]]`` with the periodic image shift
``shift[k]`` [m] to add to ``x_i - x_j``. It stays valid until some pedestrian has moved more
than ``skin/2`` since the build. Walls within ``reach`` of each pedestrian are listed the same
way, so that a pedestrian far from every wall costs nothing.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .indexing import row
from .interactions import wall_vector


@njit(cache=True)
def wrap_periodic(x, active, period):
    """Wrap x-coordinates of active pedestrians into [0, period) (no-op when period == 0)."""
    if period > 0.0:
        for i in range(x.shape[0]):
            if active[i]:
                x[i, 0] -= period * math.floor(x[i, 0] / period)


@njit(cache=True)
def _grid(x, active, reach, period):
    """Cell grid covering the active pedestrians: origin, cell sizes and counts.

    Never more than ~4 cells per pedestrian (``4 count + 64``), whatever the extent: cell counts
    are worked out in floating point, so a pedestrian thrown 1e19 m away (or a scene spanning
    billions of metres) coarsens the grid instead of overflowing its integer size; the pairs are
    then found by longer scans of fewer, larger cells - the same list. Non-finite coordinates (a
    blown-up step, reported by the step's guards) are left out of the extent."""
    n = x.shape[0]
    xmin = math.inf
    xmax = -math.inf
    ymin = math.inf
    ymax = -math.inf
    count = 0
    for i in range(n):
        if active[i]:
            count += 1
            if math.isfinite(x[i, 0]) and math.isfinite(x[i, 1]):
                xmin = min(xmin, x[i, 0])
                xmax = max(xmax, x[i, 0])
                ymin = min(ymin, x[i, 1])
                ymax = max(ymax, x[i, 1])
    if count == 0 or not xmin <= xmax:
        return 0.0, 0.0, 1.0, 1.0, 1, 1
    max_cells = float(4 * count + 64)
    csy = reach
    if period > 0.0:
        ncx = int(max(1.0, min(math.floor(period / reach), max_cells)))
        csx = period / ncx
        xmin = 0.0
        columns = float(ncx)
    else:
        csx = reach
        columns = math.floor((xmax - xmin) / csx) + 1.0
    rows = math.floor((ymax - ymin) / csy) + 1.0
    while columns * rows > max_cells:
        if period > 0.0:
            ncx = max(1, ncx // 2)
            csx = period / ncx
            columns = float(ncx)
        else:
            csx *= 2.0
            columns = math.floor((xmax - xmin) / csx) + 1.0
        csy *= 2.0
        rows = math.floor((ymax - ymin) / csy) + 1.0
    return xmin, ymin, csx, csy, int(columns), int(rows)


@njit(cache=True, inline="always")
def cell_of_coordinate(value, origin, size, cells):
    """Cell index of a coordinate along one axis, clamped into ``0 .. cells - 1`` (NaN -> 0)."""
    q = (value - origin) / size
    if not q >= 0.0:
        return 0
    if q >= cells:
        return cells - 1
    return int(q)


@njit(cache=True)
def prefix_sum(ptr):
    """Turn per-row counts in ``ptr[1:]`` into CSR row starts in place; returns the fill cursors."""
    for i in range(ptr.shape[0] - 1):
        ptr[i + 1] += ptr[i]
    return ptr[:-1].copy()


@njit(cache=True)
def sort_into_cells(x, active, reach, period):
    """Counting sort of the active pedestrians into the cell grid of :func:`_grid`.

    Returns ``(ncx, ncy, cell_of, cell_start, items)``: pedestrian i is in cell ``cell_of[i]``
    (-1 if inactive); the members of cell c are ``items[cell_start[c]:cell_start[c+1]]``."""
    n = x.shape[0]
    xmin, ymin, csx, csy, ncx, ncy = _grid(x, active, reach, period)
    ncell = ncx * ncy
    cell_of = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        if active[i]:
            cx = cell_of_coordinate(x[i, 0], xmin, csx, ncx)
            cy = cell_of_coordinate(x[i, 1], ymin, csy, ncy)
            c = cy * ncx + cx
            cell_of[i] = c
            cell_start[c + 1] += 1
        else:
            cell_of[i] = -1
    for c in range(ncell):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    items = np.empty(cell_start[ncell], np.int64)
    for i in range(n):
        c = cell_of[i]
        if c >= 0:
            items[fill[c]] = i
            fill[c] += 1
    return ncx, ncy, cell_of, cell_start, items


@njit(cache=True)
def pair_rows(fill, start, stop, x, reach, period, cells, ptr, pos, index, shift):
    """Rows ``start <= i < stop`` of the half pair list: with ``fill`` False count each row's
    partners j > i within ``reach`` [m] into ``ptr[i + 1]``; with ``fill`` True write them at
    ``index[pos[i]:]`` with their periodic shifts. Rows are independent (parallel-safe)."""
    ncx, ncy, cell_of, cell_start, items = cells
    reach2 = reach * reach
    for i in range(start, stop):
        u = row(i)
        c = cell_of[u]
        if c < 0:
            continue
        cx = c % ncx
        cy = c // ncx
        count = 0
        at = pos[u] if fill else 0
        xi = x[u, 0]
        yi = x[u, 1]
        for oy in range(-1, 2):
            yy = cy + oy
            if yy < 0 or yy >= ncy:
                continue
            for ox in range(-1, 2):
                xx = cx + ox
                if period > 0.0:
                    # fewer than 3 columns: visit each distinct column once
                    if (ncx == 1 and ox != 0) or (ncx == 2 and ox == -1):
                        continue
                    xx %= ncx
                elif xx < 0 or xx >= ncx:
                    continue
                cc = yy * ncx + xx
                for k in range(cell_start[row(cc)], cell_start[row(cc + 1)]):
                    j = items[row(k)]
                    if j <= i:
                        continue
                    raw = xi - x[row(j), 0]
                    rx = raw
                    if period > 0.0:
                        rx -= period * np.rint(rx / period)
                    ry = yi - x[row(j), 1]
                    if rx * rx + ry * ry < reach2:
                        if fill:
                            index[row(at)] = j
                            shift[row(at)] = rx - raw
                            at += 1
                        else:
                            count += 1
        if not fill:
            ptr[row(i + 1)] = count


@njit(cache=True)
def wall_rows(fill, start, stop, x, active, walls, wall_reach, wall_ptr, wall_pos, wall_index):
    """Rows ``start <= i < stop`` of the wall lists (count into ``wall_ptr[i + 1]``, or fill at
    ``wall_index[wall_pos[i]:]``): walls whose closed segment is within ``wall_reach`` [m]."""
    for i in range(start, stop):
        u = row(i)
        if not active[u]:
            continue
        count = 0
        at = wall_pos[u] if fill else 0
        for w in range(walls.shape[0]):
            _, _, d, _ = wall_vector(x[u, 0], x[u, 1], walls[w, 0, 0], walls[w, 0, 1],
                                     walls[w, 1, 0], walls[w, 1, 1], False)
            if d < wall_reach:
                if fill:
                    wall_index[row(at)] = w
                    at += 1
                else:
                    count += 1
        if not fill:
            wall_ptr[row(i + 1)] = count


@njit(cache=True)
def build_neighbor_list(x, active, reach, period, walls, wall_reach):
    """Half Verlet list of pedestrian pairs within ``reach`` and per-pedestrian wall lists.

    ``x`` (N, 2) [m] must already be wrapped into [0, period) when ``period`` > 0 (see
    :func:`wrap_periodic`); periodic grids need ``period >= 3 reach``. Returns
    ``(ptr, index, shift, wall_ptr, wall_index)``. Two passes (count, then fill) over rows; the
    parallel build (:func:`sfm_env.kernels.parallel.build_neighbor_list_parallel`) runs the same
    row passes in blocks and gives the identical list.
    """
    n = x.shape[0]
    cells = sort_into_cells(x, active, reach, period)
    ptr = np.zeros(n + 1, np.int64)
    empty = np.empty(0, np.int64)
    pair_rows(False, 0, n, x, reach, period, cells, ptr, empty, empty, np.empty(0))
    pos = prefix_sum(ptr)
    index = np.empty(ptr[n], np.int64)
    shift = np.empty(ptr[n], np.float64)
    pair_rows(True, 0, n, x, reach, period, cells, ptr, pos, index, shift)
    wall_ptr = np.zeros(n + 1, np.int64)
    wall_rows(False, 0, n, x, active, walls, wall_reach, wall_ptr, empty, empty)
    wall_pos = prefix_sum(wall_ptr)
    wall_index = np.empty(wall_ptr[n], np.int64)
    wall_rows(True, 0, n, x, active, walls, wall_reach, wall_ptr, wall_pos, wall_index)
    return ptr, index, shift, wall_ptr, wall_index


def overlapping_pairs(positions: np.ndarray, radii: np.ndarray, *, period: float, tolerance: float):
    """Pairs (i < j) whose discs overlap by more than ``tolerance`` [m]: ``(i, j, overlap)`` arrays.

    Found on the neighbour list's cell grid with reach ``2 max(R) + tolerance``, so O(N). A
    periodic strip shorter than 3 reaches (the grid's minimum) is checked pair by pair instead."""
    x = np.array(positions, dtype=float)
    n = len(x)
    reach = 2.0 * float(radii.max()) + tolerance
    active = np.ones(n, dtype=np.bool_)
    if period > 0.0 and period < 3.0 * reach:
        i, j = np.triu_indices(n, 1)
        d = x[i] - x[j]
        d[:, 0] -= period * np.rint(d[:, 0] / period)
    else:
        wrap_periodic(x, active, period)
        ptr, index, shift, _, _ = build_neighbor_list(x, active, reach, period, np.zeros((0, 2, 2)), 0.0)
        i = np.repeat(np.arange(n), np.diff(ptr))
        j = index
        d = x[i] - x[j]
        d[:, 0] += shift
    overlap = radii[i] + radii[j] - np.hypot(d[:, 0], d[:, 1])
    bad = overlap > tolerance
    return i[bad], j[bad], overlap[bad]


def all_pairs_list(n: int, active: np.ndarray, positions: np.ndarray, period: float):
    """Oracle for tests: every active pair (j > i) listed, with the minimum-image shift. O(N^2)."""
    ptr = np.zeros(n + 1, np.int64)
    idx, sh = [], []
    for i in range(n):
        for j in range(i + 1, n):
            if active[i] and active[j]:
                raw = positions[i, 0] - positions[j, 0]
                rx = raw - period * np.rint(raw / period) if period > 0 else raw
                idx.append(j)
                sh.append(rx - raw)
        ptr[i + 1] = len(idx)
    return ptr, np.asarray(idx, np.int64), np.asarray(sh, np.float64)
