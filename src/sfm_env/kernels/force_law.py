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
neighbour straight ahead, lambda for one straight behind. Opt-in **speed-dependent range** (the
required space grows with the speed: Seyfried et al. 2005's headway ``d = a + b v``, the semi-axis
``a = a_min + tau_a v`` of Chraibi, Seyfried & Schadschneider's generalized centrifugal force model
2010): i sees j as if ``T_r max(0, v_i . e_ij)`` closer, ``e_ij = -n_ij`` the direction from i to j ::

    social on i  A exp((R_ij - r_ij + T_r max(0, v_i . e_ij))/B)                 [N]

(:func:`range_shift`; ``T_r = model.range_time`` [s]): a pedestrian walking at u straight at another
keeps about ``T_r u`` more distance, one at rest, beside or walking away feels the plain force.
lambda = 1 and T_r = 0 (the defaults) are the paper's isotropic force and run the unweighted code
(:func:`interaction_force`), bit for bit; either one breaks Newton's third law for the social term
only (i and j weigh and shift it by their own velocities: :func:`anisotropic_interaction_force`),
and makes it velocity-dependent. The

body force is the paper's linear spring for ``k_n2 = 0`` (its default), and the
overlap-dependent stiffness ``k_n + k_n2 g`` of the Beijing-subway measurements otherwise. A wall
is a body at rest (``dv = -v_i``) with ``R_ij = R_i``: its friction always brakes the sliding.

Each term declares itself in :data:`TERMS` (:class:`ForceTerm`: its parameters, whether it
depends on the velocity, whether it acts only in contact, how it enters the stability estimate,
when it is off), and the rest of the package reads the declarations instead of knowing terms by
name: the split integrators advance the velocity-dependent ones (:data:`DISSIPATIVE_TERMS`:
desire and friction) by exact flows (and refuse a scene with one they have no flow for,
:data:`sfm_env.kernels.friction_split.FLOWS`), everything else (``friction=False`` below) by
velocity Verlet; the stability estimate counts the "stiffness" terms through
:func:`normal_magnitude` and the "damping" ones through :data:`.stiffness.DAMPING_TERMS`; a
validated physics step covers a term's parameters only where its evidence bounds them, else only
the term's defaults (:meth:`sfm_env.stability.ValidatedStep.covers`); the comfort read-out sums
the contact-only position-dependent terms (:func:`contact_normal_magnitude`). Adding a term: its
part here (composed into :func:`interaction_force`, :func:`normal_magnitude` /
:func:`contact_normal_magnitude` / :func:`has_contact_terms` as it declares) and its declaration,
and its parameters as :class:`~sfm_env.SFMParams` fields - ``force_law.py`` and ``params.py``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from .geometry import nearest_on_segment
from .ieee_math import exp, fma


@dataclass(frozen=True)
class ForceTerm:
    """A term of the force law as it declares itself (HOOMD-style): what the rest of the package
    reads instead of knowing the term by name.

    ``name``; ``parameters``: the :class:`~sfm_env.SFMParams` fields it reads (they reach the
    kernels through the :class:`~.state.Model` record by themselves); ``velocity_dependent``: a
    dissipative term - the split integrators must advance it by an exact or implicit flow
    (:data:`sfm_env.kernels.friction_split.FLOWS`), velocity Verlet treats it explicitly;
    ``contact_only``: it acts only where bodies overlap (its parameters all zero, the kernels skip
    the contact branch: :func:`has_contact_terms`); ``stability``: how it enters the stability
    estimate (:mod:`.stiffness`) - ``"relaxation"`` (the rate 1/tau), ``"stiffness"`` (its
    ``-d f/d r`` is part of :func:`normal_magnitude`, counted by a finite difference, and of the
    wall's maximal push), ``"damping"`` (a rate ``gamma/m``: :data:`.stiffness.DAMPING_TERMS`);
    ``off``: the parameter values at which the term is absent (a validated step that does not
    bound its parameters covers only those, :meth:`sfm_env.stability.ValidatedStep.covers`);
    ``random``: a force of random draws on a schedule of fixed steps (``"none"`` in the stability
    estimate; the split integrators, ``dt="auto"``, ``dt="local"`` and batches refuse it).
    """

    name: str
    parameters: tuple
    velocity_dependent: bool
    contact_only: bool
    stability: str
    off: tuple = ()
    random: bool = False

    def is_on(self, params) -> bool:
        """Whether the term acts with ``params`` (an SFMParams or a Model): some parameter differs
        from its ``off`` value (a term without ``off`` values always acts)."""
        if not self.off:
            return True
        return any(getattr(params, name) != value for name, value in zip(self.parameters, self.off)
                   if value is not None)


