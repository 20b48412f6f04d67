"""The force sum and Verlet's kicks on several cores (numba ``prange``), equal to the serial
kernel to round-off.

Same physics as :func:`sfm_env.kernels.forces.total_forces` (the same row kernels, hence the
same :func:`interaction_force`)::

    F_i = m_i (v_d,i e_i - v_i)/tau + sum_j f_ij + sum_W f_iW        [N]

Race-free and deterministic: the pedestrians are cut into ``blocks`` contiguous row ranges of
about equal work (:func:`balanced_bounds`, from the neighbour lists alone). Block b puts the
desire and wall forces of its rows and every pair force of its list rows (Newton's third law, one
evaluation per pair) into its own buffer ``partial[b]`` (:func:`block_forces`); a second parallel
loop then sums, for block b's rows, ``partial[b] + partial[b - 1] + ...`` in that fixed order,
clearing the buffers as it reads them (:func:`sum_block_rows`). Which thread runs which block
never changes a single bit, so results are identical run to run for a given ``blocks``; against
the serial kernel they differ only in the order of the additions.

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

from .forces import STABLE, add_pair_force_rows, add_wall_force_rows, clear_rows, desire_force_rows
from .geometry import FASTMATH, sort_into_cells
from .indexing import row
from .motion import close_and_open_rows, kick_drift_rows, undo_opening_rows
from .neighbors import prefix_sum, pair_rows, wall_rows
from .state import NeighborLists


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


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def block_forces(bodies, desire, routes, boundary, model, guards, lists, partial, dissipative, crossing_dt):
    """The parallel force pass: block b (rows ``bounds[b] <= i < bounds[b + 1]``, of about equal
    work) puts the desire and wall forces of its rows and every pair force of its list rows (both
    shares, Newton's third law) into its own buffer ``partial[b]`` (all zeros on entry).

    Returns ``(bounds, reach, code, pedestrian, wall)``: block b touched buffer rows ``bounds[b] <= i <
    reach[b]`` only (its rows and their partners j > i; with spatially ordered indices little more
    than the block); the guards as the serial kernel's (a pair overlap before a wall's, the lowest
    pedestrian index within each kind; ``dissipative``, ``crossing_dt`` as for
    :func:`~.forces.total_forces`).
    """
    blocks = partial.shape[0]
    bounds = balanced_bounds(lists.ptr, lists.wall_ptr, blocks)
    has_walls = boundary.walls.shape[0] > 0
    pair_code = int_zeros(blocks)
    pair_culprit = int_zeros(blocks)
    wall_code = int_zeros(blocks)
    wall_culprit = int_zeros(blocks)
    wall_hit = int_zeros(blocks)
    reach = int_zeros(blocks)
    for b in prange(blocks):
        start = bounds[b]
        stop = bounds[b + 1]
        buffer = partial[b]
        if dissipative:
            desire_force_rows(start, stop, bodies, buffer, desire, routes, model.tau)  # overwrites its rows
        else:
            clear_rows(start, stop, buffer)
        if has_walls:
            wall_code[b], wall_culprit[b], wall_hit[b] = add_wall_force_rows(
                start, stop, bodies, buffer, lists, boundary, model, crossing_dt, dissipative)
        pair_code[b], pair_culprit[b], reach[b] = add_pair_force_rows(start, stop, bodies, buffer, lists, model,
                                                                      guards, dissipative)
    for b in range(blocks):
        if pair_code[b] != STABLE:
            return bounds, reach, pair_code[b], pair_culprit[b], -1
    for b in range(blocks):
        if wall_code[b] != STABLE:
            return bounds, reach, wall_code[b], wall_culprit[b], wall_hit[b]
    return bounds, reach, STABLE, -1, -1


@njit(cache=True, fastmath=FASTMATH)
def sum_block_rows(b, f, partial, bounds, reach):
    """``f_i = sum_c partial[c, i]`` for block b's rows ``bounds[b] <= i < bounds[b + 1]``, over the
    blocks c <= b that touched row i, in the fixed order c = b, b - 1, ... (the same bits whichever
    thread runs what); the buffers' rows are cleared as they are read (vector loops)."""
    start = bounds[b]
    stop = bounds[b + 1]
    own = partial[b]
    for i in range(start, stop):
        u = row(i)
        f[u, 0] = own[u, 0]
        f[u, 1] = own[u, 1]
        own[u, 0] = 0.0
        own[u, 1] = 0.0
    for c in range(b - 1, -1, -1):
        earlier = partial[c]
        for i in range(start, min(stop, reach[c])):
            u = row(i)
            f[u, 0] += earlier[u, 0]
            f[u, 1] += earlier[u, 1]
            earlier[u, 0] = 0.0
            earlier[u, 1] = 0.0


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def total_forces_parallel(bodies, desire, routes, boundary, model, guards, lists, partial, dissipative, crossing_dt):
    """F = desire + pairs + walls into ``bodies.f`` [N] using ``partial`` (blocks, N, 2) as scratch,
    which must be all zeros on entry and is left so: :func:`block_forces`, then the block sums.
    Returns ``(code, pedestrian, wall)`` of the guards, as the serial kernel does."""
    bounds, reach, code, culprit, wall = block_forces(bodies, desire, routes, boundary, model, guards, lists, partial,
                                                      dissipative, crossing_dt)
    f = bodies.f
    for b in prange(partial.shape[0]):
        sum_block_rows(b, f, partial, bounds, reach)
    return code, culprit, wall


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def forces_kick_drift_parallel(bodies, desire, routes, boundary, model, guards, lists, partial, crossing_dt, h,
                               max_speed2, dt, x_old, keep_old, x_ref, half_skin2):
    """Velocity Verlet's middle on several cores: the forces (:func:`total_forces_parallel`), the
    closing half kick ``v += h F/m`` [m/s] of each row as its force is summed and, when ``dt`` > 0
    [s], already the next step's opening kick and drift ``x += dt v`` [m]
    (:func:`~sfm_env.kernels.motion.close_and_open_rows`: one parallel region fewer per step,
    every core updates the rows whose forces it summed).

    The next step is opened only if the step is sound: after an overlap (code) it is not; if any
    kicked speed exceeds ``sqrt(max_speed2)`` [m/s] the opening is taken back (to round-off) so
    that the caller reports the step's end state. ``x_old`` gets the positions before the drift
    when ``keep_old``. ``crossing_dt``: the drift that led to ``x`` (wall crossings, as for
    :func:`total_forces_parallel`). Returns ``(code, pedestrian, wall, first_fast, opened, moved)``: the
    guards, the lowest active index too fast after the closing kick (-1: none), whether the next
    step was opened and, if so, whether anyone is now farther than ``sqrt(half_skin2)`` [m] from
    ``x_ref``.
    """
    bounds, reach, code, culprit, wall = block_forces(bodies, desire, routes, boundary, model, guards, lists, partial,
                                                      True, crossing_dt)
    x = bodies.x
    v = bodies.v
    f = bodies.f
    mass = bodies.mass
    active = bodies.active
    blocks = partial.shape[0]
    opening = dt > 0.0 and code == STABLE
    firsts = int_zeros(blocks)
    moved = bool_zeros(blocks)
    for b in prange(blocks):
        sum_block_rows(b, f, partial, bounds, reach)
        firsts[b], moved[b] = close_and_open_rows(bounds[b], bounds[b + 1], x, v, f, mass, active, h, dt, opening,
                                                  max_speed2, x_old, keep_old, x_ref, half_skin2)
    first_fast = lowest_found(firsts)
    if first_fast >= 0 and opening:  # back to the step's end: the caller reports it unstable
        undo_opening_rows(0, x.shape[0], x, v, f, mass, active, h, dt)
    opened = opening and first_fast < 0
    return code, culprit, wall, first_fast, opened, opened and any_true(moved)


