"""The five integrators, each as the two halves of its step around the shared drift events
(:mod:`.time_loop` runs them: opening, then bookkeeping/removal/rebuild, then closing).

* ``VELOCITY_VERLET`` (0) - as LAMMPS ``fix nve`` (the paper's): half kick
  ``v += dt/2 F/m``, drift ``x += dt v``, forces ``F(x, v_half)`` (the velocity-dependent
  friction and desire terms see the half-kicked velocity), half kick ``v += dt/2 F/m``. On
  several cores the closing kick and the next step's opening kick and drift run inside the
  force pass (:func:`.parallel.forces_kick_drift_parallel`; two parallel regions per step).
* ``SEMI_IMPLICIT_EULER`` (1) - forces ``F(x, v)``, kick ``v += dt F/m``, drift ``x += dt v``.
  Written as the same loop as Verlet: opening kick dt (instead of dt/2), drift, forces (those
  of the next step's start), no closing kick; ``F(x, v)`` is evaluated afresh at the start of
  every call.
* ``SPLIT`` (2) - Strang splitting for stiff friction: the dissipative terms
  (:data:`.force_law.DISSIPATIVE_TERMS`: desire relaxation and sliding friction, both linear
  in the velocity) are advanced by their exact exponential flows (:mod:`.friction_split`,
  contacts swept one by one), the conservative forces (social + body, ``F_c``) by velocity
  Verlet::

      D(dt/2, forward sweep) . [kick dt/2 F_c, drift dt, F_c(x), kick dt/2 F_c] . D(dt/2, backward sweep)

  Second order in dt; unconditionally stable in the friction and desire terms, so its step is
  limited only by the springs (``dt < 2/omega``). ``f`` holds ``F_c`` during the loop (it is
  computed at the start of every call).
* ``SPLIT_IMPLICIT`` (3) - for accuracy at stiff friction: the desire exact as in ``SPLIT``, the
  friction *inside* the Verlet kicks by backward-Euler contact sweeps (``u <- u/(1 + gamma w dt/2)``
  per contact, forward sweep after the opening kick with the contacts of ``x``, backward sweep
  after the closing kick with those of the new positions)::

      E(dt/2) . [kick dt/2 F_c, I(dt/2, x), drift dt, F_c(x'), kick dt/2 F_c, I(dt/2, x')] . E(dt/2)

  Why: in ``SPLIT`` the exact friction flow kills the sliding velocity *before* the kick, so the
  drift carries an undamped ``dt/2 F_c/m`` of sliding: when ``gamma dt/m >> 1`` the drift speed
  of a contact held by friction is ``~dt a/2`` instead of the true ``a/lambda`` (a: the forcing,
  lambda = gamma w). Backward Euler after the kick keeps the steady sliding exact for one
  contact (``u (1 + lambda dt/2) = u + a dt/2`` -> ``u = a/lambda``) and every update is a
  contraction (unconditionally stable, momentum kept). First order in the friction
  (``1/(1 + z/2)^2`` vs ``exp(-z)``).

* ``VELOCITY_VERLET_LIMITED`` (4) - velocity Verlet with a displacement cap, as LAMMPS ``fix
  nve/limit xmax`` (the authors' corridor runs: xmax = 1 mm at dt = 1e-4 s): after each half kick
  a speed above ``v_max = xmax / dt`` is rescaled to ``v_max`` (direction kept), so no pedestrian
  moves more than xmax in a step. **A cap hides an unstable step** (the speed guard can no longer
  fire below v_max); it is offered only to reproduce the authors' method, never a default, and
  every rescaling is counted (``guards.limited[0]``, ``Simulator.limited_velocities``). Serial only.

Which terms an integrator treats apart comes from the force law's grouping (``dissipative`` in
the force pass), never from zeroed parameters.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from .force_pass import compute_forces, forces_and_closing_kick, kick_and_drift
from .forces import STABLE, UNSTABLE_SPEED, desire_forces
from .friction_split import collect_contacts, desire_relax, friction_solve, relax_velocities
from .geometry import BORROWING
from .indexing import row
from .motion import first_too_fast, kick_rows, kicked, too_fast
from .state import Bodies

VELOCITY_VERLET = 0
SEMI_IMPLICIT_EULER = 1
SPLIT = 2
SPLIT_IMPLICIT = 3
VELOCITY_VERLET_LIMITED = 4
IMPLICIT_SWEEPS = 20  # at most, Gauss-Seidel sweeps of SPLIT_IMPLICIT's friction solve
IMPLICIT_TOLERANCE = 1e-4  # [m/s] the solve stops when no sliding speed changed more in a sweep

#: the split integrators' arrays of one time-loop call: ``inv_mass`` (N,) 1/m [1/kg],
#: ``target_velocity`` (N, 2) v_d e(x) [m/s], ``relaxing`` (N,) bool (active, with a target),
#: ``at_rest`` (N, 2) zeros and ``unit_mass`` (N,) ones (scratch of :func:`desire_targets`), ``tau`` [s]
Relaxation = namedtuple("Relaxation", ("inv_mass", "target_velocity", "relaxing", "at_rest", "unit_mass", "tau"))


# ---------------------------------------------------------------------------- velocity Verlet
@njit(cache=True)
def verlet_open(bodies, dt, max_speed2, drift, partial, opened, moved_in_pass):
    """Opening half kick and drift (the :data:`~.motion.Drift` ``drift``), unless the last force
    pass already made them (``opened``)."""
    if opened:
        return -1, moved_in_pass
    return kick_and_drift(bodies, 0.5 * dt, dt, False, max_speed2, drift, partial)


@njit(cache=True, inline="always")
def verlet_close(state, lists, partial, dt, max_speed2, open_next, drift):
    """Forces of the new positions (wall crossings of the drift checked), closing half kick and, on
    several cores with ``open_next``, the next step's opening. Returns ``(code, pedestrian, wall,
    first too fast after the kick, opened, moved)``."""
    return forces_and_closing_kick(state, lists, partial, dt, max_speed2, open_next, drift)


# ---------------------------------------------------------------------------- capped velocity Verlet
@njit(**BORROWING)
def limit_speeds(v, active, v_max):
    """LAMMPS ``fix nve/limit``: every active speed above ``v_max`` [m/s] rescaled to ``v_max``
    (direction kept); returns how many were rescaled. NaN speeds are left for the guards."""
    limit2 = v_max * v_max
    count = 0
    for i in range(v.shape[0]):
        u = row(i)
        s2 = v[u, 0] * v[u, 0] + v[u, 1] * v[u, 1]
        if active[u] and s2 > limit2:
            scale = v_max / np.sqrt(s2)
            v[u, 0] *= scale
            v[u, 1] *= scale
            count += 1
    return count


@njit(cache=True)
def limited_open(bodies, dt, max_speed2, drift, guards):
    """Opening half kick, the cap (``guards.max_step / dt``), drift; returns ``(-1, moved)``."""
    n = bodies.x.shape[0]
    kick_rows(0, n, bodies.v, bodies.f, bodies.mass, bodies.active, 0.5 * dt, False, max_speed2)
    guards.limited[0] += limit_speeds(bodies.v, bodies.active, guards.max_step / dt)
    return kick_and_drift(bodies, 0.0, dt, False, max_speed2, drift, None)


@njit(cache=True)
def limited_close(state, lists, dt, max_speed2):
    """Forces of the new positions (wall crossings checked), closing half kick, the cap, the speed
    guard (only NaN or a cap above ``max_speed`` can trip it). Returns ``(code, pedestrian, wall,
    first too fast)``."""
    code, culprit, wall = compute_forces(state, lists, None, True, dt)
    bodies = state.bodies
    guards = state.guards
    n = bodies.x.shape[0]
    kick_rows(0, n, bodies.v, bodies.f, bodies.mass, bodies.active, 0.5 * dt, False, max_speed2)
    guards.limited[0] += limit_speeds(bodies.v, bodies.active, guards.max_step / dt)
    first = first_too_fast(0, n, bodies.v, bodies.active, max_speed2) if code == STABLE else -1
    return code, culprit, wall, first


# ---------------------------------------------------------------------------- semi-implicit Euler
@njit(cache=True)
def euler_open(bodies, dt, max_speed2, drift, partial):
    """Kick by dt with the forces of the step start (speeds checked), then drift."""
    return kick_and_drift(bodies, dt, dt, True, max_speed2, drift, partial)


@njit(cache=True)
def euler_close(state, lists, partial, dt):
    """The forces of the next step's start (wall crossings of the drift checked); no closing kick."""
    return compute_forces(state, lists, partial, True, dt)


