"""Scenes of two laboratory experiments, in the experiments' own coordinates [m], for validation
(:mod:`sfm_env.validation`, docs/validation.md).

**Jülich unidirectional corridor** ``uo-<entrance>-180-<exit>`` (Zhang et al., J. Stat. Mech.
P06004, 2011): pedestrians walk in -y. The camera's walkable area (PedPy's fundamental-diagram
notebook) is a buffer x in [-1, 2.8], y in [4, 8], the corridor x in [0, 1.8], y in [-4, 4] and
an exit area x in [-1, 2.8], y in [-6.5, -4]. The buffer is entered through an opening of width
``entrance`` in the wall y = 8, centred on the corridor (x = 0.9); the corridor is left through an
opening of width ``exit`` in the wall y = -4, also centred. Upstream of y = 8 a waiting area
(:data:`WAITING_WIDTH` wide) holds the run's pedestrians at the start, on a lattice of density
:data:`WAITING_DENSITY` filling it from the entrance wall backwards; downstream the exit area is
closed at y = -8 and a pedestrian is out (and removed 1 m later) when its centre crosses the end of
the camera's view, y = -6.5. Entrance and exit are gaps in thin walls (two-sided, force-free tips, as the paper's door); the
experiment's were short passages whose length the data do not give. Every wall with nothing
walkable behind it is one-sided (``Scene(wall_sides=...)``): with two-sided walls the crowd pushes
pedestrians round the corridor's mouth into the wall, whose corner the projection rule gives no
force (measured: uo-180-180-180 at v_d = 1.3 m/s, t = 17.6 s), and a round post at the corner
instead pushes everyone approaching it back, as hard as a wall (A e^((R - d)/B)).

**Wuppertal bottleneck** ``040_c_56_h-`` (Adrian et al., J. R. Soc. Interface 17:20190871,
2020; doi 10.34735/ped.2018.1): a room x in [-2.8, 2.8] (w = 5.6 m), y in [0, 8] in front of a
0.5 m wide bottleneck x in [-0.25, 0.25], y in [-1.1, -0.15] (its entrance chamfered to
x = +-0.4 at y = 0), pedestrians walk in -y; the room behind the barriers (y > 6.7 in PedPy's
walkable area) is closed at y = 8, since no one starts there. Below y = -1.1 an exit area 7 m
wide; a pedestrian is out when it crosses y = -2 (end of the view) and removed 0.5 m later.
The 75 pedestrians start at seeded random positions (no overlap) in the area the experiment's
first frame shows them in, x in [-2.6, 2.6], y in [0.3, 6].

Both scenes' desire follows a :class:`~sfm_env.geometry.Route`: toward the nearest point of each
opening's target segment (the opening less ``R`` + :data:`TARGET_CLEARANCE` on each side, as the
paper's 0.92 m door has a 0.32 m target segment), and after the last opening straight down (-y).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import (InvalidParameter, reject_unknown_options, require_at_most, require_choice, require_integer,
                      require_non_negative, require_positive, require_seed)
from ..geometry import Direction, Route, side_of_line
from ..params import SFMParams, require_params
from ..scene import MAX_PEDESTRIANS, Door, Scene
from .placement import random_positions
from .registry import register_scene

#: corridor of the Jülich series: x in [0, CORRIDOR_WIDTH], y in [-CORRIDOR_HALF_LENGTH, CORRIDOR_HALF_LENGTH] [m]
CORRIDOR_WIDTH = 1.8
CORRIDOR_HALF_LENGTH = 4.0
#: the buffer (upstream) and exit area (downstream) of the camera's view: x in [-1, 2.8] [m]
AREA_X = (-1.0, 2.8)
BUFFER_END = 8.0  # y of the entrance wall [m]
VIEW_END = -6.5  # y where the camera's view (and the walkable area) ends downstream [m]
EXIT_AREA_END = -8.0  # y of the wall closing the exit area [m]
#: the waiting area upstream of the entrance: width [m] (centred on the corridor) and start density [p/m^2]
WAITING_WIDTH = 8.0
WAITING_DENSITY = 2.0
#: kept free on each side of an opening's target segment beyond the radius [m]
#: (the paper's 0.92 m door: 0.46 - 0.23 - 0.07 = 0.16 m half-length)
TARGET_CLEARANCE = 0.07
MIN_TARGET_HALF_LENGTH = 0.01  # [m]
#: the largest ``opening_depth`` of :func:`uo_corridor` [m] (the buffer and the exit area are 4 and 2.5 m long)
MAX_OPENING_DEPTH = 1.0

#: pedestrian counts of the runs whose trajectories the package holds (ids seen by the camera)
RUN_COUNTS = {(50, 180): 61, (100, 180): 121, (180, 70): 148, (180, 120): 170, (180, 180): 220}

#: the Wuppertal bottleneck 040_c_56_h-
BOTTLENECK_WIDTH = 0.5  # [m]
BOTTLENECK_ROOM_HALF_WIDTH = 2.8  # w / 2 [m]
BOTTLENECK_ROOM_END = 8.0  # y of the wall closing the room [m]
BOTTLENECK_PASSAGE = (-1.1, -0.15)  # y range of the passage's straight walls [m]
BOTTLENECK_CHAMFER_HALF_WIDTH = 0.4  # x = +-0.4 at y = 0 [m]
BOTTLENECK_EXIT_HALF_WIDTH = 3.5  # [m]
BOTTLENECK_VIEW_END = -2.0  # [m]
BOTTLENECK_START_AREA = ((-2.6, 2.6), (0.3, 6.0))  # [m]
BOTTLENECK_COUNT = 75
MOUTH_GAP = 0.01  # [m] between the room's front wall and the passage's walls (square mouth: free tips)


def target_segment(centre_x: float, y: float, width: float, radius: float) -> tuple:
    """The desire's target segment in an opening of ``width`` [m] centred at x = ``centre_x`` on the line y."""
    half = max(0.5 * width - radius - TARGET_CLEARANCE, MIN_TARGET_HALF_LENGTH)
    return ((centre_x - half, y), (centre_x + half, y))


