"""Local (multi-rate) time stepping: each pedestrian in a step class, the stiff contacts sub-cycled.

The scheme is the multiple-time-stepping velocity Verlet of r-RESPA (Tuckerman, Berne & Martyna,
J. Chem. Phys. 97, 1990 (1992)) with the force split *by pedestrian*: every pedestrian i has a
class ``c_i`` (its step ``H / 2^c_i``, H the coarse step); every interaction has the level of its
finest pedestrian - a pair ``max(c_i, c_j)``, a wall and the desire ``c_i`` - and the force of
level l, ``F_l``, is integrated with the step ``h_l = H / 2^l``::

    step(l):  v += h_l/2 F_l / m;  [drift h_l if l = L, else step(l+1) twice];  F_l(x, v);  v += h_l/2 F_l / m

from ``step(0)``. Why this scheme: a pair force enters both bodies as equal and opposite kicks at
its own level, so Newton's third law holds per pair and momentum is conserved to round-off in a
closed system; a pedestrian's own terms are all evaluated at least as often as its class asks,
so the stiff pedestrians (a jam at the door) are integrated as by a uniform small step while
the free walkers take the coarse one (no slow force kicks a fast oscillator: the resonance
that limits force-split r-RESPA does not arise); with every pedestrian in one class it *is*
velocity Verlet, to the bit. Asynchronous variational integrators (Lew et al. 2003) would give each
interaction a free step of its own, but need a priority queue per event and give up the
vectorised passes; block steps of powers of two keep every level a plain loop.

Work is spent only where it is needed: a pedestrian drifts once per step of its *member level*
``m_i`` (the finest level of its interactions, >= c_i; between two of its kicks its velocity is
constant, so one drift of ``h_m`` equals the many small ones of the recursion), and a level-l
force pass visits only the level-l interactions. The coarse end evaluates every interaction at
once with the serial force kernel (:func:`~.force_pass.compute_forces`); the fine levels are
subtracted from that total, so level 0 costs nothing extra.

Classes (:func:`assign_classes`) come from the per-pedestrian stability limits of the current
state (:func:`~.stiffness.contact_rates`, overlaps deepened by what two bodies approaching at
their present relative speed reach before the next classification and two coarse steps more):
each pedestrian takes the largest step of the ladder ``dt_max / 2^k`` not above ``safety x`` its
limit (with hysteresis), the coarse step is the largest taken; re-assigned every ``reclassify``
seconds (:func:`classify`; the split is reused when nothing changed). When sub-cycling would cost
more than one uniform step of the finest class, everyone takes that step, and such one-class
stretches run on the ordinary velocity-Verlet loop (:func:`~.time_loop.advance`). Exits, route
stages, wall crossings and the neighbour-list skin are checked at each pedestrian's own drifts;
evacuees are removed at the coarse end. Measured speed and accuracy: docs/accuracy.md, "Local time
stepping".
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from numba import njit

from .bookkeeping import bookkeep_one, rebuild, remove_evacuees
from .force_law import has_contact_terms, interaction_force
from .force_pass import compute_forces
from .forces import STABLE, UNSTABLE_OVERLAP, UNSTABLE_SPEED, UNSTABLE_STIFF, WALL_CROSSING, crosses_wall, \
    desire_force_of, \
    wall_force_of
from .geometry import wrap
from .motion import drifted, kicked, too_fast
from .integrators import VELOCITY_VERLET
from .stiffness import contact_rates, pedestrian_limits
from .state import Outcome
from .time_loop import EVENT_EXIT as TIME_LOOP_EXIT, EVENT_UNSTABLE as TIME_LOOP_UNSTABLE, advance

#: the velocity-dependent force terms (:data:`.force_law.DISSIPATIVE_TERMS`) the multiple-time-step
#: pass computes (its pairs through :func:`~.force_law.interaction_force`): a declared one missing here
#: makes ``dt="local"`` refuse a scene where it acts (:func:`sfm_env.simulator.check_local_terms`)
VELOCITY_TERMS = ("desire", "friction")

#: finest class: the coarse step divided by 2^MAX_LEVEL at most
MAX_LEVEL = 10
#: the ladder's finest step is dt_max / 2^MAX_LADDER_HALVINGS (~9e-12 s at 10 ms): a pedestrian whose
#: limit asks for less (or is not a number) is reported unstable, never stepped on for ever
MAX_LADDER_HALVINGS = 30
#: smallest overlap look-ahead of the classification [m] (as ``stability.LOOKAHEAD``)
LOOKAHEAD = 0.01
#: the classification's look-ahead covers the relative approach over this many coarse steps (beyond
#: the ones until the next classification)
HORIZON = 2.0
#: a class gets coarser only when the coarser step is below its limit / HYSTERESIS
HYSTERESIS = 1.5
#: cost of one sub-cycled pair in a level pass, in listed pairs of the full (vectorised) pass:
#: measured 30-50 ns per contact pair vs ~9 ns per listed pair (bottleneck, 1375 listed pairs)
FINE_PAIR_COST = 3.0
#: cost of one pedestrian's step (kicks, drift, desire, walls, bookkeeping), in listed pairs
ROW_COST = 2.0
EVENT_NONE = 0
EVENT_EXIT = 1
EVENT_UNSTABLE = 2


@njit(cache=True)
def _finest_ladder_class(allowed, dt_max, first, last):
    """The smallest k in [first, last] with ``dt_max / 2^k <= allowed`` [s] (``last`` if none)."""
    k = first
    while k < last and dt_max * 0.5 ** k > allowed:
        k += 1
    return k


@njit(cache=True)
def assign_classes(limits, active, safety, dt_max, cap, max_level, held, cls):
    """Classes ``cls`` (in place, 0 = the coarse step) and ``(H [s], L)``: the coarse step and the
    finest class, from the per-pedestrian limits [s].

    Steps are the ladder ``dt_max / 2^k``: pedestrian i takes the largest one not above
    ``safety x limit_i`` and not above ``cap`` [s]; the coarse step H is the largest taken, the
    classes count the halvings from it (at most ``max_level``: if the range is wider the coarse
    step shrinks). A class becomes coarser only when the coarser step is below
    ``limit / HYSTERESIS`` (``held[i]``: the step it had, 0 if none; updated here), so that the
    classes - and the force split - change rarely. Every step is a ladder step: where a run ends
    does not change the steps taken (:func:`advance_local`). Returns ``(H, L, stiff)``: ``stiff`` the
    lowest pedestrian whose limit asks for a step below the ladder's finest
    (:data:`MAX_LADDER_HALVINGS`) or is not a number (-1: none; the caller reports it unstable)."""
    n = limits.shape[0]
    far = MAX_LADDER_HALVINGS
    k_cap = _finest_ladder_class(cap, dt_max, 0, far)
    k_low = far
    k_high = 0
    stiff = -1
    for i in range(n):
        if not active[i]:
            cls[i] = k_cap
            continue
        allowed = safety * limits[i]
        if not allowed >= dt_max * 0.5 ** far and stiff < 0:
            stiff = i
        if not allowed == allowed:
            allowed = 0.0
        k = _finest_ladder_class(allowed, dt_max, k_cap, far)
        if held[i] > 0.0:  # hysteresis: keep a finer step unless the coarser one has a margin
            k_held = _finest_ladder_class(held[i], dt_max, k_cap, far)
            k = max(k, min(k_held, _finest_ladder_class(allowed / HYSTERESIS, dt_max, k_cap, far)))
        cls[i] = k
        k_low = min(k_low, k)
        k_high = max(k_high, k)
    if k_low > k_high:  # nobody active
        return dt_max * 0.5 ** k_cap, 0, stiff
    k_low = max(k_low, k_high - max_level)
    for i in range(n):
        k = max(cls[i], k_low)
        if active[i]:
            held[i] = dt_max * 0.5 ** k
        cls[i] = k - k_low if active[i] else 0
    return dt_max * 0.5 ** k_low, k_high - k_low, stiff


@njit(cache=True, inline="always")
def pair_level(i, j, k, cls, bodies, lists, horizon, cutoff):
    """The level of the listed pair (i, j) (``k``: its slot in ``lists``): the class of its finer
    pedestrian when the two are in contact or can reach it within ``horizon`` [s] at their relative
    speed (plus :data:`LOOKAHEAD`), else 0 - a pair that only feels the social force is soft
    (stiffness ``A/B e^((R_ij - r_ij)/B)`` <= A/B) and goes with the coarse step. The reach is at
    most the ``cutoff`` [m]: every pair within it is listed, so the levels do not depend on which
    extra pairs a build listed."""
    c = max(cls[i], cls[j])
    if c == 0:
        return 0
    x = bodies.x
    v = bodies.v
    rx = x[i, 0] - x[j, 0] + lists.shift[k]
    ry = x[i, 1] - x[j, 1]
    ahead = max(LOOKAHEAD, horizon * math.sqrt((v[i, 0] - v[j, 0]) ** 2 + (v[i, 1] - v[j, 1]) ** 2))
    reach = min(bodies.radius[i] + bodies.radius[j] + ahead, cutoff)
    return c if rx * rx + ry * ry < reach * reach else 0


@njit(cache=True)
def level_pairs(bodies, lists, cls, member, top, horizon, cutoff):
    """Levels of the listed pairs (:func:`pair_level`) and the pairs of level >= 1 grouped by level:
    ``(ptr (top+2,), first, second, shift)`` - the pedestrians of each pair and its periodic image
    shift [m], so that the grouping stays valid when the lists are rebuilt before the next
    classification. ``member[i]`` is set to the finest level of i's interactions (``c_i`` and its
    pairs). Also returns the number of listed pairs within the ``cutoff`` [m] (the work model's
    size of the full pass: a function of the state, unlike the list's length)."""
    lp = lists.ptr
    index = lists.index
    n = cls.shape[0]
    levels = np.empty(index.shape[0], np.int64)
    member[:] = cls
    ptr = np.zeros(top + 2, np.int64)
    x = bodies.x
    within = 0
    cutoff2 = cutoff * cutoff
    for i in range(n):
        for k in range(lp[i], lp[i + 1]):
            j = index[k]
            rx = x[i, 0] - x[j, 0] + lists.shift[k]
            ry = x[i, 1] - x[j, 1]
            within += 1 if rx * rx + ry * ry < cutoff2 else 0
            lv = pair_level(i, j, k, cls, bodies, lists, horizon, cutoff)
            member[i] = max(member[i], lv)
            member[j] = max(member[j], lv)
            levels[k] = lv
            if lv >= 1:
                ptr[lv + 1] += 1
    for lv in range(top + 1):
        ptr[lv + 1] += ptr[lv]
    fill = ptr[:-1].copy()
    first = np.empty(ptr[top + 1], np.int64)
    second = np.empty(ptr[top + 1], np.int64)
    shift = np.empty(ptr[top + 1])
    for i in range(n):
        for k in range(lp[i], lp[i + 1]):
            lv = levels[k]
            if lv >= 1:
                first[fill[lv]] = i
                second[fill[lv]] = index[k]
                shift[fill[lv]] = lists.shift[k]
                fill[lv] += 1
    return (ptr, first, second, shift), within


@njit(cache=True)
def grouped_by(level, top):
    """Counting sort of the pedestrians by ``level`` (0..top): ``(ptr (top+2,), order)``; the
    pedestrians of level l are ``order[ptr[l]:ptr[l + 1]]`` and those at level >= l the suffix
    ``order[ptr[l]:]``."""
    n = level.shape[0]
    ptr = np.zeros(top + 2, np.int64)
    for i in range(n):
        ptr[level[i] + 1] += 1
    for lv in range(top + 1):
        ptr[lv + 1] += ptr[lv]
    fill = ptr[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[level[i]]] = i
        fill[level[i]] += 1
    return ptr, order


@njit(cache=True)
def level_forces(level, out, state, lists, levels):
    """``out`` = the force [N] of the level-``level`` interactions (>= 1): the desire and walls of
    the pedestrians of that class, the pairs of that level (``levels``: the classification's
    ``(pairs, members, classes)``). Rows of pedestrians below the level are not touched (they stay
    zero). Returns ``(code, pedestrian, wall)`` of the overlap guards."""
    bodies, desire, routes, boundary, model, guards = (state.bodies, state.desire, state.routes, state.boundary,
                                                       state.model, state.guards)
    pairs, members, classes = levels
    member_ptr, member_order = members
    cls_ptr, cls_order = classes
    pair_ptr, pair_first, pair_second, pair_shift = pairs
    x = bodies.x
    v = bodies.v
    radius = bodies.radius
    n = member_order.shape[0]
    for q in range(member_ptr[level], n):
        u = member_order[q]
        out[u, 0] = 0.0
        out[u, 1] = 0.0
    code = STABLE
    culprit = -1
    culprit_wall = -1
    has_contact = has_contact_terms(model, True)
    for q in range(cls_ptr[level], cls_ptr[level + 1]):
        u = cls_order[q]
        if not bodies.active[u]:
            continue
        fx, fy = desire_force_of(u, bodies, desire, routes, model.tau)
        px = wrap(x[u, 0], boundary.period)
        for k in range(lists.wall_ptr[u], lists.wall_ptr[u + 1]):
            w = lists.wall_index[k]
            gx, gy, deep = wall_force_of(px, x[u, 1], v[u, 0], v[u, 1], radius[u], w, boundary, model, has_contact,
                                         True)
            if deep and code == STABLE:
                code = UNSTABLE_OVERLAP
                culprit = u
                culprit_wall = w
            fx += gx
            fy += gy
        out[u, 0] += fx
        out[u, 1] += fy
    rc2 = model.cutoff * model.cutoff
    for q in range(pair_ptr[level], pair_ptr[level + 1]):
        i = pair_first[q]
        j = pair_second[q]
        rx = x[i, 0] - x[j, 0] + pair_shift[q]
        ry = x[i, 1] - x[j, 1]
        d2 = rx * rx + ry * ry
        if d2 >= rc2 or d2 == 0.0:
            continue
        d = math.sqrt(d2)
        contact = radius[i] + radius[j]
        if d < guards.min_distance_fraction * contact and code == STABLE:
            code = UNSTABLE_OVERLAP
            culprit = i
        fx, fy = interaction_force(rx, ry, d, contact, v[j, 0] - v[i, 0], v[j, 1] - v[i, 1], model, has_contact,
                                   True)
        out[i, 0] += fx
        out[i, 1] += fy
        out[j, 0] -= fx
        out[j, 1] -= fy
    return code, culprit, culprit_wall


@njit(cache=True)
def same_array(x, y):
    """Whether two 1-d integer arrays are equal."""
    if x.shape[0] != y.shape[0]:
        return False
    for k in range(x.shape[0]):
        if x[k] != y[k]:
            return False
    return True


@njit(cache=True)
def same_structure(pairs, members, classes, old_pairs, old_members, old_classes):
    """Whether two classifications' groupings (:func:`level_pairs`, :func:`grouped_by`) are equal, so
    that their force splits are too."""
    return (same_array(pairs[0], old_pairs[0]) and same_array(pairs[1], old_pairs[1])
            and same_array(pairs[2], old_pairs[2]) and same_array(members[0], old_members[0])
            and same_array(members[1], old_members[1]) and same_array(classes[0], old_classes[0])
            and same_array(classes[1], old_classes[1]))


@njit(cache=True)
def kick_members(level, h, f, bodies, members, check_speed, max_speed2):
    """``v += (h/m) f`` [m/s] for the pedestrians of member level >= ``level``; returns the first
    active one faster than ``sqrt(max_speed2)`` (or NaN) after the kick when ``check_speed``, else -1."""
    member_ptr, member_order = members
    v = bodies.v
    first = -1
    for q in range(member_ptr[level], member_order.shape[0]):
        u = member_order[q]
        vx, vy = kicked(v[u, 0], v[u, 1], f[u, 0], f[u, 1], h / bodies.mass[u])
        v[u, 0] = vx
        v[u, 1] = vy
        if check_speed and first < 0 and bodies.active[u] and too_fast(vx, vy, max_speed2):
            first = u
    return first


@njit(cache=True)
def split_forces(total, split, top, uniform, state, lists, levels):
    """Partition the total force ``total`` [N] (all interactions, this state) into ``split[l]``,
    l = 0..top: the fine levels by :func:`level_forces` (``levels``: ``(pairs, members, classes)``),
    level 0 the rest (``total`` minus them); with ``uniform`` (one class) ``split[0] = total``.
    Returns the guards' ``(code, pedestrian, wall)``."""
    code = STABLE
    culprit = -1
    wall = -1
    split[0, :, :] = total
    if uniform:
        return code, culprit, wall
    n = total.shape[0]
    for lv in range(1, top + 1):
        split[lv, :, :] = 0.0
        c, p, w = level_forces(lv, split[lv], state, lists, levels)
        if c != STABLE and code == STABLE:
            code, culprit, wall = c, p, w
        for i in range(n):
            split[0, i, 0] -= split[lv, i, 0]
            split[0, i, 1] -= split[lv, i, 1]
    return code, culprit, wall


@njit(cache=True)
def classify(state, lists, options, cap, held, cls, member):
    """Classes, member levels and the level structures of the current state: ``(H, top, uniform,
    pairs, members, classes, stiff)`` (:func:`assign_classes`, :func:`level_pairs`, :func:`grouped_by`;
    ``stiff``: a pedestrian beyond the ladder, or -1), with the :data:`LocalOptions` ``options``
    (``safety``, ``dt_max``, ``max_level``) and the coarse step's ``cap`` [s];
    overlaps and contacts looked ahead over ``options.reclassify`` [s] (until the next
    classification) and :data:`HORIZON` coarse steps at the relative speeds.

    When the sub-cycled pairs would cost more than one uniform step of the finest class for
    everyone (the work model: a fine pair costs :data:`FINE_PAIR_COST` pairs of the full pass,
    ``2^l + 1`` times per coarse step at level l; a pedestrian's kicks, drift and own terms
    :data:`ROW_COST` per step of its member level; the full pass counted by the pairs within the
    cut-off), everyone takes the finest step instead: velocity Verlet at that step (a crowd in
    contact everywhere has nothing local to exploit)."""
    bodies, boundary, model = state.bodies, state.boundary, state.model
    safety, dt_max, max_level, interval = options.safety, options.dt_max, options.max_level, options.reclassify
    omega2, rate = contact_rates(bodies, lists, boundary, model, LOOKAHEAD, interval + HORIZON * cap)
    limits = pedestrian_limits(omega2, rate, bodies.active)
    big, top, stiff = assign_classes(limits, bodies.active, safety, dt_max, cap, max_level, held, cls)
    pairs, within = level_pairs(bodies, lists, cls, member, top, interval + HORIZON * big, model.cutoff)
    if top > 0:
        full = float(within)
        multi = full
        for lv in range(1, top + 1):
            multi += FINE_PAIR_COST * (2.0 ** lv + 1.0) * (pairs[0][lv + 1] - pairs[0][lv])
        rows = 0.0
        for i in range(cls.shape[0]):
            if bodies.active[i]:
                rows += 1.0
                multi += ROW_COST * 2.0 ** member[i]
        if multi > 2.0 ** top * (full + ROW_COST * rows):
            big *= 0.5 ** top
            top = 0
            for i in range(cls.shape[0]):
                cls[i] = 0
                if bodies.active[i]:
                    held[i] = big
            pairs, _ = level_pairs(bodies, lists, cls, member, top, interval + HORIZON * big, model.cutoff)
    for i in range(cls.shape[0]):
        if not bodies.active[i]:
            member[i] = 0
    return big, top, top == 0, pairs, grouped_by(member, top), grouped_by(cls, top), stiff


@njit(cache=True)
def top_speed(bodies, floor):
    """The largest active speed [m/s], at least ``floor``."""
    top = floor
    for i in range(bodies.x.shape[0]):
        if bodies.active[i]:
            s = math.sqrt(bodies.v[i, 0] ** 2 + bodies.v[i, 1] ** 2)
            top = max(top, s)
    return top


@njit(cache=True)
def coarse_cap(dt_max, skin, bodies, speed_floor):
    """The largest coarse step [s]: ``dt_max``, and a quarter ``skin`` [m] at the top speed (at
    least ``speed_floor`` [m/s])."""
    return min(dt_max, 0.25 * skin / top_speed(bodies, speed_floor))


#: the options of a local-time-stepping run (:func:`advance_local`): ``dt_max`` [s], ``safety``,
#: ``max_level``, ``reclassify`` [s], ``speed_floor`` [m/s] (:class:`sfm_env.stability.LocalSteps`)
LocalOptions = namedtuple("LocalOptions", ("dt_max", "safety", "max_level", "reclassify", "speed_floor"))
#: per coarse step of one call: its start ``t`` [s], coarse step ``h`` [s] and the active pedestrians
#: of each class ``counts`` (steps, levels)
StepRecord = namedtuple("StepRecord", ("t", "h", "counts"))

#: the state local time stepping carries from one call to the next (:func:`advance_local`), so that a
#: run made in many calls takes the steps of one call: ``cls``, ``member`` (N,) classes and member
#: levels, ``held`` (N,) the hysteresis' steps [s], ``split`` / ``next_split`` (levels, N, 2) the
#: force split [N], ``clock`` (4,): time of the last classification [s] (NaN: none yet), coarse
#: step H [s], finest level, one class (0/1); ``pairs``, ``members``, ``classes`` the level structures
LocalState = namedtuple("LocalState", ("cls", "member", "held", "split", "next_split", "clock", "pairs", "members",
                                       "classes"))


def new_local_state(n_pedestrians: int, max_level: int) -> LocalState:
    """The state of a run not classified yet (its first call classifies)."""
    n = n_pedestrians
    levels = np.zeros(2, np.int64)
    empty = np.empty(0, np.int64)
    order = np.arange(n, dtype=np.int64)
    ptr = np.array([0, n], np.int64)
    return LocalState(np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n), np.zeros((max_level + 1, n, 2)),
                      np.zeros((max_level + 1, n, 2)), np.array([np.nan, 0.0, 0.0, 1.0]),
                      (levels, empty, empty, np.empty(0)), (ptr, order), (ptr.copy(), order.copy()))


