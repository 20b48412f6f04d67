"""Geometric inputs of a scene: walls, targets (desire directions), exits.

Targets are encoded for the kernels as *kinds* with two points each:

===========  ====  ===========================================================
kind         code  desire direction e_i
===========  ====  ===========================================================
none         0     no desire force at all
point        1     toward the point a
segment      2     toward the nearest point of the segment a-b
direction    3     the fixed unit vector a (b unused)
===========  ====  ===========================================================

A :class:`Route` chains segment targets: once a pedestrian has crossed the line through its
current segment (the authors' convention), it heads for the next target of the route.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from .errors import InvalidParameter
from .kernels.ieee_math import norm_of

TARGET_NONE = 0
TARGET_POINT = 1
TARGET_SEGMENT = 2
TARGET_DIRECTION = 3


@dataclass(frozen=True)
class Direction:
    """A target that is a fixed heading: e_i = (x, y)/|(x, y)| everywhere (e.g. +x along a corridor)."""

    x: float
    y: float

    def __post_init__(self):
        try:
            n = math.sqrt(float(self.x) ** 2 + float(self.y) ** 2)
        except (TypeError, ValueError):
            n = math.nan
        if not (math.isfinite(n) and n > 0):
            raise InvalidParameter(f"Direction must be a finite non-zero vector, got ({self.x!r}, {self.y!r})")


@dataclass(frozen=True)
class Route:
    """A sequence of targets: segments that are passed by crossing their line, then a final target.

    ``Route(((20, 9.84), (20, 10.16)), ((40, 0), (40, 20)))`` is the bottleneck's desire: toward
    the nearest point of the door's target segment, and once past x = 20 toward the far line.
    Every stage but the last must be a segment.
    """

    stages: tuple

    def __init__(self, *stages):
        object.__setattr__(self, "stages", tuple(stages))
        if not self.stages:
            raise InvalidParameter("Route needs at least one target")


def _as_point(value, what: str) -> tuple[float, float]:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(f"{what} must be a point (x, y), got {value!r}") from None
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise InvalidParameter(f"{what} must be a finite point (x, y), got {value!r}")
    return float(arr[0]), float(arr[1])


def as_segment(value, what: str) -> np.ndarray:
    """A segment ((x1, y1), (x2, y2)) as a (2, 2) float array; it must be finite and have length > 0."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(f"{what} must be a segment ((x1, y1), (x2, y2)), got {value!r}") from None
    if arr.shape != (2, 2) or not np.isfinite(arr).all():
        raise InvalidParameter(f"{what} must be a finite segment ((x1, y1), (x2, y2)), got {value!r}")
    if np.hypot(*(arr[1] - arr[0])) <= 0.0:
        raise InvalidParameter(f"{what} has zero length: {value!r}")
    return arr


def encode_target(value, what: str) -> tuple[int, tuple[float, float], tuple[float, float]]:
    """(kind, a, b) of one non-route target: None, point, segment or :class:`Direction`."""
    if value is None:
        return TARGET_NONE, (0.0, 0.0), (0.0, 0.0)
    if isinstance(value, Direction):
        n = math.sqrt(value.x * value.x + value.y * value.y)  # basic operations: the same bits everywhere
        return TARGET_DIRECTION, (value.x / n, value.y / n), (0.0, 0.0)
    if isinstance(value, Route):
        raise InvalidParameter(f"{what}: a Route cannot be nested inside a Route")
    try:
        shape = np.asarray(value, dtype=float).shape
    except (TypeError, ValueError):
        shape = None
    if shape == (2,):
        return TARGET_POINT, _as_point(value, what), (0.0, 0.0)
    if shape == (2, 2):
        seg = as_segment(value, what)
        return TARGET_SEGMENT, (seg[0, 0], seg[0, 1]), (seg[1, 0], seg[1, 1])
    raise InvalidParameter(
        f"{what} must be None, a point (x, y), a segment ((x1, y1), (x2, y2)), a Direction or a Route; got {value!r}")


