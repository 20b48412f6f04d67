"""The serial force pass: desire + every listed pair + every listed wall, for all pedestrians.

    F_i = m_i (v_d,i e_i - v_i)/tau + sum_j f_ij + sum_W f_iW        [N]

with ``f_ij`` and ``f_iW`` composed from the parts of :mod:`.force_law`. Pair forces are computed
once per pair and applied to both bodies (Newton's third law holds to round-off). The row
kernels (``*_rows``: the pedestrians ``start <= i < stop``) are shared with the parallel pass
(:mod:`.parallel`); :mod:`.force_pass` chooses between the two.

**The order of the additions is a function of the state alone**, so that the bits of F do not
depend on the neighbour list's history (its skin, when it was rebuilt, how a run is chunked) nor
on the number of cores: pedestrian u's force is ::

    F_u = (((desire_u - f_(i1,u)) - f_(i2,u) ...) + S_u) + f_(u,W1) + f_(u,W2) ...

with the shares of the rows ``i1 < i2 < ... < u`` in increasing i, ``S_u = 0 + f_(u,j1) + f_(u,j2)
...`` over u's own partners ``u < j1 < j2 ...`` in increasing j (the list keeps every row sorted)
and the walls in increasing index. A listed pair beyond the cut-off and a listed wall out of reach
add an exact zero, which changes no sum: the listed extras never show. ``dissipative`` False leaves out
the velocity-dependent terms (:data:`.force_law.DISSIPATIVE_TERMS`: desire and friction) for the
split integrators. State arguments are the records of :mod:`.state`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .force_law import (anisotropic_interaction_force, desire_direction, desire_force, has_contact_terms,
                        interaction_force, motion, motion_direction, wall_interaction_force)
from .geometry import BORROWING, ON_LINE, crossing_point, rounds_free_end, wall_offset, wrap
from .indexing import row

#: heading modes for the desire direction (set by policies / the RL environment)
HEADING_TARGET = 0  # e_i points to the target
HEADING_RELATIVE = 1  # e_i is the target direction rotated by the pedestrian's heading angle
HEADING_ABSOLUTE = 2  # e_i = (cos, sin) of the pedestrian's heading angle, whatever the target

#: instability codes
STABLE = 0
UNSTABLE_OVERLAP = 1
UNSTABLE_SPEED = 2
WALL_CROSSING = 3  # a centre crossed a two-sided wall segment in the last drift
UNSTABLE_STIFF = 4  # dt="local": a pedestrian's stability limit asks for a step below the ladder's finest


@njit(**BORROWING)
def desire_forces(bodies, out, desire, routes, tau):
    """Overwrite ``out`` (N, 2) with the desire force ``m (v_d e - v)/tau`` [N] (zero for inactive
    pedestrians and for those whose target is None)."""
    desire_force_rows(0, bodies.x.shape[0], bodies, out, desire, routes, tau)


@njit(**BORROWING)
def desire_force_rows(start, stop, bodies, out, desire, routes, tau):
    """:func:`desire_forces` for the pedestrians ``start <= i < stop`` only."""
    for i in range(start, stop):
        u = row(i)
        out[u, 0], out[u, 1] = desire_force_of(u, bodies, desire, routes, tau)


@njit(cache=True, inline="always")
def desire_force_of(u, bodies, desire, routes, tau):
    """The desire force ``m (v_d e - v)/tau`` (fx, fy) [N] of pedestrian ``u`` (zero when inactive or
    when its target is None), its direction ``e`` from the heading mode; with the fluctuation term
    on (``desire.fluctuation`` not empty) plus ``m xi_u`` (:mod:`sfm_env.fluctuation`)."""
    if not bodies.active[u]:
        return 0.0, 0.0
    t = routes.ptr[u] + routes.stage[u]
    kind = routes.kind[t]
    if kind == 0:
        return 0.0, 0.0
    ex, ey = desire_direction(bodies.x[u, 0], bodies.x[u, 1], kind, routes.a[t, 0], routes.a[t, 1],
                              routes.b[t, 0], routes.b[t, 1])
    if desire.mode == HEADING_RELATIVE:
        c = desire.cos[u]
        s = desire.sin[u]
        ex, ey = c * ex - s * ey, s * ex + c * ey
    elif desire.mode == HEADING_ABSOLUTE:
        ex = desire.cos[u]
        ey = desire.sin[u]
    fx, fy = desire_force(bodies.mass[u], tau, desire.speed[u], ex, ey, bodies.v[u, 0], bodies.v[u, 1])
    if desire.fluctuation.shape[0] > 0:
        m = bodies.mass[u]
        fx += m * desire.fluctuation[u, 0]
        fy += m * desire.fluctuation[u, 1]
    return fx, fy


@njit(cache=True)
def clear_rows(start, stop, out):
    """``out[i] = 0`` for ``start <= i < stop`` (the desire's place when it is left out)."""
    for i in range(start, stop):
        u = row(i)
        out[u, 0] = 0.0
        out[u, 1] = 0.0


@njit(cache=True)
def add_pair_forces(bodies, out, lists, model, guards, dissipative):
    """Add every listed pair's force within the cut-off to ``out`` (j gets the opposite).

    Returns ``(code, pedestrian)``: ``UNSTABLE_OVERLAP`` if two centres came closer than
    ``min_distance_fraction * (R_i + R_j)`` (no stable step does that), else ``STABLE``.
    """
    return add_pair_force_rows(0, bodies.x.shape[0], bodies, out, lists, model, guards, dissipative)


#: listed pairs per block of the pair loop: gathered into contiguous buffers, then one SIMD loop
#: over the block computes every force (measured at rho = 7: 117 -> 86 ns/pedestrian for the pair
#: sum); 7 buffers of this length stay in the L1 cache
PAIR_BLOCK = 256


@njit(cache=True, inline="always")
def pair_distance(rx, ry, contact_distance, rc2, min_distance_fraction):
    """``(d, inside, close)`` of one gathered pair: its centre distance ``d = |(rx, ry)|`` [m],
    whether it lies within the cut-off (``d^2 < rc2`` [m^2]), and 1 if it is inside and closer than
    ``min_distance_fraction x contact_distance`` [m] (an impossible overlap), else 0."""
    d2 = rx * rx + ry * ry
    d = math.sqrt(d2)
    inside = d2 < rc2
    return d, inside, 1 if (inside and d < min_distance_fraction * contact_distance) else 0


@njit(cache=True)
def pair_forces_of_block(m, gathered, forces, model, has_contact, friction, rc2, min_distance_fraction):
    """``(gx[q], gy[q])`` = :func:`interaction_force` of the pairs q < m (zero beyond the cut-off
    ``sqrt(rc2)`` [m^2] and for coincident centres) from the contiguous buffers ``gathered`` =
    ``(rx, ry, dvx, dvy, contact_distance)`` of ``x_i - x_j`` [m], ``v_j - v_i`` [m/s] and
    ``R_i + R_j`` [m], into ``forces`` = ``(gx, gy)`` [N]. Branch-free so that LLVM vectorises it.
    Returns the number of pairs within the cut-off closer than ``min_distance_fraction (R_i + R_j)``."""
    rx, ry, dvx, dvy, contact_distance = gathered
    gx, gy = forces
    too_close = 0
    for q in range(m):
        d, inside, close = pair_distance(rx[q], ry[q], contact_distance[q], rc2, min_distance_fraction)
        too_close += close
        fx, fy = interaction_force(rx[q], ry[q], d if d > 0.0 else 1.0, contact_distance[q], dvx[q], dvy[q],
                                   model, has_contact, friction)
        keep = inside and d > 0.0
        gx[q] = fx if keep else 0.0
        gy[q] = fy if keep else 0.0
    return too_close


@njit(cache=True, inline="always")
def direction_dependent_pair_forces(m, gathered, directions, forces, model, has_contact, friction, rc2,
                                    min_distance_fraction, ranged):
    """:func:`pair_forces_of_block` for the direction-dependent social force (``model.anisotropy`` < 1
    or ``model.range_time`` > 0): also the motions of i and j in, ``directions`` = ``(eix, eiy, ejx,
    ejy, s_i, s_j)`` (:func:`~.force_law.motion`: directions [-], ``max(|v|, V_MIN)`` [m/s]; the speeds
    are read only when ``ranged``), and ``forces`` = ``(gx, gy, hx, hy)`` out: the force on i and minus
    the force on j (:func:`~.force_law.anisotropic_interaction_force`). Inlined into the two block
    kernels below with ``ranged`` a constant, so the anisotropy alone runs no code of the range."""
    rx, ry, dvx, dvy, contact_distance = gathered
    eix, eiy, ejx, ejy, s_i, s_j = directions
    gx, gy, hx, hy = forces
    too_close = 0
    for q in range(m):
        d, inside, close = pair_distance(rx[q], ry[q], contact_distance[q], rc2, min_distance_fraction)
        too_close += close
        fx, fy, ux, uy = anisotropic_interaction_force((rx[q], ry[q]), d if d > 0.0 else 1.0, contact_distance[q],
                                                       (dvx[q], dvy[q]), model, (has_contact, friction, ranged),
                                                       (eix[q], eiy[q], s_i[q] if ranged else 0.0),
                                                       (ejx[q], ejy[q], s_j[q] if ranged else 0.0))
        keep = inside and d > 0.0
        gx[q] = fx if keep else 0.0
        gy[q] = fy if keep else 0.0
        hx[q] = ux if keep else 0.0
        hy[q] = uy if keep else 0.0
    return too_close


@njit(cache=True)
def anisotropic_pair_forces_of_block(m, gathered, directions, forces, model, has_contact, friction, rc2,
                                     min_distance_fraction):
    """:func:`direction_dependent_pair_forces` without the speed-dependent range (T_r = 0)."""
    return direction_dependent_pair_forces(m, gathered, directions, forces, model, has_contact, friction, rc2,
                                           min_distance_fraction, False)


@njit(cache=True)
def ranged_pair_forces_of_block(m, gathered, directions, forces, model, has_contact, friction, rc2,
                                min_distance_fraction):
    """:func:`direction_dependent_pair_forces` with the speed-dependent range (T_r > 0)."""
    return direction_dependent_pair_forces(m, gathered, directions, forces, model, has_contact, friction, rc2,
                                           min_distance_fraction, True)


@njit(cache=True)
def add_pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative):
    """:func:`add_pair_forces` for the list rows ``start <= i < stop`` only (their partners j > i
    anywhere): :func:`pair_force_rows` as the serial pass runs it."""
    return pair_force_rows_of_model(start, stop, bodies, out, lists, model, guards, dissipative, False)


