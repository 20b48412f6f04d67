"""The force sum and Verlet's kicks on several cores (numba ``prange``), **bit for bit the serial
kernel's**, whatever the number of cores.

Same physics as :func:`sfm_env.kernels.forces.total_forces` (the same row kernels, hence the
same :func:`interaction_force`)::

    F_i = m_i (v_d,i e_i - v_i)/tau + sum_j f_ij + sum_W f_iW        [N]

in two parallel loops over ``blocks`` contiguous row ranges of about equal work
(:func:`balanced_bounds`, from the neighbour lists alone). The first runs the serial kernel's rows
on each block (:func:`block_forces`: desire, pairs, walls - the row kernels in ``store`` mode, their
buffers in the :class:`~.state.NeighborLists` of an ``incoming`` build): every row whose force takes
shares from its own block only is finished there, in the serial order; a share for a later block,
or for a *boundary row* (one that also takes shares from rows before its block), is stored in its
list slot instead. The second finishes the boundary rows from the stored forces, in the serial
order again (:func:`~.forces.finish_boundary_rows`: through the inverted list). So every force
gets exactly the serial kernel's additions in its order: no bit depends on the block count or on
which thread ran what, and the second loop touches the few rows near the blocks' edges.

In the velocity-Verlet time loop the second loop also kicks its rows and, when the step goes on,
opens the next step (kick and drift, :func:`forces_kick_drift_parallel`): two parallel regions
per step. Inside a ``parallel=True`` function numba makes every array expression or allocation a
parallel region of its own (~1.5-2 us each, more than the work at N of a few thousand), so the
kernels here allocate and reduce through small serial helpers.
"""
from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from ..errors import InvalidParameter

from .forces import (STABLE, WALL_CROSSING, clear_rows, desire_force_rows, finish_boundary_rows,
                     store_pair_force_rows, store_wall_force_rows)
from .geometry import sort_into_cells
from .indexing import row
from .motion import close_and_open_rows, kick_drift_rows, undo_opening_rows
from .neighbors import finished_lists, prefix_sum, pair_rows, wall_rows


# Helpers called from the ``parallel=True`` kernels below: there numba turns every array
# expression and allocation (``np.zeros``, ``a.sum()``, ``a.any()``) into a parallel region of its
# own, whose start (~1.5-2 us) cost more than the work; inside these plain kernels they stay loops.
@njit(cache=True)
def int_zeros(k):
    """``np.zeros(k, np.int64)``, allocated serially."""
    return np.zeros(k, np.int64)


@njit(cache=True)
def bool_zeros(k):
    """``np.zeros(k, np.bool_)``, allocated serially."""
    return np.zeros(k, np.bool_)


@njit(cache=True)
def lowest_found(firsts):
    """The first entry >= 0 of the blocks' lowest offending indices (blocks in row order), else -1."""
    for first in firsts:
        if first >= 0:
            return first
    return -1


@njit(cache=True)
def any_true(flags):
    """Whether any entry of a short bool array is True (serially)."""
    for flag in flags:
        if flag:
            return True
    return False


#: relative costs of the force pass's work items, for cutting it into blocks of equal work
#: (measured single-thread at rho = 7: ~8.7 ns per listed pair, ~4.5 ns per pedestrian for the
#: desire and the row overhead, ~25 ns per listed wall)
PAIR_WEIGHT = 2
ROW_WEIGHT = 1
WALL_WEIGHT = 6


@njit(cache=True, inline="always")
def work_before(r, ptr, wall_ptr):
    """Work of the force-pass rows ``i < r`` in units of :data:`ROW_WEIGHT` (monotonic in r)."""
    return PAIR_WEIGHT * ptr[r] + ROW_WEIGHT * r + WALL_WEIGHT * wall_ptr[r]


