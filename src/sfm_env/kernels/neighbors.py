"""Verlet neighbour list built on a cell grid (cells >= cut-off + skin).

The list holds every pair of active pedestrians closer than ``reach = cutoff + skin`` once
(j > i, so that each pair force is computed once and applied with Newton's third law), in
CSR form: the neighbours of i are ``index[ptr[i]:ptr[i+1]]``, **in increasing j** (the force
pass adds in that order: its bits then depend on the state only, never on which extra pairs a
build listed; :mod:`.forces`), with the periodic image shift ``shift[k] = -L rint((x_i - x_j)/L)``
[m] to add to ``x_i - x_j`` (:func:`~.geometry.image_shift`: the same bits as the minimum image
taken then and there). It stays valid until some pedestrian has moved more than ``skin/2`` since
the build (a wrap across the periodic seam counts as a move of a period). Walls within ``reach``
of each pedestrian are listed the same way, in increasing index, so that a pedestrian far from
every wall costs nothing.

For the parallel force pass (``incoming`` True) the build also inverts the pair list
(``in_ptr``, ``in_pair``: the slots k naming pedestrian j as partner, in increasing k, so in
increasing i) and allocates the pass's buffers (``pair_force``, ``wall_force``, ``row_sum``,
``boundary``);
otherwise these are empty.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import image_shift, sort_into_cells, wall_vector, wrap
from .indexing import row
from .state import NeighborLists
from ..geometry import minimum_image_x


@njit(cache=True)
def wrap_periodic(x, active, period):
    """Wrap x-coordinates of active pedestrians into [0, period) (no-op when period == 0)."""
    if period > 0.0:
        for i in range(x.shape[0]):
            if active[i]:
                x[i, 0] = wrap(x[i, 0], period)


@njit(cache=True)
def prefix_sum(ptr):
    """Turn per-row counts in ``ptr[1:]`` into CSR row starts in place; returns the fill cursors."""
    for i in range(ptr.shape[0] - 1):
        ptr[i + 1] += ptr[i]
    return ptr[:-1].copy()


@njit(cache=True)
def pair_rows(fill, start, stop, x, reach, period, cells, csr):
    """Rows ``start <= i < stop`` of the half pair list ``csr`` = ``(ptr, pos, index, shift)``: with
    ``fill`` False count each row's partners j > i within ``reach`` [m] into ``ptr[i + 1]``; with
    ``fill`` True write them at ``index[pos[i]:]`` with their periodic shifts [m]. Rows are
    independent (parallel-safe)."""
    ptr, pos, index, shift = csr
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
                    image = image_shift(raw, period)
                    rx = raw + image
                    ry = yi - x[row(j), 1]
                    if rx * rx + ry * ry < reach2:
                        if fill:
                            index[row(at)] = j
                            shift[row(at)] = image
                            at += 1
                        else:
                            count += 1
        if fill:
            sort_row(pos[u], at, index, shift)
        else:
            ptr[row(i + 1)] = count


@njit(cache=True, inline="always")
def sort_row(first, last, index, shift):
    """Sort the list slots ``first <= k < last`` (one row) by partner index, shifts alongside
    (insertion sort: rows hold a few dozen partners, found nearly in order cell by cell)."""
    for k in range(first + 1, last):
        j = index[row(k)]
        s = shift[row(k)]
        m = k - 1
        while m >= first and index[row(m)] > j:
            index[row(m + 1)] = index[row(m)]
            shift[row(m + 1)] = shift[row(m)]
            m -= 1
        index[row(m + 1)] = j
        shift[row(m + 1)] = s


@njit(cache=True)
def wall_rows(fill, start, stop, x, active, walls, thickness, wall_reach, csr):
    """Rows ``start <= i < stop`` of the wall lists ``csr`` = ``(wall_ptr, wall_pos, wall_index)``
    (count into ``wall_ptr[i + 1]``, or fill at ``wall_index[wall_pos[i]:]``, in increasing wall
    index): walls whose closed segment is within ``wall_reach`` [m] of the centre, plus the wall's
    ``thickness[w]`` [m] (an obstacle's radius)."""
    wall_ptr, wall_pos, wall_index = csr
    for i in range(start, stop):
        u = row(i)
        if not active[u]:
            continue
        count = 0
        at = wall_pos[u] if fill else 0
        for w in range(walls.shape[0]):
            _, _, d, _ = wall_vector(x[u, 0], x[u, 1], walls[w, 0, 0], walls[w, 0, 1],
                                     walls[w, 1, 0], walls[w, 1, 1], False)
            if d < wall_reach + thickness[w]:
                if fill:
                    wall_index[row(at)] = w
                    at += 1
                else:
                    count += 1
        if not fill:
            wall_ptr[row(i + 1)] = count


@njit(cache=True)
def finished_lists(ptr, index, shift, wall_ptr, wall_index, incoming):
    """The :class:`~.state.NeighborLists` of a built pair and wall list; with ``incoming`` also the
    inverted pair list and the parallel pass's buffers (see the module)."""
    n = ptr.shape[0] - 1
    pairs = index.shape[0]
    if not incoming:
        empty = np.empty(0, np.int64)
        return NeighborLists(ptr, index, shift, wall_ptr, wall_index, np.zeros(1, np.int64), empty,
                             np.empty((0, 2)), np.empty((0, 2)), np.empty((0, 2)), np.zeros(0, np.bool_))
    in_ptr = np.zeros(n + 1, np.int64)
    for k in range(pairs):
        in_ptr[index[k] + 1] += 1
    cursor = prefix_sum(in_ptr)
    in_pair = np.empty(pairs, np.int64)
    for k in range(pairs):
        j = index[k]
        in_pair[cursor[j]] = k
        cursor[j] += 1
    return NeighborLists(ptr, index, shift, wall_ptr, wall_index, in_ptr, in_pair, np.empty((pairs, 2)),
                         np.empty((wall_index.shape[0], 2)), np.empty((n, 2)), np.zeros(n, np.bool_))


@njit(cache=True)
def build_neighbor_list(x, active, reach, period, walls, thickness, wall_reach, incoming=False):
    """Half Verlet list of pedestrian pairs within ``reach`` and per-pedestrian wall lists.

    ``x`` (N, 2) [m] must already be wrapped into [0, period) when ``period`` > 0 (see
    :func:`wrap_periodic`); periodic grids need ``period >= 3 reach``; ``thickness`` (W,) the walls'
    thickness [m] (:func:`wall_rows`). Returns the :class:`~.state.NeighborLists` (``incoming``:
    with the parallel pass's inverted list and buffers, :func:`finished_lists`). Two passes
    (count, then fill) over rows; the parallel build
    (:func:`sfm_env.kernels.parallel.build_neighbor_list_parallel`) runs the same row passes in
    blocks and gives the identical list.
    """
    n = x.shape[0]
    cells = sort_into_cells(x, active, reach, period)
    ptr = np.zeros(n + 1, np.int64)
    empty = np.empty(0, np.int64)
    pair_rows(False, 0, n, x, reach, period, cells, (ptr, empty, empty, np.empty(0)))
    pos = prefix_sum(ptr)
    index = np.empty(ptr[n], np.int64)
    shift = np.empty(ptr[n], np.float64)
    pair_rows(True, 0, n, x, reach, period, cells, (ptr, pos, index, shift))
    wall_ptr = np.zeros(n + 1, np.int64)
    wall_rows(False, 0, n, x, active, walls, thickness, wall_reach, (wall_ptr, empty, empty))
    wall_pos = prefix_sum(wall_ptr)
    wall_index = np.empty(wall_ptr[n], np.int64)
    wall_rows(True, 0, n, x, active, walls, thickness, wall_reach, (wall_ptr, wall_pos, wall_index))
    return finished_lists(ptr, index, shift, wall_ptr, wall_index, incoming)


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
        d[:, 0] = minimum_image_x(d[:, 0], period=period)
    else:
        wrap_periodic(x, active, period)
        lists = build_neighbor_list(x, active, reach, period, np.zeros((0, 2, 2)), np.zeros(0), 0.0)
        ptr, index, shift = lists.ptr, lists.index, lists.shift
        i = np.repeat(np.arange(n), np.diff(ptr))
        j = index
        d = x[i] - x[j]
        d[:, 0] += shift
    overlap = radii[i] + radii[j] - np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    bad = overlap > tolerance
    return i[bad], j[bad], overlap[bad]