@njit(cache=True)
def store_pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative):
    """:func:`pair_force_rows` as a block of the parallel pass runs it (``store``)."""
    return pair_force_rows_of_model(start, stop, bodies, out, lists, model, guards, dissipative, True)


@njit(cache=True, inline="always")
def pair_force_rows_of_model(start, stop, bodies, out, lists, model, guards, dissipative, store):
    """:func:`pair_force_rows` with the kind of social force chosen once per call: each branch inlines
    its own copy with ``social_kind = (anisotropic, ranged)`` constants, so the isotropic default
    (lambda = 1, T_r = 0) runs the isotropic loops alone (a run-time switch inside the rows cost ~8
    instructions per pedestrian per pass at rho = 1, counted with ``benchmarks/builds.py
    --instructions``), and the anisotropy alone runs no code of the speed-dependent range (a run-time
    switch in the block cost it ~55 % at rho = 4)."""
    if model.range_time > 0.0:
        return pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative, store, (True, True))
    if model.anisotropy < 1.0:
        return pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative, store, (True, False))
    return pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative, store, (False, False))


@njit(cache=True, inline="always")
def pair_force_rows(start, stop, bodies, out, lists, model, guards, dissipative, store, social_kind):
    """The pair forces of the list rows ``start <= i < stop`` (their partners j > i anywhere); the
    culprit is the lowest such i. Returns ``(code, culprit)``. Inlined into the serial and the
    parallel entry point with ``store`` a constant: compiled once with ``store`` a run-time value it
    ran ~45 % slower (measured at rho = 7).

    Rows are taken in blocks of about :data:`PAIR_BLOCK` listed pairs: gather (scalar), forces
    (:func:`pair_forces_of_block`, vectorised), then i's sum ``S_i`` in list order and j's share
    (Newton's third law) scattered - the same additions, in the same order, as a plain loop over the
    list. ``store`` (the parallel pass, one block of rows): the same, except where the order
    needs the other blocks - a share for a row of a later block, or for a *boundary row* of this
    one (a row that also takes shares from rows before the block: :func:`is_boundary_row`), goes to
    its slot ``lists.pair_force[k]``, and a boundary row's own sum to ``lists.row_sum`` - for
    :func:`finish_boundary_rows` after every block is done. ``social_kind = (anisotropic, ranged)``,
    constants of each inlined copy: with the direction-dependent social force (``anisotropic``:
    ``model.anisotropy`` < 1 or ``model.range_time`` > 0; ``ranged``: T_r > 0, the speeds gathered too)
    j's share is its own force (:func:`direction_dependent_pair_forces`), not minus i's; lambda = 1 with
    T_r = 0 runs the isotropic code."""
    anisotropic, ranged = social_kind
    x = bodies.x
    v = bodies.v
    f = out
    radius = bodies.radius
    ptr = lists.ptr
    index = lists.index
    shift = lists.shift
    min_distance_fraction = guards.min_distance_fraction
    has_contact = has_contact_terms(model, dissipative)
    rc2 = model.cutoff * model.cutoff
    code = STABLE
    culprit = -1
    pair_force = lists.pair_force
    row_sum = lists.row_sum
    boundary = lists.boundary  # store: which of the block's rows are boundary rows (looked up once)
    if store:
        before = ptr[start]  # the list slots of the rows before the block
        in_ptr = lists.in_ptr
        in_pair = lists.in_pair
        for i in range(start, stop):
            boundary[row(i)] = is_boundary_row(i, before, in_ptr, in_pair)
    rows = 15 if ranged else (13 if anisotropic else 7)
    buffers = np.empty((rows, PAIR_BLOCK))
    first = start
    while first < stop:
        k0 = ptr[first]
        last = first + 1  # rows first..last-1: at least one, else at most PAIR_BLOCK pairs
        while last < stop and ptr[last + 1] - k0 <= PAIR_BLOCK:
            last += 1
        if ptr[last] - k0 > buffers.shape[1]:  # a single row longer than a block
            buffers = np.empty((rows, ptr[last] - k0))
        rx = buffers[0]
        ry = buffers[1]
        dvx = buffers[2]
        dvy = buffers[3]
        contact = buffers[4]
        gx = buffers[5]
        gy = buffers[6]
        hx = buffers[7] if anisotropic else gx  # minus j's share: i's force unless anisotropic
        hy = buffers[8] if anisotropic else gy
        for i in range(first, last):
            u = row(i)
            for k in range(ptr[u], ptr[i + 1]):
                j = row(index[row(k)])
                q = row(k - k0)
                rx[q] = x[u, 0] - x[j, 0] + shift[row(k)]
                ry[q] = x[u, 1] - x[j, 1]
                dvx[q] = v[j, 0] - v[u, 0]
                dvy[q] = v[j, 1] - v[u, 1]
                contact[q] = radius[u] + radius[j]
        if anisotropic:  # a loop of its own: the isotropic gather above stays branch-free
            for i in range(first, last):
                u = row(i)
                for k in range(ptr[u], ptr[i + 1]):
                    j = row(index[row(k)])
                    q = row(k - k0)
                    if ranged:
                        buffers[9, q], buffers[10, q], buffers[13, q] = motion(v[u, 0], v[u, 1])
                        buffers[11, q], buffers[12, q], buffers[14, q] = motion(v[j, 0], v[j, 1])
                    else:
                        buffers[9, q], buffers[10, q] = motion_direction(v[u, 0], v[u, 1])
                        buffers[11, q], buffers[12, q] = motion_direction(v[j, 0], v[j, 1])
        m = ptr[last] - k0
        if ranged:
            too_close = ranged_pair_forces_of_block(m, (rx, ry, dvx, dvy, contact),
                                                    (buffers[9], buffers[10], buffers[11], buffers[12],
                                                     buffers[13], buffers[14]),
                                                    (gx, gy, hx, hy), model, has_contact, dissipative, rc2,
                                                    min_distance_fraction)
        elif anisotropic:
            directions = (buffers[9], buffers[10], buffers[11], buffers[12], buffers[9], buffers[9])  # no speeds
            too_close = anisotropic_pair_forces_of_block(m, (rx, ry, dvx, dvy, contact), directions,
                                                         (gx, gy, hx, hy), model, has_contact, dissipative, rc2,
                                                         min_distance_fraction)
        else:
            too_close = pair_forces_of_block(m, (rx, ry, dvx, dvy, contact), (gx, gy), model, has_contact,
                                             dissipative, rc2, min_distance_fraction)
        if too_close > 0 and code == STABLE:
            for q in range(m):
                d2 = rx[q] * rx[q] + ry[q] * ry[q]
                if d2 < rc2 and math.sqrt(d2) < min_distance_fraction * contact[q]:
                    code = UNSTABLE_OVERLAP
                    for i in range(first, last):
                        if ptr[i + 1] - k0 > q:
                            culprit = i
                            break
                    break
        for i in range(first, last):  # i's sum in list order, j's share scattered
            u = row(i)
            fxi = 0.0
            fyi = 0.0
            for k in range(ptr[u], ptr[i + 1]):
                q = row(k - k0)
                fxi += gx[q]
                fyi += gy[q]
                j = index[row(k)]
                if store and (j >= stop or boundary[row(j)]):
                    pair_force[row(k), 0] = hx[q]
                    pair_force[row(k), 1] = hy[q]
                else:
                    w = row(j)
                    f[w, 0] -= hx[q]
                    f[w, 1] -= hy[q]
            if store and boundary[u]:
                row_sum[u, 0] = fxi
                row_sum[u, 1] = fyi
            else:
                f[u, 0] += fxi
                f[u, 1] += fyi
        first = last
    return code, culprit


