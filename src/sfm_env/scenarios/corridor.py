"""The paper's periodic corridor: 28 m long (periodic in x), 22 m wide, everyone heading +x.

Pedestrians start (``start``) on a lattice covering the corridor (y from 0.25 m to 21.75 m) jittered
by +-0.01 m (``"lattice"``, the default and the reference benchmark's), on the same lattice jittered
by a stated ``jitter`` (``"jittered"``), or at seeded random positions (``"random"``), with normal
random velocities (sigma = 0.1 m/s). Above about 5.4 p/m^2 discs must overlap, so no start-overlap
check is made.
"""
from __future__ import annotations

import numpy as np

from ..errors import (InvalidParameter, reject_unknown_options, require_at_most, require_bool, require_choice,
                      require_non_negative, require_positive, require_seed)
from ..geometry import Direction
from ..params import MAX_DESIRED_SPEED, SFMParams, require_params
from ..scene import MAX_COORDINATE, MAX_PEDESTRIANS, Scene
from ..stability import ValidatedStep
from .bottleneck import START_MODES
from .placement import START_MARGIN, random_positions, random_sequential_spacing
from .registry import register_scene

LENGTH = 28.0  # corridor period [m]
WIDTH = 22.0  # corridor width [m]
LATTICE_MARGIN = 0.25  # start lattice's distance from each wall [m]
MAX_DENSITY = 12.0  # [p/m^2]: centres would nearly coincide beyond it
LATTICE_JITTER = 0.01  # [m] the "lattice" start's jitter (each coordinate uniform in +-LATTICE_JITTER)
DEFAULT_JITTER = 0.15  # [m] the "jittered" start's default jitter
#: the "random" start's packing: centres at least the diameter (plus START_MARGIN) apart while n such
#: discs cover at most this fraction of the corridor, else the distance at which they cover it (random
#: sequential addition jams at 0.547; 0.4 is reached in a few candidates per disc)
RANDOM_START_PACKING = 0.4


def corridor_lattice(*, n: int, length: float, width: float, rng: np.random.Generator,
                     margin: float = LATTICE_MARGIN, jitter: float = 0.01) -> np.ndarray:
    """n positions on a lattice of spacing sqrt(length (width - 2 margin)/n), jittered by +-jitter [m]."""
    a = np.sqrt(length * (width - 2 * margin) / n)
    nx = int(np.ceil(length / a))
    ny = int(np.ceil(n / nx))
    gx, gy = np.meshgrid((np.arange(nx) + 0.5) * length / nx,
                         margin + (np.arange(ny) + 0.5) * (width - 2 * margin) / ny)
    return np.c_[gx.ravel(), gy.ravel()][:n] + rng.uniform(-jitter, jitter, (n, 2))


#: the steps validated for the corridor (docs/accuracy.md)
CORRIDOR_STEPS = (
    ValidatedStep(1e-3, "docs/accuracy.md: 1 ms vs 1e-4 for the softest, densest runs (rho = 7, 9, k_n = 0): "
                        "v_x, degree, overlap, flow to 3-4 digits", k_t_max=2.4e5, density_max=8.0),
    ValidatedStep(2.5e-4, "docs/accuracy.md: 1 ms is unstable in the start transient at rho >= 8",
                  k_t_max=2.4e5, density_min=8.0),
)


def _start_jitter(start: str, jitter, *, length: float, width: float, n: int) -> float | None:
    """The lattice jitter [m] of ``start``: LATTICE_JITTER for "lattice", ``jitter`` (DEFAULT_JITTER if
    None) for "jittered", None for "random"; a ``jitter`` with another start, or one that is negative
    or beyond the lattice spacing, raises :class:`InvalidParameter`."""
    if start != "jittered":
        if jitter is not None:
            raise InvalidParameter(f"jitter applies to start='jittered' only, got jitter={jitter!r} with "
                                   f"start={start!r}")
        return LATTICE_JITTER if start == "lattice" else None
    if jitter is None:
        return DEFAULT_JITTER
    spacing = np.sqrt(length * (width - 2 * LATTICE_MARGIN) / n)
    return require_at_most("jitter", require_non_negative("jitter", jitter, "m"), float(spacing), "m",
                           "the start lattice's spacing at this density")


@register_scene(name="corridor", env_id="sfm_env/Corridor-v0",
                description="A 28 m x 22 m corridor, periodic in x, everyone heading +x at global density ``density`` "
                            "(p/m^2). Without exits an episode only truncates.",
                env_defaults={"max_cycles": 500, "reward": "progress"}, validated_steps=CORRIDOR_STEPS)
