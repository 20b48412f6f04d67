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

with ``n_ij = (x_i - x_j)/r_ij`` (from j to i), ``t_ij = (-n_y, n_x)``, ``dv_ji = v_j - v_i``.
Opt-in **anisotropic social force** (Helbing & Molnar 1995; Helbing, Farkas, Molnar & Vicsek 2002):
the social term on i is multiplied by ::

    w(cos phi_ij) = lambda + (1 - lambda) (1 + cos phi_ij)/2                   [-]
    cos phi_ij    = e_i . (-n_ij),   e_i = v_i / max(|v_i|, V_MIN)              (direction of motion)

(:func:`anisotropic_weight`, :func:`motion_direction`; ``lambda = model.anisotropy``): 1 for a
neighbour straight ahead, lambda for one straight behind. lambda = 1 (the default) is the paper's
isotropic force and runs the unweighted code (:func:`interaction_force`), bit for bit; lambda < 1
breaks Newton's third law for the social term only (i and j weigh it by their own directions:
:func:`anisotropic_interaction_force`), and makes it velocity-dependent through e_i. The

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

#: below this speed [m/s] the direction of motion fades out (e_i = v_i / V_MIN): a pedestrian at
#: rest has no front, and its weight tends to (1 + lambda)/2 on every side, continuously
V_MIN = 0.1

# ---------------------------------------------------------------------------- the terms
@njit(cache=True, inline="always")
def social_magnitude(overlap, model):
    """Social force along n [N]: ``A exp(overlap/B)`` with ``overlap = R_ij - r_ij`` [m] (any sign),
    A [N], B [m] (``model``: the :class:`~.state.Model` record). ``overlap/B`` is taken as
    ``overlap (1/B)``: one division per pass (hoisted out of the pair loop) instead of one per pair."""
    return model.A * exp(overlap * (1.0 / model.B))


@njit(cache=True, inline="always")
def anisotropic_weight(cos_phi, anisotropy):
    """Weight of the social force [-]: ``lambda + (1 - lambda)(1 + cos phi)/2`` with ``cos phi``
    [-] the cosine of the angle between i's direction of motion and the direction from i to j,
    ``anisotropy`` = lambda in [0, 1] (1: isotropic). In [lambda, 1] for |cos phi| <= 1."""
    return anisotropy + (1.0 - anisotropy) * 0.5 * (1.0 + cos_phi)


@njit(cache=True, inline="always")
def motion_direction(vx, vy):
    """``e = v / max(|v|, V_MIN)`` [-] for a velocity (vx, vy) [m/s]: the unit direction of motion,
    shrinking to zero (no front) below :data:`V_MIN`."""
    speed = math.sqrt(vx * vx + vy * vy)
    inverse = 1.0 / (speed if speed > V_MIN else V_MIN)
    return vx * inverse, vy * inverse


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


@njit(cache=True, inline="always")
def anisotropic_interaction_force(rx, ry, dist, contact_distance, dvx, dvy, model, has_contact, friction,
                                  eix, eiy, ejx, ejy):
    """``(fx, fy, hx, hy)``: the force [N] on body i from body j, and minus the force on j from i, for
    the anisotropic social force (``model.anisotropy`` < 1). Arguments as :func:`interaction_force`,
    plus the directions of motion e_i = (eix, eiy), e_j = (ejx, ejy) [-] (:func:`motion_direction`).
    The social term is ``w_i A exp(overlap/B) n_ij`` on i, ``-w_j A exp(overlap/B) n_ij`` on j, with
    ``w_i = anisotropic_weight(-e_i . n_ij)`` and ``w_j = anisotropic_weight(e_j . n_ij)`` (j sees i
    in direction +n_ij); body force and friction are the pair's, equal and opposite."""
    inverse = 1.0 / dist
    nx = rx * inverse
    ny = ry * inverse
    overlap = contact_distance - dist
    social = social_magnitude(overlap, model)
    fn_i = anisotropic_weight(-(eix * nx + eiy * ny), model.anisotropy) * social
    fn_j = anisotropic_weight(ejx * nx + ejy * ny, model.anisotropy) * social
    if has_contact and overlap > 0.0:
        body = body_magnitude(overlap, model)
        fn_i += body
        fn_j += body
        if friction:
            ft = friction_coefficient(overlap, model) * fma(dvy, nx, -(dvx * ny))
            return (fma(fn_i, nx, -(ft * ny)), fma(fn_i, ny, ft * nx),
                    fma(fn_j, nx, -(ft * ny)), fma(fn_j, ny, ft * nx))
    return fn_i * nx, fn_i * ny, fn_j * nx, fn_j * ny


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
