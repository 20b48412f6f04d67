"""Kicks and drifts of the time loop, as row-range functions (one call per block of pedestrians).

    kick:   v_i <- v_i + (h / m_i) F_i        [m/s]   (h [s]: dt/2 for Verlet, dt for Euler)
    drift:  x_i <- x_i + dt v_i               [m]

The serial stepper calls each once per step with the whole range ``0 <= i < N``; the parallel one
calls them per block of rows (:mod:`.parallel`), velocity Verlet's closing kick and the next
step's opening kick and drift fused into one pass (:func:`close_and_open_rows`). Every
pedestrian's update depends only on its own row; the speed guard reports the lowest offending index.
"""
from __future__ import annotations

from collections import namedtuple

from numba import njit

from .geometry import wrapped_drift
from .ieee_math import fma
from .indexing import row


#: what a drift records and checks: ``x_old`` (N, 2) gets the positions before it [m] when
#: ``keep_old``; a pedestrian farther than ``sqrt(half_skin2)`` [m] from ``x_ref`` (N, 2), its position
#: at the last neighbour-list build, "moved"; x wrapped into [0, ``period``) [m] when periodic
Drift = namedtuple("Drift", ("x_old", "keep_old", "x_ref", "half_skin2", "period"))


@njit(cache=True, inline="always")
def kicked(vx, vy, fx, fy, h_over_m):
    """One kick ``v + (h/m) F`` [m/s], a fused multiply-add (:func:`~.ieee_math.fma`). Scalars in and
    out: a helper taking the arrays would cost reference counting per pedestrian."""
    return fma(h_over_m, fx, vx), fma(h_over_m, fy, vy)


@njit(cache=True, inline="always")
def drifted(px, py, vx, vy, dt, on, ref_x, ref_y, half_skin2, period):
    """One drift ``x + dt v`` [m] (``on`` False: ``x`` unchanged, selected so that loops stay
    branch-free), x wrapped into [0, period) (:func:`~.geometry.wrapped_drift`; a wrapped pedestrian
    is then a period from its reference, so the lists are rebuilt with its new images), and
    whether the new position is farther than ``sqrt(half_skin2)`` [m] from the reference
    ``(ref_x, ref_y)`` of the last neighbour-list build. Scalars, as :func:`kicked`."""
    xn = wrapped_drift(fma(dt, vx, px), period) if on else px
    yn = fma(dt, vy, py) if on else py
    dx = xn - ref_x
    dy = yn - ref_y
    return xn, yn, on and dx * dx + dy * dy > half_skin2


@njit(cache=True, inline="always")
def too_fast(vx, vy, max_speed2):
    """|v|^2 above ``max_speed2`` [m^2/s^2], or not a number."""
    return not vx * vx + vy * vy <= max_speed2


@njit(cache=True)
def kick_drift_rows(start, stop, bodies, h, dt, check_speed, max_speed2, drift):
    """Kick by ``h`` [s] then drift by ``dt`` [s] the active pedestrians ``start <= i < stop`` of
    ``bodies``.

    With ``check_speed`` the kicked speeds are checked against ``sqrt(max_speed2)`` [m/s]; the
    :data:`Drift` ``drift`` says where the old positions go and when a pedestrian moved (x is
    wrapped when periodic: :func:`drifted`). Returns ``(first, moved)``: the lowest too-fast index
    (-1 if none) and whether anyone moved.

    Branch-free so that it vectorises: an inactive pedestrian's force is zero (the force kernels
    leave it so), hence its kick changes nothing, and its position is selected unchanged."""
    x, v, f, mass, active = bodies.x, bodies.v, bodies.f, bodies.mass, bodies.active
    x_old, keep_old, x_ref, half_skin2, period = drift
    n_fast = 0
    moved = False
    for i in range(start, stop):
        u = row(i)
        on = active[u]
        vx, vy = kicked(v[u, 0], v[u, 1], f[u, 0], f[u, 1], h / mass[u])
        v[u, 0] = vx
        v[u, 1] = vy
        n_fast += 1 if (on and too_fast(vx, vy, max_speed2)) else 0
        if keep_old:
            x_old[u, 0] = x[u, 0]
            x_old[u, 1] = x[u, 1]
        x[u, 0], x[u, 1], strayed = drifted(x[u, 0], x[u, 1], vx, vy, dt, on, x_ref[u, 0], x_ref[u, 1], half_skin2,
                                            period)
        moved |= strayed
    first = first_too_fast(start, stop, v, active, max_speed2) if check_speed and n_fast > 0 else -1
    return first, moved


