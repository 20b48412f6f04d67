"""The force law, as parts: each term of the model is one small compiled function, and the pair
and wall interactions are composed from them - so every kernel (the force passes, the exact
friction flows of the split integrators, the stability estimate, the comfort read-out) uses the
same physics, written once.

Helbing, Farkas & Vicsek (2000), as used by Sticco, Frank & Dorso (2020), Eqs. (1)-(4)
(docs/model.md, "Equation of motion")::

    desire       m (v_d e_i - v_i)/tau                                          [N]
    social       A exp((R_ij - r_ij)/B) n_ij                                    [N]
    body         (k_n + k_n2 g) g n_ij,            g = g(R_ij - r_ij) = max(., 0) [N]
    friction     k_t g (dv_ji . t_ij) t_ij                                      [N]

with ``n_ij = (x_i - x_j)/r_ij`` (from j to i), ``t_ij = (-n_y, n_x)``, ``dv_ji = v_j - v_i``. The
body force is the paper's linear spring for ``k_n2 = 0`` (its default), and the
overlap-dependent stiffness ``k_n + k_n2 g`` of the Beijing-subway measurements otherwise. A wall
is a body at rest (``dv = -v_i``) with ``R_ij = R_i``: its friction always brakes the sliding.

Which terms depend on the velocity is part of the law: :data:`DISSIPATIVE_TERMS` (desire and
friction) - the split integrators advance exactly those by their exact flows and everything
else (the conservative social and body forces, ``friction=False`` below) by velocity Verlet.
A new velocity-dependent term must join that list and the flows of
:mod:`sfm_env.kernels.friction_split`.
"""
from __future__ import annotations

import math

from numba import njit

from .geometry import nearest_on_segment
from .ieee_math import exp, fma

#: the terms that depend on the velocity (the split integrators treat them by exact flows)
DISSIPATIVE_TERMS = ("desire", "friction")
#: the terms that depend on the positions only
CONSERVATIVE_TERMS = ("social", "body")

# ---------------------------------------------------------------------------- the terms
@njit(cache=True, inline="always")
def social_magnitude(overlap, model):
    """Social force along n [N]: ``A exp(overlap/B)`` with ``overlap = R_ij - r_ij`` [m] (any sign),
    A [N], B [m] (``model``: the :class:`~.state.Model` record). ``overlap/B`` is taken as
    ``overlap (1/B)``: one division per pass (hoisted out of the pair loop) instead of one per pair."""
    return model.A * exp(overlap * (1.0 / model.B))


@njit(cache=True, inline="always")
def body_magnitude(overlap, model):
    """Body (normal contact) force along n [N] for ``overlap`` > 0 [m]: ``(k_n + k_n2 overlap) overlap``
    with k_n [kg/s^2] and k_n2 [kg/(m s^2)] (k_n2 = 0: the paper's linear spring)."""
    return fma(model.k_n2, overlap, model.k_n) * overlap


@njit(cache=True, inline="always")
def friction_coefficient(overlap, model):
    """Sliding-friction coefficient ``gamma = k_t overlap`` [kg/s] for ``overlap`` > 0 [m]: the
    friction force is ``gamma (dv_ji . t) t``."""
    return model.k_t * overlap


@njit(cache=True, inline="always")
def normal_magnitude(overlap, model):
    """The whole position-dependent force along n [N] at ``overlap`` [m]: social, plus body in contact."""
    fn = social_magnitude(overlap, model)
    if overlap > 0.0:
        fn += body_magnitude(overlap, model)
    return fn


@njit(cache=True, inline="always")
def has_contact_terms(model, friction):
    """Whether any term acts only in contact (body force, or friction when ``friction``): when not,
    kernels skip the contact branch (a scene computes only what it contains)."""
    return model.k_n > 0.0 or model.k_n2 > 0.0 or (friction and model.k_t > 0.0)


@njit(cache=True, inline="always")
def interaction_force(rx, ry, dist, contact_distance, dvx, dvy, model, has_contact, friction):
    """Force (fx, fy) [N] on body i from body j: social + body (+ friction when ``friction``).

    ``(rx, ry) = x_i - x_j`` [m] and ``dist = |r|`` (!= 0; negative for a centre beyond a
    one-sided wall, see :func:`~.geometry.wall_offset`) [m]; ``contact_distance`` = R_i + R_j [m]
    (R_i for a wall); ``(dvx, dvy) = v_j - v_i`` [m/s]; ``model`` the :class:`~.state.Model`;
    ``has_contact`` (:func:`has_contact_terms`) False skips the contact branch.
    """
    inverse = 1.0 / dist  # one division for both components
    nx = rx * inverse
    ny = ry * inverse
    overlap = contact_distance - dist
    fn = social_magnitude(overlap, model)
    if has_contact and overlap > 0.0:
        fn += body_magnitude(overlap, model)
        if friction:  # the products written as fused multiply-adds (kernels.ieee_math.fma)
            ft = friction_coefficient(overlap, model) * fma(dvy, nx, -(dvx * ny))
            return fma(fn, nx, -(ft * ny)), fma(fn, ny, ft * nx)
    return fn * nx, fn * ny


@njit(cache=True)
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
        qx, qy = nearest_on_segment(px, py, ax, ay, bx, by)
        dx = qx - px
        dy = qy - py
    else:
        return 0.0, 0.0
    norm = math.sqrt(dx * dx + dy * dy)
    if norm > 0.0:
        return dx / norm, dy / norm
    return 0.0, 0.0


@njit(cache=True, inline="always")
def desire_force(mass, tau, speed, ex, ey, vx, vy):
    """The desire force ``m (v_d e - v)/tau`` (fx, fy) [N]: mass [kg], tau [s], speed v_d [m/s]
    (``m (1/tau)``: the division is hoisted out of the pedestrian loop; ``v_d e - v`` fused)."""
    k = mass * (1.0 / tau)
    return k * fma(speed, ex, -vx), k * fma(speed, ey, -vy)