def encode_route(value, what: str) -> list[tuple[int, tuple, tuple]]:
    """The stages of a target (a plain target is a route of one stage)."""
    stages = value.stages if isinstance(value, Route) else (value,)
    encoded = [encode_target(s, f"{what} stage {k}") for k, s in enumerate(stages)]
    for k, (kind, _, _) in enumerate(encoded[:-1]):
        if kind != TARGET_SEGMENT:
            raise InvalidParameter(f"{what}: every Route stage but the last must be a segment; stage {k} is not")
    return encoded


def is_single_target(value, n: int) -> bool:
    """True if ``value`` is one target for all ``n`` pedestrians rather than a per-pedestrian list.

    One target: None, a :class:`Direction`, a :class:`Route`, a point ``(x, y)`` or a segment
    ``((x1, y1), (x2, y2))``. A list of ``n`` entries each of which is a target is per pedestrian;
    that documented form wins where the two readings meet: with ``n = 2`` a *list* of two points is
    one point per pedestrian. A tuple or array of two points with ``n = 2`` could be either and is
    refused with the ways to say which is meant."""
    if value is None or isinstance(value, (Direction, Route)):
        return True
    if isinstance(value, (list, tuple)) and any(v is None or isinstance(v, (Direction, Route)) for v in value):
        return False
    try:
        shape = np.asarray(value, dtype=float).shape
    except (TypeError, ValueError):
        return False
    if shape == (2,):
        return True
    if shape != (2, 2):
        return False
    if n != 2:
        return True
    if isinstance(value, list):
        return False
    raise InvalidParameter(
        f"targets={value!r} with 2 pedestrians is ambiguous: one segment for both, or one point each? Write "
        f"a list of one target per pedestrian - [(x1, y1), (x2, y2)] for a point each, or [segment, segment] "
        f"for the same segment - or Route(segment) for one segment for everybody")


def encode_targets(targets, n: int):
    """Per-pedestrian routes as CSR arrays: ``route_ptr (n+1,)``, ``kind (M,)``, ``a (M, 2)``, ``b (M, 2)``."""
    if is_single_target(targets, n):
        per_ped: Sequence = [targets] * n
    else:
        if not isinstance(targets, (list, tuple, np.ndarray)):
            raise InvalidParameter(f"targets must be None, a point (x, y), a segment, a Direction, a Route, or a "
                                   f"list of one of those per pedestrian; got {targets!r}")
        per_ped = list(targets)
        if len(per_ped) != n:
            raise InvalidParameter(f"targets must be one target or a list of {n} (one per pedestrian), "
                                   f"got a list of {len(per_ped)}")
    cache: dict[int, list] = {}
    ptr = np.zeros(n + 1, np.int64)
    kinds, a_pts, b_pts = [], [], []
    for i, t in enumerate(per_ped):
        key = id(t)
        enc = cache.get(key)
        if enc is None:
            enc = encode_route(t, f"targets[{i}]")
            cache[key] = enc
        for kind, a, b in enc:
            kinds.append(kind)
            a_pts.append(a)
            b_pts.append(b)
        ptr[i + 1] = len(kinds)
    return (ptr, np.asarray(kinds, np.int64),
            np.asarray(a_pts, float).reshape(-1, 2), np.asarray(b_pts, float).reshape(-1, 2))


def encode_walls(walls, what: str = "walls", limit: float = math.inf) -> np.ndarray:
    """Wall (or exit) segments as a (W, 2, 2) float array (``walls=[]`` is an open plane); every
    coordinate within ``+-limit`` [m]."""
    if isinstance(walls, np.ndarray):
        walls = list(walls)
    if not isinstance(walls, (list, tuple)):
        raise InvalidParameter(f"{what} must be a list of segments ((x1, y1), (x2, y2)) ([] for none), got {walls!r}")
    segs = [as_segment(w, f"{what}[{k}]") for k, w in enumerate(walls)]
    arr = np.asarray(segs, float).reshape(-1, 2, 2)
    if arr.size and np.abs(arr).max() > limit:
        k = int(np.argmax(np.abs(arr).reshape(len(arr), -1).max(axis=1)))
        raise InvalidParameter(f"{what}[{k}] = {arr[k].tolist()} reaches beyond +-{limit:g} m "
                               f"(sfm_env.scene.MAX_COORDINATE); move the scene nearer the origin")
    return arr


