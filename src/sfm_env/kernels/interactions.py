"""The interaction force between two bodies (pedestrian-pedestrian or pedestrian-wall): one
function, used by every kernel, so the physics exists exactly once.

Helbing, Farkas & Vicsek (2000), as used by Sticco, Frank & Dorso (2020), Eqs. (3)-(4)::

    f_ij = A exp((R_ij - r_ij)/B) n_ij                       social force        [N]
         + k_n g(R_ij - r_ij) n_ij                           body force          [N]
         + k_t g(R_ij - r_ij) (dv_ji . t_ij) t_ij              sliding friction    [N]

with ``n_ij = (x_i - x_j)/r_ij`` (from j to i), ``t_ij = (-n_y, n_x)``, ``dv_ji = v_j - v_i``
and ``g(x) = max(x, 0)``. A wall is a body at rest (``dv = -v_i``) with ``R_ij = R_i``: its
friction ``-k_t g(R_i - d) (v_i . t) t`` always brakes the sliding.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

#: LLVM fast-math flags for the kernels: everything but 'nnan'/'ninf', so that NaN/inf stay
#: detectable (an unstable step must be reported, not optimised away).
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


_EXP_STEPS = 16.0  # table points per unit of the argument
_EXP_LOW = -746.0  # exp underflows to 0 below ~-745.13 ...
_EXP_HIGH = 710.0  # ... and overflows to inf above ~709.78
_EXP_OFFSET = int(-_EXP_LOW * _EXP_STEPS)
with np.errstate(over="ignore"):
    _EXP_TABLE = np.exp(np.arange(-_EXP_OFFSET, int(_EXP_HIGH * _EXP_STEPS) + 2) / _EXP_STEPS)
_EXP_K_MAX = _EXP_TABLE.shape[0] - 2 - _EXP_OFFSET


@njit(cache=True, fastmath=FASTMATH, inline="always")
def table_exp(x):
    """exp(x) to ~2 ulp (max relative error 4.4e-16 measured), branch-free so that loops calling
    it vectorise (AVX2/AVX-512 gathers from the table); ~1.6x faster than libm even unvectorised.

    ``exp(x) = exp(k/16) exp(r)`` with ``k = floor(16 x)``, the first factor from a table covering
    exp's whole finite range and ``exp(r)``, ``0 <= r < 1/16``, from its Taylor polynomial of degree
    8 (truncation < 2e-16). Below -746 the result is 0 (as exp's), above 710 inf, NaN stays NaN
    (the clamps are written so that a NaN passes them and the table index stays in range).
    """
    y = x * _EXP_STEPS
    y = _EXP_HIGH * _EXP_STEPS if y > _EXP_HIGH * _EXP_STEPS else y
    y = _EXP_LOW * _EXP_STEPS if y < _EXP_LOW * _EXP_STEPS else y
    k = min(max(int(math.floor(y)), -_EXP_OFFSET), _EXP_K_MAX)
    r = (y - k) / _EXP_STEPS
    p = 1.0 + r * (1.0 + r * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (
        1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0 + r * (1.0 / 40320.0))))))))
    return _EXP_TABLE[k + _EXP_OFFSET] * p


@njit(cache=True, fastmath=FASTMATH, inline="always")
def interaction_force(rx, ry, dist, contact_distance, dvx, dvy, A, B, k_n, k_t, has_contact):
    """Force (fx, fy) [N] on body i from body j.

    Parameters: ``(rx, ry) = x_i - x_j`` [m] and ``dist = |r|`` > 0 [m]; ``contact_distance``
    = R_i + R_j [m] (R_i for a wall); ``(dvx, dvy) = v_j - v_i`` [m/s]; A [N], B [m],
    k_n [kg/s^2], k_t [kg/(m s)]; ``has_contact`` False skips the body/friction branch (k_n = k_t = 0).
    """
    nx = rx / dist
    ny = ry / dist
    overlap = contact_distance - dist
    fn = A * table_exp(overlap / B)
    if has_contact and overlap > 0.0:
        fn += k_n * overlap
        ft = k_t * overlap * (dvy * nx - dvx * ny)
        return fn * nx - ft * ny, fn * ny + ft * nx
    return fn * nx, fn * ny


@njit(cache=True, fastmath=FASTMATH, inline="always")
def wall_vector(px, py, ax, ay, bx, by, projection):
    """``(rx, ry, |r|, t)``: the vector [m] from the wall segment a-b to the point p, its length [m],
    and p's position along the wall, ``t = (p - a).(b - a)/|b - a|^2`` (in [0, 1] within its extent).

    ``projection=True`` (the paper's rule): the segment acts only on points whose projection
    falls on it, through the perpendicular distance; otherwise the length returned is ``inf``
    (segment ends and corners exert nothing). ``projection=False``: the nearest point of the
    closed segment, ends included (corners repel)."""
    abx = bx - ax
    aby = by - ay
    t = ((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby)
    s = t
    if s < 0.0 or s > 1.0:
        if projection:
            return 0.0, 0.0, math.inf, t
        s = 0.0 if s < 0.0 else 1.0
    rx = px - (ax + s * abx)
    ry = py - (ay + s * aby)
    return rx, ry, math.sqrt(rx * rx + ry * ry), t


@njit(cache=True, fastmath=FASTMATH)
def wall_offset(px, py, ax, ay, bx, by, projection, side):
    """``(rx, ry, d)``: :func:`wall_vector` with the distance signed by the side the pedestrian belongs to.

    ``side`` +1 / -1: a one-sided wall whose walkable side is the left / right of a->b; on the
    other side ``d = -|r|``, so that :func:`interaction_force` (``n = r/d``, overlap ``R - d``)
    pushes the centre back with an overlap deeper than ``R``: the wall cannot be crossed for good.
    ``side`` 0 (two-sided): ``d = |r|``. On the walkable side the result is bit for bit the two-sided one.
    """
    rx, ry, d, _ = wall_vector(px, py, ax, ay, bx, by, projection)
    if side != 0.0 and side * ((bx - ax) * ry - (by - ay) * rx) < 0.0:
        d = -d
    return rx, ry, d


@njit(cache=True, fastmath=FASTMATH, inline="always")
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
    cx = px - rest * dx
    cy = py - rest * dy
    if period > 0.0:
        cx -= period * math.floor(cx / period)
    t = ((cx - ax) * abx + (cy - ay) * aby) / (abx * abx + aby * aby)
    return t if 0.0 <= t <= 1.0 else -1.0


@njit(cache=True, fastmath=FASTMATH, inline="always")
def rounds_free_end(t, length, radius, a_free, b_free):
    """Whether a crossing at ``t`` along a wall of ``length`` [m] (:func:`crossing_point`) passes
    within ``radius`` [m] of a free end (``a_free``/``b_free`` 1.0): the body rounds a jamb's tip,
    which the projection rule allows (no force acts at segment ends, so a centre arriving at the
    tip diagonally slips past it) - a door passage, not an escape through the wall."""
    return (a_free > 0.0 and t * length <= radius) or (b_free > 0.0 and (1.0 - t) * length <= radius)


@njit(cache=True, fastmath=FASTMATH)
def desire_direction(px, py, kind, ax, ay, bx, by):
    """Unit vector e [-] toward a target of the given kind (see ``sfm_env.geometry``).

    kind 1: toward point a; kind 2: toward the nearest point of segment a-b; kind 3: the fixed
    direction a; kind 0 or a pedestrian standing on its target: (0, 0).
    """
    if kind == 3:
        return ax, ay
    if kind == 1:
        dx = ax - px
        dy = ay - py
    elif kind == 2:
        abx = bx - ax
        aby = by - ay
        s = ((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby)
        s = min(max(s, 0.0), 1.0)
        dx = ax + s * abx - px
        dy = ay + s * aby - py
    else:
        return 0.0, 0.0
    norm = math.sqrt(dx * dx + dy * dy)
    if norm > 0.0:
        return dx / norm, dy / norm
    return 0.0, 0.0


@njit(cache=True, fastmath=FASTMATH)
def side_of_line(px, py, ax, ay, bx, by):
    """Signed distance [m] of p from the line through a-b (positive on the left of a->b)."""
    abx = bx - ax
    aby = by - ay
    return (abx * (py - ay) - aby * (px - ax)) / math.sqrt(abx * abx + aby * aby)
