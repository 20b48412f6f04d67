"""Kicks and drifts of the time loop, as row-range functions (one call per block of pedestrians).

    kick:   v_i <- v_i + (h / m_i) F_i        [m/s]   (h [s]: dt/2 for Verlet, dt for Euler)
    drift:  x_i <- x_i + dt v_i               [m]

The stepper calls each once per step with the whole range ``0 <= i < N``, also with the parallel
force kernel (a parallel kick/drift was measured to gain nothing, docs/performance.md). Every
pedestrian's update depends only on its own row; the speed guard reports the lowest offending index.
"""
from __future__ import annotations

from numba import njit

from .interactions import FASTMATH


@njit(cache=True, fastmath=FASTMATH, inline="always")
def kicked(vx, vy, fx, fy, h_over_m):
    """One kick ``v + (h/m) F`` [m/s]. Scalars in and out: a helper taking the arrays would cost
    reference counting per pedestrian."""
    return vx + h_over_m * fx, vy + h_over_m * fy


@njit(cache=True, fastmath=FASTMATH, inline="always")
def too_fast(vx, vy, max_speed2):
    """|v|^2 above ``max_speed2`` [m^2/s^2], or not a number."""
    return not vx * vx + vy * vy <= max_speed2


@njit(cache=True, fastmath=FASTMATH)
def kick_drift_rows(start, stop, x, v, f, mass, active, h, dt, check_speed, max_speed2, x_old, keep_old, x_ref,
                    half_skin2):
    """Kick by ``h`` [s] then drift by ``dt`` [s] the active pedestrians ``start <= i < stop``.

    With ``check_speed`` the kicked speeds are checked against ``sqrt(max_speed2)`` [m/s];
    with ``keep_old`` the positions before the drift go to ``x_old``. Returns ``(first, moved)``:
    the lowest too-fast index (-1 if none) and whether anyone is farther than ``sqrt(half_skin2)``
    [m] from its position ``x_ref`` at the last neighbour-list build.

    Branch-free so that it vectorises: an inactive pedestrian's force is zero (the force kernels
    leave it so), hence its kick changes nothing, and its position is selected unchanged."""
    n_fast = 0
    moved = False
    for i in range(start, stop):
        on = active[i]
        vx, vy = kicked(v[i, 0], v[i, 1], f[i, 0], f[i, 1], h / mass[i])
        v[i, 0] = vx
        v[i, 1] = vy
        n_fast += 1 if (on and too_fast(vx, vy, max_speed2)) else 0
        xo = x[i, 0]
        yo = x[i, 1]
        if keep_old:
            x_old[i, 0] = xo
            x_old[i, 1] = yo
        xn = xo + dt * vx if on else xo
        yn = yo + dt * vy if on else yo
        x[i, 0] = xn
        x[i, 1] = yn
        dx = xn - x_ref[i, 0]
        dy = yn - x_ref[i, 1]
        moved |= on and dx * dx + dy * dy > half_skin2
    first = first_too_fast(start, stop, v, active, max_speed2) if check_speed and n_fast > 0 else -1
    return first, moved


@njit(cache=True, fastmath=FASTMATH)
def kick_rows(start, stop, v, f, mass, active, h, check_speed, max_speed2):
    """Kick by ``h`` [s] the active pedestrians ``start <= i < stop`` (branch-free, as
    :func:`kick_drift_rows`); returns the lowest index whose kicked speed exceeds
    ``sqrt(max_speed2)`` [m/s] (or is NaN) when ``check_speed``, else -1."""
    n_fast = 0
    for i in range(start, stop):
        vx, vy = kicked(v[i, 0], v[i, 1], f[i, 0], f[i, 1], h / mass[i])
        v[i, 0] = vx
        v[i, 1] = vy
        n_fast += 1 if (active[i] and too_fast(vx, vy, max_speed2)) else 0
    return first_too_fast(start, stop, v, active, max_speed2) if check_speed and n_fast > 0 else -1


@njit(cache=True, fastmath=FASTMATH)
def first_too_fast(start, stop, v, active, max_speed2):
    """The lowest active index in ``start <= i < stop`` whose speed exceeds ``sqrt(max_speed2)``
    [m/s] or is NaN; -1 if none."""
    for i in range(start, stop):
        if active[i] and too_fast(v[i, 0], v[i, 1], max_speed2):
            return i
    return -1