@njit(cache=True)
def advance_local(max_steps, t_end, t, stop_on_exit, engine, lists, options, state, forces_valid, record):
    """Coarse steps from ``t`` [s] until ``t >= t_end`` [s] (each a whole ladder step: the last one may
    end past ``t_end``) or ``max_steps`` of them, continuing the run ``state`` (:data:`LocalState`)
    of the engine's state ``engine`` (:class:`~.state.EngineState`, updated in place).

    ``options`` (:data:`LocalOptions`): ``dt_max`` [s] the largest coarse step (also at most a
    quarter skin at the top speed, which is at least ``speed_floor`` [m/s]); ``safety`` and
    ``max_level``: see :func:`assign_classes`; ``reclassify`` [s]: simulated time between two
    classifications (at least one coarse step; the look-ahead covers it). Nothing depends on
    ``t_end`` or ``max_steps`` but where the call returns: the classes, the classification times and
    the steps are those of one uninterrupted run, so a run made in calls of any length is bit for bit
    the same. ``forces_valid`` False: ``bodies.f`` and
    the split are recomputed for the current state first (the desire changed), without a new
    classification.
    Per coarse step q, the :data:`StepRecord` ``record`` gets its start ``t[q]`` [s], coarse step
    ``h[q]`` [s] and ``counts[q, c]`` the active pedestrians of class c.
    Returns ``(outcome, lists, pedestrian_steps, state)``: the :class:`~.state.Outcome` (steps,
    t [s], event, pedestrian, code, wall, rebuilds), the lists it left, the physics steps
    (one pedestrian advanced by one drift) and the run's new :data:`LocalState`.
    """
    bodies, desire, routes, boundary, exits, model, guards, upkeep = engine
    record_t, record_h, record_counts = record
    reclassify = options.reclassify
    n = bodies.x.shape[0]
    max_speed2 = guards.max_speed * guards.max_speed
    has_exits = exits.segments.shape[0] > 0
    bookkeeping = has_exits or routes.kind.shape[0] > routes.ptr.shape[0] - 1
    remove = exits.removal_distance >= 0.0
    has_walls = boundary.walls.shape[0] > 0
    half_skin2 = 0.25 * upkeep.skin * upkeep.skin
    rebuilds = 0
    physics_steps = 0
    cls = state.cls
    member = state.member
    held = state.held
    split = state.split
    next_split = state.next_split
    clock = state.clock
    pairs = state.pairs
    members = state.members
    classes = state.classes
    fresh = not clock[0] == clock[0]
    if fresh or not forces_valid:
        code, culprit, wall = compute_forces(engine, lists, None, True, 0.0)
        if code != STABLE:
            return Outcome(0, t, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists, physics_steps, state
    if fresh:
        cap = coarse_cap(options.dt_max, upkeep.skin, bodies, options.speed_floor)
        big, top, uniform, pairs, members, classes, stiff = classify(engine, lists, options, cap, held, cls,
                                                                     member)
        if stiff >= 0:
            return Outcome(0, t, EVENT_UNSTABLE, stiff, UNSTABLE_STIFF, -1, rebuilds), lists, physics_steps, state
        classified = t
    else:
        classified = clock[0]
        big = clock[1]
        top = int(clock[2])
        uniform = clock[3] > 0.0
    if fresh or not forces_valid:
        code, culprit, wall = split_forces(bodies.f, split, top, uniform, engine, lists,
                                           (pairs, members, classes))
        if code != STABLE:
            kept = LocalState(cls, member, held, split, next_split, _clock(clock, classified, big, top, uniform),
                              pairs, members, classes)
            return Outcome(0, t, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists, physics_steps, kept
    step = 0
    while step < max_steps:
        if not t < t_end:
            break
        if uniform and t + big - classified < reclassify:
            # one class: the plain velocity-Verlet loop (time_loop.advance, bit for bit the same steps)
            # for the steps of the stretch before its last one (that one, whose end is due for a new
            # classification, is the coarse step below); a margin of two steps is left to the
            # one-by-one steps, so that round-off in the estimate never runs past the stretch's end
            stretch = int((classified + reclassify - t) / big) - 2
            stretch = min(max(stretch, 1), max_steps - step, max(1, math.ceil((t_end - t) / big)))
            active = 0
            for i in range(n):
                if bodies.active[i]:
                    active += 1
            (done, t_new, event, culprit, code, wall, more), lists = advance(
                stretch, big, t, VELOCITY_VERLET, stop_on_exit, engine, lists, None)
            for q in range(done):
                record_t[step + q] = t + q * big
                record_h[step + q] = big
                record_counts[step + q, :] = 0
                record_counts[step + q, 0] = active
            t = t_new
            step += done
            rebuilds += more
            physics_steps += done * active
            split[0, :, :] = bodies.f  # F of this state (velocity Verlet keeps it)
            if event == TIME_LOOP_UNSTABLE or event == TIME_LOOP_EXIT:
                kept = LocalState(cls, member, held, split, next_split, _clock(clock, classified, big, top, uniform),
                                  pairs, members, classes)
                ended = EVENT_UNSTABLE if event == TIME_LOOP_UNSTABLE else EVENT_EXIT
                outcome = Outcome(step, t, ended, culprit, code, wall, rebuilds)
                return outcome, lists, physics_steps, kept
            continue
        record_t[step] = t
        record_h[step] = big
        record_counts[step, :] = 0
        for i in range(n):
            if bodies.active[i]:
                record_counts[step, cls[i]] += 1
        n_fine = 1 << top
        h_fine = big / n_fine
        member_ptr, member_order = members
        exited = 0
        for s in range(n_fine):
            # the openings: every level whose sub-step starts here (kicks commute; coarse first)
            for lv in range(top + 1):
                if s % (n_fine >> lv) == 0:
                    kick_members(lv, 0.5 * big * 0.5 ** lv, split[lv], bodies, members, False, max_speed2)
            # the drifts: each pedestrian by its member level's step, at the start of its sub-step
            need_rebuild = False
            for m in range(top + 1):
                span = n_fine >> m
                if s % span != 0:
                    continue
                h = big * 0.5 ** m
                t_new = t + (s + span) * h_fine
                for q in range(member_ptr[m], member_ptr[m + 1]):
                    u = member_order[q]
                    if not bodies.active[u]:
                        continue
                    old_x = bodies.x[u, 0]
                    old_y = bodies.x[u, 1]
                    px, py, strayed = drifted(old_x, old_y, bodies.v[u, 0], bodies.v[u, 1], h, True,
                                              upkeep.x_ref[u, 0], upkeep.x_ref[u, 1], half_skin2, boundary.period)
                    bodies.x[u, 0] = px
                    bodies.x[u, 1] = py
                    need_rebuild = need_rebuild or strayed
                    physics_steps += 1
                    if has_walls:
                        wx = wrap(px, boundary.period)
                        for k in range(lists.wall_ptr[u], lists.wall_ptr[u + 1]):
                            w = lists.wall_index[k]
                            if crosses_wall(wx, py, h * bodies.v[u, 0], h * bodies.v[u, 1], w, bodies.radius[u],
                                            boundary):
                                outcome = Outcome(step, t + (s + 1) * h_fine, EVENT_UNSTABLE, u, WALL_CROSSING, w,
                                                  rebuilds)
                                return outcome, lists, physics_steps, state
                    if bookkeeping:
                        exited += bookkeep_one(u, px, py, old_x, old_y, t_new, routes, exits, boundary.period)
            if need_rebuild:  # the level structures name pedestrians, not list slots: they stay valid
                lists = rebuild(bodies, boundary, model, upkeep, 0)
                rebuilds += 1
            if s == n_fine - 1:
                break
            # the closings of the fine levels whose sub-step ends here (fine first)
            for lv in range(top, 0, -1):
                if (s + 1) % (n_fine >> lv) != 0:
                    continue
                code, culprit, wall = level_forces(lv, split[lv], engine, lists, (pairs, members, classes))
                fast = kick_members(lv, 0.5 * big * 0.5 ** lv, split[lv], bodies, members, True, max_speed2)
                if code == STABLE and fast >= 0:
                    code, culprit, wall = UNSTABLE_SPEED, fast, -1
                if code != STABLE:
                    outcome = Outcome(step, t + (s + 1) * h_fine, EVENT_UNSTABLE, culprit, code, wall, rebuilds)
                    return outcome, lists, physics_steps, state
        # the coarse end: every level closes; evacuees leave first
        removed = has_exits and remove and remove_evacuees(bodies, exits)
        if removed:
            lists = rebuild(bodies, boundary, model, upkeep, 0)
            rebuilds += 1
        t_next = t + big
        code, culprit, wall = compute_forces(engine, lists, None, True, 0.0)
        if code == STABLE:
            code, culprit, wall = split_forces(bodies.f, split, top, uniform, engine, lists,
                                               (pairs, members, classes))
        if code != STABLE:
            return Outcome(step + 1, t_next, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists, physics_steps, state
        # the next step's classes and split, from the same forces (velocities before the closing kicks):
        # a new classification every `reclassify` seconds, after a removal and when the crowd got
        # faster (a smaller cap); in between the same classes, levels and split (the split just
        # computed serves the opening)
        old_top = top
        old_members = members
        cap = coarse_cap(options.dt_max, upkeep.skin, bodies, options.speed_floor)
        renew = t_next - classified >= reclassify or removed or cap < big
        if renew:
            classified = t_next
            old_pairs = pairs
            old_classes = classes
            big_next, top, uniform, pairs, members, classes, stiff = classify(
                engine, lists, options, cap, held, cls, member)
            if stiff >= 0:
                outcome = Outcome(step + 1, t_next, EVENT_UNSTABLE, stiff, UNSTABLE_STIFF, -1, rebuilds)
                return outcome, lists, physics_steps, state
            if top == old_top and same_structure(pairs, members, classes, old_pairs, old_members, old_classes):
                renew = False  # the same split: the one just computed serves the opening
            else:
                code, culprit, wall = split_forces(bodies.f, next_split, top, uniform, engine, lists,
                                                   (pairs, members, classes))
        else:
            big_next = big
        fast = -1
        for lv in range(old_top, -1, -1):
            first = kick_members(lv, 0.5 * big * 0.5 ** lv, split[lv], bodies, old_members, True, max_speed2)
            if fast < 0:
                fast = first
        if code == STABLE and fast >= 0:
            code, culprit, wall = UNSTABLE_SPEED, fast, -1
        t = t_next
        big = big_next
        if renew:
            split, next_split = next_split, split
        step += 1
        if code != STABLE:
            return Outcome(step, t, EVENT_UNSTABLE, culprit, code, wall, rebuilds), lists, physics_steps, state
        if exited > 0 and stop_on_exit:
            kept = LocalState(cls, member, held, split, next_split, _clock(clock, classified, big, top, uniform),
                              pairs, members, classes)
            return Outcome(step, t, EVENT_EXIT, -1, STABLE, -1, rebuilds), lists, physics_steps, kept
    kept = LocalState(cls, member, held, split, next_split, _clock(clock, classified, big, top, uniform),
                      pairs, members, classes)
    return Outcome(step, t, EVENT_NONE, -1, STABLE, -1, rebuilds), lists, physics_steps, kept


@njit(cache=True)
def _clock(clock, classified, big, top, uniform):
    """The ``clock`` of a :data:`LocalState`, written in place and returned."""
    clock[0] = classified
    clock[1] = big
    clock[2] = top
    clock[3] = 1.0 if uniform else 0.0
    return clock