#: the model's terms, in the order of docs/model.md's equation of motion
TERMS = (
    ForceTerm("desire", ("desired_speed", "tau"), velocity_dependent=True, contact_only=False, stability="relaxation"),
    ForceTerm("social", ("A", "B"), velocity_dependent=False, contact_only=False, stability="stiffness",
              off=(0.0, None)),
    ForceTerm("body", ("k_n", "k_n2"), velocity_dependent=False, contact_only=True, stability="stiffness",
              off=(0.0, 0.0)),
    ForceTerm("friction", ("k_t",), velocity_dependent=True, contact_only=True, stability="damping", off=(0.0,)),
    # the opt-in anisotropy of the social force (its weight <= 1: the isotropic social force's
    # stiffness bounds it); velocity-dependent through the direction of motion, with no exact flow
    ForceTerm("anisotropy", ("anisotropy",), velocity_dependent=True, contact_only=False, stability="stiffness",
              off=(1.0,)),
    # the opt-in speed-dependent range of the social force (its amplification exp(T_r |v|/B) and its
    # rate d f/d v = f T_r/B enter the stability estimate: :func:`range_amplification`)
    ForceTerm("speed_range", ("range_time",), velocity_dependent=True, contact_only=False, stability="stiffness",
              off=(0.0,)),
    # the opt-in wall social force of its own strength and range (A_w = wall_A_factor A,
    # B_w = wall_B_factor B); counted in the walls' stiffness (:func:`wall_normal_magnitude`)
    ForceTerm("wall_social", ("wall_A_factor", "wall_B_factor"), velocity_dependent=False, contact_only=False,
              stability="stiffness", off=(1.0, 1.0)),
    # the opt-in fluctuation force m xi_i (sfm_env.fluctuation): random draws, constant over each
    # interval; it has no rate of its own (it depends on neither position nor velocity)
    ForceTerm("fluctuation", ("fluctuation", "fluctuation_interval"), velocity_dependent=False, contact_only=False,
              stability="none", off=(0.0, None), random=True),
)
#: the terms of random draws (:attr:`ForceTerm.random`)
RANDOM_TERMS = tuple(t.name for t in TERMS if t.random)
#: the terms that depend on the velocity (the split integrators treat them by exact flows)
DISSIPATIVE_TERMS = tuple(t.name for t in TERMS if t.velocity_dependent)
#: the terms that depend on the positions only
CONSERVATIVE_TERMS = tuple(t.name for t in TERMS if not t.velocity_dependent)


def term(name: str) -> ForceTerm:
    """The declaration of the term ``name``."""
    for t in TERMS:
        if t.name == name:
            return t
    raise KeyError(f"no force term {name!r}; terms: {[t.name for t in TERMS]}")


def term_parameters() -> tuple:
    """Every SFMParams field a declared term reads."""
    return tuple(p for t in TERMS for p in t.parameters)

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
def wall_social_magnitude(overlap, model):
    """A wall's social force along its normal [N]: ``A_w exp(overlap/B_w)`` with ``overlap = R_i - d_iW``
    [m], ``A_w = wall_A_factor A`` [N] and ``B_w = wall_B_factor B`` [m] (both factors 1: exactly
    :func:`social_magnitude`, bit for bit - a product with 1.0 is exact)."""
    return (model.A * model.wall_A_factor) * exp(overlap * (1.0 / (model.B * model.wall_B_factor)))


@njit(cache=True, inline="always")
def anisotropic_weight(cos_phi, anisotropy):
    """Weight of the social force [-]: ``lambda + (1 - lambda)(1 + cos phi)/2`` with ``cos phi``
    [-] the cosine of the angle between i's direction of motion and the direction from i to j,
    ``anisotropy`` = lambda in [0, 1] (1: isotropic). In [lambda, 1] for |cos phi| <= 1."""
    return anisotropy + (1.0 - anisotropy) * 0.5 * (1.0 + cos_phi)


@njit(cache=True, inline="always")
def motion(vx, vy):
    """``(ex, ey, s)`` for a velocity (vx, vy) [m/s]: ``s = max(|v|, V_MIN)`` [m/s] and ``e = v / s``
    [-], the unit direction of motion, shrinking to zero (no front) below :data:`V_MIN`; ``v = s e``."""
    speed = math.sqrt(vx * vx + vy * vy)
    s = speed if speed > V_MIN else V_MIN
    inverse = 1.0 / s
    return vx * inverse, vy * inverse, s


@njit(cache=True, inline="always")
def motion_direction(vx, vy):
    """``e = v / max(|v|, V_MIN)`` [-] for a velocity (vx, vy) [m/s] (:func:`motion`)."""
    ex, ey, _ = motion(vx, vy)
    return ex, ey


@njit(cache=True, inline="always")
def range_shift(cos_phi, speed, model):
    """How much closer i sees j under the speed-dependent range [m]: ``T_r max(0, v_i . e_ij)`` =
    ``T_r s max(0, cos phi)`` with ``cos phi = e_i . e_ij`` [-] and ``s`` [m/s] as :func:`motion`
    gives them (``v_i = s e_i``), ``T_r = model.range_time`` [s] (0: no shift, exactly)."""
    return model.range_time * speed * max(cos_phi, 0.0)


