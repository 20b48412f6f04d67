"""The paper's bottleneck with a round column in front of the door.

The classic obstacle experiment (Helbing et al. 2005; Frank & Dorso 2011): a column placed a
little before an exit can lower the clogging of a crowd pushing at high desired speed. The
column is a disc obstacle (:class:`~sfm_env.Scene` ``obstacles``): it repels from every side
through the wall force law with contact distance ``R_i + radius`` - round, so, unlike a polygon
under the projection rule, nothing can slip through its corners.
"""
from __future__ import annotations

import numpy as np

from ..errors import InvalidParameter, reject_unknown_options, require_finite, require_positive
from ..params import SFMParams
from ..scene import Scene
from .bottleneck import DOOR_WIDTH, ROOM_SIZE, STIFF_CROWD_STEPS, bottleneck
from .registry import register_scene
from ..kernels.ieee_math import norm_of

COLUMN_DIAMETER = 0.8  # [m]
COLUMN_DISTANCE = 1.5  # from the door wall to the column's centre [m]
START_CLEARANCE = 0.05  # gap [m] between the column and a start position moved off it


@register_scene(name="bottleneck_column", env_id="sfm_env/BottleneckColumn-v0",
                description="The paper's bottleneck (20 m x 20 m room, 0.92 m door, 225 pedestrians) with a round "
                            "column of ``column_diameter`` centred ``column_distance`` before the door.",
                env_defaults={"max_cycles": 3000, "reward": "time"}, validated_steps=STIFF_CROWD_STEPS)
@reject_unknown_options
def bottleneck_column(*, params: SFMParams | None = None, seed: int = 0, n_pedestrians: int = 225,
                      column_diameter: float = COLUMN_DIAMETER, column_distance: float = COLUMN_DISTANCE,
                      column_offset: float = 0.0, reinject: bool = False, door_width: float = DOOR_WIDTH,
                      wall_model: str = "projection", removal_distance: float | None = 3.0,
                      initial_speed_sigma: float = 0.1, start: str = "lattice") -> Scene:
    """The bottleneck with a column before the door.

    Parameters
    ----------
    params : SFMParams (paper defaults if None).
    seed : seeds the initial velocities and the re-injection stream.
    n_pedestrians : number of pedestrians, on the bottleneck's lattice (225: 15 x 15).
    column_diameter : diameter of the round column [m].
    column_distance : distance from the door wall (x = 20 m) to the column's centre [m].
    column_offset : the column centre's offset [m] along the door wall from the door's axis (y = 10 m).
    reinject : re-inject every evacuee at the rear of the room (stationary measurements).
    door_width : door gap [m] (paper: 0.92).
    wall_model : "projection" (paper) or "segment" (docs/model.md, "Walls").
    removal_distance : evacuees are removed once this far [m] beyond the door (None: never).
    initial_speed_sigma : standard deviation [m/s] of each initial velocity component.
    start : the bottleneck's start ("lattice", "jittered" or "random").

    Start positions of the lattice that the column would overlap are moved radially off it (to
    ``START_CLEARANCE`` from its surface); the rest is the paper's start exactly.
    """
    radius = require_positive("column_diameter", column_diameter, "m") / 2.0
    distance = require_positive("column_distance", column_distance, "m")
    offset = require_finite("column_offset", column_offset)
    centre = np.array([ROOM_SIZE - distance, ROOM_SIZE / 2.0 + offset])
    if distance < radius or not (radius < centre[1] < ROOM_SIZE - radius) or centre[0] < radius:
        raise InvalidParameter(f"the column (diameter {column_diameter} m, {distance} m before the door, offset "
                               f"{offset} m) must stand inside the room, clear of the door wall")
    base = bottleneck(params=params, seed=seed, n_pedestrians=n_pedestrians, reinject=reinject,
                      door_width=door_width, wall_model=wall_model, removal_distance=removal_distance,
                      initial_speed_sigma=initial_speed_sigma, start=start)
    positions = base.positions.copy()
    clearance = radius + base.radii + START_CLEARANCE
    offsets = positions - centre
    distances = norm_of(offsets[:, 0], offsets[:, 1])
    for i in np.flatnonzero(distances < clearance):
        direction = offsets[i] / distances[i] if distances[i] > 0 else np.array([-1.0, 0.0])
        positions[i] = centre + clearance[i] * direction
    return base.replace(positions=positions, obstacles=[(tuple(centre), radius)], name="bottleneck_column")
