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