@njit(cache=True, inline="always")
def range_amplification(speed, model):
    """The most the speed-dependent range multiplies a social force by for a pedestrian at ``speed``
    [m/s]: ``exp(T_r speed/B)`` [-] (1 for T_r = 0); the force's rate ``d f/d v`` is ``f T_r/B``
    [kg/s] - both counted by the stability estimate (:func:`.stiffness.contact_rates`)."""
    return exp(model.range_time * speed * (1.0 / model.B))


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
def wall_normal_magnitude(overlap, model):
    """The whole position-dependent force of a wall along its normal [N] at ``overlap`` = R_i - d [m]:
    the wall's social force (:func:`wall_social_magnitude`), plus the body force in contact."""
    fn = wall_social_magnitude(overlap, model)
    if overlap > 0.0:
        fn += body_magnitude(overlap, model)
    return fn


@njit(cache=True, inline="always")
def contact_normal_magnitude(overlap, model):
    """The contact-only part of the force along n [N] at ``overlap`` > 0 [m]: the terms declared
    ``contact_only`` and position-dependent (today the body force) - what a pedestrian feels as
    compression (:mod:`sfm_env.analysis.comfort`)."""
    return body_magnitude(overlap, model)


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
    overlap = contact_distance - dist
    return compose_interaction(rx * inverse, ry * inverse, overlap, social_magnitude(overlap, model), dvx, dvy,
                               model, has_contact, friction)


@njit(cache=True, inline="always")
def wall_interaction_force(rx, ry, dist, contact_distance, dvx, dvy, model, has_contact, friction):
    """Force (fx, fy) [N] on body i from a wall: :func:`interaction_force` with the wall's own social
    force (:func:`wall_social_magnitude`); ``contact_distance`` = R_i (plus the wall's thickness),
    ``(dvx, dvy) = -v_i`` (a wall is at rest)."""
    inverse = 1.0 / dist
    overlap = contact_distance - dist
    return compose_interaction(rx * inverse, ry * inverse, overlap, wall_social_magnitude(overlap, model), dvx, dvy,
                               model, has_contact, friction)


@njit(cache=True, inline="always")
def compose_interaction(nx, ny, overlap, social, dvx, dvy, model, has_contact, friction):
    """``(fx, fy)`` [N] along the unit normal ``(nx, ny)`` and its tangent ``t = (-ny, nx)``: the
    social force ``social`` [N], plus in contact (``overlap`` > 0 [m], ``has_contact``) the body force
    and, when ``friction``, ``k_t overlap (dv . t) t`` with ``(dvx, dvy)`` [m/s] the other body's
    velocity relative to i's."""
    fn = social
    if has_contact and overlap > 0.0:
        fn += body_magnitude(overlap, model)
        if friction:  # the products written as fused multiply-adds (kernels.ieee_math.fma)
            ft = friction_coefficient(overlap, model) * fma(dvy, nx, -(dvx * ny))
            return fma(fn, nx, -(ft * ny)), fma(fn, ny, ft * nx)
    return fn * nx, fn * ny


@njit(cache=True, inline="always")
def anisotropic_interaction_force(r, dist, contact_distance, dv, model, switches, e_i, e_j):
    """``(fx, fy, hx, hy)``: the force [N] on body i from body j, and minus the force on j from i, for
    the direction-dependent social force (``model.anisotropy`` < 1 or ``model.range_time`` > 0).
    Arguments as :func:`interaction_force` with ``r = (rx, ry)``, ``dv = (dvx, dvy)``, ``switches =
    (has_contact, friction, ranged)`` (``ranged``: apply the speed-dependent range; a constant of
    each inlined copy), plus the motions ``e_i = (eix, eiy, s_i)``, ``e_j = (ejx, ejy, s_j)``
    (:func:`motion`: the direction [-] and ``max(|v|, V_MIN)`` [m/s]). The social term is
    ``w_i A exp((overlap + shift_i)/B) n_ij`` on i, ``-w_j A exp((overlap + shift_j)/B) n_ij`` on j,
    with ``w_i = anisotropic_weight(cos_i)``, ``shift_i = range_shift(cos_i, s_i)``, ``cos_i = -e_i . n_ij``
    and ``cos_j = e_j . n_ij`` (j sees i in direction +n_ij); body force and friction are the pair's,
    equal and opposite. Without ``ranged`` the social part is computed once for both (the speeds unread)."""
    rx, ry = r
    dvx, dvy = dv
    has_contact, friction, ranged = switches
    eix, eiy, s_i = e_i
    ejx, ejy, s_j = e_j
    inverse = 1.0 / dist
    nx = rx * inverse
    ny = ry * inverse
    overlap = contact_distance - dist
    cos_i = -(eix * nx + eiy * ny)
    cos_j = ejx * nx + ejy * ny
    if ranged:
        social_i = social_magnitude(overlap + range_shift(cos_i, s_i, model), model)
        social_j = social_magnitude(overlap + range_shift(cos_j, s_j, model), model)
    else:
        social_i = social_magnitude(overlap, model)
        social_j = social_i
    fn_i = anisotropic_weight(cos_i, model.anisotropy) * social_i
    fn_j = anisotropic_weight(cos_j, model.anisotropy) * social_j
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
