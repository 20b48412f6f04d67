"""Seeded start positions shared by the scenes: random sequential addition in a box.

:func:`random_positions` draws uniform candidate centres one after another and keeps a candidate
only if it lies at least ``min_distance`` from every centre kept so far (minimum image in x in a
periodic corridor). The kept centres are found on a cell grid, so the cost per candidate does not
grow with the crowd; the accept/reject decisions, and so the positions, are those of the plain
all-pairs test.
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameter
from ..kernels.ieee_math import norm_of

START_MARGIN = 0.01  # [m] kept free between two start discs, and between a disc and a wall


def random_positions(*, n: int, radius: float, rng: np.random.Generator, size: float | None = None,
                     box=None, tries: int = 200_000, min_distance: float | None = None,
                     period_x: float | None = None) -> np.ndarray:
    """n centres [m] by random sequential addition in the square room [0, size]^2 or in
    ``box = ((x0, x1), (y0, y1))`` [m], ``radius + START_MARGIN`` off its edges.

    Parameters
    ----------
    n : number of centres.
    radius : disc radius [m]; sets the edge margin and, by default, the exclusion distance.
    rng : the generator the candidates are drawn from (two uniforms per candidate).
    size, box : the square room's side [m], or the box.
    tries : candidates drawn at most before :class:`~sfm_env.InvalidParameter` is raised.
    min_distance : smallest centre-to-centre distance kept [m] (default ``2 radius + START_MARGIN``:
        no two discs overlap).
    period_x : the box is periodic in x with this period [m] (``x1 - x0``): no x margin, and distances
        across the seam by minimum image.
    """
    (x0, x1), (y0, y1) = box if box is not None else ((0.0, size), (0.0, size))
    exclusion = 2.0 * radius + START_MARGIN if min_distance is None else float(min_distance)
    low = np.array([x0, y0]) + radius + START_MARGIN
    high = np.array([x1, y1]) - radius - START_MARGIN
    if period_x is not None:
        low[0], high[0] = x0, x1
    cell = max(exclusion, 1e-9)
    columns = max(int((x1 - x0) // cell), 1) if period_x is not None else None
    members: dict[tuple[int, int], list[int]] = {}
    placed = np.empty((n, 2))
    count = 0
    for _ in range(tries):
        p = rng.uniform(low, high)
        ix, iy = int((p[0] - x0) // cell), int((p[1] - y0) // cell)
        if period_x is not None:
            ix = min(ix, columns - 1)  # the last column takes the remainder, so it is at least one cell wide
        near = [k for jx in range(ix - 1, ix + 2) for jy in range(iy - 1, iy + 2)
                for k in members.get((jx % columns if columns else jx, jy), ())]
        if near:
            gap = placed[near] - p
            if period_x is not None:
                gap[:, 0] -= period_x * np.round(gap[:, 0] / period_x)
        if not near or np.min(norm_of(*gap.T)) >= exclusion:
            placed[count] = p
            members.setdefault((ix, iy), []).append(count)
            count += 1
            if count == n:
                return placed
    raise InvalidParameter(f"could not place {n} pedestrians at random {exclusion:.3g} m apart in "
                           f"{box or 'the room'}; use fewer pedestrians (or start='lattice')")


def random_sequential_spacing(*, n: int, area: float, packing: float) -> float:
    """The exclusion distance [m] at which n discs of that diameter cover the fraction ``packing`` of
    ``area`` [m^2]: sqrt(4 packing area / (pi n))."""
    return math.sqrt(4.0 * packing * area / (math.pi * n))