@njit(cache=True)
def balanced_bounds(ptr, wall_ptr, blocks):
    """Row bounds ``bounds[0] = 0 <= ... <= bounds[blocks] = N`` cutting the force pass into
    ``blocks`` contiguous row ranges of about equal work (:func:`work_before`; listed pairs
    dominate). Depends only on the neighbour lists, never on thread timing: deterministic."""
    n = ptr.shape[0] - 1
    all_work = work_before(n, ptr, wall_ptr)
    bounds = np.empty(blocks + 1, np.int64)
    bounds[0] = 0
    bounds[blocks] = n
    for b in range(1, blocks):
        goal = b * all_work // blocks
        lo = bounds[b - 1]  # smallest r >= lo with work_before(r) >= goal
        hi = n
        while lo < hi:
            mid = (lo + hi) // 2
            if work_before(mid, ptr, wall_ptr) < goal:
                lo = mid + 1
            else:
                hi = mid
        bounds[b] = lo
    return bounds


@njit(cache=True, parallel=True)
def block_forces(bodies, desire, routes, boundary, model, guards, lists, blocks, dissipative, crossing_dt):
    """The parallel pass's first half: block b (rows ``bounds[b] <= i < bounds[b + 1]``, of about
    equal work) runs the serial kernel's rows (desire, pairs, walls) in ``store`` mode: its rows'
    forces are finished but the boundary rows', whose shares are stored (see the module).

    Returns ``(bounds, code, pedestrian, wall)``: the guards as the serial kernel's (a pair overlap
    before a wall's, a wall crossing before a wall overlap, the lowest pedestrian index within each
    kind; ``dissipative``, ``crossing_dt`` as for :func:`~.forces.total_forces`).
    """
    if lists.in_ptr.shape[0] != bodies.x.shape[0] + 1:
        raise ValueError("the parallel force pass needs neighbour lists built for it (incoming=True: "
                         "kernels.neighbors.finished_lists)")
    bounds = balanced_bounds(lists.ptr, lists.wall_ptr, blocks)
    has_walls = boundary.walls.shape[0] > 0
    pair_code = int_zeros(blocks)
    pair_culprit = int_zeros(blocks)
    wall_code = int_zeros(blocks)
    wall_culprit = int_zeros(blocks)
    wall_hit = int_zeros(blocks)
    f = bodies.f
    for b in prange(blocks):
        start = bounds[b]
        stop = bounds[b + 1]
        if dissipative:
            desire_force_rows(start, stop, bodies, f, desire, routes, model.tau)  # overwrites its rows
        else:
            clear_rows(start, stop, f)
        pair_code[b], pair_culprit[b] = store_pair_force_rows(start, stop, bodies, f, lists, model, guards,
                                                              dissipative)
        if has_walls:
            wall_code[b], wall_culprit[b], wall_hit[b] = store_wall_force_rows(
                start, stop, bodies, f, lists, boundary, model, crossing_dt, dissipative)
    for b in range(blocks):
        if pair_code[b] != STABLE:
            return bounds, pair_code[b], pair_culprit[b], -1
    for b in range(blocks):
        if wall_code[b] == WALL_CROSSING:
            return bounds, wall_code[b], wall_culprit[b], wall_hit[b]
    for b in range(blocks):
        if wall_code[b] != STABLE:
            return bounds, wall_code[b], wall_culprit[b], wall_hit[b]
    return bounds, STABLE, -1, -1


@njit(cache=True, parallel=True)
def total_forces_parallel(bodies, desire, routes, boundary, model, guards, lists, partial, dissipative, crossing_dt):
    """F = desire + pairs + walls into ``bodies.f`` [N] on ``partial.shape[0]`` blocks (``lists``
    built with ``incoming``): :func:`block_forces`, then the sums in the serial order. Returns
    ``(code, pedestrian, wall)`` of the guards, as the serial kernel does."""
    blocks = partial.shape[0]
    bounds, code, culprit, wall = block_forces(bodies, desire, routes, boundary, model, guards, lists, blocks,
                                               dissipative, crossing_dt)
    for b in prange(blocks):
        finish_boundary_rows(bounds[b], bounds[b + 1], bodies, desire, routes, lists, model.tau, dissipative)
    return code, culprit, wall


