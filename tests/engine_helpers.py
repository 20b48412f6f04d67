"""Small scenes shared by the engine tests."""
from __future__ import annotations

import numpy as np

import sfm_env


def single_pedestrian(*, params=None, position=(0.0, 0.0), velocity=(0.0, 0.0), walls=(), target=None,
                      **scene_options):
    params = sfm_env.SFMParams() if params is None else params
    return sfm_env.Scene(params=params, positions=[position], velocities=[velocity], walls=list(walls),
                         targets=target, **scene_options)


def random_cluster(*, n: int, box: float, seed: int, min_gap: float = 0.25):
    """n non-coincident random positions in a box x box square (dense: overlaps allowed)."""
    rng = np.random.default_rng(seed)
    pts = []
    while len(pts) < n:
        p = rng.uniform(0.0, box, 2)
        if all(np.hypot(*(p - q)) > min_gap for q in pts):
            pts.append(p)
    return np.array(pts), rng.normal(0.0, 0.5, (n, 2))


def all_pairs_list(n: int, active: np.ndarray, positions: np.ndarray, period: float):
    """Oracle for tests: every active pair (j > i) listed, rows in increasing j, with the
    minimum-image shift ``-L rint((x_i - x_j)/L)``. O(N^2)."""
    ptr = np.zeros(n + 1, np.int64)
    idx, sh = [], []
    for i in range(n):
        for j in range(i + 1, n):
            if active[i] and active[j]:
                raw = positions[i, 0] - positions[j, 0]
                idx.append(j)
                sh.append(-(period * np.rint(raw / period)) if period > 0 else 0.0)
        ptr[i + 1] = len(idx)
    return ptr, np.asarray(idx, np.int64), np.asarray(sh, np.float64)


def forces_with(sim, *, lists=None, partial=None, min_distance_fraction=None):
    """The simulator's force pass on its current state, with other neighbour lists (e.g. every
    pair) or another parallel scratch; returns ``(code, forces)``."""
    from sfm_env.kernels.force_pass import compute_forces
    from sfm_env.kernels.state import NeighborLists

    out = np.zeros_like(sim.bodies.f)
    guards = sim.guards if min_distance_fraction is None else sim.guards._replace(
        min_distance_fraction=min_distance_fraction)
    lists = sim.neighbor_lists if lists is None else NeighborLists(*lists)
    state = sim.state._replace(bodies=sim.bodies._replace(f=out), guards=guards)
    code, _, _ = compute_forces(state, lists, partial, True, 0.0)
    return code, out


def check_forces_against_oracle(params, oracle, periodic, *, seed=11):
    """A random dense cluster of 150 walking +x: the cell-list forces equal ``oracle(x, v, params,
    period)`` to 1e-9 of the largest force, and the all-pairs list's bit for bit; returns ``(x, v,
    expected)``."""
    x, v = random_cluster(n=150, box=6.0, seed=seed, min_gap=0.2)
    scene = sfm_env.Scene(params=params, positions=x, velocities=v, targets=sfm_env.Direction(1.0, 0.0),
                          periodic_x=periodic, max_initial_overlap=None)
    sim = sfm_env.Simulator(scene)
    expected = oracle(x, v, params, periodic or 0.0)
    assert np.abs(sim.forces - expected).max() <= 1e-9 * np.abs(expected).max()
    ptr, idx, sh = all_pairs_list(len(x), np.ones(len(x), bool), sim.bodies.x, periodic or 0.0)
    _, brute = forces_with(sim, lists=(ptr, idx, sh) + tuple(sim.neighbor_lists)[3:], min_distance_fraction=0.0)
    assert np.array_equal(sim.forces, brute)
    return x, v, expected
