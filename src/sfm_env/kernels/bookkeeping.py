"""What happens between a drift and the force pass: route stages, exit crossings, removal of
evacuees, and the neighbour-list rebuild - the events of a step, shared by every integrator."""
from __future__ import annotations

from numba import njit

from .force_pass import build_lists
from .geometry import BORROWING, image_shift, segment_parameter, side_of_line
from .neighbors import wrap_periodic


@njit(cache=True)
def rebuild(bodies, boundary, model, upkeep, blocks=0):
    """Wrap periodic coordinates, rebuild the neighbour lists (reach ``cutoff + skin``), reset the
    reference positions; returns the new :class:`~.state.NeighborLists`. ``blocks`` > 0: build on
    several cores in that many blocks (the identical list, with the parallel force pass's inverted
    list and buffers: :func:`.force_pass.build_lists`)."""
    x = bodies.x
    active = bodies.active
    reach = model.cutoff + upkeep.skin
    wrap_periodic(x, active, boundary.period)
    lists = build_lists(x, active, reach, boundary, blocks)
    upkeep.x_ref[:, :] = x
    return lists


@njit(**BORROWING)
def route_and_exit_bookkeeping(x, x_old, active, t_new, routes, exits, period):
    """After a drift from ``x_old`` to ``x``: advance route stages (a pedestrian that crossed the
    line through its current segment target heads for the next one) and record exit crossings
    (time ``t_new`` [s]). Returns the number of pedestrians that exited in this step.

    One call per step, looping inside: calling a function with array arguments once per
    pedestrian costs reference counting that dominated the step (~150 ns/pedestrian)."""
    exited = 0
    for i in range(x.shape[0]):
        if active[i]:
            exited += bookkeep_one(i, x[i, 0], x[i, 1], x_old[i, 0], x_old[i, 1], t_new, routes, exits, period)
    return exited


@njit(cache=True, inline="always")
def bookkeep_one(i, px, py, old_x, old_y, t_new, routes, exits, period):
    """:func:`route_and_exit_bookkeeping` of one active pedestrian ``i`` that drifted from
    ``(old_x, old_y)`` to ``(px, py)`` [m] (a drift across a periodic seam, wrapped into
    [0, ``period``), is taken from the image of ``old_x`` next to ``px``); returns 1 if it exited in
    this drift, else 0."""
    old_x = old_x + image_shift(old_x - px, period)
    route_ptr = routes.ptr
    route_kind = routes.kind
    route_a = routes.a
    route_b = routes.b
    stage = routes.stage
    stage_side = routes.stage_side
    segments = exits.segments
    evacuated = exits.evacuated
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
        return 0
    for e in range(segments.shape[0]):
        ax = segments[e, 0, 0]
        ay = segments[e, 0, 1]
        bx = segments[e, 1, 0]
        by = segments[e, 1, 1]
        s_new = side_of_line(px, py, ax, ay, bx, by)
        s_old = side_of_line(old_x, old_y, ax, ay, bx, by)
        if (s_old < 0.0 <= s_new) or (s_new < 0.0 <= s_old):
            u = segment_parameter(px, py, ax, ay, bx, by)
            if 0.0 <= u <= 1.0:
                evacuated[i] = True
                exits.exit_time[i] = t_new
                exits.exit_id[i] = e
                exits.exit_side[i] = 1.0 if s_new >= 0.0 else -1.0
                return 1
    return 0


@njit(**BORROWING)
def remove_evacuees(bodies, exits):
    """Deactivate every evacuee farther than ``exits.removal_distance`` [m] beyond its exit line
    (its force is zeroed); returns whether anyone was removed (the lists must then be rebuilt)."""
    x = bodies.x
    active = bodies.active
    segments = exits.segments
    removed = False
    for i in range(x.shape[0]):
        if active[i] and exits.evacuated[i]:
            e = exits.exit_id[i]
            s = side_of_line(x[i, 0], x[i, 1], segments[e, 0, 0], segments[e, 0, 1], segments[e, 1, 0],
                             segments[e, 1, 1])
            if s * exits.exit_side[i] > exits.removal_distance:
                active[i] = False
                bodies.f[i, 0] = 0.0
                bodies.f[i, 1] = 0.0
                removed = True
    return removed