# ---------------------------------------------------------------------------- split integrators
@njit(cache=True)
def desire_targets(bodies, desire, routes, relax):
    """``relax.target_velocity = v_d e(x)`` [m/s] (the desire force at v = 0 for unit mass and tau)
    and ``relax.relaxing`` = active and having a target (a target None exerts no desire force),
    with the :data:`Relaxation` ``relax``'s scratch ``at_rest`` and ``unit_mass``."""
    target_velocity = relax.target_velocity
    relaxing = relax.relaxing
    still = Bodies(bodies.x, relax.at_rest, target_velocity, bodies.radius, relax.unit_mass, bodies.active)
    desire_forces(still, target_velocity, desire, routes, 1.0)
    for i in range(bodies.x.shape[0]):
        relaxing[i] = bodies.active[i] and routes.kind[routes.ptr[i] + routes.stage[i]] != 0


@njit(cache=True)
def split_open(implicit, bodies, dt, max_speed2, drift, partial, relax, contacts):
    """The first half of the dissipative flows (exact desire; exact friction sweep, or for
    ``implicit`` the kick and then the backward-Euler friction solve), then the (rest of the)
    opening kick and the drift. ``relax``: the :data:`Relaxation` of the call."""
    v = bodies.v
    inv_mass = relax.inv_mass
    if implicit:
        desire_relax(0.5 * dt, v, relax.target_velocity, relax.relaxing, relax.tau)
        for i in range(v.shape[0]):
            if bodies.active[i]:
                v[i, 0], v[i, 1] = kicked(v[i, 0], v[i, 1], bodies.f[i, 0], bodies.f[i, 1], 0.5 * dt / bodies.mass[i])
        friction_solve(True, IMPLICIT_SWEEPS, IMPLICIT_TOLERANCE, v, inv_mass, contacts)
        return kick_and_drift(bodies, 0.0, dt, False, max_speed2, drift, partial)
    relax_velocities(0.5 * dt, True, v, inv_mass, relax.relaxing, relax.target_velocity, relax.tau, contacts)
    return kick_and_drift(bodies, 0.5 * dt, dt, False, max_speed2, drift, partial)


