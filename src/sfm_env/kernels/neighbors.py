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

from .interactions import wall_offset


@njit(cache=True)
def wrap_periodic(x, active, period):
    """Wrap x-coordinates of active pedestrians into [0, period) (no-op when period == 0)."""
    if period > 0.0:
        for i in range(x.shape[0]):
            if active[i]:
                x[i, 0] -= period * math.floor(x[i, 0] / period)


@njit(cache=True)
def _grid(x, active, reach, period):
    """Cell grid covering the active pedestrians: origin, cell sizes and counts."""
    n = x.shape[0]
    xmin = math.inf
    xmax = -math.inf
    ymin = math.inf
    ymax = -math.inf
    count = 0
    for i in range(n):
        if active[i]:
            count += 1
            xmin = min(xmin, x[i, 0])
            xmax = max(xmax, x[i, 0])
            ymin = min(ymin, x[i, 1])
            ymax = max(ymax, x[i, 1])
    if count == 0:
        return 0.0, 0.0, 1.0, 1.0, 1, 1
    # never more cells than ~4 per pedestrian, even if someone wandered far away
    max_cells = 4 * count + 64
    if period > 0.0:
        ncx = max(1, int(period / reach))
        csx = period / ncx
        xmin = 0.0
    else:
        csx = reach
        ncx = int((xmax - xmin) / csx) + 1
    csy = reach
    ncy = int((ymax - ymin) / csy) + 1
    while ncx * ncy > max_cells:
        if period > 0.0:
            ncx = max(1, ncx // 2)
            csx = period / ncx
        else:
            csx *= 2.0
            ncx = int((xmax - xmin) / csx) + 1
        csy *= 2.0
        ncy = int((ymax - ymin) / csy) + 1
    return xmin, ymin, csx, csy, ncx, ncy


@njit(cache=True)
def _prefix_sum(ptr):
    """Turn per-row counts in ``ptr[1:]`` into CSR row starts in place; returns the fill cursors."""
    for i in range(ptr.shape[0] - 1):
        ptr[i + 1] += ptr[i]
    return ptr[:-1].copy()


@njit(cache=True)
def build_neighbor_list(x, active, reach, period, walls, wall_reach):
    """Half Verlet list of pedestrian pairs within ``reach`` and per-pedestrian wall lists.

    ``x`` (N, 2) [m] must already be wrapped into [0, period) when ``period`` > 0 (see
    :func:`wrap_periodic`); periodic grids need ``period >= 3 reach``. Returns
    ``(ptr, index, shift, wall_ptr, wall_index)``.
    """
    n = x.shape[0]
    xmin, ymin, csx, csy, ncx, ncy = _grid(x, active, reach, period)
    ncell = ncx * ncy
    cell_of = np.empty(n, np.int64)
    cell_start = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        if active[i]:
            cx = min(int((x[i, 0] - xmin) / csx), ncx - 1)
            cy = min(int((x[i, 1] - ymin) / csy), ncy - 1)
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

    reach2 = reach * reach
    ptr = np.zeros(n + 1, np.int64)
    # two passes: count, then fill (the list is rebuilt rarely; no overflow handling needed)
    for sweep in range(2):
        if sweep == 1:
            pos = _prefix_sum(ptr)
            index = np.empty(ptr[n], np.int64)
            shift = np.empty(ptr[n], np.float64)
        for i in range(n):
            c = cell_of[i]
            if c < 0:
                continue
            cx = c % ncx
            cy = c // ncx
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
                    for k in range(cell_start[cc], cell_start[cc + 1]):
                        j = items[k]
                        if j <= i:
                            continue
                        raw = x[i, 0] - x[j, 0]
                        rx = raw
                        if period > 0.0:
                            rx -= period * np.rint(rx / period)
                        ry = x[i, 1] - x[j, 1]
                        if rx * rx + ry * ry < reach2:
                            if sweep == 0:
                                ptr[i + 1] += 1
                            else:
                                index[pos[i]] = j
                                shift[pos[i]] = rx - raw
                                pos[i] += 1

    n_walls = walls.shape[0]
    wall_ptr = np.zeros(n + 1, np.int64)
    for sweep in range(2):
        if sweep == 1:
            wpos = _prefix_sum(wall_ptr)
            wall_index = np.empty(wall_ptr[n], np.int64)
        for i in range(n):
            if not active[i]:
                continue
            for w in range(n_walls):
                _, _, d = wall_offset(x[i, 0], x[i, 1], walls[w, 0, 0], walls[w, 0, 1],
                                      walls[w, 1, 0], walls[w, 1, 1], False)
                if d < wall_reach:
                    if sweep == 0:
                        wall_ptr[i + 1] += 1
                    else:
                        wall_index[wpos[i]] = w
                        wpos[i] += 1
    return ptr, index, shift, wall_ptr, wall_index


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
