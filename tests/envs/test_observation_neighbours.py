"""The observation's neighbour search (expanding rings of cells, early stop) equals brute force:
the K nearest by (distance, index), the density count, on open and periodic scenes, sparse and
dense, with ties (lattices) and inactive pedestrians."""
import numpy as np
import pytest

from sfm_env.envs.observations import DENSITY_RADIUS, nearest_neighbours
from sfm_env.geometry import minimum_image_x


def brute_force(x, active, k, radius, period):
    n = len(x)
    index = np.full((n, k), -1)
    distance = np.full((n, k), np.inf)
    density = np.zeros(n, np.int64)
    for i in np.flatnonzero(active):
        d = x - x[i]
        if period:
            d[:, 0] = minimum_image_x(d[:, 0], period=period)
        square = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]  # the kernel's rounding; ranked by it, ties by index
        dist = np.sqrt(square)
        others = active.copy()
        others[i] = False
        density[i] = np.count_nonzero(others & (square <= DENSITY_RADIUS ** 2))
        near = np.flatnonzero(others & (square <= radius * radius))
        order = near[np.lexsort((near, square[near]))][:k]
        index[i, :len(order)] = order
        distance[i, :len(order)] = dist[order]
    return index, distance, density


def searched(x, active, k, radius, period):
    n = len(x)
    index = np.empty((n, k), np.int64)
    distance = np.empty((n, k))
    density = np.empty(n, np.int64)
    nearest_neighbours(x, active, k, radius, period, DENSITY_RADIUS, index, distance, density)
    return index, distance, density


CASES = [  # (n, box width, box height, period, k, radius)
    (300, 10.0, 10.0, 0.0, 6, 3.0),     # dense, 3 p/m^2
    (40, 30.0, 30.0, 0.0, 6, 3.0),      # sparse: fewer than K in range
    (200, 5.0, 8.0, 5.0, 6, 3.0),       # periodic, 5 columns: the stencil would wrap onto itself
    (50, 2.5, 6.0, 2.5, 8, 4.0),        # periodic narrower than the sensing disc
    (500, 28.0, 22.0, 28.0, 3, 1.0),    # corridor-like, radius = density radius
    (100, 8.0, 8.0, 0.0, 12, 7.5),      # large radius, many rings
]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_ring_search_equals_brute_force(case, seed):
    n, w, h, period, k, radius = case
    rng = np.random.default_rng(seed)
    x = rng.uniform([0.0, 0.0], [w, h], size=(n, 2))
    if period:
        x[:, 0] += rng.integers(-2, 3, n) * period  # unwrapped coordinates, as the engine keeps them
    active = rng.random(n) > 0.1
    got, want = searched(x, active, k, radius, period), brute_force(x, active, k, radius, period)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_allclose(got[1], want[1], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got[2], want[2])


def test_lattice_ties_are_broken_by_index():
    g = np.arange(6) * 0.8
    x = np.array([(a, b) for a in g for b in g], float)  # every inner point has 4 neighbours at 0.8 m
    active = np.ones(len(x), bool)
    got, want = searched(x, active, 6, 3.0, 0.0), brute_force(x, active, 6, 3.0, 0.0)
    np.testing.assert_array_equal(got[0], want[0])
    np.testing.assert_array_equal(got[2], want[2])
