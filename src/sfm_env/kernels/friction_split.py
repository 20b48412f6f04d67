"""Exact (exponential) velocity updates for the two linear damping terms of the model, used by
the ``"split"`` integrator (see :mod:`sfm_env.kernels.integrators`).

Both velocity-dependent forces are linear in the velocity, so each has an exact flow at fixed
positions:

* desire, per pedestrian: ``m dv/dt = m (w - v)/tau`` with ``w = v_d e(x)`` [m/s]::

      v(h) = w + (v - w) exp(-h/tau)

* sliding friction, per contact (Shardlow's splitting, as for DPD's dissipative force): the
  relative tangential velocity ``u = (v_j - v_i) . t`` [m/s] obeys
  ``du/dt = -gamma (1/m_i + 1/m_j) u`` with ``gamma = k_t g(R_ij - r_ij)`` [kg/s], so::

      u(h) = u exp(-gamma (1/m_i + 1/m_j) h)
      J = -(u(h) - u)/(1/m_i + 1/m_j)          impulse along t [N s]
      v_i += J t/m_i,   v_j -= J t/m_j        (momentum kept to round-off)

  A wall is a body at rest (``1/m_j = 0``). ``gamma`` is the friction part of the force law,
  :func:`~.force_law.friction_coefficient`, so the friction law exists only there.

The contacts (and their decay factors) are collected once per position (:func:`collect_contacts`)
and swept one after the other; :func:`relax_velocities` sweeps them forward or backward so that ``relax(h/2, forward) ... relax(h/2, backward)`` is a symmetric (second-order)
composition. Every update is a contraction of a relative velocity: unconditionally stable.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .force_law import friction_coefficient
from .geometry import ON_LINE, wall_offset, wrap
from .ieee_math import exp, expm1


#: the exact or implicit flow of each velocity-dependent term (:data:`.force_law.DISSIPATIVE_TERMS`)
#: that the split integrators advance: term name -> the kernels that do it. A declared
#: velocity-dependent term missing here makes the split integrators refuse a scene where it acts
#: (:func:`sfm_env.simulator.check_split_flows`).
FLOWS = {"desire": ("desire_relax",), "friction": ("friction_sweep", "friction_solve")}


@njit(cache=True)
def collect_contacts(h, bodies, inv_mass, lists, boundary, model, implicit=False):
    """Every touching pair and wall contact of the current positions, in sweep order, with its
    tangent and its exact-flow factor over ``h`` [s]: ``expm1(-gamma w h)/w`` for a pair
    (``w = 1/m_i + 1/m_j``; the impulse is ``-u`` times it), ``expm1(-gamma h/m_i)`` for a wall
    (partner -1); ``implicit``: ``gamma h`` [kg] instead (for :func:`friction_solve`). ``gamma``
    is the friction part of the force law, :func:`~.force_law.friction_coefficient`.
    Returns ``(count, first, second, tangent_x, tangent_y, factor)``."""
    x = bodies.x
    radius = bodies.radius
    active = bodies.active
    ptr = lists.ptr
    index = lists.index
    shift = lists.shift
    wall_ptr = lists.wall_ptr
    wall_index = lists.wall_index
    walls = boundary.walls
    n = x.shape[0]
    size = index.shape[0] + wall_index.shape[0]
    first = np.empty(size, np.int64)
    second = np.empty(size, np.int64)
    tan_x = np.empty(size)
    tan_y = np.empty(size)
    factor = np.empty(size)
    c = 0
    for i in range(n):
        if not active[i]:
            continue
        for k in range(ptr[i], ptr[i + 1]):
            j = index[k]
            rx = x[i, 0] - x[j, 0] + shift[k]
            ry = x[i, 1] - x[j, 1]
            d = math.sqrt(rx * rx + ry * ry)
            contact_distance = radius[i] + radius[j]
            if d >= contact_distance or d == 0.0:
                continue
            gamma = friction_coefficient(contact_distance - d, model)
            w = inv_mass[i] + inv_mass[j]
            first[c] = i
            second[c] = j
            tan_x[c] = -ry / d
            tan_y[c] = rx / d
            factor[c] = expm1(-gamma * w * h) / w
            if implicit:
                factor[c] = gamma * h
            c += 1
        px = wrap(x[i, 0], boundary.period)
        for k in range(wall_ptr[i], wall_ptr[i + 1]):
            wl = wall_index[k]
            thickness = boundary.props[wl, 3]
            rx, ry, d = wall_offset(px, x[i, 1], walls[wl, 0, 0], walls[wl, 0, 1], walls[wl, 1, 0],
                                    walls[wl, 1, 1], boundary.projection and thickness == 0.0, boundary.props[wl, 0])
            contact_distance = radius[i] + thickness
            if d >= contact_distance or abs(d) < ON_LINE:
                continue
            gamma = friction_coefficient(contact_distance - d, model)
            first[c] = i
            second[c] = -1
            tan_x[c] = -ry / d
            tan_y[c] = rx / d
            factor[c] = expm1(-gamma * inv_mass[i] * h)
            if implicit:
                factor[c] = gamma * h
            c += 1
    return c, first, second, tan_x, tan_y, factor


@njit(cache=True)
def no_contacts():
    """An empty contact collection (the type :func:`collect_contacts` returns), for integrators
    without exact flows."""
    return 0, np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0), np.empty(0), np.empty(0)


@njit(cache=True)
def friction_sweep(forward, v, inv_mass, contacts):
    """Exact friction flow of every collected contact (see :func:`collect_contacts`), one after
    the other: in collection order when ``forward``, in the exact reverse otherwise."""
    count, first, second, tan_x, tan_y, factor = contacts
    for q in range(count):
        c = q if forward else count - 1 - q
        i = first[c]
        j = second[c]
        tx = tan_x[c]
        ty = tan_y[c]
        if j < 0:  # wall at rest: the sliding speed u = v_i . t decays
            du = (v[i, 0] * tx + v[i, 1] * ty) * factor[c]
            v[i, 0] += du * tx
            v[i, 1] += du * ty
        else:
            impulse = -((v[j, 0] - v[i, 0]) * tx + (v[j, 1] - v[i, 1]) * ty) * factor[c]
            v[i, 0] += impulse * tx * inv_mass[i]
            v[i, 1] += impulse * ty * inv_mass[i]
            v[j, 0] -= impulse * tx * inv_mass[j]
            v[j, 1] -= impulse * ty * inv_mass[j]


@njit(cache=True)
def friction_solve(forward, max_sweeps, tolerance, v, inv_mass, contacts):
    """Backward-Euler friction over ``h`` of every contact collected with ``implicit``, solved
    together: the friction impulses ``J_c = gamma_c h u_c(v')`` [N s] of the new velocities ``v'``
    by symmetric Gauss-Seidel sweeps (alternating direction, first ``forward``) until no sliding
    speed changed by more than ``tolerance`` [m/s] in a sweep, at most ``max_sweeps``::

        dJ_c = (gamma_c h u_c - J_c) / (1 + gamma_c h w_c),   v_i += dJ_c t/m_i,  v_j -= dJ_c t/m_j

    with ``u_c = (v_j - v_i) . t`` (``v_j = 0`` for a wall) and ``w_c = 1/m_i + 1/m_j``. One
    sweep from ``J = 0`` is the per-contact update ``u <- u/(1 + gamma h w)``. Applied after the
    kick of a forcing ``a``, the solution keeps the steady sliding ``u = a/lambda`` exact.
    Returns the number of sweeps done."""
    count, first, second, tan_x, tan_y, rate_h = contacts
    impulse = np.zeros(count)
    sweep = 0
    change = math.inf
    while sweep < max_sweeps and change > tolerance:
        ahead = forward == (sweep % 2 == 0)
        sweep += 1
        change = 0.0
        for q in range(count):
            c = q if ahead else count - 1 - q
            i, j, tx, ty = first[c], second[c], tan_x[c], tan_y[c]
            if j < 0:  # wall at rest
                u = -(v[i, 0] * tx + v[i, 1] * ty)
                w = inv_mass[i]
            else:
                u = (v[j, 0] - v[i, 0]) * tx + (v[j, 1] - v[i, 1]) * ty
                w = inv_mass[i] + inv_mass[j]
            dj = (rate_h[c] * u - impulse[c]) / (1.0 + rate_h[c] * w)
            impulse[c] += dj
            change = max(change, abs(dj) * w)
            v[i, 0] += dj * tx * inv_mass[i]
            v[i, 1] += dj * ty * inv_mass[i]
            if j >= 0:
                v[j, 0] -= dj * tx * inv_mass[j]
                v[j, 1] -= dj * ty * inv_mass[j]
    return sweep


@njit(cache=True)
def desire_relax(h, v, target_velocity, relaxing, tau):
    """Exact desire flow over ``h`` [s]: ``v <- w + (v - w) exp(-h/tau)`` for ``relaxing`` pedestrians."""
    decay = exp(-h / tau)
    for i in range(v.shape[0]):
        if relaxing[i]:
            v[i, 0] = target_velocity[i, 0] + (v[i, 0] - target_velocity[i, 0]) * decay
            v[i, 1] = target_velocity[i, 1] + (v[i, 1] - target_velocity[i, 1]) * decay


@njit(cache=True)
def relax_velocities(h, forward, v, inv_mass, relaxing, target_velocity, tau, contacts):
    """Both damping flows over ``h`` [s] (the contacts collected for the same ``h``): desire then
    friction (``forward``), or the reverse."""
    if forward:
        desire_relax(h, v, target_velocity, relaxing, tau)
    friction_sweep(forward, v, inv_mass, contacts)
    if not forward:
        desire_relax(h, v, target_velocity, relaxing, tau)