def encode_obstacles(obstacles, *, limit: float = math.inf) -> np.ndarray:
    """Round obstacles ``[((x, y), radius), ...]`` [m] as a (K, 3) float array (x, y, radius)."""
    if isinstance(obstacles, np.ndarray):
        obstacles = list(obstacles)
    if not isinstance(obstacles, (list, tuple)):
        raise InvalidParameter(f"obstacles must be a list of discs ((x, y), radius) ([] for none), got {obstacles!r}")
    rows = []
    for k, obstacle in enumerate(obstacles):
        try:
            centre, radius = obstacle
            x, y = _as_point(centre, f"obstacles[{k}] centre")
            radius = float(radius) if not isinstance(radius, (bool, str)) else math.nan
        except (TypeError, ValueError):
            raise InvalidParameter(f"obstacles[{k}] must be a disc ((x, y), radius) [m], got {obstacle!r}") from None
        if not (math.isfinite(radius) and radius > 0.0):
            raise InvalidParameter(f"obstacles[{k}] radius must be > 0 m, got {obstacle!r}")
        if max(abs(x), abs(y)) + radius > limit:
            raise InvalidParameter(f"obstacles[{k}] = {obstacle!r} reaches beyond +-{limit:g} m "
                                   f"(sfm_env.scene.MAX_COORDINATE); move the scene nearer the origin")
        rows.append((x, y, radius))
    return np.asarray(rows, float).reshape(-1, 3)


def encode_wall_sides(wall_sides, n_walls: int) -> np.ndarray:
    """(W,) float array of wall sides: 0 two-sided, +1 walkable on the left of a->b, -1 on its right."""
    if wall_sides is None:
        return np.zeros(n_walls)
    if isinstance(wall_sides, (str, bytes)) or not hasattr(wall_sides, "__len__"):
        raise InvalidParameter(f"wall_sides must be None or a list of {n_walls} entries in (-1, 0, +1), "
                               f"got {wall_sides!r}")
    sides = list(wall_sides)
    if len(sides) != n_walls:
        raise InvalidParameter(f"wall_sides must have one entry per wall ({n_walls}), got {len(sides)}")
    for k, side in enumerate(sides):
        if isinstance(side, bool) or side not in (-1, 0, 1):
            raise InvalidParameter(f"wall_sides[{k}] must be 0 (two-sided), +1 (walkable on the left of the "
                                   f"segment's direction) or -1 (on its right), got {side!r}")
    return np.asarray(sides, float).reshape(n_walls)


def encode_exit_walls(exit_walls, walls: np.ndarray, wall_sides: np.ndarray, exits: np.ndarray,
                      tolerance: float = 1e-9) -> np.ndarray:
    """(W,) float array, 1.0 for the walls of ``exit_walls`` (indices into ``walls``): two-sided walls
    lying on an exit segment (collinear with it and within its extent, to ``tolerance`` [m]), so
    that a centre pushed through one crosses that exit in the same drift and is booked out by it."""
    flags = np.zeros(len(walls))
    if isinstance(exit_walls, (str, bytes)) or not hasattr(exit_walls, "__iter__"):
        raise InvalidParameter(f"exit_walls must be a list of wall indices, got {exit_walls!r}")
    for k in exit_walls:
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k < len(walls):
            raise InvalidParameter(f"exit_walls entries must be wall indices in [0, {len(walls)}), got {k!r}")
        if flags[k]:
            raise InvalidParameter(f"exit_walls lists wall {k} more than once; list each wall once")
        if wall_sides[k] != 0.0:
            raise InvalidParameter(f"exit_walls[{k}]: wall {k} is one-sided (a centre beyond it is pushed back, "
                                   f"it never crosses); only two-sided walls can be exit walls")
        a, b = walls[k]
        on_exit = False
        for e0, e1 in exits:
            d = e1 - e0
            length2 = float(d @ d)
            if length2 == 0.0:
                continue
            cross = [abs(d[0] * (p[1] - e0[1]) - d[1] * (p[0] - e0[0])) / math.sqrt(length2) for p in (a, b)]
            along = [float((p - e0) @ d) / length2 for p in (a, b)]
            if max(cross) <= tolerance and min(along) >= -tolerance and max(along) <= 1.0 + tolerance:
                on_exit = True
        if not on_exit:
            raise InvalidParameter(f"exit_walls: wall {k} {walls[k].tolist()} does not lie on an exit segment; a "
                                   f"crossing of it would not be booked as an evacuation")
        flags[k] = 1.0
    return flags


