"""The paper's bottleneck: a 20 m x 20 m room with a 0.92 m door, 225 pedestrians.

Geometry (docs/model.md, "Scenes"; from the authors' configuration): walls y = 0 and y = 20 from x = 0 to 40;
the back wall x = 0; the door wall x = 20 with a gap y in [9.54, 10.46] (two diameters); a far
wall x = 40 closing the outside region. Inside the room e_i points to the nearest point of the
target segment x = 20, y in [9.84, 10.16]; once past x = 20, to the far line x = 40 (i.e. +x).
A pedestrian is evacuated when its centre crosses x = 20. The start is a 15 x 15 square lattice
filling the room with small random velocities (normal, sigma = 0.1 m/s per component).
"""
from __future__ import annotations

import numpy as np

from ..errors import (InvalidParameter, reject_unknown_options, require_at_most, require_bool, require_choice,
                      require_integer, require_non_negative, require_positive, require_seed)
from ..geometry import Route
from ..params import MAX_DESIRED_SPEED, SFMParams, require_params
from ..scene import MAX_PEDESTRIANS, Door, Reinjection, Scene
from ..stability import ValidatedStep
from .placement import START_MARGIN, random_positions
from .registry import register_scene

ROOM_SIZE = 20.0  # room side [m]
OUTSIDE_END = 40.0  # far wall of the outside region [m]
DOOR_WIDTH = 0.92  # door gap [m]
TARGET_HALF_WIDTH = 0.16  # desire target segment half-length [m]
START_MODES = ("lattice", "jittered", "random")

#: ``door_wall`` choices, and the door wall's two segments in :func:`bottleneck_walls`
DOOR_WALLS = ("solid", "exit")
DOOR_WALL_INDICES = (3, 4)


def bottleneck_walls(*, room_size: float = ROOM_SIZE, door_width: float = DOOR_WIDTH,
                     outside_end: float = OUTSIDE_END) -> list:
    """Wall segments of the bottleneck (room, door wall with its gap, outside region)."""
    c = room_size / 2.0
    lo, hi = c - door_width / 2.0, c + door_width / 2.0
    return [
        ((0.0, 0.0), (outside_end, 0.0)),
        ((0.0, room_size), (outside_end, room_size)),
        ((0.0, 0.0), (0.0, room_size)),
        ((room_size, 0.0), (room_size, lo)),
        ((room_size, hi), (room_size, room_size)),
        ((outside_end, 0.0), (outside_end, room_size)),
    ]