def _opening_wall(y: float, x_from: float, x_to: float, centre: float, width: float, cuts=()) -> list:
    """The wall y = const from x_from to x_to with a gap of ``width`` centred at x = centre (none if
    the gap fills it), cut into pieces at the x of ``cuts``."""
    lo, hi = centre - 0.5 * width, centre + 0.5 * width
    walls = []
    for start, stop in ((x_from, lo), (hi, x_to)):
        edges = [start, *sorted(x for x in cuts if start + 1e-9 < x < stop - 1e-9), stop]
        walls += [((a, y), (b, y)) for a, b in zip(edges, edges[1:]) if b > a + 1e-9]
    return walls


def opening_jambs(centre: float, y: float, width: float, depth: float) -> list:
    """The two jambs of an opening of ``width`` centred at x = ``centre`` in the wall y = ``y``: thin walls
    x = centre -+ width/2 along y in [y - depth/2, y + depth/2] (none for ``depth`` 0) [m]."""
    if depth <= 0.0:
        return []
    return [((x, y - 0.5 * depth), (x, y + 0.5 * depth)) for x in (centre - 0.5 * width, centre + 0.5 * width)]


def oriented_walls(pieces) -> tuple[list, list]:
    """(walls, wall_sides) from ``[(segment, inside), ...]``: ``inside`` a walkable point on the
    wall's one walkable side (the wall is one-sided), or None for a thin wall walkable on both sides."""
    walls, sides = [], []
    for segment, inside in pieces:
        walls.append(segment)
        if inside is None:
            sides.append(0)
        else:
            left = side_of_line(np.array([inside], dtype=float), np.array(segment, dtype=float))[0] > 0.0
            sides.append(1 if left else -1)
    return walls, sides


