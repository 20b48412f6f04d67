"""The force sum on several cores (numba ``prange``), equal to the serial kernel to round-off.

Same physics as :func:`sfm_env.kernels.forces.total_forces` (the same row kernels, hence the
same :func:`interaction_force`)::

    F_i = m_i (v_d,i e_i - v_i)/tau + sum_j f_ij + sum_W f_iW        [N]

Race-free and deterministic: the pedestrians are cut into ``blocks`` fixed index ranges; block
b walks the half neighbour list of its rows and adds every pair force (Newton's third law, one
evaluation per pair) into its own buffer ``partial[b]`` (only rows from its first to its largest
partner are touched). A second parallel loop over i then sums ``desire_i + sum_b partial[b, i] +
walls_i`` in the fixed order b = 0, 1, ... Which thread runs
which block never changes a single bit, so results are identical run to run for a given
``blocks``; against the serial kernel they differ only in the order of the additions.
"""
from __future__ import annotations

import numba
import numpy as np
from numba import njit, prange

from ..errors import InvalidParameter

from .forces import STABLE, add_pair_force_rows, add_wall_force_rows, desire_force_rows
from .interactions import FASTMATH
from .neighbors import prefix_sum, pair_rows, sort_into_cells, wall_rows


@njit(cache=True, fastmath=FASTMATH, parallel=True)
def total_forces_parallel(x, v, f, radius, mass, active, desired_speed, heading_mode, heading_cos, heading_sin,
                          route_ptr, route_kind, route_a, route_b, stage, walls, projection, period, model,
                          min_distance_fraction, lists, partial):
    """F = desire + pairs + walls into ``f`` [N] using ``partial`` (blocks, N, 2) as scratch.

    Returns ``(code, pedestrian)`` of the overlap guard, as the serial kernel does (a pair
    overlap before a wall one, the lowest pedestrian index within each kind).
    """
    tau, A, B, k_n, k_t, cutoff = model
    ptr, index, shift, wall_ptr, wall_index = lists
    n = x.shape[0]
    blocks = partial.shape[0]
    pair_code = np.zeros(blocks, np.int64)
    pair_culprit = np.zeros(blocks, np.int64)
    wall_code = np.zeros(blocks, np.int64)
    wall_culprit = np.zeros(blocks, np.int64)
    # block b touches rows start_b..reach_b-1 only (its rows and their partners j > i): zero and sum
    # just that span (with spatially ordered indices it is little more than the block itself)
    reach = np.empty(blocks, np.int64)
    for b in prange(blocks):
        start = b * n // blocks
        stop = (b + 1) * n // blocks
        top = stop
        for k in range(ptr[start], ptr[stop]):
            top = max(top, index[k] + 1)
        reach[b] = top
        buffer = partial[b]
        buffer[start:top, :] = 0.0
        pair_code[b], pair_culprit[b] = add_pair_force_rows(start, stop, x, v, buffer, radius, ptr, index, shift,
                                                            A, B, k_n, k_t, cutoff, min_distance_fraction)
    for b in prange(blocks):
        start = b * n // blocks
        stop = (b + 1) * n // blocks
        desire_force_rows(start, stop, x, v, f, mass, active, desired_speed, tau, heading_mode, heading_cos,
                          heading_sin, route_ptr, route_kind, route_a, route_b, stage)
        for i in range(start, stop):
            for c in range(b + 1):  # blocks after b never touch row i < their start
                if i < reach[c]:
                    f[i, 0] += partial[c, i, 0]
                    f[i, 1] += partial[c, i, 1]
        if walls.shape[0] > 0:
            wall_code[b], wall_culprit[b] = add_wall_force_rows(start, stop, x, v, f, radius, wall_ptr, wall_index,
                                                                walls, projection, period, A, B, k_n, k_t, cutoff)
    for codes, culprits in ((pair_code, pair_culprit), (wall_code, wall_culprit)):
        for b in range(blocks):
            if codes[b] != STABLE:
                return codes[b], culprits[b]
    return STABLE, -1


@njit(cache=True, parallel=True)
def build_neighbor_list_parallel(x, active, reach, period, walls, wall_reach, blocks):
    """:func:`~sfm_env.kernels.neighbors.build_neighbor_list` with its row passes (count, fill; pairs
    and walls) in ``blocks`` blocks on several cores: the identical list (the cell sort and the
    prefix sums stay serial, O(N))."""
    n = x.shape[0]
    cells = sort_into_cells(x, active, reach, period)
    ptr = np.zeros(n + 1, np.int64)
    empty = np.empty(0, np.int64)
    for b in prange(blocks):
        pair_rows(False, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells, ptr, empty, empty,
                  np.empty(0))
    pos = prefix_sum(ptr)
    index = np.empty(ptr[n], np.int64)
    shift = np.empty(ptr[n], np.float64)
    for b in prange(blocks):
        pair_rows(True, b * n // blocks, (b + 1) * n // blocks, x, reach, period, cells, ptr, pos, index, shift)
    wall_ptr = np.zeros(n + 1, np.int64)
    for b in prange(blocks):
        wall_rows(False, b * n // blocks, (b + 1) * n // blocks, x, active, walls, wall_reach, wall_ptr, empty, empty)
    wall_pos = prefix_sum(wall_ptr)
    wall_index = np.empty(wall_ptr[n], np.int64)
    for b in prange(blocks):
        wall_rows(True, b * n // blocks, (b + 1) * n // blocks, x, active, walls, wall_reach, wall_ptr, wall_pos,
                  wall_index)
    return ptr, index, shift, wall_ptr, wall_index


def scratch_for(n_pedestrians: int, blocks: int) -> np.ndarray:
    """The ``(blocks, N, 2)`` scratch array :func:`total_forces_parallel` needs."""
    return np.zeros((blocks, n_pedestrians, 2))


#: below this many pedestrians ``parallel="auto"`` uses the serial kernel. Measured on the 2-core
#: dev machine, idle, corridor rho = 7 (benchmarks/scaling.py --parallel, docs/performance.md):
#: N = 225 parallel 0.92x serial, N = 1000 1.24x, 2000 1.37x, 5000 1.54x, 50,000 1.59x
BREAK_EVEN_PEDESTRIANS = 1000
#: scratch blocks per thread: a few blocks each keep the threads busy when rows differ in length
BLOCKS_PER_THREAD = 2


def force_scratch(*, parallel, n_pedestrians: int):
    """Scratch for :func:`total_forces_parallel`, or None where the serial kernel is to be used.

    ``parallel``: True, False or ``"auto"`` (parallel from :data:`BREAK_EVEN_PEDESTRIANS` on,
    when numba has more than one thread). The block count is fixed here, so a simulation's
    results never depend on how the threads are scheduled.
    """
    if parallel not in (True, False, "auto"):
        raise InvalidParameter(f"parallel must be True, False or 'auto', got {parallel!r}")
    threads = numba.get_num_threads()
    if parallel == "auto":
        parallel = threads > 1 and n_pedestrians >= BREAK_EVEN_PEDESTRIANS
    if not parallel:
        return None
    return scratch_for(n_pedestrians, BLOCKS_PER_THREAD * threads)