#: the steps validated for the bottleneck family (this scene and the column bottleneck)
STIFF_CROWD_STEPS = (
    ValidatedStep(1e-3, "docs/accuracy.md, 'Speed vs accuracy': 1 ms vs 1e-4 over the full evacuation grid, "
                        "chi-square 12.2/7 (k_n = 1.2e5) and 8.3/7 (1.2e6)", k_n_min=1.2e5, k_t_max=2.4e5),
)
#: the plain bottleneck's own steps, largest first for each integrator (validated on this scene only,
#: not the column's):
#: 2 ms for the stiffest crowds (at k_n = 1.2e5 it blows up from v_d = 5, so that region keeps 1 ms),
#: 0.5 ms without body force (k_n = 0; 1 ms is biased there at high v_d), and the split_implicit
#: integrator's (its friction backward Euler, its desire exact) 10 ms at k_n = 1.2e5 up to 9 m/s
#: (6.25 ms up to 10 m/s, where 10 ms runs 5 % fast) and 2 ms for k_n = 0
BOTTLENECK_STEPS = (
    ValidatedStep(2e-3, "docs/accuracy.md, 'Larger steps for the RL tasks': velocity Verlet 2 ms over v_d = 0.5-10, "
                        "10 seeds, 0 of 240 runs unstable; vs 1 ms chi-square 11.0/12 (k_n = 6e5) and 18.2/12 "
                        "(1.2e6), vs 1e-4 9.0/7 (6e5) and 5.0/7 (1.2e6); k_n = 1.2e5: 33 of its 50 runs at v_d >= 6 "
                        "unstable",
                  k_n_min=6e5, k_n_max=1.2e6, k_t_max=2.4e5, desired_speed_max=10.0),
    *STIFF_CROWD_STEPS,
    ValidatedStep(5e-4, "docs/accuracy.md, 'Larger steps for the RL tasks': velocity Verlet 0.5 ms over v_d = 0.5-10, "
                        "10 seeds, 0 of 120 runs unstable; vs 1e-4 chi-square 17.7/12 (fast-math tables) and 5.6/7 "
                        "(deterministic kernels); the worst points with 30 seeds z = -0.1 (v_d = 3), +1.0 (8)",
                  k_n_max=0.0, k_t_max=2.4e5, desired_speed_max=10.0),
    ValidatedStep(1e-2, "docs/accuracy.md, 'Larger steps for the RL tasks': split_implicit 10 ms at k_n = 1.2e5, "
                        "0 of 400 runs unstable; vs velocity Verlet 1 ms chi-square 7.0/12 (lattice start, v_d = "
                        "0.5-10, 30 seeds at v_d = 0.5, 1.5, 3, 7) and 3.3/7 (jittered start, v_d = 1-9, 30 seeds "
                        "from v_d = 4); at v_d = 10 (jittered) -5.4 % (z = -3.4), so validated up to 9 m/s",
                  k_n_min=1.2e5, k_n_max=1.2e5, k_t_max=2.4e5, desired_speed_max=9.0, integrator="split_implicit"),
    ValidatedStep(6.25e-3, "docs/accuracy.md, 'Larger steps for the RL tasks': split_implicit 6.25 ms at k_n = 1.2e5 "
                           "over v_d = 0.5-10, 10 seeds, 0 of 180 runs unstable; vs velocity Verlet 1 ms chi-square "
                           "13.8/12 (lattice start) and 4.2/6 (jittered start; v_d = 10: -2.9 %, z = -1.2)",
                  k_n_min=1.2e5, k_n_max=1.2e5, k_t_max=2.4e5, desired_speed_max=10.0, integrator="split_implicit"),
    ValidatedStep(2e-3, "docs/accuracy.md, 'Larger steps for the RL tasks': split_implicit 2 ms over v_d = 0.5-10, "
                        "10 seeds, 0 of 200 runs unstable; vs 1e-4 chi-square 15.4/12 (deterministic kernels) and "
                        "18.4/12 (fast-math tables); 30 seeds at v_d = 8, 9: -2.7 % (z = -2.2), -3.0 % (z = -1.5); "
                        "jittered start v_d = 7, 10: z = -0.1, -1.1",
                  k_n_max=0.0, k_t_max=2.4e5, desired_speed_max=10.0, integrator="split_implicit"),
)


@register_scene(name="bottleneck", env_id="sfm_env/Bottleneck-v0",
                description="A 20 m x 20 m room with a 0.92 m door; 225 pedestrians (``n_pedestrians``) start on a "
                            "lattice and leave through the door. Agents terminate when their centre crosses x = 20 m.",
                env_defaults={"max_cycles": 3000, "reward": "time"}, validated_steps=BOTTLENECK_STEPS)