@njit(cache=True)
def kick_rows(start, stop, v, f, mass, active, h, check_speed, max_speed2):
    """Kick by ``h`` [s] the active pedestrians ``start <= i < stop`` (branch-free, as
    :func:`kick_drift_rows`); returns the lowest index whose kicked speed exceeds
    ``sqrt(max_speed2)`` [m/s] (or is NaN) when ``check_speed``, else -1."""
    n_fast = 0
    for i in range(start, stop):
        u = row(i)
        vx, vy = kicked(v[u, 0], v[u, 1], f[u, 0], f[u, 1], h / mass[u])
        v[u, 0] = vx
        v[u, 1] = vy
        n_fast += 1 if (active[u] and too_fast(vx, vy, max_speed2)) else 0
    return first_too_fast(start, stop, v, active, max_speed2) if check_speed and n_fast > 0 else -1


@njit(cache=True)
def first_too_fast(start, stop, v, active, max_speed2):
    """The lowest active index in ``start <= i < stop`` whose speed exceeds ``sqrt(max_speed2)``
    [m/s] or is NaN; -1 if none."""
    for i in range(start, stop):
        u = row(i)
        if active[u] and too_fast(v[u, 0], v[u, 1], max_speed2):
            return i
    return -1


@njit(cache=True)
def close_and_open_rows(start, stop, bodies, h, dt, opening, max_speed2, drift):
    """Velocity Verlet across a step boundary for the pedestrians ``start <= i < stop``, in one pass:
    the closing kick ``v += (h/m) F`` [m/s] (``h`` [s]) and, with ``opening``, already the next
    step's opening kick ``v += (h/m) F`` and drift ``x += dt v`` [m] (recorded and checked as
    ``drift``, a :data:`Drift`). The same arithmetic as :func:`kick_rows` then :func:`kick_drift_rows`.

    Returns ``(first, moved)``: the lowest active index faster than ``sqrt(max_speed2)`` [m/s] (or
    NaN) after the closing kick (-1: none), and whether anyone moved (the drift's ``half_skin2``).
    Undo the opening with :func:`undo_opening_rows`."""
    x, v, f, mass, active = bodies.x, bodies.v, bodies.f, bodies.mass, bodies.active
    x_old, keep_old, x_ref, half_skin2, period = drift
    first = -1
    moved = False
    for i in range(start, stop):
        u = row(i)
        on = active[u]
        h_over_m = h / mass[u]
        vx, vy = kicked(v[u, 0], v[u, 1], f[u, 0], f[u, 1], h_over_m)
        first = i if (first < 0 and on and too_fast(vx, vy, max_speed2)) else first
        if opening:
            vx, vy = kicked(vx, vy, f[u, 0], f[u, 1], h_over_m)
            if keep_old:
                x_old[u, 0] = x[u, 0]
                x_old[u, 1] = x[u, 1]
            x[u, 0], x[u, 1], strayed = drifted(x[u, 0], x[u, 1], vx, vy, dt, on, x_ref[u, 0], x_ref[u, 1],
                                                half_skin2, period)
            moved |= strayed
        v[u, 0] = vx
        v[u, 1] = vy
    return first, moved


@njit(cache=True)
def undo_opening_rows(start, stop, x, v, f, mass, active, h, dt, period):
    """Take back :func:`close_and_open_rows`' opening kick and drift (``x -= dt v``, wrapped into
    [0, ``period``) again; ``v -= (h/m) F``): the step's end state to round-off (the state an
    unstable step is reported in)."""
    for i in range(start, stop):
        u = row(i)
        if active[u]:
            x[u, 0] = wrapped_drift(fma(-dt, v[u, 0], x[u, 0]), period)
            x[u, 1] = fma(-dt, v[u, 1], x[u, 1])
            v[u, 0], v[u, 1] = kicked(v[u, 0], v[u, 1], f[u, 0], f[u, 1], -h / mass[u])
