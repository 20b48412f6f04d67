"""Array indexing for the compiled row loops."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, inline="always")
def row(i):
    """Index ``i`` (>= 0) as an unsigned integer, for subscripts in the compiled loops.

    With a signed index numba guards every access against negative (wrap-around) indices. LLVM
    drops the guards for a loop counter that starts at a literal 0, but not for a counter from a
    run-time ``start`` nor for an index read from an array (``j = index[k]``), and the guarded
    loops are much slower (measured, bit-identical results: the pair loop's gather/scatter through
    ``index[k]`` ~20 % of the serial step at rho = 7, 96.6 -> 80.5 ns/ped-step; the fused kick/drift
    pass from a run-time start 7.35 -> 4.09 us per 2000 rows; the list build 609 -> 434 us).
    Use it only inside subscripts, never in arithmetic (unsigned with signed mixes to float)."""
    return np.uint64(i)