@reject_unknown_options
def bottleneck(*, params: SFMParams | None = None, seed: int = 0, n_pedestrians: int = 225,
               reinject: bool = False, door_width: float = DOOR_WIDTH, wall_model: str = "projection",
               removal_distance: float | None = 3.0, initial_speed_sigma: float = 0.1,
               start: str = "lattice", door_wall: str = "solid") -> Scene:
    """The bottleneck evacuation scene.

    Parameters
    ----------
    params : SFMParams (paper defaults if None).
    seed : seeds the initial velocities and the re-injection stream.
    n_pedestrians : number of pedestrians, placed on the first cells of a ceil(sqrt(N)) x ceil(sqrt(N)) lattice filling
        the room (225 -> the paper's 15 x 15).
    reinject : re-inject every pedestrian that crosses the door at the rear of the room
        (x in [0, 4] m) - the paper's stationary measurements.
    door_width : door gap [m] (paper: 0.92).
    wall_model : "projection" (paper) or "segment" (corners repel; docs/model.md, "Walls").
    removal_distance : an evacuated pedestrian is removed once this far [m] beyond x = 20
        (it no longer touches anyone in the room); None keeps everyone until the far wall at x = 40
        as in the authors' runs.
    initial_speed_sigma : standard deviation [m/s] of each initial velocity component.
    start : "lattice" (the paper's: the seed changes only the initial velocities), "jittered" (each
        lattice point moved by a seeded uniform offset of up to half a lattice spacing less a
        radius, so no two overlap) or "random" (seeded random positions in the room, no overlap) -
        starts that differ from seed to seed, e.g. for RL copies.
    door_wall : "solid" (a pedestrian the crowd pushes through the door wall raises
        :class:`~sfm_env.SimulationUnstable`) or "exit" (it is evacuated: it crosses the exit line
        x = 20 there, as in the authors' runs, which counted a pedestrian out by x; soft crowds at
        v_d >= 6-8 push one through in the first seconds at any step; docs/model.md, "Walls").
    """
    params = require_params(params)
    door_wall = require_choice("door_wall", door_wall, DOOR_WALLS)
    start = require_choice("start", start, START_MODES)
    seed = require_seed("seed", seed)
    n = require_integer("n_pedestrians", n_pedestrians, minimum=1, maximum=MAX_PEDESTRIANS)
    reinject = require_bool("reinject", reinject)
    initial_speed_sigma = require_at_most("initial_speed_sigma", require_non_negative(
        "initial_speed_sigma", initial_speed_sigma, "m/s"), MAX_DESIRED_SPEED, "m/s")
    door_width = require_positive("door_width", door_width, "m")
    if door_width >= ROOM_SIZE:
        raise InvalidParameter(f"door_width must be < {ROOM_SIZE} m, got {door_width!r}")
    side = int(np.ceil(np.sqrt(n)))
    spacing = ROOM_SIZE / side
    if spacing < 2.0 * params.radius:
        raise InvalidParameter(f"n_pedestrians = {n} does not fit the room on a lattice without overlap "
                               f"(spacing {spacing:.3g} m < 2R = {2 * params.radius:.3g} m)")
    gx, gy = np.meshgrid((np.arange(side) + 0.5) * spacing, (np.arange(side) + 0.5) * spacing)
    positions = np.c_[gx.ravel(), gy.ravel()][:n]
    rng = np.random.default_rng(seed)
    velocities = rng.normal(0.0, initial_speed_sigma, (n, 2))
    if start != "lattice":  # its own stream: the lattice start stays the paper's, bit for bit
        placement = np.random.default_rng([seed, 1])
        if start == "jittered":
            reach = max(0.5 * spacing - params.radius - START_MARGIN, 0.0)
            positions = positions + placement.uniform(-reach, reach, positions.shape)
        else:
            positions = random_positions(n=n, radius=params.radius, size=ROOM_SIZE, rng=placement)
    c = ROOM_SIZE / 2.0
    target = Route(((ROOM_SIZE, c - TARGET_HALF_WIDTH), (ROOM_SIZE, c + TARGET_HALF_WIDTH)),
                   ((OUTSIDE_END, 0.0), (OUTSIDE_END, ROOM_SIZE)))
    return Scene(
        params=params, positions=positions, velocities=velocities,
        walls=bottleneck_walls(door_width=door_width), targets=target,
        exit_walls=DOOR_WALL_INDICES if door_wall == "exit" else (),
        exits=[((ROOM_SIZE, 0.0), (ROOM_SIZE, ROOM_SIZE))],
        removal_distance=None if reinject else removal_distance,
        reinjection=Reinjection(x_range=(0.0, 4.0), y_range=(0.0, ROOM_SIZE)) if reinject else None,
        wall_model=wall_model, bounds=((0.0, OUTSIDE_END), (0.0, ROOM_SIZE)),
        seed=int(rng.integers(2**63)), name="bottleneck",
        features={"door": Door(gap=((ROOM_SIZE, c - door_width / 2.0), (ROOM_SIZE, c + door_width / 2.0)),
                               into_room=(-1.0, 0.0), wall_length=c - door_width / 2.0)},
    )
