"""The compiled time loop: integrators, neighbour-list upkeep, routes, exits and the
instability guard, for ``n_steps`` steps or until an event needs Python.

Integrators (``integrator`` code):

* ``VELOCITY_VERLET`` (0) - as LAMMPS ``fix nve`` (the paper's): half kick
  ``v += dt/2 F/m``, drift ``x += dt v``, forces ``F(x, v_half)`` (the velocity-dependent
  friction and desire terms see the half-kicked velocity), half kick ``v += dt/2 F/m``.
* ``SEMI_IMPLICIT_EULER`` (1) - forces ``F(x, v)``, kick ``v += dt F/m``, drift ``x += dt v``.
  Written as the same loop as Verlet: opening kick dt (instead of dt/2), drift, forces (those
  of the next step's start), no closing kick; ``F(x, v)`` is evaluated afresh at the start of
  every call.
* ``SPLIT`` (2) - Strang splitting for stiff friction: the two forces linear in the velocity
  (desire relaxation and sliding friction) are advanced by their exact exponential flows
  (:mod:`.friction_split`, contacts swept one by one), the position-only forces
  (social + body spring, ``F_c``) by velocity Verlet::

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

Events returned to Python: ``EVENT_NONE`` (all steps done), ``EVENT_EXIT`` (someone crossed an
exit in the last step and ``stop_on_exit``), ``EVENT_UNSTABLE`` (NaN/inf, a speed above
``max_speed`` or an impossible overlap; the step is finished and the state left as it is).
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .forces import STABLE, UNSTABLE_SPEED, desire_forces, total_forces
from .friction_split import collect_contacts, desire_relax, friction_solve, relax_velocities
from .interactions import FASTMATH, side_of_line
from .motion import kick_drift_rows, kick_rows, kicked, too_fast
from .neighbors import build_neighbor_list, wrap_periodic
from .parallel import build_neighbor_list_parallel, forces_kick_drift_parallel, kick_drift_parallel

VELOCITY_VERLET = 0
SEMI_IMPLICIT_EULER = 1
SPLIT = 2
SPLIT_IMPLICIT = 3
IMPLICIT_SWEEPS = 20  # at most, Gauss-Seidel sweeps of SPLIT_IMPLICIT's friction solve
IMPLICIT_TOLERANCE = 1e-4  # [m/s] the solve stops when no sliding speed changed more in a sweep

EVENT_NONE = 0
EVENT_EXIT = 1
EVENT_UNSTABLE = 2


@njit(cache=True)
def rebuild(x, active, walls, period, cutoff, skin, x_ref, blocks=0):
    """Wrap periodic coordinates, rebuild the neighbour lists, reset the reference positions.
    ``blocks`` > 0: build on several cores in that many blocks (the identical list)."""
    wrap_periodic(x, active, period)
    if blocks > 0:
        lists = build_neighbor_list_parallel(x, active, cutoff + skin, period, walls, cutoff + skin, blocks)
    else:
        lists = build_neighbor_list(x, active, cutoff + skin, period, walls, cutoff + skin)
    x_ref[:, :] = x
    return lists


@njit(cache=True, fastmath=FASTMATH)
def route_and_exit_bookkeeping(x, x_old, active, t_new, route_ptr, route_kind, route_a, route_b, stage,
                               stage_side, exits, evacuated, exit_time, exit_id, exit_side):
    """After a drift from ``x_old`` to ``x``: advance route stages (a pedestrian that crossed the
    line through its current segment target heads for the next one) and record exit crossings
    (time ``t_new`` [s]). Returns the number of pedestrians that exited in this step.

    One call per step, looping inside: calling a function with array arguments once per
    pedestrian costs reference counting that dominated the step (~150 ns/pedestrian)."""
    exited = 0
    for i in range(x.shape[0]):
        if not active[i]:
            continue
        px = x[i, 0]
        py = x[i, 1]
        last = route_ptr[i + 1] - route_ptr[i] - 1
        if stage[i] < last:
            t = route_ptr[i] + stage[i]
            s = side_of_line(px, py, route_a[t, 0], route_a[t, 1], route_b[t, 0], route_b[t, 1])
            if s * stage_side[i] < 0.0:
                stage[i] += 1
                t += 1
                if route_kind[t] == 2:
                    s2 = side_of_line(px, py, route_a[t, 0], route_a[t, 1], route_b[t, 0], route_b[t, 1])
                    stage_side[i] = 1.0 if s2 >= 0.0 else -1.0
        if evacuated[i]:
            continue
        for e in range(exits.shape[0]):
            ax = exits[e, 0, 0]
            ay = exits[e, 0, 1]
            bx = exits[e, 1, 0]
            by = exits[e, 1, 1]
            s_new = side_of_line(px, py, ax, ay, bx, by)
            s_old = side_of_line(x_old[i, 0], x_old[i, 1], ax, ay, bx, by)
            if (s_old < 0.0 <= s_new) or (s_new < 0.0 <= s_old):
                abx = bx - ax
                aby = by - ay
                u = ((px - ax) * abx + (py - ay) * aby) / (abx * abx + aby * aby)
                if 0.0 <= u <= 1.0:
                    evacuated[i] = True
                    exit_time[i] = t_new
                    exit_id[i] = e
                    exit_side[i] = 1.0 if s_new >= 0.0 else -1.0
                    exited += 1
                    break
    return exited


@njit(cache=True, fastmath=FASTMATH)
def desire_targets(x, active, desired_speed, heading_mode, heading_cos, heading_sin,
                   route_ptr, route_kind, route_a, route_b, stage, target_velocity, relaxing, at_rest, unit_mass):
    """``target_velocity = v_d e(x)`` [m/s] (the desire force at v = 0 for unit mass and tau) and
    ``relaxing`` = active and having a target (a target None exerts no desire force).
    ``at_rest`` (N, 2) zeros and ``unit_mass`` (N,) ones are the caller's scratch (allocated once)."""
    desire_forces(x, at_rest, target_velocity, unit_mass, active, desired_speed, 1.0, heading_mode,
                  heading_cos, heading_sin, route_ptr, route_kind, route_a, route_b, stage)
    for i in range(x.shape[0]):
        relaxing[i] = active[i] and route_kind[route_ptr[i] + stage[i]] != 0


