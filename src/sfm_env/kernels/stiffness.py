"""Per-pedestrian stiffness and damping rates of the current state: what the stability estimate
(:mod:`sfm_env.stability`, ``dt="auto"``) and the step classes of local time stepping
(:mod:`.local_steps`) are computed from.

Per pedestrian i (Gershgorin bound of the linearised dynamics, masses m_i)::

    omega_i^2  = sum_j K_ij (1/m_i + 1/m_j) + sum_W K_iW/m_i                   [1/s^2]
    lambda_i   = 1/tau + sum_j gamma_ij (1/m_i + 1/m_j) + sum_W gamma_iW/m_i   [1/s]

with the normal stiffness ``K = -d f_n/d r`` [N/m] (read off the force law's position-dependent
part :func:`~.force_law.normal_magnitude` by a finite difference, so the force law lives in one
place) and the friction rate ``gamma = k_t g(R_ij - r_ij)`` [kg/s]
(:func:`~.force_law.friction_coefficient`), every overlap taken a look-ahead deeper than it is.
With the speed-dependent range (``T_r = model.range_time`` > 0) a pair's social force is at most
``a = exp(T_r s/B)`` times the plain one, ``s`` the larger of the two speeds
(:func:`~.force_law.range_amplification`): its stiffness is counted ``a`` times, and its rate
``d f/d v = a f_social T_r/B`` [kg/s] joins gamma.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .force_law import (friction_coefficient, normal_magnitude, range_amplification, social_magnitude,
                        wall_normal_magnitude)
from .geometry import wall_offset, wrap

_FD = 1e-7  # finite-difference step of the normal stiffness [m]
#: the declared ``stability="damping"`` terms these rates count (as ``gamma`` above); the
#: ``"stiffness"`` terms are counted through :func:`~.force_law.normal_magnitude` whatever they
#: are, the ``"relaxation"`` term is the 1/tau of lambda
DAMPING_TERMS = ("friction",)
RELAXATION_TERMS = ("desire",)


@njit(cache=True, inline="always")
def normal_stiffness(d, contact_distance, model):
    """-d f_n / d r [N/m] at centre distance d [m]: the local stiffness of the force law's
    position-dependent part (:func:`~.force_law.normal_magnitude`), by a finite difference, so
    that any term added there is counted here."""
    f_near = normal_magnitude(contact_distance - (d - _FD), model)
    f_far = normal_magnitude(contact_distance - d, model)
    return (f_near - f_far) / _FD


@njit(cache=True, inline="always")
def wall_normal_stiffness(d, contact_distance, model):
    """:func:`normal_stiffness` of a wall [N/m] at distance d [m]: the finite difference of
    :func:`~.force_law.wall_normal_magnitude` (the wall's own social force, plus the body force)."""
    f_near = wall_normal_magnitude(contact_distance - (d - _FD), model)
    f_far = wall_normal_magnitude(contact_distance - d, model)
    return (f_near - f_far) / _FD


@njit(cache=True)
def contact_rates(bodies, lists, boundary, model, lookahead, horizon=0.0):
    """Per-pedestrian ``(omega^2 [1/s^2], lambda [1/s])`` of the current state (see the module).

    Each pair's overlap is taken ``max(lookahead, horizon |v_i - v_j|)`` [m] deeper than it is
    (a wall's ``max(lookahead, horizon |v_i|)``): ``horizon`` [s] = 0 gives the one look-ahead of
    ``dt="auto"``; local time stepping passes twice its coarse step (the depth two bodies approaching
    at their present speeds reach before the next classification, with a factor 2 for the change of
    speed in between)."""
    x = bodies.x
    v = bodies.v
    radius = bodies.radius
    mass = bodies.mass
    active = bodies.active
    ptr = lists.ptr
    index = lists.index
    shift = lists.shift
    wall_ptr = lists.wall_ptr
    wall_index = lists.wall_index
    walls = boundary.walls
    cutoff = model.cutoff
    n = x.shape[0]
    omega2 = np.zeros(n)
    rate = np.zeros(n)
    for i in range(n):
        if not active[i]:
            continue
        rate[i] += 1.0 / model.tau
        for k in range(ptr[i], ptr[i + 1]):
            j = index[k]
            rx = x[i, 0] - x[j, 0] + shift[k]
            ry = x[i, 1] - x[j, 1]
            d = math.sqrt(rx * rx + ry * ry)
            ahead = lookahead
            if horizon > 0.0:
                ahead = max(lookahead, horizon * math.sqrt((v[i, 0] - v[j, 0]) ** 2 + (v[i, 1] - v[j, 1]) ** 2))
            if d >= cutoff or d == 0.0:
                continue
            de = max(d - ahead, 1e-6)
            cd = radius[i] + radius[j]
            w = 1.0 / mass[i] + 1.0 / mass[j]
            stiffness = normal_stiffness(de, cd, model)
            gamma = friction_coefficient(max(cd - de, 0.0), model)
            if model.range_time > 0.0:  # the speed-dependent range: at most a times the force and its stiffness
                a = range_amplification(math.sqrt(max(v[i, 0] ** 2 + v[i, 1] ** 2, v[j, 0] ** 2 + v[j, 1] ** 2)), model)
                stiffness *= a
                gamma += a * social_magnitude(cd - de, model) * model.range_time * (1.0 / model.B)
            omega2[i] += stiffness * w
            omega2[j] += stiffness * w
            rate[i] += gamma * w
            rate[j] += gamma * w
        px = wrap(x[i, 0], boundary.period)
        ahead = lookahead
        if horizon > 0.0:
            ahead = max(lookahead, horizon * math.sqrt(v[i, 0] ** 2 + v[i, 1] ** 2))
        for k in range(wall_ptr[i], wall_ptr[i + 1]):
            wl = wall_index[k]
            thickness = boundary.props[wl, 3]
            _, _, d = wall_offset(px, x[i, 1], walls[wl, 0, 0], walls[wl, 0, 1], walls[wl, 1, 0], walls[wl, 1, 1],
                                  boundary.projection and thickness == 0.0, boundary.props[wl, 0])
            if d >= cutoff + thickness or d == 0.0:
                continue
            if d > 0.0:
                de = max(d - ahead, 1e-6)
            else:  # beyond a one-sided wall's line (signed distance): deeper, and stiffer
                de = d - ahead
            omega2[i] += wall_normal_stiffness(de, radius[i] + thickness, model) / mass[i]
            gamma = friction_coefficient(max(radius[i] + thickness - de, 0.0), model)
            rate[i] += gamma / mass[i]
    return omega2, rate


@njit(cache=True)
def pedestrian_limits(omega2, rate, active):
    """Per pedestrian the explicit (velocity Verlet) stability limit [s] of the damped oscillator
    ``x'' = -omega^2 x - lambda x'`` (stable for ``omega^2 dt^2 + 2 lambda dt < 4``):
    ``2 / (lambda/2 + sqrt(lambda^2/4 + omega^2))`` from ``omega2`` [1/s^2] and ``rate`` (lambda)
    [1/s]; inf if inactive or if nothing acts, NaN for a non-finite state."""
    n = omega2.shape[0]
    out = np.full(n, np.inf)
    for i in range(n):
        if active[i]:
            inverse = 0.5 * rate[i] + math.sqrt(0.25 * rate[i] * rate[i] + max(omega2[i], 0.0))
            if inverse > 0.0:
                out[i] = 2.0 / inverse
            elif not inverse >= 0.0:  # NaN: a non-finite state, the guards report it
                out[i] = np.nan
    return out