@njit(cache=True, parallel=True)
def build_neighbor_list_parallel(x, active, reach, period, walls, thickness, wall_reach, blocks):
    """:func:`~sfm_env.kernels.neighbors.build_neighbor_list` with its row passes (count, fill; pairs
    and walls) in ``blocks`` blocks on several cores: the identical list (the cell sort and the
    prefix sums stay serial, O(N))."""
    n = x.shape[0]
    cells = sort_into_cells(x, active, reach, period)
    ptr = int_zeros(n + 1)
    empty = np.empty(0, np.int64)
    for b in prange(blocks):
        pair_rows(False, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells, ptr, empty, empty,
                  np.empty(0))
    pos = prefix_sum(ptr)
    index = np.empty(ptr[n], np.int64)
    shift = np.empty(ptr[n], np.float64)
    for b in prange(blocks):
        pair_rows(True, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells, ptr, pos, index, shift)
    wall_ptr = int_zeros(n + 1)
    for b in prange(blocks):
        wall_rows(False, b * n // blocks, (b + 1) * n // blocks, x, active, walls, thickness, wall_reach, wall_ptr, empty,
                  empty)
    wall_pos = prefix_sum(wall_ptr)
    wall_index = np.empty(wall_ptr[n], np.int64)
    for b in prange(blocks):
        wall_rows(True, b * n // blocks, (b + 1) * n // blocks, x, active, walls, thickness, wall_reach, wall_ptr,
                  wall_pos, wall_index)
    return NeighborLists(ptr, index, shift, wall_ptr, wall_index)


def scratch_for(n_pedestrians: int, blocks: int) -> np.ndarray:
    """The ``(blocks, N, 2)`` scratch array :func:`total_forces_parallel` needs."""
    return np.zeros((blocks, n_pedestrians, 2))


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


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def kick_drift_parallel(blocks, x, v, f, mass, active, h, dt, check_speed, max_speed2, x_old, keep_old, x_ref,
                        half_skin2):
    """:func:`~sfm_env.kernels.motion.kick_drift_rows` over all pedestrians in ``blocks`` row blocks
    of equal size (the first step of a time-loop call; later ones are opened inside the force
    pass); the same result."""
    n = x.shape[0]
    firsts = int_zeros(blocks)
    moved = bool_zeros(blocks)
    for b in prange(blocks):
        firsts[b], moved[b] = kick_drift_rows(b * n // blocks, (b + 1) * n // blocks, x, v, f, mass, active, h, dt,
                                              check_speed, max_speed2, x_old, keep_old, x_ref, half_skin2)
    return lowest_found(firsts), any_true(moved)
