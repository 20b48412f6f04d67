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
from ..kernels.geometry import minimum_image, nearest_on_segment, sort_into_cells, wrap
from ..kernels.ieee_math import norm_of

OWN = 6  # own velocity (2), preferred speed, target vector (2), target distance
#: named columns of the layout (use these, not numbers)
VELOCITY = slice(0, 2)  # own velocity [m/s]
PREFERRED_SPEED = 2  # own v_d [m/s]
TARGET_VECTOR = slice(3, 5)  # to the nearest point of the current target [m]
TARGET_DISTANCE = 5  # [m]
WALL_VECTOR = slice(-3, -1)  # to the nearest wall or obstacle surface [m]
LOCAL_DENSITY = -1  # [p/m^2]
PER_NEIGHBOUR = 5  # relative position (2), relative velocity (2), mask
TAIL = 3  # wall vector (2), local density
DENSITY_RADIUS = 1.0  # [m]
MAX_DENSITY = 50.0  # [p/m^2]
OPEN_PLANE_EXTENT = 100.0  # L [m] when a scene has no walls


def observation_size(n_neighbors: int) -> int:
    return OWN + PER_NEIGHBOUR * n_neighbors + TAIL


def neighbour_columns(k: int) -> dict[str, slice | int]:
    """The columns of the k-th nearest neighbour (0-based): ``offset`` (x_j - x_i, 2) [m],
    ``velocity`` (v_j - v_i, 2) [m/s], ``present`` (1 or 0)."""
    base = OWN + PER_NEIGHBOUR * k
    return {"offset": slice(base, base + 2), "velocity": slice(base + 2, base + 4), "present": base + 4}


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
    span = pts.max(axis=0) - pts.min(axis=0)
    return float(norm_of(span[0], span[1]))


#: cell size of the neighbour search, a hair over the density radius: the density circle lies in
#: the own cell and the first ring, and anything in ring r + 1 is at least r cells away
CELL_OVER_DENSITY_RADIUS = 1.0 + 1e-9


@njit(cache=True, inline="always")
def _closer(d, j, d_other, j_other):
    """Neighbour order: by distance, ties by index (so the result does not depend on visiting order)."""
    return d < d_other or (d == d_other and j < j_other)