@njit(cache=True)
def split_close(implicit, state, lists, partial, dt, max_speed2, relax, first_too_fast):
    """F_c of the new positions (wall crossings of the drift checked), the closing half kick, the
    second half of the dissipative flows with the contacts of the new positions, the speed check.
    Returns ``(code, pedestrian, wall, contacts)`` (the contacts serve the next opening)."""
    bodies = state.bodies
    code, culprit, wall = compute_forces(state, lists, partial, False, dt)
    if first_too_fast >= 0:
        code = UNSTABLE_SPEED
        culprit = first_too_fast
        wall = -1
    kick_rows(0, bodies.x.shape[0], bodies.v, bodies.f, bodies.mass, bodies.active, 0.5 * dt, False, max_speed2)
    desire_targets(bodies, state.desire, state.routes, relax)
    inv_mass = relax.inv_mass
    contacts = collect_contacts(0.5 * dt, bodies, inv_mass, lists, state.boundary, state.model, implicit)
    v = bodies.v
    if implicit:
        friction_solve(False, IMPLICIT_SWEEPS, IMPLICIT_TOLERANCE, v, inv_mass, contacts)
        desire_relax(0.5 * dt, v, relax.target_velocity, relax.relaxing, relax.tau)
    else:
        relax_velocities(0.5 * dt, False, v, inv_mass, relax.relaxing, relax.target_velocity, relax.tau, contacts)
    for i in range(v.shape[0]):
        if bodies.active[i] and code == STABLE and too_fast(v[i, 0], v[i, 1], max_speed2):
            code = UNSTABLE_SPEED
            culprit = i
    return code, culprit, wall, contacts


def integrator_code(name: str) -> int:
    """The kernel code of an integrator name (see :data:`sfm_env.simulator.INTEGRATORS`)."""
    return {"velocity_verlet": VELOCITY_VERLET, "semi_implicit_euler": SEMI_IMPLICIT_EULER, "split": SPLIT,
            "split_implicit": SPLIT_IMPLICIT, "velocity_verlet_limited": VELOCITY_VERLET_LIMITED}[name]


__all__ = ["VELOCITY_VERLET", "SEMI_IMPLICIT_EULER", "SPLIT", "SPLIT_IMPLICIT", "VELOCITY_VERLET_LIMITED", "np"]
