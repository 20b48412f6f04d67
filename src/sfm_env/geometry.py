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

from .errors import InvalidParameter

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
        n = math.hypot(self.x, self.y)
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
        n = math.hypot(value.x, value.y)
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


def is_single_target(value) -> bool:
    """True if ``value`` is one target (applies to everyone) rather than a per-pedestrian list."""
    if value is None or isinstance(value, (Direction, Route)):
        return True
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return arr.shape in ((2,), (2, 2))


def encode_targets(targets, n: int):
    """Per-pedestrian routes as CSR arrays: ``route_ptr (n+1,)``, ``kind (M,)``, ``a (M, 2)``, ``b (M, 2)``."""
    if is_single_target(targets):
        per_ped: Sequence = [targets] * n
    else:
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


def encode_walls(walls) -> np.ndarray:
    """Wall segments as a (W, 2, 2) float array (``walls=[]`` is an open plane)."""
    segs = [as_segment(w, f"walls[{k}]") for k, w in enumerate(walls)]
    return np.asarray(segs, float).reshape(-1, 2, 2)


def point_segment_distance(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Euclidean distance [m] from each point (N, 2) to the closed segment ``seg`` (ends included)."""
    a, b = seg[0], seg[1]
    ab = b - a
    s = np.clip(((points - a) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.hypot(*(points - (a + s[:, None] * ab)).T)


def projection_distance(points: np.ndarray, seg: np.ndarray) -> np.ndarray:
    """Perpendicular distance [m] to the segment's line for points whose projection falls on the
    segment (the paper's projection rule); ``inf`` for the others (the segment does not act on them)."""
    a, b = seg[0], seg[1]
    ab = b - a
    s = ((points - a) @ ab) / (ab @ ab)
    d = np.abs((points - a) @ np.array([-ab[1], ab[0]])) / np.hypot(*ab)
    return np.where((s >= 0.0) & (s <= 1.0), d, np.inf)
