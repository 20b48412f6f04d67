"""The paper's periodic corridor: 28 m long (periodic in x), 22 m wide, everyone heading +x.

Pedestrians start on a jittered lattice covering the corridor (y from 0.25 m to 21.75 m) with
normal random velocities (sigma = 0.1 m/s), as in the reference benchmark. Above about
5.4 p/m^2 discs must overlap, so no start-overlap check is made.
"""
from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter, require_positive
from ..geometry import Direction
from ..params import SFMParams
from ..scene import Scene
from ._options import reject_unknown_options

LENGTH = 28.0  # corridor period [m]
WIDTH = 22.0  # corridor width [m]


def corridor_lattice(*, n: int, length: float, width: float, rng: np.random.Generator,
                     margin: float = 0.25, jitter: float = 0.01) -> np.ndarray:
    """n positions on a lattice of spacing sqrt(length (width - 2 margin)/n), jittered by +-jitter [m]."""
    a = np.sqrt(length * (width - 2 * margin) / n)
    nx = int(np.ceil(length / a))
    ny = int(np.ceil(n / nx))
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * length / nx,
                         margin + (np.arange(ny) + 0.5) * (width - 2 * margin) / ny)
    return np.c_[gx.ravel(), gy.ravel()][:n] + rng.uniform(-jitter, jitter, (n, 2))


@reject_unknown_options
def corridor(*, params: SFMParams | None = None, density: float = 1.0, seed: int = 0,
             length: float = LENGTH, width: float = WIDTH, wall_model: str = "projection",
             initial_speed_sigma: float = 0.1) -> Scene:
    """The corridor scene at global density ``density`` = N/(length width) [p/m^2] (paper: 0.5 to 9)."""
    params = SFMParams() if params is None else params
    density = require_positive("density", density, "p/m^2")
    length = require_positive("length", length, "m")
    width = require_positive("width", width, "m")
    n = int(round(density * length * width))
    if n < 1:
        raise InvalidParameter(f"density {density} p/m^2 gives no pedestrian in {length} x {width} m")
    if density > 12.0:
        raise InvalidParameter(f"density must be <= 12 p/m^2 (centres would nearly coincide), got {density!r}")
    rng = np.random.default_rng(seed)
    positions = corridor_lattice(n=n, length=length, width=width, rng=rng)
    velocities = rng.normal(0.0, initial_speed_sigma, (n, 2))
    return Scene(params=params, positions=positions, velocities=velocities,
                 walls=[((0.0, 0.0), (length, 0.0)), ((0.0, width), (length, width))],
                 targets=Direction(1.0, 0.0), periodic_x=length, wall_model=wall_model,
                 max_initial_overlap=None, bounds=((0.0, length), (0.0, width)), seed=seed, name="corridor")