@njit(cache=True, fastmath=FASTMATH)
def advance(n_steps, dt, t, integrator, stop_on_exit,
            x, v, f, radius, mass, active,
            desired_speed, heading_mode, heading_cos, heading_sin,
            route_ptr, route_kind, route_a, route_b, stage, stage_side,
            walls, wall_props, projection, period,
            exits, removal_distance, evacuated, exit_time, exit_id, exit_side,
            model, max_speed, min_distance_fraction, skin, x_ref, lists, partial=None):
    """Integrate up to ``n_steps`` steps of ``dt`` [s] from time ``t`` [s].

    ``model = (tau, A, B, k_n, k_t, cutoff)``; ``lists`` is the neighbour-list tuple from
    :func:`rebuild`. ``partial``: None for the serial force kernel, or the ``(blocks, N, 2)``
    scratch of the parallel one (:mod:`.parallel`), which then also rebuilds the neighbour lists
    and kicks/drifts in ``blocks`` blocks on several cores (velocity Verlet: the closing kick and
    the next step's opening inside the force pass). For velocity Verlet, ``f`` must hold the
    forces of the current state.
    ``wall_props`` (W, 3): each wall's side and free ends (:attr:`sfm_env.Scene.wall_properties`).
    Every force evaluation after a drift also checks that drift for wall crossings
    (:func:`~sfm_env.kernels.forces.add_wall_forces`). Returns ``(steps_done, t, event, pedestrian,
    instability_code, wall, lists, rebuilds)`` (``wall``: the wall of a wall instability, else -1).
    """
    n = x.shape[0]
    cutoff = model[5]
    half_skin2 = 0.25 * skin * skin
    max_speed2 = max_speed * max_speed
    has_exits = exits.shape[0] > 0
    # route stages or exits to watch? (a corridor has neither: no bookkeeping at all)
    bookkeeping = has_exits or route_kind.shape[0] > route_ptr.shape[0] - 1
    remove = removal_distance >= 0.0
    rebuilds = 0
    need_rebuild = False
    implicit = integrator == SPLIT_IMPLICIT
    split = integrator == SPLIT or implicit  # exact desire, friction outside F_c
    euler = integrator == SEMI_IMPLICIT_EULER
    blocks = 0 if partial is None else partial.shape[0]
    # parallel Verlet: closing kick and the next opening kick + drift inside the force pass
    fused = blocks > 0 and integrator == VELOCITY_VERLET
    if split:  # F_c: social + body force only (no desire: tau = inf, no friction: k_t = 0)
        conservative = (math.inf, model[1], model[2], model[3], 0.0, cutoff)
        tau = model[0]
        k_t = model[4]
        inv_mass = 1.0 / mass
        target_velocity = np.zeros((n, 2))
        relaxing = np.zeros(n, dtype=np.bool_)
        at_rest = np.zeros((n, 2))
        unit_mass = np.ones(n)
        desire_targets(x, active, desired_speed, heading_mode, heading_cos, heading_sin,
                       route_ptr, route_kind, route_a, route_b, stage, target_velocity, relaxing, at_rest, unit_mass)
    else:
        conservative = model
    if integrator != VELOCITY_VERLET:  # split: F_c; Euler: F(x, v) (again every call: the desire may have changed)
        code, culprit, wall = total_forces(x, v, f, radius, mass, active, desired_speed, heading_mode, heading_cos,
                                           heading_sin, route_ptr, route_kind, route_a, route_b, stage, walls,
                                           wall_props, projection, period, conservative, min_distance_fraction, lists,
                                           partial)
        if code != STABLE:
            return 0, t, EVENT_UNSTABLE, culprit, code, wall, lists, rebuilds
    if split:
        contacts = collect_contacts(0.5 * dt, x, radius, inv_mass, active, lists, walls, wall_props, projection,
                                    period, model[2], k_t, implicit)
    # SPLIT_IMPLICIT kicks before its friction sweep, outside the opening loop
    opening_kick = dt if euler else (0.0 if implicit else 0.5 * dt)
    x_old = np.empty((n, 2) if bookkeeping else (0, 2))
    opened = False  # x, v already hold this step's opening kick and drift (done by the last force pass)
    moved_in_pass = False
    for step in range(n_steps):
        t_new = t + dt
        exited = 0
        first_too_fast = -1  # first pedestrian too fast after Euler's kick
        if implicit:
            desire_relax(0.5 * dt, v, target_velocity, relaxing, tau)
            for i in range(n):
                if active[i]:
                    v[i, 0], v[i, 1] = kicked(v[i, 0], v[i, 1], f[i, 0], f[i, 1], 0.5 * dt / mass[i])
            friction_solve(True, IMPLICIT_SWEEPS, IMPLICIT_TOLERANCE, v, inv_mass, contacts)
        elif split:
            relax_velocities(0.5 * dt, True, v, inv_mass, relaxing, target_velocity, tau, contacts)
        # opening kick (Verlet, split: dt/2 with the forces of the step start; Euler: dt), drift, bookkeeping
        if opened:
            moved = moved_in_pass
            opened = False
        elif blocks > 0:
            first_too_fast, moved = kick_drift_parallel(blocks, x, v, f, mass, active, opening_kick, dt, euler,
                                                        max_speed2, x_old, bookkeeping, x_ref, half_skin2)
        else:
            first_too_fast, moved = kick_drift_rows(0, n, x, v, f, mass, active, opening_kick, dt, euler, max_speed2,
                                                    x_old, bookkeeping, x_ref, half_skin2)
        need_rebuild = need_rebuild or moved
        if bookkeeping:
            exited = route_and_exit_bookkeeping(x, x_old, active, t_new, route_ptr, route_kind, route_a, route_b,
                                                stage, stage_side, exits, evacuated, exit_time, exit_id, exit_side)
        if has_exits and remove:
            for i in range(n):
                if active[i] and evacuated[i]:
                    e = exit_id[i]
                    s = side_of_line(x[i, 0], x[i, 1], exits[e, 0, 0], exits[e, 0, 1], exits[e, 1, 0], exits[e, 1, 1])
                    if s * exit_side[i] > removal_distance:
                        active[i] = False
                        f[i, 0] = 0.0
                        f[i, 1] = 0.0
                        need_rebuild = True
        if need_rebuild:
            lists = rebuild(x, active, walls, period, cutoff, skin, x_ref, blocks)
            rebuilds += 1
            need_rebuild = False
        # forces of the new positions (Euler: of the next step's start), then Euler's speed verdict
        kick_too_fast = -1
        if partial is not None and fused:
            open_next = step < n_steps - 1 and not (exited > 0 and stop_on_exit)
            next_drift = dt if open_next else 0.0
            code, culprit, wall, kick_too_fast, opened, moved_in_pass = forces_kick_drift_parallel(
                x, v, f, radius, mass, active, desired_speed, heading_mode, heading_cos, heading_sin, route_ptr,
                route_kind, route_a, route_b, stage, walls, wall_props, projection, period, conservative,
                min_distance_fraction, lists, partial, dt, 0.5 * dt, max_speed2, next_drift, x_old,
                bookkeeping, x_ref, half_skin2)
        else:
            code, culprit, wall = total_forces(x, v, f, radius, mass, active, desired_speed, heading_mode,
                                               heading_cos, heading_sin, route_ptr, route_kind, route_a, route_b,
                                               stage, walls, wall_props, projection, period, conservative,
                                               min_distance_fraction, lists, partial, dt)
        if first_too_fast >= 0:
            code = UNSTABLE_SPEED
            culprit = first_too_fast
            wall = -1
        if not euler:  # closing half kick (split: speeds checked after its damping flows)
            check = not split and code == STABLE
            if fused:
                first_too_fast = kick_too_fast if check else -1
            else:
                first_too_fast = kick_rows(0, n, v, f, mass, active, 0.5 * dt, check, max_speed2)
            if first_too_fast >= 0:
                code = UNSTABLE_SPEED
                culprit = first_too_fast
                wall = -1
        if split:
            desire_targets(x, active, desired_speed, heading_mode, heading_cos, heading_sin,
                           route_ptr, route_kind, route_a, route_b, stage, target_velocity, relaxing, at_rest,
                           unit_mass)
            contacts = collect_contacts(0.5 * dt, x, radius, inv_mass, active, lists, walls, wall_props, projection,
                                        period, model[2], k_t, implicit)
            if implicit:
                friction_solve(False, IMPLICIT_SWEEPS, IMPLICIT_TOLERANCE, v, inv_mass, contacts)
                desire_relax(0.5 * dt, v, target_velocity, relaxing, tau)
            else:
                relax_velocities(0.5 * dt, False, v, inv_mass, relaxing, target_velocity, tau, contacts)
            for i in range(n):
                if active[i] and code == STABLE and too_fast(v[i, 0], v[i, 1], max_speed2):
                    code = UNSTABLE_SPEED
                    culprit = i
        t = t_new
        if code != STABLE or (exited > 0 and stop_on_exit) or step == n_steps - 1:
            if need_rebuild:  # leave lists valid for the next call
                lists = rebuild(x, active, walls, period, cutoff, skin, x_ref, blocks)
                rebuilds += 1
            if code != STABLE:
                return step + 1, t, EVENT_UNSTABLE, culprit, code, wall, lists, rebuilds
            if exited > 0 and stop_on_exit:
                return step + 1, t, EVENT_EXIT, -1, code, -1, lists, rebuilds
    return n_steps, t, EVENT_NONE, -1, STABLE, -1, lists, rebuilds