@njit(cache=True)
def forces_kick_drift_parallel(state, lists, partial, crossing_dt, h, max_speed2, dt, drift):
    """Velocity Verlet's middle on several cores: the forces (:func:`total_forces_parallel`), the
    closing half kick ``v += h F/m`` [m/s] of each row as its force is summed and, when ``dt`` > 0
    [s], already the next step's opening kick and drift ``x += dt v`` [m]
    (:func:`~sfm_env.kernels.motion.close_and_open_rows`: one parallel region fewer per step,
    every core updates the rows whose forces it summed).

    ``state``: the :class:`~.state.EngineState` (unpacked here: numba's parallel regions cannot
    take a record of records). The next step is opened only if the step is sound: after an overlap
    or a wall crossing (code) it is not; if any kicked speed exceeds ``sqrt(max_speed2)`` [m/s] the
    opening is taken back (to round-off) so that the caller reports the step's end state.
    ``drift``: the :data:`~.motion.Drift` of the opening (old positions, half-skin check).
    ``crossing_dt``: the drift that led to ``x`` (wall crossings, as for
    :func:`total_forces_parallel`). Returns ``(code, pedestrian, wall, first_fast, opened, moved)``:
    the guards, the lowest active index too fast after the closing kick (-1: none), whether the next
    step was opened and, if so, whether anyone moved half a skin.
    """
    bodies = state.bodies
    blocks = partial.shape[0]
    bounds, code, culprit, wall = block_forces(bodies, state.desire, state.routes, state.boundary, state.model,
                                               state.guards, lists, blocks, True, crossing_dt)
    opening = dt > 0.0 and code == STABLE
    firsts, moved = _close_and_open_blocks(bounds, bodies, state.desire, state.routes, lists, state.model.tau, h,
                                           dt if opening else 0.0, max_speed2, drift)
    first_fast = lowest_found(firsts)
    if first_fast >= 0 and opening:  # back to the step's end: the caller reports it unstable
        undo_opening_rows(0, bodies.x.shape[0], bodies.x, bodies.v, bodies.f, bodies.mass, bodies.active, h, dt,
                          drift.period)
    opened = opening and first_fast < 0
    return code, culprit, wall, first_fast, opened, opened and any_true(moved)


@njit(cache=True, parallel=True)
def _close_and_open_blocks(bounds, bodies, desire, routes, lists, tau, h, dt, max_speed2, drift):
    """:func:`forces_kick_drift_parallel`'s second region: per block of rows the boundary rows'
    forces (:func:`~.forces.finish_boundary_rows`), the closing kick and, when ``dt`` > 0 [s], the
    opening (:func:`~sfm_env.kernels.motion.close_and_open_rows`). Returns the blocks' lowest
    too-fast rows and whether each moved half a skin."""
    blocks = bounds.shape[0] - 1
    firsts = int_zeros(blocks)
    moved = bool_zeros(blocks)
    for b in prange(blocks):
        finish_boundary_rows(bounds[b], bounds[b + 1], bodies, desire, routes, lists, tau, True)
        firsts[b], moved[b] = close_and_open_rows(bounds[b], bounds[b + 1], bodies, h, dt, dt > 0.0, max_speed2,
                                                  drift)
    return firsts, moved


