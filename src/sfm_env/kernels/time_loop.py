"""The compiled time loop, in one place for every integrator: the integrator's opening half, the
drift events (route stages, exits, removal, neighbour-list rebuilds; :mod:`.bookkeeping`), the
integrator's closing half (forces, wall-crossing check, closing kick or flows;
:mod:`.integrators`) and the instability guards, for ``n_steps`` steps or until an event needs
Python.

Events returned to Python: ``EVENT_NONE`` (all steps done), ``EVENT_EXIT`` (someone crossed an
exit in the last step and ``stop_on_exit``), ``EVENT_UNSTABLE`` (NaN/inf, a speed above
``max_speed``, an impossible overlap or a wall crossing; the step is finished and the state left
as it is).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .bookkeeping import rebuild, remove_evacuees, route_and_exit_bookkeeping
from .force_pass import compute_forces
from .forces import STABLE, UNSTABLE_SPEED
from .friction_split import collect_contacts, no_contacts
from .integrators import (SEMI_IMPLICIT_EULER, SPLIT, SPLIT_IMPLICIT, VELOCITY_VERLET, VELOCITY_VERLET_LIMITED,
                          Relaxation, desire_targets, euler_close, euler_open, limited_close, limited_open, split_close,
                          split_open, verlet_close, verlet_open)
from .motion import Drift
from .state import Outcome

EVENT_NONE = 0
EVENT_EXIT = 1
EVENT_UNSTABLE = 2


@njit(cache=True)
def advance(n_steps, dt, t, integrator, stop_on_exit, state, lists, partial=None):
    """Integrate up to ``n_steps`` steps of ``dt`` [s] from time ``t`` [s].

    ``state``: the :class:`~.state.EngineState`, updated in place; ``lists`` the current
    :class:`~.state.NeighborLists`. ``partial``: None for the serial force kernel, or the
    ``(blocks, 0)`` token of the parallel one (:mod:`.parallel`), which then also rebuilds the
    neighbour lists and kicks/drifts in ``blocks`` blocks on several cores. For velocity Verlet,
    ``state.bodies.f`` must hold the forces of the current state. Every force evaluation after a
    drift also checks that drift for wall crossings (:func:`~.forces.add_wall_forces`).
    Returns ``(outcome, lists)``: the :class:`~.state.Outcome` (steps done, t [s], event, culprit,
    instability code, wall of a wall instability else -1, list rebuilds) and the lists it left.
    """
    bodies = state.bodies
    routes = state.routes
    boundary = state.boundary
    exits = state.exits
    model = state.model
    upkeep = state.upkeep
    n = bodies.x.shape[0]
    max_speed2 = state.guards.max_speed * state.guards.max_speed
    has_exits = exits.segments.shape[0] > 0
    # route stages or exits to watch? (a corridor has neither: no bookkeeping at all)
    bookkeeping = has_exits or routes.kind.shape[0] > routes.ptr.shape[0] - 1
    remove = exits.removal_distance >= 0.0
    blocks = 0 if partial is None else partial.shape[0]
    rebuilds = 0
    need_rebuild = False
    implicit = integrator == SPLIT_IMPLICIT
    split = integrator == SPLIT or implicit
    inv_mass = 1.0 / bodies.mass
    k = n if split else 0  # the split integrators' scratch (empty for the others)
    relax = Relaxation(inv_mass, np.zeros((k, 2)), np.zeros(k, dtype=np.bool_), np.zeros((k, 2)), np.ones(k), model.tau)
    if split:
        desire_targets(bodies, state.desire, routes, relax)
    if integrator != VELOCITY_VERLET and integrator != VELOCITY_VERLET_LIMITED:
        # split: F_c; Euler: F(x, v) (again every call: the desire may have changed)
        code, culprit, wall = compute_forces(state, lists, partial, not split, 0.0)
        if code != STABLE:
            return Outcome(0, t, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists
    contacts = collect_contacts(0.5 * dt, bodies, inv_mass, lists, boundary, model, implicit) if split else no_contacts()
    x_old = np.empty((n, 2) if bookkeeping else (0, 2))
    drift = Drift(x_old, bookkeeping, upkeep.x_ref, 0.25 * upkeep.skin * upkeep.skin, boundary.period)
    opened = False  # x, v already hold this step's opening kick and drift (done by the last force pass)
    moved_in_pass = False
    for step in range(n_steps):
        t_new = t + dt
        exited = 0
        # the integrator's opening half: kicks/flows and the drift
        if integrator == VELOCITY_VERLET:
            first_too_fast, moved = verlet_open(bodies, dt, max_speed2, drift, partial, opened, moved_in_pass)
            opened = False
        elif integrator == SEMI_IMPLICIT_EULER:
            first_too_fast, moved = euler_open(bodies, dt, max_speed2, drift, partial)
        elif integrator == VELOCITY_VERLET_LIMITED:
            first_too_fast, moved = limited_open(bodies, dt, max_speed2, drift, state.guards)
        else:
            first_too_fast, moved = split_open(implicit, bodies, dt, max_speed2, drift, partial, relax, contacts)
        # the drift's events
        need_rebuild = need_rebuild or moved
        if bookkeeping:
            exited = route_and_exit_bookkeeping(bodies.x, x_old, bodies.active, t_new, routes, exits, boundary.period)
        if has_exits and remove and remove_evacuees(bodies, exits):
            need_rebuild = True
        if need_rebuild:
            lists = rebuild(bodies, boundary, model, upkeep, blocks)
            rebuilds += 1
            need_rebuild = False
        # the integrator's closing half: forces of the new positions, closing kick or flows
        if integrator == VELOCITY_VERLET:
            open_next = step < n_steps - 1 and not (exited > 0 and stop_on_exit)
            code, culprit, wall, kick_too_fast, opened, moved_in_pass = verlet_close(state, lists, partial, dt,
                                                                                     max_speed2, open_next, drift)
            if code == STABLE and kick_too_fast >= 0:
                code = UNSTABLE_SPEED
                culprit = kick_too_fast
                wall = -1
        elif integrator == VELOCITY_VERLET_LIMITED:
            code, culprit, wall, kick_too_fast = limited_close(state, lists, dt, max_speed2)
            if code == STABLE and kick_too_fast >= 0:
                code = UNSTABLE_SPEED
                culprit = kick_too_fast
                wall = -1
        elif integrator == SEMI_IMPLICIT_EULER:
            code, culprit, wall = euler_close(state, lists, partial, dt)
            if first_too_fast >= 0:
                code = UNSTABLE_SPEED
                culprit = first_too_fast
                wall = -1
        else:
            code, culprit, wall, contacts = split_close(implicit, state, lists, partial, dt, max_speed2, relax,
                                                        first_too_fast)
        t = t_new
        if code != STABLE or (exited > 0 and stop_on_exit) or step == n_steps - 1:
            if need_rebuild:  # leave lists valid for the next call
                lists = rebuild(bodies, boundary, model, upkeep, blocks)
                rebuilds += 1
            if code != STABLE:
                return Outcome(step + 1, t, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists
            if exited > 0 and stop_on_exit:
                return Outcome(step + 1, t, EVENT_EXIT, -1, code, -1, rebuilds), lists
    return Outcome(n_steps, t, EVENT_NONE, -1, STABLE, -1, rebuilds), lists