@njit(**BORROWING)
def add_wall_forces(bodies, out, lists, boundary, model, crossing_dt, dissipative):
    """Add the force of every listed wall within the cut-off to ``out`` (walls are at rest).

    ``boundary.props`` (W, 5): per wall its side (0 two-sided, the paper's; +-1 one-sided, acting
    through the signed distance, :func:`~.geometry.wall_offset`), whether its ends are free, its
    thickness [m] and whether it is an exit wall (:attr:`sfm_env.Scene.wall_properties`: its
    crossings are evacuations, booked by the exit it lies on). A wall with a thickness is a capsule (a disc obstacle: zero length): it acts through the distance to the closed segment
    with contact distance ``R_i + thickness`` (round, never clipped) and the cut-off counted from
    its surface.

    Returns ``(code, pedestrian, wall)``. ``UNSTABLE_OVERLAP``: a centre on a wall's line (closer
    than :data:`~.geometry.ON_LINE`: no normal), more than its radius beyond a one-sided wall's
    line, or more than its radius inside an obstacle's surface. With ``crossing_dt`` > 0 [s] the
    drift just made (``x_old = x - crossing_dt v``) is checked too: a centre whose path crossed a
    two-sided wall segment gives ``WALL_CROSSING`` (the projection rule would push it further
    out: the escape would be permanent, so it is caught in the step it happens), unless it crossed
    within its radius of a free end (:func:`~.geometry.rounds_free_end`: a jamb's tip). Under
    the projection rule a centre inside a door gap may slide up to a jamb's line and be kicked back:
    that is the paper's wall model, not an instability. The culprit is the lowest offending
    pedestrian (a crossing before an overlap), ``wall`` its wall (-1 when stable).
    """
    return add_wall_force_rows(0, bodies.x.shape[0], bodies, out, lists, boundary, model, crossing_dt, dissipative)