@njit(cache=True, parallel=True)
def build_neighbor_list_parallel(x, active, reach, period, walls, thickness, wall_reach, blocks):
    """:func:`~sfm_env.kernels.neighbors.build_neighbor_list` with its row passes (count, fill; pairs
    and walls) in ``blocks`` blocks on several cores: the identical list, built with ``incoming``
    for the parallel force pass (the cell sort, the prefix sums and the inversion stay serial, O(N))."""
    n = x.shape[0]
    cells = sort_into_cells(x, active, reach, period)
    ptr = int_zeros(n + 1)
    empty = np.empty(0, np.int64)
    for b in prange(blocks):
        pair_rows(False, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells,
                  (ptr, empty, empty, np.empty(0)))
    pos = prefix_sum(ptr)
    index = np.empty(ptr[n], np.int64)
    shift = np.empty(ptr[n], np.float64)
    for b in prange(blocks):
        pair_rows(True, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells, (ptr, pos, index, shift))
    wall_ptr = int_zeros(n + 1)
    for b in prange(blocks):
        wall_rows(False, b * n // blocks, (b + 1) * n // blocks, x, active, walls, thickness, wall_reach,
                  (wall_ptr, empty, empty))
    wall_pos = prefix_sum(wall_ptr)
    wall_index = np.empty(wall_ptr[n], np.int64)
    for b in prange(blocks):
        wall_rows(True, b * n // blocks, (b + 1) * n // blocks, x, active, walls, thickness, wall_reach,
                  (wall_ptr, wall_pos, wall_index))
    return finished_lists(ptr, index, shift, wall_ptr, wall_index, True)


def scratch_for(n_pedestrians: int, blocks: int) -> np.ndarray:
    """The ``(blocks, 0)`` token that selects the parallel kernel with that many blocks (its buffers
    live in the neighbour lists, built with ``incoming``: :func:`~.neighbors.finished_lists`)."""
    return np.zeros((blocks, 0))


#: below this much force-pass work (:func:`work_before` of all rows: listed pairs, pedestrians and
#: listed walls) ``parallel="auto"`` uses the serial kernel: two parallel regions per step cost a
#: few microseconds. Measured on the 2-core dev machine, idle, corridors, serial and parallel timed
#: in alternation (benchmarks/scaling.py --parallel, docs/performance.md), parallel/serial speed-up
#: against work: rho = 1: 1352 (N = 616): 0.89, 4564 (2000): 1.24, 11504 (5000): 1.48; rho = 7:
#: ~5000 (N = 225): 0.97-1.17, 21008 (1000): 1.60-1.63. The same threshold fits both densities.
BREAK_EVEN_WORK = 4000
#: scratch blocks per thread: one, since the blocks are cut to equal work (:func:`balanced_bounds`)
BLOCKS_PER_THREAD = 1


def force_scratch(*, parallel, n_pedestrians: int, lists=None):
    """Scratch for :func:`total_forces_parallel`, or None where the serial kernel is to be used.

    ``parallel``: True, False or ``"auto"``: parallel when numba has more than one thread and the
    force pass of the neighbour ``lists`` (required then) holds at least :data:`BREAK_EVEN_WORK`.
    The block count is fixed here, so a simulation's results never depend on how the threads are
    scheduled.
    """
    if parallel not in (True, False, "auto"):
        raise InvalidParameter(f"parallel must be True, False or 'auto', got {parallel!r}")
    threads = numba.get_num_threads()
    if parallel == "auto":
        if lists is None:
            raise InvalidParameter("parallel='auto' needs the neighbour lists to weigh the force pass")
        parallel = threads > 1 and work_before(n_pedestrians, lists.ptr, lists.wall_ptr) >= BREAK_EVEN_WORK
    if not parallel:
        return None
    return scratch_for(n_pedestrians, BLOCKS_PER_THREAD * threads)


@njit(cache=True, parallel=True)
def kick_drift_parallel(blocks, bodies, h, dt, check_speed, max_speed2, drift):
    """:func:`~sfm_env.kernels.motion.kick_drift_rows` over all pedestrians in ``blocks`` row blocks
    of equal size (the first step of a time-loop call; later ones are opened inside the force
    pass); the same result."""
    n = bodies.x.shape[0]
    firsts = int_zeros(blocks)
    moved = bool_zeros(blocks)
    for b in prange(blocks):
        firsts[b], moved[b] = kick_drift_rows(b * n // blocks, (b + 1) * n // blocks, bodies, h, dt, check_speed,
                                              max_speed2, drift)
    return lowest_found(firsts), any_true(moved)