def free_wall_ends(walls: np.ndarray, period: float | None = None) -> np.ndarray:
    """(W, 2) bool: whether each wall's end a / b is free, i.e. touches no other wall (neither its
    end nor its interior; with ``period`` the periodic images of the walls count).

    A free end is a jamb's tip: under the projection rule nothing acts there, and a centre can
    round it (see :func:`sfm_env.kernels.interactions.crossed_segment`); ends joined to another
    wall (room corners, a door wall standing on the outer wall) leave no such opening."""
    walls = np.asarray(walls, float).reshape(-1, 2, 2)
    free = np.ones((len(walls), 2), dtype=bool)
    scale = max(1.0, float(np.abs(walls).max(initial=0.0)))
    shifts = (0.0,) if not period else (-period, 0.0, period)
    for w, wall in enumerate(walls):
        for end in range(2):
            point = wall[end]
            for other_index, other in enumerate(walls):
                for shift in shifts:
                    if other_index == w and shift == 0.0:
                        continue
                    moved = other + np.array([shift, 0.0])
                    if point_segment_distance(point[None, :], moved)[0] <= 1e-9 * scale:
                        free[w, end] = False
    return free


def dot2(points: np.ndarray, vector) -> np.ndarray:
    """``points . vector`` for (N, 2) points, written out (numpy's ``@`` calls BLAS, whose last
    bits depend on the CPU)."""
    return points[..., 0] * vector[0] + points[..., 1] * vector[1]


