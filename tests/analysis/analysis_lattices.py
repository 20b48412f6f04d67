"""Hand-built configurations shared by the analysis tests (imported as a helper module)."""

import numpy as np

RADIUS = 0.23
SPACING = 0.44  # slightly less than 2R: every nearest-neighbour pair overlaps by 0.02 m


def triangular_lattice(*, rows: int, cols: int, spacing: float = SPACING) -> np.ndarray:
    """Hexagonal packing: odd rows shifted by half a spacing, row pitch spacing * sqrt(3)/2."""
    row, col = np.divmod(np.arange(rows * cols), cols)
    x = spacing * (col + 0.5 * (row % 2))
    y = spacing * np.sqrt(3.0) / 2.0 * row
    return np.column_stack([x, y])


def square_lattice(*, rows: int, cols: int, spacing: float = SPACING) -> np.ndarray:
    row, col = np.divmod(np.arange(rows * cols), cols)
    return np.column_stack([spacing * col, spacing * row]).astype(float)


def brute_force_pairs(positions, radii, periodic_x=None):
    """O(N^2) oracle: (i, j, overlap) for i < j with r_ij < R_i + R_j."""
    radii = np.broadcast_to(np.asarray(radii, dtype=float), (len(positions),))
    separation = positions[:, None, :] - positions[None, :, :]
    if periodic_x is not None:
        separation[..., 0] -= periodic_x * np.round(separation[..., 0] / periodic_x)
    distance = np.hypot(separation[..., 0], separation[..., 1])
    reach = radii[:, None] + radii[None, :]
    i, j = np.nonzero(np.triu(distance < reach, k=1))
    return i, j, reach[i, j] - distance[i, j]