@njit(**BORROWING)
def add_wall_force_rows(start, stop, bodies, out, lists, boundary, model, crossing_dt, dissipative):
    """:func:`add_wall_forces` for the pedestrians ``start <= i < stop`` only (the serial pass)."""
    return wall_force_rows(start, stop, bodies, out, lists, boundary, model, crossing_dt, dissipative, False)


@njit(**BORROWING)
def store_wall_force_rows(start, stop, bodies, out, lists, boundary, model, crossing_dt, dissipative):
    """:func:`wall_force_rows` as a block of the parallel pass runs it (``store``)."""
    return wall_force_rows(start, stop, bodies, out, lists, boundary, model, crossing_dt, dissipative, True)


@njit(cache=True, inline="always")
def wall_force_rows(start, stop, bodies, out, lists, boundary, model, crossing_dt, dissipative, store):
    """:func:`add_wall_forces` for the pedestrians ``start <= i < stop`` only; ``store`` (the parallel
    pass, one block): a boundary row's walls go to ``lists.wall_force[k]`` (zero where deep)
    instead, added by :func:`finish_boundary_rows` after its pairs."""
    x = bodies.x
    v = bodies.v
    f = out
    radius = bodies.radius
    wall_ptr = lists.wall_ptr
    wall_index = lists.wall_index
    period = boundary.period
    has_contact = has_contact_terms(model, dissipative)
    code = STABLE
    culprit = -1
    culprit_wall = -1
    for i in range(start, stop):
        u = row(i)
        px = wrap(x[u, 0], period)
        py = x[u, 1]
        later = store and lists.boundary[u]  # (set by the block's pair pass, which runs first)
        for k in range(wall_ptr[u], wall_ptr[i + 1]):
            w = wall_index[k]
            if crossing_dt > 0.0 and code != WALL_CROSSING and crosses_wall(
                    px, py, crossing_dt * v[u, 0], crossing_dt * v[u, 1], w, radius[u], boundary):
                code = WALL_CROSSING
                culprit = i
                culprit_wall = w
            gx, gy, deep = wall_force_of(px, py, v[u, 0], v[u, 1], radius[u], w, boundary, model, has_contact,
                                         dissipative)
            if deep:
                if code == STABLE:
                    code = UNSTABLE_OVERLAP
                    culprit = i
                    culprit_wall = w
                gx = 0.0
                gy = 0.0
                if not later:
                    continue
            if later:
                lists.wall_force[k, 0] = gx
                lists.wall_force[k, 1] = gy
            else:
                f[u, 0] += gx
                f[u, 1] += gy
    return code, culprit, culprit_wall