def side_of_line(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Signed distance [m] of each point (N, 2) from the line through ``seg`` (positive on the left of a->b)."""
    a, b = seg[0], seg[1]
    ab = b - a
    return dot2(points - a, (-ab[1], ab[0])) / norm_of(ab[0], ab[1])


def wrap_x(x, *, period: float | None):
    """x [m] wrapped into [0, period) (unchanged without a period); numpy form of
    :func:`sfm_env.kernels.geometry.wrap`."""
    if not period:
        return x
    return x - period * np.floor(np.asarray(x, float) / period)


def minimum_image_x(dx, *, period: float | None):
    """The x separation [m] of the nearest periodic images, ``dx - L rint(dx/L)`` (``dx`` without a
    period); numpy form of :func:`sfm_env.kernels.geometry.minimum_image`."""
    if not period:
        return dx
    return dx - period * np.rint(np.asarray(dx, float) / period)


def point_segment_distance(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Euclidean distance [m] from each point (N, 2) to the closed segment ``seg`` (ends included;
    a segment of zero length is a point); numpy form of :func:`sfm_env.kernels.geometry.wall_vector`."""
    a, b = seg[0], seg[1]
    ab = b - a
    length2 = float(ab[0] * ab[0] + ab[1] * ab[1])
    s = np.clip(dot2(points - a, ab) / length2, 0.0, 1.0) if length2 > 0.0 else np.zeros(len(points))
    offset = points - (a + s[:, None] * ab)
    return norm_of(offset[:, 0], offset[:, 1])


def projection_distance(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Perpendicular distance [m] to the segment's line for points whose projection falls on the
    segment (the paper's projection rule); ``inf`` for the others (the segment does not act on them)."""
    a, b = seg[0], seg[1]
    ab = b - a
    s = dot2(points - a, ab) / (ab[0] * ab[0] + ab[1] * ab[1])
    d = np.abs(dot2(points - a, (-ab[1], ab[0]))) / norm_of(ab[0], ab[1])
    return np.where((s >= 0.0) & (s <= 1.0), d, np.inf)


#: most cells of the grid :func:`first_unenclosed` floods (coarser cells for larger scenes)
ENCLOSURE_MAX_CELLS = 4_000_000


@njit(cache=True)
def _flood_escapes(blocked, seen, start_x, start_y):
    """Flood the free cells 4-connected to (start_x, start_y), marking them in ``seen``; True if the
    grid's border is reached."""
    nx, ny = blocked.shape
    stack = np.empty((nx * ny, 2), np.int64)
    top = 0
    stack[0, 0] = start_x
    stack[0, 1] = start_y
    seen[start_x, start_y] = True
    top = 1
    while top > 0:
        top -= 1
        cx = stack[top, 0]
        cy = stack[top, 1]
        if cx == 0 or cy == 0 or cx == nx - 1 or cy == ny - 1:
            return True
        for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            x = cx + dx
            y = cy + dy
            if not seen[x, y] and not blocked[x, y]:
                seen[x, y] = True
                stack[top, 0] = x
                stack[top, 1] = y
                top += 1
    return False


@njit(cache=True)
def _rasterize(blocked, x0, y0, h, segments, clearance):
    """Mark the cells whose centre is within ``clearance`` [m] of a segment."""
    nx, ny = blocked.shape
    for k in range(segments.shape[0]):
        ax, ay, bx, by = segments[k, 0, 0], segments[k, 0, 1], segments[k, 1, 0], segments[k, 1, 1]
        i0 = max(0, int((min(ax, bx) - clearance - x0) / h) - 1)
        i1 = min(nx - 1, int((max(ax, bx) + clearance - x0) / h) + 1)
        j0 = max(0, int((min(ay, by) - clearance - y0) / h) - 1)
        j1 = min(ny - 1, int((max(ay, by) + clearance - y0) / h) + 1)
        abx = bx - ax
        aby = by - ay
        ab2 = abx * abx + aby * aby
        for i in range(i0, i1 + 1):
            px = x0 + (i + 0.5) * h
            for j in range(j0, j1 + 1):
                py = y0 + (j + 0.5) * h
                t = min(max(((px - ax) * abx + (py - ay) * aby) / ab2, 0.0), 1.0)
                dx = px - ax - t * abx
                dy = py - ay - t * aby
                if dx * dx + dy * dy <= clearance * clearance:
                    blocked[i, j] = True


def first_unenclosed(points, segments, *, clearance: float):
    """The first of ``points`` (N, 2) [m] from which a disc centre keeping ``clearance`` [m] from every
    segment can reach infinity, or None if the segments enclose them all.

    A flood fill on a grid of cells of about ``clearance / 2`` (coarser for large scenes, at most
    :data:`ENCLOSURE_MAX_CELLS`) around the segments' bounding box: gaps narrower than about
    ``2 clearance`` count as closed; a point whose own cell is within the clearance of a wall is
    skipped (start overlaps are checked elsewhere). On a coarse grid (cells wider than
    ``clearance / 0.71``) a wall blocks every cell it passes through, so that no wall leaks between
    cell centres: there gaps narrower than about two cells count as closed."""
    points = np.asarray(points, float).reshape(-1, 2)
    segments = np.asarray(segments, float).reshape(-1, 2, 2)
    if not len(points):
        return None
    if not len(segments):
        return points[0]
    everything = np.concatenate([segments.reshape(-1, 2), points])
    low = everything.min(axis=0) - 4.0 * clearance
    high = everything.max(axis=0) + 4.0 * clearance
    h = max(clearance / 2.0, math.sqrt(float(np.prod(high - low)) / ENCLOSURE_MAX_CELLS))
    shape = np.maximum(np.ceil((high - low) / h).astype(int), 3)
    blocked = np.zeros(tuple(shape), np.bool_)
    # a blocking radius above half a cell diagonal (0.7071 h) blocks every cell a segment passes through
    _rasterize(blocked, float(low[0]), float(low[1]), h, segments, max(clearance, 0.71 * h))
    seen = np.zeros(tuple(shape), np.bool_)  # cells of regions already found enclosed
    for p in points:
        i, j = (np.clip(((p - low) / h).astype(int), 0, shape - 1))
        if blocked[i, j] or seen[i, j]:
            continue
        if _flood_escapes(blocked, seen, i, j):
            return p
    return None