def uo_pedestrian_count(entrance: float, exit: float) -> int:
    """The run's pedestrian count: the recorded one for the five runs the package holds, else
    interpolated linearly in the varying width between the recorded runs of the same family
    (entrance-limited: exit 1.8 m; exit-limited: entrance 1.8 m), clamped to their range."""
    key = (int(round(100 * entrance)), int(round(100 * exit)))
    if key in RUN_COUNTS:
        return RUN_COUNTS[key]
    if key[1] == 180 or key[0] != 180:  # entrance-limited family (vary the entrance)
        family = sorted((e, n) for (e, x), n in RUN_COUNTS.items() if x == 180)
        width = key[0]
    else:
        family = sorted((x, n) for (e, x), n in RUN_COUNTS.items() if e == 180)
        width = key[1]
    widths, counts = zip(*family)
    return int(round(float(np.interp(width, widths, counts))))


@register_scene(name="uo_corridor", env_id="sfm_env/UoCorridor-v0", env_defaults={"max_cycles": 3000, "reward": "time"},
                description="The Jülich unidirectional corridor experiment uo-<entrance>-180-<exit>: "
                "a waiting area, an entrance of width ``entrance``, a 3.8 m buffer, the 1.8 m x 8 m corridor and an "
                "exit of width ``exit``; pedestrians walk in -y (docs/validation.md).")