@reject_unknown_options
def corridor(*, params: SFMParams | None = None, density: float = 1.0, seed: int = 0,
             length: float = LENGTH, width: float = WIDTH, wall_model: str = "projection",
             initial_speed_sigma: float = 0.1, one_sided_walls: bool = True, start: str = "lattice",
             jitter: float | None = None) -> Scene:
    """The corridor scene at global density ``density`` = N/(length width) [p/m^2] (paper: 0.5 to 9).

    Parameters
    ----------
    params : SFMParams (paper defaults if None).
    density : global density N/(length width) [p/m^2] (paper: 0.5 to 9).
    seed : seeds the start positions and the initial velocities.
    length : corridor period along x [m] (paper: 28).
    width : distance between the walls y = 0 and y = width [m] (paper: 22).
    wall_model : "projection" (paper) or "segment" (docs/model.md, "Walls").
    initial_speed_sigma : standard deviation [m/s] of each initial velocity component.
    one_sided_walls : the two walls act through the signed distance (nothing is walkable behind
        them), so a centre the crowd pushes beyond a wall's line is pushed back instead of out
        (with two-sided walls dense, stiff-friction corridors lose pedestrians through the walls
        in the start transient: 28 m x 22 m at 9 p/m^2, k_n = 1.2e6, k_t = 2.4e6: 19 in the first
        0.25 s). Identical to the paper's two-sided walls in every state where no centre reaches a
        wall's line; False: the paper's two-sided walls, where such a crossing raises
        :class:`~sfm_env.SimulationUnstable`.
    start : "lattice" (default: the lattice of spacing ~1/sqrt(density) jittered by +-0.01 m, a crystal
        heading +x), "jittered" (the same lattice, each coordinate moved by a seeded uniform offset in
        +-``jitter``) or "random" (random sequential addition over the corridor, uniform in x, y in
        [0.24, width - 0.24] m: no two discs overlap up to 2.3 p/m^2 at the paper's radius; denser,
        centres at least sqrt(4 x 0.4 / (pi density)) m apart, ``RANDOM_START_PACKING``).
    jitter : the "jittered" start's largest offset per coordinate [m] (default 0.15); only with
        start="jittered".
    """
    params = require_params(params)
    seed = require_seed("seed", seed)
    one_sided_walls = require_bool("one_sided_walls", one_sided_walls)
    initial_speed_sigma = require_at_most("initial_speed_sigma", require_non_negative(
        "initial_speed_sigma", initial_speed_sigma, "m/s"), MAX_DESIRED_SPEED, "m/s")
    density = require_at_most("density", require_positive("density", density, "p/m^2"), MAX_DENSITY, "p/m^2",
                              "centres would nearly coincide")
    length = require_at_most("length", require_positive("length", length, "m"), MAX_COORDINATE, "m")
    width = require_at_most("width", require_positive("width", width, "m"), MAX_COORDINATE, "m")
    if width <= 2.0 * LATTICE_MARGIN:
        raise InvalidParameter(f"width must exceed the start lattice's two wall margins, 2 x {LATTICE_MARGIN} m, "
                               f"got {width!r}")
    count = density * length * width
    if count > MAX_PEDESTRIANS:
        raise InvalidParameter(f"density x length x width = {count:.3g} pedestrians is more than "
                               f"sfm_env.scene.MAX_PEDESTRIANS = {MAX_PEDESTRIANS:g}")
    n = int(round(count))
    if n < 1:
        raise InvalidParameter(f"density {density} p/m^2 gives no pedestrian in {length} x {width} m")
    start = require_choice("start", start, START_MODES)
    jitter = _start_jitter(start, jitter, length=length, width=width, n=n)
    rng = np.random.default_rng(seed)
    if start == "random":
        spacing = random_sequential_spacing(n=n, area=length * width, packing=RANDOM_START_PACKING)
        positions = random_positions(n=n, radius=params.radius, rng=rng, box=((0.0, length), (0.0, width)),
                                     min_distance=min(spacing, 2.0 * params.radius + START_MARGIN),
                                     period_x=length, tries=max(200_000, 200 * n))
    else:
        positions = corridor_lattice(n=n, length=length, width=width, rng=rng, jitter=jitter)
    velocities = rng.normal(0.0, initial_speed_sigma, (n, 2))
    return Scene(params=params, positions=positions, velocities=velocities,
                 walls=[((0.0, 0.0), (length, 0.0)), ((0.0, width), (length, width))],
                 wall_sides=[1, -1] if one_sided_walls else None,
                 targets=Direction(1.0, 0.0), periodic_x=length, wall_model=wall_model,
                 max_initial_overlap=None, bounds=((0.0, length), (0.0, width)), seed=seed, name="corridor")
