"""Compiled plane geometry, once: periodic wrap and minimum image, a point against a segment
(nearest point, projection, side, crossing), and the cell grid every neighbour search bins into.

The numpy forms of the same operations are in :mod:`sfm_env.geometry` (tested equal). Periodicity
is along x only, period ``period`` [m] (0: none).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: No kernel is compiled with fast-math flags (numba's default, strict IEEE-754): every result is
#: then the same bits on every CPU and compiler target. Reassociation ('reassoc') lets LLVM sum in
#: the order of the target's vector width and contraction ('contract') fuses a*b + c into one FMA
#: where the CPU has it, so the flags the kernels once used gave three evacuation times on one
#: machine (host, haswell and generic targets; docs/architecture.md, "Determinism").
BORROWING = {"cache": True, "_nrt": False}
#: [m] a centre closer than this to a wall's line is *on* it: the projection's round-off
#: (~1e-16 of the coordinates) leaves such a normal pointing anywhere, along the wall included.
#: No physical state comes near (its overlap with the wall would be the whole radius).
ON_LINE = 1e-9


# ---------------------------------------------------------------------------- periodic x
@njit(cache=True, inline="always")
def wrap(value, period):
    """``value`` [m] wrapped into [0, period) (unchanged when ``period`` is 0)."""
    if period > 0.0:
        return value - period * math.floor(value / period)
    return value


@njit(cache=True, inline="always")
def wrapped_drift(value, period):
    """A coordinate [m] just drifted, back into [0, period) by one period at most (unchanged when
    ``period`` is 0): a function of the value alone, so every run wraps the same positions at the
    same steps however it is chunked and whenever its lists are rebuilt (branch-free selects, so
    that the drift loops vectorise; a drift longer than a period is an instability the guards catch)."""
    value = value - period if (period > 0.0 and value >= period) else value
    return value + period if (period > 0.0 and value < 0.0) else value


@njit(cache=True, inline="always")
def image_shift(dx, period):
    """The shift [m] that turns the separation ``dx`` into that of the nearest periodic images,
    ``-L rint(dx/L)`` (0 without a period): ``dx + image_shift(dx)`` is :func:`minimum_image`."""
    if period > 0.0:
        return -(period * np.rint(dx / period))
    return 0.0


@njit(cache=True, inline="always")
def minimum_image(dx, period):
    """The separation ``dx`` [m] of the nearest periodic images, ``dx - L rint(dx/L)`` (``dx`` if no period)."""
    return dx + image_shift(dx, period)


# ---------------------------------------------------------------------------- a point and a segment
@njit(cache=True, inline="always")
def segment_parameter(px, py, ax, ay, bx, by):
    """``t = (p - a).(b - a)/|b - a|^2``: p's position along the segment a-b (0 at a, 1 at b; 0 for
    a segment of zero length, a point)."""
    abx = bx - ax
    aby = by - ay
    length2 = abx * abx + aby * aby
    return ((px - ax) * abx + (py - ay) * aby) / length2 if length2 > 0.0 else 0.0


@njit(cache=True, inline="always")
def nearest_on_segment(px, py, ax, ay, bx, by):
    """The nearest point (x, y) [m] of the closed segment a-b to p."""
    t = min(max(segment_parameter(px, py, ax, ay, bx, by), 0.0), 1.0)
    return ax + t * (bx - ax), ay + t * (by - ay)


@njit(cache=True, inline="always")
def wall_vector(px, py, ax, ay, bx, by, projection):
    """``(rx, ry, |r|, t)``: the vector [m] from the wall segment a-b to the point p, its length [m],
    and p's position along the wall :func:`segment_parameter` (in [0, 1] within its extent).

    ``projection=True`` (the paper's rule): the segment acts only on points whose projection
    falls on it, through the perpendicular distance; otherwise the length returned is ``inf``
    (segment ends and corners exert nothing). ``projection=False``: the nearest point of the
    closed segment, ends included (corners repel). A segment of zero length is a point: the
    centre of a disc obstacle (call it with ``projection=False``)."""
    abx = bx - ax
    aby = by - ay
    length2 = abx * abx + aby * aby
    t = ((px - ax) * abx + (py - ay) * aby) / length2 if length2 > 0.0 else 0.0  # a == b: a point (a disc)
    s = t
    if s < 0.0 or s > 1.0:
        if projection:
            return 0.0, 0.0, math.inf, t
        s = 0.0 if s < 0.0 else 1.0
    rx = px - (ax + s * abx)
    ry = py - (ay + s * aby)
    return rx, ry, math.sqrt(rx * rx + ry * ry), t


@njit(cache=True)
def wall_offset(px, py, ax, ay, bx, by, projection, side):
    """``(rx, ry, d)``: :func:`wall_vector` with the distance signed by the wall's side.

    ``side`` +1 / -1: a one-sided wall whose walkable side is the left / right of a->b; on the
    other side ``d = -|r|``, so that the force law (``n = r/d``, overlap ``R - d``) pushes the
    centre back with an overlap deeper than ``R``: the wall cannot be crossed for good. ``side``
    0 (two-sided): ``d = |r|``. On the walkable side the result is bit for bit the two-sided one.
    """
    rx, ry, d, _ = wall_vector(px, py, ax, ay, bx, by, projection)
    if side != 0.0 and side * ((bx - ax) * ry - (by - ay) * rx) < 0.0:
        d = -d
    return rx, ry, d


@njit(cache=True)
def side_of_line(px, py, ax, ay, bx, by):
    """Signed distance [m] of p from the line through a-b (positive on the left of a->b)."""
    abx = bx - ax
    aby = by - ay
    return (abx * (py - ay) - aby * (px - ax)) / math.sqrt(abx * abx + aby * aby)


@njit(cache=True, inline="always")
def crossing_point(px, py, dx, dy, ax, ay, bx, by, period):
    """Where the straight path from ``p - (dx, dy)`` to ``p`` [m] crossed the segment a-b: the
    crossing point's position along it, ``t`` in [0, 1] (0 at a, 1 at b), or -1 if it did not.

    The side of the wall's line changes (``s_old > 0 >= s_new`` or ``s_old < 0 <= s_new`` with
    ``s = (b - a) x (p - a)``) and the crossing point, ``p - (1 - s_old/(s_old - s_new)) (dx, dy)``,
    projects onto the segment (ends included). ``period`` > 0: the crossing point's x is wrapped
    into [0, period) first (walls of a periodic scene lie in one period). A path through a door
    gap crosses the door wall's *line* but no segment of it: not a crossing.
    """
    abx = bx - ax
    aby = by - ay
    s_new = abx * (py - ay) - aby * (px - ax)
    s_old = s_new - (abx * dy - aby * dx)
    if not ((s_old > 0.0 and s_new <= 0.0) or (s_old < 0.0 and s_new >= 0.0)):
        return -1.0
    rest = 1.0 - s_old / (s_old - s_new)  # fraction of the path after the line
    cx = wrap(px - rest * dx, period)
    cy = py - rest * dy
    t = ((cx - ax) * abx + (cy - ay) * aby) / (abx * abx + aby * aby)
    return t if 0.0 <= t <= 1.0 else -1.0


@njit(cache=True, inline="always")
def rounds_free_end(t, length, radius, a_free, b_free):
    """Whether a crossing at ``t`` along a wall of ``length`` [m] (:func:`crossing_point`) passes
    within ``radius`` [m] of a free end (``a_free``/``b_free`` 1.0): the body rounds a jamb's tip,
    which the projection rule allows (no force acts at segment ends, so a centre arriving at the
    tip diagonally slips past it) - a door passage, not an escape through the wall."""
    return (a_free > 0.0 and t * length <= radius) or (b_free > 0.0 and (1.0 - t) * length <= radius)


# ---------------------------------------------------------------------------- the cell grid
@njit(cache=True)
def grid_of(x, active, reach, period):
    """Cell grid covering the active pedestrians: ``(x_min, y_min, cell_x, cell_y, columns, rows)``.

    Cells are at least ``reach`` [m]; never more than ~4 cells per pedestrian (``4 count + 64``),
    whatever the extent: cell counts are worked out in floating point, so a pedestrian thrown
    1e19 m away (or a scene spanning billions of metres) coarsens the grid instead of overflowing
    its integer size; pairs are then found by longer scans of fewer, larger cells - the same
    list. Non-finite coordinates (a blown-up step, reported by the step's guards) are left out of
    the extent. A periodic x axis spans [0, period) in whole cells."""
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
    ncx = 1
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
def sort_into_cells(x, active, reach, period):
    """Counting sort of the active pedestrians into the cell grid of :func:`grid_of`.

    ``x`` must be wrapped into [0, period) when periodic. Returns ``(ncx, ncy, cell_of,
    cell_start, items)``: pedestrian i is in cell ``cell_of[i] = cy ncx + cx`` (-1 if inactive);
    the members of cell c are ``items[cell_start[c]:cell_start[c+1]]``."""
    n = x.shape[0]
    xmin, ymin, csx, csy, ncx, ncy = grid_of(x, active, reach, period)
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