@reject_unknown_options
def uo_corridor(*, params: SFMParams | None = None, seed: int = 0, entrance: float = 1.8, exit: float = 1.8,
                n_pedestrians: int | None = None, opening_depth: float = 0.0) -> Scene:
    """The Jülich corridor ``uo-<100 entrance>-180-<100 exit>`` in the experiment's coordinates [m].

    Parameters
    ----------
    params : SFMParams (paper defaults if None).
    seed : seeds the start lattice's jitter and the initial velocities.
    entrance : width of the opening from the waiting area into the buffer [m] (series: 0.5 to 1.8).
    exit : width of the opening at the corridor's end [m] (series: 0.7 to 1.8).
    n_pedestrians : number of pedestrians; None: the run's count (:func:`uo_pedestrian_count`).
    opening_depth : depth [m] of each opening's jambs (0: thin walls, the paper's door with force-free
        tips). With ``d > 0`` every opening in a wall is a passage of length d centred on the wall's
        line: two thin walls x = const along y in [y_wall - d/2, y_wall + d/2] at the opening's edges,
        acting by projection on whoever is inside it, so a body cannot overlap the door frame (the
        corridor's own walls are the exit's jambs when ``exit`` is the corridor's width). Not given by
        the data; a search fitted it (docs/validation.md, "The openings' jambs"), the published
        ``validated`` set keeps thin walls.
    """
    params = require_params(params)
    seed = require_seed("seed", seed)
    entrance = require_positive("entrance", entrance, "m")
    exit = require_positive("exit", exit, "m")
    for name, width in (("entrance", entrance), ("exit", exit)):
        if width > CORRIDOR_WIDTH + 1e-9:
            raise InvalidParameter(f"{name} = {width!r} m is wider than the {CORRIDOR_WIDTH} m corridor")
        if width <= 2.0 * params.radius:
            raise InvalidParameter(f"{name} = {width!r} m does not let a pedestrian of diameter "
                                   f"{2 * params.radius:g} m through")
    n = uo_pedestrian_count(entrance, exit) if n_pedestrians is None else require_integer(
        "n_pedestrians", n_pedestrians, minimum=1, maximum=MAX_PEDESTRIANS)
    opening_depth = require_at_most("opening_depth", require_non_negative("opening_depth", opening_depth, "m"),
                                    MAX_OPENING_DEPTH, "m", "sfm_env.scenarios.experiments.MAX_OPENING_DEPTH")
    c = 0.5 * CORRIDOR_WIDTH
    x0, x1 = c - 0.5 * WAITING_WIDTH, c + 0.5 * WAITING_WIDTH
    spacing = 1.0 / math.sqrt(WAITING_DENSITY)
    columns = int(WAITING_WIDTH // spacing)
    rows = -(-n // columns)
    depth = rows * spacing
    top = BUFFER_END + depth + 0.5 * spacing
    rng = np.random.default_rng(seed)
    row, column = np.divmod(np.arange(n), columns)
    positions = np.c_[x0 + (column + 0.5) * WAITING_WIDTH / columns, BUFFER_END + (row + 0.5) * spacing]
    jitter = max(0.5 * spacing - params.radius - 0.01, 0.0)
    positions += rng.uniform(-jitter, jitter, positions.shape)
    velocities = rng.normal(0.0, 0.05, (n, 2))
    (ax0, ax1), w = AREA_X, CORRIDOR_WIDTH
    L = CORRIDOR_HALF_LENGTH
    waiting, buffer, corridor, exit_area = (c, 0.5 * (BUFFER_END + top)), (c, 6.0), (c, 0.0), (c, -6.0)
    entrance_wall = [(seg, waiting if seg[1][0] <= ax0 + 1e-9 or seg[0][0] >= ax1 - 1e-9 else None)
                     for seg in _opening_wall(BUFFER_END, x0, x1, c, entrance, cuts=(ax0, ax1))]
    walls, sides = oriented_walls([
        (((x0, top), (x1, top)), waiting), (((x0, BUFFER_END), (x0, top)), waiting),
        (((x1, BUFFER_END), (x1, top)), waiting), *entrance_wall,
        (((ax0, L), (ax0, BUFFER_END)), buffer), (((ax1, L), (ax1, BUFFER_END)), buffer),
        (((ax0, L), (0.0, L)), buffer), (((w, L), (ax1, L)), buffer),
        (((0.0, -L), (0.0, L)), corridor), (((w, -L), (w, L)), corridor),
        *((seg, None) for seg in _opening_wall(-L, 0.0, w, c, exit)),
        (((ax0, -L), (0.0, -L)), exit_area), (((w, -L), (ax1, -L)), exit_area),
        (((ax0, EXIT_AREA_END), (ax0, -L)), exit_area), (((ax1, EXIT_AREA_END), (ax1, -L)), exit_area),
        (((ax0, EXIT_AREA_END), (ax1, EXIT_AREA_END)), exit_area),
        *((jamb, None) for jamb in opening_jambs(c, BUFFER_END, entrance, opening_depth)),
        *((jamb, None) for jamb in (opening_jambs(c, -L, exit, opening_depth) if exit < w - 1e-9 else ()))])
    route = Route(target_segment(c, BUFFER_END, entrance, params.radius),
                  ((params.radius + TARGET_CLEARANCE, L), (w - params.radius - TARGET_CLEARANCE, L)),
                  target_segment(c, -L, exit, params.radius),
                  Direction(0.0, -1.0))
    return Scene(params=params, positions=positions, velocities=velocities, walls=walls, wall_sides=sides, targets=route,
                 exits=[((ax0, VIEW_END), (ax1, VIEW_END))], removal_distance=1.0,
                 bounds=((x0, x1), (EXIT_AREA_END, top)), seed=int(rng.integers(2**63)),
                 name=f"uo-{round(100 * entrance):03d}-180-{round(100 * exit):03d}")


BOTTLENECK_MOUTHS = ("chamfered", "square")


@register_scene(name="wuppertal_bottleneck", env_id="sfm_env/WuppertalBottleneck-v0",
                env_defaults={"max_cycles": 3000, "reward": "time"}, description="The Wuppertal bottleneck experiment 040_c_56_h-: a 5.6 m "
                "wide room, a 0.5 m wide and 1 m long bottleneck, 75 pedestrians walking in -y (docs/validation.md).")
@reject_unknown_options
def wuppertal_bottleneck(*, params: SFMParams | None = None, seed: int = 0, n_pedestrians: int = BOTTLENECK_COUNT,
                         mouth: str = "chamfered") -> Scene:
    """The bottleneck of the Wuppertal run ``040_c_56_h-`` in the experiment's coordinates [m].

    Parameters
    ----------
    params : SFMParams (paper defaults if None).
    seed : seeds the random start positions and velocities.
    n_pedestrians : number of pedestrians (the run's: 75), placed without overlap in x in
        [-2.6, 2.6], y in [0.3, 6] m.
    mouth : "chamfered" (default; the walkable area's): 0.15 m chamfers from x = +-0.4 at y = 0
        down to the passage's walls at x = +-0.25, joined to them; "square": the room's front wall
        y = 0 ends in force-free tips at x = +-0.25, as the paper's door, and the passage's walls run
        from 1 cm below it to 1 cm above the exit wall (free tips too).
    """
    params = require_params(params)
    seed = require_seed("seed", seed)
    n = require_integer("n_pedestrians", n_pedestrians, minimum=1, maximum=MAX_PEDESTRIANS)
    mouth = require_choice("mouth", mouth, BOTTLENECK_MOUTHS)
    if 2.0 * params.radius >= BOTTLENECK_WIDTH:
        raise InvalidParameter(f"a pedestrian of diameter {2 * params.radius:g} m does not pass the "
                               f"{BOTTLENECK_WIDTH} m bottleneck")
    h, room, end = 0.5 * BOTTLENECK_WIDTH, BOTTLENECK_ROOM_HALF_WIDTH, BOTTLENECK_ROOM_END
    low, high = BOTTLENECK_PASSAGE
    exit_half = BOTTLENECK_EXIT_HALF_WIDTH
    bottom = BOTTLENECK_VIEW_END - 1.0
    room_side, passage, exit_area = (0.0, 4.0), (0.0, 0.5 * (low + high)), (0.0, BOTTLENECK_VIEW_END)
    if mouth == "square":
        front = [(((-room, 0.0), (-h, 0.0)), room_side), (((-h, low + MOUTH_GAP), (-h, -MOUTH_GAP)), passage)]
    else:
        front = [(((-room, 0.0), (-BOTTLENECK_CHAMFER_HALF_WIDTH, 0.0)), room_side),
                 (((-BOTTLENECK_CHAMFER_HALF_WIDTH, 0.0), (-h, high)), (0.0, 0.0)), (((-h, low), (-h, high)), passage)]
    # the exit wall is two-sided: the room lies 1.1 m behind it, within a one-sided wall's reach (scene.ONE_SIDED_REACH)
    left = [(((-room, 0.0), (-room, end)), room_side), *front, (((-exit_half, low), (-h, low)), None),
            (((-exit_half, bottom), (-exit_half, low)), exit_area)]
    walls, sides = oriented_walls([(((-room, end), (room, end)), room_side), *left,
                                   *((((-a[0], a[1]), (-b[0], b[1])), p and (-p[0], p[1])) for (a, b), p in left),
                                   (((-exit_half, bottom), (exit_half, bottom)), exit_area)])
    rng = np.random.default_rng(seed)
    positions = random_positions(n=n, radius=params.radius, box=BOTTLENECK_START_AREA,
                                 rng=np.random.default_rng([seed, 1]))
    velocities = rng.normal(0.0, 0.05, (n, 2))
    route = Route(target_segment(0.0, 0.0, BOTTLENECK_WIDTH, params.radius),
                  target_segment(0.0, low, BOTTLENECK_WIDTH, params.radius), Direction(0.0, -1.0))
    return Scene(params=params, positions=positions, velocities=velocities, walls=walls, wall_sides=sides, targets=route,
                 exits=[((-exit_half, BOTTLENECK_VIEW_END), (exit_half, BOTTLENECK_VIEW_END))], removal_distance=0.5,
                 bounds=((-exit_half, exit_half), (bottom, end)), seed=int(rng.integers(2**63)),
                 name="040_c_56_h-",
                 features={"door": Door(gap=((-h, 0.0), (h, 0.0)), into_room=(0.0, 1.0), wall_length=room - h)})
