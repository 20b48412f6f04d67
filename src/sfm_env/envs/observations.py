"""What a pedestrian agent sees: the observation layout, its bounds and how it is computed.

One observation per agent, a float32 vector (``n_neighbors = K``)::

    index             quantity                                           unit    bound
    0:2               own velocity v_i                                   m/s     +-v_lim
    2                 own preferred speed v_d,i (the plain-SFM speed)    m/s     [0, v_max]
    3:5               vector to the nearest point of the current target  m       +-L
    5                 distance to that point                             m       [0, L]
    6 + 5k : 8 + 5k   k-th nearest neighbour: x_j - x_i                  m       +-r_s
    8 + 5k : 10 + 5k  k-th nearest neighbour: v_j - v_i                  m/s     +-2 v_lim
    10 + 5k           k-th neighbour present (1) or padding (0)          -       [0, 1]
    6 + 5K : 8 + 5K   nearest wall point minus own position              m       +-L
    8 + 5K            local density: pedestrians within 1 m / (pi 1 m^2) p/m^2   [0, 50]

``L`` is the diagonal of the walls' bounding box, ``r_s`` the sensing radius (neighbours
farther away are padding), ``v_lim`` the simulator's instability speed (no stable state exceeds
it). For a target that is a fixed direction (the corridor) the target vector is that unit
direction and the distance is 0. Every value is clipped into its bound.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry import TARGET_DIRECTION, TARGET_NONE, TARGET_POINT
from ..kernels.geometry import nearest_on_segment

OWN = 6  # own velocity (2), preferred speed, target vector (2), target distance
PER_NEIGHBOUR = 5  # relative position (2), relative velocity (2), mask
TAIL = 3  # wall vector (2), local density
DENSITY_RADIUS = 1.0  # [m]
MAX_DENSITY = 50.0  # [p/m^2]
OPEN_PLANE_EXTENT = 100.0  # L [m] when a scene has no walls


def observation_size(n_neighbors: int) -> int:
    return OWN + PER_NEIGHBOUR * n_neighbors + TAIL


def observation_bounds(*, n_neighbors: int, speed_limit: float, max_desired_speed: float,
                       extent: float, sensing_radius: float) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 arrays of the layout above."""
    high = np.empty(observation_size(n_neighbors), np.float32)
    high[0:2] = speed_limit
    high[2] = max_desired_speed
    high[3:6] = extent
    neighbours = high[OWN:OWN + PER_NEIGHBOUR * n_neighbors].reshape(n_neighbors, PER_NEIGHBOUR)
    neighbours[:, 0:2] = sensing_radius
    neighbours[:, 2:4] = 2.0 * speed_limit
    neighbours[:, 4] = 1.0
    high[-3:-1] = extent
    high[-1] = MAX_DENSITY
    low = -high
    low[2] = 0.0
    low[5] = 0.0
    low[OWN + 4:OWN + PER_NEIGHBOUR * n_neighbors:PER_NEIGHBOUR] = 0.0
    low[-1] = 0.0
    return low, high


def scene_extent(walls: np.ndarray) -> float:
    """Diagonal [m] of the walls' bounding box (``OPEN_PLANE_EXTENT`` for an open plane)."""
    if not len(walls):
        return OPEN_PLANE_EXTENT
    pts = walls.reshape(-1, 2)
    return float(np.hypot(*(pts.max(axis=0) - pts.min(axis=0))))