@njit(cache=True, inline="always")
def is_boundary_row(i, before, in_ptr, in_pair):
    """Whether pedestrian i takes a pair share from a row before the block whose list slots end at
    ``before`` (its first incoming slot in the inverted list ``in_ptr`` / ``in_pair``, in list order,
    is one of theirs): the parallel pass must then add i's force after the earlier blocks are done
    (:func:`finish_boundary_rows`). Takes the arrays, not the lists record: reading a record's
    array in a loop costs two atomic reference-count updates each time (~70 ns per row here)."""
    q = in_ptr[row(i)]
    return before > 0 and q < in_ptr[row(i + 1)] and in_pair[row(q)] < before


@njit(**BORROWING)
def finish_boundary_rows(start, stop, bodies, desire, routes, lists, tau, dissipative):
    """The parallel pass's second half for one block of rows ``start <= i < stop``: the force of
    each boundary row (:func:`is_boundary_row`) from the stored shares, in the serial pass's order
    (the module's formula), so that the bits equal it: its desire (zero when not ``dissipative``),
    minus every share it takes in increasing row (``lists.in_ptr`` / ``in_pair``: the earlier
    blocks' first, then its own block's), plus its own sum, plus its walls. The other rows were
    finished by the first half."""
    f = bodies.f
    in_ptr = lists.in_ptr
    in_pair = lists.in_pair
    pair_force = lists.pair_force
    row_sum = lists.row_sum
    wall_ptr = lists.wall_ptr
    wall_force = lists.wall_force
    boundary = lists.boundary
    for i in range(start, stop):
        u = row(i)
        if not boundary[u]:
            continue
        fx = 0.0
        fy = 0.0
        if dissipative:
            fx, fy = desire_force_of(u, bodies, desire, routes, tau)
        for q in range(in_ptr[u], in_ptr[i + 1]):
            k = row(in_pair[row(q)])
            fx -= pair_force[k, 0]
            fy -= pair_force[k, 1]
        fx += row_sum[u, 0]
        fy += row_sum[u, 1]
        for k in range(wall_ptr[u], wall_ptr[i + 1]):
            fx += wall_force[row(k), 0]
            fy += wall_force[row(k), 1]
        f[u, 0] = fx
        f[u, 1] = fy


