"""Serial or on several cores: the one place that chooses, for every kernel of a step that has both
forms - the force pass, the kick and drift, velocity Verlet's closing kick (with the next step's
opening on several cores) and the neighbour-list build.

``partial`` is None for the serial kernels (:func:`.forces.total_forces`, :mod:`.motion`,
:func:`.neighbors.build_neighbor_list`) or the ``(blocks, 0)`` token of the parallel ones
(:mod:`.parallel`: the force pass equal to round-off, the rest identical). Both import the same row
kernels; neither imports the other. ``state`` is the :class:`~.state.EngineState`.
"""
from __future__ import annotations

from numba import njit

from .forces import STABLE, total_forces
from .geometry import BORROWING
from .motion import kick_drift_rows, kick_rows
from .neighbors import build_neighbor_list
from .parallel import build_neighbor_list_parallel, forces_kick_drift_parallel, kick_drift_parallel, \
    total_forces_parallel


@njit(cache=True, inline="always")
def compute_forces(state, lists, partial, dissipative, crossing_dt):
    """F into ``state.bodies.f`` [N]: every term (``dissipative`` True) or the conservative ones only
    (the split integrators). ``crossing_dt`` > 0 [s]: check the drift that led here for wall
    crossings. Returns ``(code, pedestrian, wall)`` of the guards. (Inlined: a call that passes
    the whole state costs its ~40 arrays' reference counts, a fixed cost a sparse scene's pass felt.)"""
    if partial is not None:
        return total_forces_parallel(state.bodies, state.desire, state.routes, state.boundary, state.model,
                                     state.guards, lists, partial, dissipative, crossing_dt)
    return total_forces(state.bodies, state.desire, state.routes, state.boundary, state.model, state.guards, lists,
                        dissipative, crossing_dt)


@njit(cache=True)
def kick_and_drift(bodies, h, dt, check_speed, max_speed2, drift, partial):
    """Kick by ``h`` [s] and drift by ``dt`` [s] every active pedestrian (the :data:`~.motion.Drift`
    ``drift``: old positions, half-skin check, periodic wrap); returns ``(first too fast or -1,
    anyone moved half a skin)``."""
    if partial is not None:
        return kick_drift_parallel(partial.shape[0], bodies, h, dt, check_speed, max_speed2, drift)
    return _kick_and_drift_serial(bodies, h, dt, check_speed, max_speed2, drift)


@njit(**BORROWING)
def _kick_and_drift_serial(bodies, h, dt, check_speed, max_speed2, drift):
    """:func:`kick_and_drift` on one core (borrowing the records' arrays: no reference counting)."""
    return kick_drift_rows(0, bodies.x.shape[0], bodies, h, dt, check_speed, max_speed2, drift)


@njit(cache=True, inline="always")
def forces_and_closing_kick(state, lists, partial, dt, max_speed2, open_next, drift):
    """Velocity Verlet's close: the forces of the new positions (wall crossings of the drift of
    ``dt`` [s] checked), the closing half kick and, on several cores with ``open_next``, already the
    next step's opening (:func:`.parallel.forces_kick_drift_parallel`). Returns ``(code, pedestrian,
    wall, first too fast after the kick, opened, moved)``."""
    if partial is not None:
        next_drift = dt if open_next else 0.0
        return forces_kick_drift_parallel(state, lists, partial, dt, 0.5 * dt, max_speed2, next_drift, drift)
    code, culprit, wall = compute_forces(state, lists, None, True, dt)
    bodies = state.bodies
    first = kick_rows(0, bodies.x.shape[0], bodies.v, bodies.f, bodies.mass, bodies.active, 0.5 * dt,
                      code == STABLE, max_speed2)
    return code, culprit, wall, first, False, False


@njit(cache=True)
def build_lists(x, active, reach, boundary, blocks):
    """The :class:`~.state.NeighborLists` of ``x`` (wrapped) within ``reach`` [m] (walls too):
    serially, or with ``blocks`` > 0 on several cores in that many blocks (the identical list, with
    the parallel force pass's inverted list and buffers)."""
    thickness = boundary.props[:, 3]
    if blocks > 0:
        return build_neighbor_list_parallel(x, active, reach, boundary.period, boundary.walls, thickness, reach,
                                            blocks)
    return build_neighbor_list(x, active, reach, boundary.period, boundary.walls, thickness, reach)