@njit(cache=True)
def nearest_neighbours(x, active, k, radius, period, density_radius, index, distance, density_count):
    """K nearest active neighbours of every active pedestrian within ``radius`` [m] (cell list).

    Fills ``index`` (N, k) with neighbour indices sorted by distance (-1 = none) and
    ``distance`` (N, k) [m]; ``density_count[i]`` = active pedestrians other than i within
    ``density_radius`` (<= radius) [m]. x is minimum-imaged when ``period`` > 0. Cost O(N) at
    bounded density.
    """
    n = x.shape[0]
    index[:] = -1
    distance[:] = np.inf
    density_count[:] = 0
    if n == 0:
        return
    xmin = np.inf
    ymin = np.inf
    xmax = -np.inf
    ymax = -np.inf
    for i in range(n):
        if active[i]:
            px = x[i, 0] % period if period > 0.0 else x[i, 0]
            xmin = min(xmin, px)
            xmax = max(xmax, px)
            ymin = min(ymin, x[i, 1])
            ymax = max(ymax, x[i, 1])
    if not xmin <= xmax:
        return
    # cells of half the sensing radius, searched two rings out: 25 cells of (r/2)^2 = 6.25 r^2
    # instead of 9 cells of r^2 (the same disc of radius r is covered)
    cell = 0.5 * radius
    rings = 2
    if period > 0.0:
        xmin = 0.0
        ncx = int(period // cell)
        if ncx < 2 * rings + 1:
            ncx = 1
        cw = period / ncx
    else:
        ncx = int((xmax - xmin) // cell) + 1
        cw = cell
    ncy = int((ymax - ymin) // cell) + 1
    head = np.full(ncx * ncy, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    cx = np.zeros(n, np.int64)
    cy = np.zeros(n, np.int64)
    for i in range(n):
        if not active[i]:
            continue
        px = x[i, 0] % period if period > 0.0 else x[i, 0]
        cx[i] = min(int((px - xmin) / cw), ncx - 1)
        cy[i] = min(int((x[i, 1] - ymin) / cell), ncy - 1)
        c = cx[i] * ncy + cy[i]
        nxt[i] = head[c]
        head[c] = i
    r2 = radius * radius
    rd2 = density_radius * density_radius
    for i in range(n):
        if not active[i]:
            continue
        found = 0
        for ox in range(-rings, rings + 1):
            if ncx == 1 and ox != 0:
                continue
            gx = cx[i] + ox
            if period > 0.0:
                gx %= ncx
            elif gx < 0 or gx >= ncx:
                continue
            for oy in range(-rings, rings + 1):
                gy = cy[i] + oy
                if gy < 0 or gy >= ncy:
                    continue
                j = head[gx * ncy + gy]
                while j >= 0:
                    if j != i:
                        dx = x[j, 0] - x[i, 0]
                        if period > 0.0:
                            dx -= period * math.floor(dx / period + 0.5)
                        dy = x[j, 1] - x[i, 1]
                        d2 = dx * dx + dy * dy
                        if d2 <= rd2:
                            density_count[i] += 1
                        if d2 <= r2:
                            d = math.sqrt(d2)
                            if found < k or d < distance[i, k - 1]:
                                slot = min(found, k - 1)
                                while slot > 0 and distance[i, slot - 1] > d:
                                    distance[i, slot] = distance[i, slot - 1]
                                    index[i, slot] = index[i, slot - 1]
                                    slot -= 1
                                distance[i, slot] = d
                                index[i, slot] = j
                                found = min(found + 1, k)
                    j = nxt[j]


@njit(cache=True)
def fill_observations(idx, x, v, desired_speed, kind, a, b, nb_index, density_count, walls, thickness, k, period,
                      low, high, out):
    """Write the observation rows of the pedestrians ``idx`` into ``out`` (len(idx), size) float32,
    in the layout of this module's docstring, clipped into [low, high].

    ``kind``/``a``/``b`` are the current targets of the pedestrians ``idx`` (same order);
    ``nb_index`` (N, >=k) and ``density_count`` (N,) come from :func:`nearest_neighbours` over
    everyone. One compiled pass, so that an env step costs little next to its physics.
    """
    size = out.shape[1]
    area = math.pi * DENSITY_RADIUS * DENSITY_RADIUS
    row = np.empty(size)
    for r in range(idx.shape[0]):
        i = idx[r]
        row[:] = 0.0
        px = x[i, 0]
        py = x[i, 1]
        row[0] = v[i, 0]
        row[1] = v[i, 1]
        row[2] = desired_speed[i]
        if kind[r] == TARGET_DIRECTION:
            norm = math.hypot(a[r, 0], a[r, 1])
            row[3] = a[r, 0] / norm
            row[4] = a[r, 1] / norm
        elif kind[r] != TARGET_NONE:
            abx = b[r, 0] - a[r, 0]
            aby = b[r, 1] - a[r, 1]
            s = 0.0
            if kind[r] != TARGET_POINT:
                length2 = abx * abx + aby * aby
                if length2 > 0.0:
                    s = min(max(((px - a[r, 0]) * abx + (py - a[r, 1]) * aby) / length2, 0.0), 1.0)
            row[3] = a[r, 0] + s * abx - px
            row[4] = a[r, 1] + s * aby - py
            row[5] = math.hypot(row[3], row[4])
        for m in range(k):
            j = nb_index[i, m]
            if j < 0:
                break
            base = OWN + PER_NEIGHBOUR * m
            dx = x[j, 0] - px
            if period > 0.0:
                dx -= period * math.floor(dx / period + 0.5)
            row[base] = dx
            row[base + 1] = x[j, 1] - py
            row[base + 2] = v[j, 0] - v[i, 0]
            row[base + 3] = v[j, 1] - v[i, 1]
            row[base + 4] = 1.0
        best = math.inf
        for w in range(walls.shape[0]):
            qx, qy = nearest_on_segment(px, py, walls[w, 0, 0], walls[w, 0, 1], walls[w, 1, 0], walls[w, 1, 1])
            wx = qx - px
            wy = qy - py
            d = math.sqrt(wx * wx + wy * wy)
            surface = d - thickness[w]  # an obstacle's surface, not its centre
            if surface < best:
                best = surface
                scale = surface / d if d > 0.0 else 0.0
                row[size - 3] = wx * scale
                row[size - 2] = wy * scale
        row[size - 1] = density_count[i] / area
        for c in range(size):
            out[r, c] = min(max(row[c], low[c]), high[c])