@njit(cache=True, inline="always")
def crosses_wall(px, py, dx, dy, w, radius, boundary):
    """Whether the drift ``(dx, dy)`` [m] that ended at ``(px, py)`` (x wrapped) took a centre of
    ``radius`` [m] across wall ``w``: only two-sided segments (side 0, no thickness) that are not
    exit walls (``props[w, 4]``: the exit they lie on books the crossing) count, and not a crossing
    within the radius of a free end (:func:`~.geometry.rounds_free_end`)."""
    props = boundary.props
    if props[w, 0] != 0.0 or props[w, 3] != 0.0 or props[w, 4] != 0.0:
        return False
    walls = boundary.walls
    ax = walls[w, 0, 0]
    ay = walls[w, 0, 1]
    bx = walls[w, 1, 0]
    by = walls[w, 1, 1]
    at = crossing_point(px, py, dx, dy, ax, ay, bx, by, boundary.period)
    return at >= 0.0 and not rounds_free_end(at, math.sqrt((bx - ax) ** 2 + (by - ay) ** 2), radius, props[w, 1],
                                             props[w, 2])


@njit(cache=True, inline="always")
def wall_force_of(px, py, vx, vy, radius, w, boundary, model, has_contact, dissipative):
    """``(fx, fy, deep)``: the force [N] of wall ``w`` on a pedestrian at ``(px, py)`` (x wrapped)
    [m] moving at ``(vx, vy)`` [m/s] (zero beyond the cut-off); ``deep`` True (and no force) when the
    centre is on the wall's line or a radius deep behind it (see :func:`add_wall_forces`)."""
    walls = boundary.walls
    thickness = boundary.props[w, 3]
    rx, ry, d = wall_offset(px, py, walls[w, 0, 0], walls[w, 0, 1], walls[w, 1, 0], walls[w, 1, 1],
                            boundary.projection and thickness == 0.0, boundary.props[w, 0])
    if d >= model.cutoff + thickness:
        return 0.0, 0.0, False
    if abs(d) < ON_LINE or d < thickness - radius:  # on the line (no normal), or a radius deep
        return 0.0, 0.0, True
    gx, gy = wall_interaction_force(rx, ry, d, radius + thickness, -vx, -vy, model, has_contact, dissipative)
    return gx, gy, False


@njit(cache=True)
def total_forces(bodies, desire, routes, boundary, model, guards, lists, dissipative, crossing_dt):
    """F = desire + pairs + walls into ``bodies.f`` [N] (serially); returns ``(code, pedestrian, wall)``
    of the guards (a pair overlap first, then a wall crossing or overlap; ``wall`` -1 unless a wall's).

    ``dissipative`` False: without the velocity-dependent terms (desire, friction). ``crossing_dt``
    > 0 [s]: the positions were just reached by a drift ``x += crossing_dt v``; wall crossings in
    it are reported (:func:`add_wall_forces`).
    """
    f = bodies.f
    if dissipative:
        desire_forces(bodies, f, desire, routes, model.tau)
    else:
        clear_rows(0, f.shape[0], f)
    code, culprit = add_pair_forces(bodies, f, lists, model, guards, dissipative)
    wall = -1
    if boundary.walls.shape[0] > 0:
        wcode, wculprit, wall = add_wall_forces(bodies, f, lists, boundary, model, crossing_dt, dissipative)
        if code == STABLE:
            code = wcode
            culprit = wculprit
        else:
            wall = -1
    return code, culprit, wall