@njit(cache=True)
def nearest_neighbours(x, active, k, radius, period, density_radius, index, distance, density_count):
    """K nearest active neighbours of every active pedestrian within ``radius`` [m], on the engine's
    cell grid (:func:`sfm_env.kernels.geometry.sort_into_cells`, cells of ``density_radius``).

    Fills ``index`` (N, k) with neighbour indices sorted by distance (compared squared), ties by index (-1 = none)
    and ``distance`` (N, k) [m]; ``density_count[i]`` = active pedestrians other than i within
    ``density_radius`` (<= radius) [m]. x is minimum-imaged when ``period`` > 0.

    The search visits rings of cells outward (Chebyshev ring r: cells r columns or rows away) and
    stops after ring r >= 1 once k neighbours are found no farther than r cells (nothing unvisited
    can be closer: cells are at least ``density_radius`` wide), so in a crowd it reads about 9
    cells instead of the whole sensing disc. Cost O(N) at bounded density.
    """
    n = x.shape[0]
    index[:] = -1
    distance[:] = np.inf
    density_count[:] = 0
    if n == 0:
        return
    wrapped = np.empty((n, 2))
    for i in range(n):
        wrapped[i, 0] = wrap(x[i, 0], period)
        wrapped[i, 1] = x[i, 1]
    reach = density_radius * CELL_OVER_DENSITY_RADIUS
    ncx, ncy, cell_of, cell_start, items = sort_into_cells(wrapped, active, reach, period)
    rings = int(math.ceil(radius / reach))
    periodic = period > 0.0
    # on a periodic axis each column is visited once, at its offset of smallest size
    lowest = -((ncx - 1) // 2) if periodic else -rings
    highest = ncx // 2 if periodic else rings
    r2 = radius * radius
    rd2 = density_radius * density_radius
    for i in range(n):
        if not active[i]:
            continue
        found = 0
        cx = cell_of[i] % ncx
        cy = cell_of[i] // ncx
        for r in range(rings + 1):
            if r > ncx and r > ncy:
                break
            for oy in range(-r, r + 1):
                gy = cy + oy
                if gy < 0 or gy >= ncy:
                    continue
                step = 1 if (oy == -r or oy == r) else max(2 * r, 1)
                for ox in range(-r, r + 1, step):
                    if ox < lowest or ox > highest:
                        continue
                    gx = cx + ox
                    if periodic:
                        gx %= ncx
                    elif gx < 0 or gx >= ncx:
                        continue
                    c = gy * ncx + gx
                    for slot_k in range(cell_start[c], cell_start[c + 1]):
                        j = items[slot_k]
                        if j == i:
                            continue
                        dx = minimum_image(x[j, 0] - x[i, 0], period)
                        dy = x[j, 1] - x[i, 1]
                        d2 = dx * dx + dy * dy
                        if d2 <= rd2:
                            density_count[i] += 1
                        # ranked by the squared distance (no root per candidate; the order of the
                        # distances, ties by index): distance[i] holds squares until the row is done
                        if d2 <= r2 and (found < k or _closer(d2, j, distance[i, k - 1], index[i, k - 1])):
                            slot = min(found, k - 1)
                            while slot > 0 and _closer(d2, j, distance[i, slot - 1], index[i, slot - 1]):
                                distance[i, slot] = distance[i, slot - 1]
                                index[i, slot] = index[i, slot - 1]
                                slot -= 1
                            distance[i, slot] = d2
                            index[i, slot] = j
                            found = min(found + 1, k)
            if r >= 1 and found == k and distance[i, k - 1] <= (r * reach) * (r * reach):
                break
        for m in range(found):
            distance[i, m] = math.sqrt(distance[i, m])


@njit(cache=True)
def fill_observations(idx, agents, targets, neighbours, surroundings, sensing, out):
    """Write the observation rows of the pedestrians ``idx`` into ``out`` (len(idx), size) float32,
    in the layout of this module's docstring, clipped into ``[low, high]`` (size,).

    ``agents``: ``(x, v, desired_speed)`` of everyone ((N, 2) [m], (N, 2) [m/s], (N,) [m/s]);
    ``targets``: ``(kind, a, b)``, the current targets of the pedestrians ``idx`` (same order);
    ``neighbours``: ``(nb_index, density_count)``, (N, >=k) and (N,) from :func:`nearest_neighbours`
    over everyone; ``surroundings``: ``(walls, thickness, period)``, the walls (W, 2, 2) [m], their
    thickness (W,) [m] and the x period [m] (0: none); ``sensing``: ``(k, sensing_radius, low,
    high)``, the neighbours observed (the radius is :func:`nearest_neighbours`'). One compiled pass,
    so that an env step costs little next to its physics.
    """
    x, v, desired_speed = agents
    kind, a, b = targets
    nb_index, density_count = neighbours
    walls, thickness, period = surroundings
    k, _, low, high = sensing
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
            norm = math.sqrt(a[r, 0] * a[r, 0] + a[r, 1] * a[r, 1])
            row[3] = a[r, 0] / norm
            row[4] = a[r, 1] / norm
        elif kind[r] != TARGET_NONE:
            qx, qy = a[r, 0], a[r, 1]
            if kind[r] != TARGET_POINT:
                qx, qy = nearest_on_segment(px, py, a[r, 0], a[r, 1], b[r, 0], b[r, 1])
            row[3] = qx - px
            row[4] = qy - py
            row[5] = math.sqrt(row[3] * row[3] + row[4] * row[4])
        for m in range(k):
            j = nb_index[i, m]
            if j < 0:
                break
            base = OWN + PER_NEIGHBOUR * m
            row[base] = minimum_image(x[j, 0] - px, period)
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
