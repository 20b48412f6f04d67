"""A scene: pedestrians (struct of arrays), walls, targets, exits, boundary - validated once.

A scene is pure data; :class:`sfm_env.Simulator` runs it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import (InvalidParameter, UnknownOption, require_at_most, require_choice, require_finite, require_non_negative,
                     require_positive, require_seed)
from .geometry import (encode_exit_walls, encode_obstacles, encode_targets, encode_wall_sides, encode_walls,
                       free_wall_ends, is_single_target, point_segment_distance, wrap_x, projection_distance,
                       side_of_line)
from .kernels.neighbors import overlapping_pairs
from .params import MAX_DESIRED_SPEED, SFMParams, draw_heterogeneous
from .errors import reject_unknown_options
from .kernels.ieee_math import norm_of

WALL_MODELS = ("projection", "segment")


@dataclass(frozen=True)
class Reinjection:
    """Put a pedestrian that crosses an exit back at the rear of the room (stationary measurements).

    It is placed at the first free spot (no overlap with anyone or any wall) found scanning
    columns from ``x_range[0]`` toward ``x_range[1]`` with random y in ``y_range`` [m],
    with its velocity reset to zero and its route restarted.
    """

    x_range: tuple[float, float] = (0.0, 4.0)
    y_range: tuple[float, float] = (0.0, 20.0)

    def __post_init__(self):
        for name in ("x_range", "y_range"):
            try:
                lo, hi = (require_finite(f"Reinjection.{name}", b) for b in getattr(self, name))
            except (TypeError, ValueError):
                lo, hi = math.nan, math.nan
            if not hi > lo:
                raise InvalidParameter(f"Reinjection.{name} must be a finite (low, high) with high > low, "
                                       f"got {getattr(self, name)!r}")
            object.__setattr__(self, name, (lo, hi))


#: a one-sided wall reaches this many cut-offs behind its line (the kernels see a wall within the
#: cut-off plus the neighbour lists' skin); farther behind, e.g. in another room beyond a solid block,
#: a centre is not "on its wrong side"
ONE_SIDED_REACH = 2.0

#: largest coordinate accepted [m]: beyond ~1e6 m a step's drift (1e-4 s x 1 mm/s) falls below the
#: float spacing of the position, and the physics can no longer be resolved
MAX_COORDINATE = 1e6
#: largest crowd a scene builder lays out (memory: ~1 kB per pedestrian with its lists)
MAX_PEDESTRIANS = 10_000_000


@dataclass(frozen=True)
class Door:
    """A door a scene declares (``scene.features["door"]``) for the measurements that need one
    (blocking clusters, outflow): the gap [m], the unit normal pointing into the room, and the
    length [m] of door wall beyond each edge (a blocking arch's ends may rest anywhere on it)."""

    gap: tuple
    into_room: tuple
    wall_length: float

    @property
    def centre(self) -> tuple[float, float]:
        """The middle of the gap (x, y) [m]."""
        (x1, y1), (x2, y2) = self.gap
        return (0.5 * (x1 + x2), 0.5 * (y1 + y2))

    @property
    def width(self) -> float:
        """The gap's width [m]."""
        (x1, y1), (x2, y2) = self.gap
        return float(norm_of(x2 - x1, y2 - y1))


def _array(name: str, value, shape: tuple, limit: float | None = None) -> np.ndarray:
    """``value`` as a finite float array of ``shape`` (None: any length), every entry within
    ``+-limit`` when given; else :class:`InvalidParameter` naming the first bad entry."""
    if value is None or isinstance(value, (str, bytes)):
        raise InvalidParameter(f"{name} must be a float array of shape {shape}, got {value!r}")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(f"{name} must be a float array of shape {shape}, got {type(value).__name__}") from None
    if arr.ndim != len(shape) or any(s is not None and a != s for a, s in zip(arr.shape, shape)):
        raise InvalidParameter(f"{name} must have shape {shape} (N pedestrians), got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        raise InvalidParameter(f"{name} must be finite; {name}[{', '.join(map(str, idx))}] = {float(arr[tuple(idx)])!r}")
    if limit is not None and arr.size and np.abs(arr).max() > limit:
        idx = np.unravel_index(np.argmax(np.abs(arr)), arr.shape)
        raise InvalidParameter(f"{name}[{', '.join(map(str, idx))}] = {float(arr[idx])!r} is beyond +-{limit:g} "
                               f"(sfm_env.scene.MAX_COORDINATE: farther out a step's drift is below the float "
                               f"spacing of the position); move the scene nearer the origin")
    return arr


def _per_pedestrian(name: str, value, default: float, n: int, unit: str) -> np.ndarray:
    """A per-pedestrian float array: None -> ``default``; a scalar or an (N,) array [unit]."""
    if value is None:
        return np.full(n, default)
    arr = _array(name, value, (None,) * np.ndim(value) if not isinstance(value, (str, bytes)) else (n,))
    if arr.ndim == 0:
        return np.full(n, float(arr))
    if arr.shape != (n,):
        raise InvalidParameter(f"{name} must be a number or have shape ({n},) (one per pedestrian) [{unit}], "
                               f"got shape {arr.shape}")
    return arr


class Scene:
    """Pedestrians, walls, targets, exits and boundary of one simulation.

    Parameters
    ----------
    params : SFMParams
        Model parameters; ``radius``, ``mass`` and ``desired_speed`` are the defaults of the
        per-pedestrian arrays below.
    positions : (N, 2) array [m]
    velocities : (N, 2) array [m/s], default zeros.
    walls : list of segments ``((x1, y1), (x2, y2))`` [m]; ``[]`` is an open plane.
    wall_sides : None (every wall two-sided, the paper's) or one entry per wall: ``0`` two-sided,
        ``+1`` one-sided with the walkable side on the left of ``(x1, y1) -> (x2, y2)``, ``-1`` on
        its right. A centre that crosses a two-sided wall segment raises
        :class:`~sfm_env.SimulationUnstable` in that step (the projection rule would push it further
        out); a one-sided wall acts through the signed distance, so a centre pushed beyond its line
        is pushed back, ever harder (docs/model.md, "Walls"). Use it for walls with nothing walkable
        behind them (the corridor's).
    exit_walls : indices of two-sided walls lying on an exit segment whose crossing is an evacuation,
        not an error: a centre the crowd pushes through one crosses the exit in the same drift, is
        booked out there and walks on outside (the authors' runs counted such pedestrians: their exit
        is the line of the door wall). Default none: every crossing raises.
    obstacles : list of round obstacles ``((x, y), radius)`` [m] (columns): they repel from every
        side through the same force law as a wall, with contact distance ``R_i + radius`` (round,
        so nothing can clip them); a pedestrian starting inside one is an error.
    targets : one target for all or a list with one per pedestrian: a point ``(x, y)``, a
        segment, a :class:`~sfm_env.geometry.Direction`, a :class:`~sfm_env.geometry.Route`, or
        ``None`` (no desire force).
    periodic_x : period length [m] in x, or None.
    radii, masses, desired_speeds : per-pedestrian overrides (scalar or (N,)) [m], [kg], [m/s]. Where
        radii / desired_speeds are None and ``params.radius_sd`` / ``params.desired_speed_sd`` > 0, they
        are drawn per pedestrian (:func:`sfm_env.params.draw_heterogeneous`, from ``seed``).
    exits : list of segments [m]; a pedestrian whose centre crosses one is evacuated.
    removal_distance : distance [m] beyond its exit line at which an evacuated pedestrian is
        removed from the simulation (None: never removed).
    reinjection : a :class:`Reinjection`, or None: evacuated pedestrians are put back in the room.
    wall_model : ``"projection"`` (the paper's rule: a segment acts only on pedestrians whose
        centre projects onto it; no corner forces) or ``"segment"`` (point-to-segment distance,
        corners repel; stricter, roughly halves a door's flow).
    max_initial_overlap : largest pedestrian-pedestrian or pedestrian-wall overlap [m] accepted
        at start (None: no check, e.g. corridors denser than close packing).
    bounds : ``((x_min, x_max), (y_min, y_max))`` [m] the walls enclose, or None; a pedestrian
        outside them at start is an error (x is not checked when periodic).
    seed : seed of the scene's random stream (used for re-injection).
    name : a label.
    features : named geometry that measurements read, e.g. ``{"door": Door(...)}`` (a scene
        builder declares them; see :class:`Door`).
    """

    @reject_unknown_options
    def __init__(self, *, params: SFMParams, positions, velocities=None, walls=(), wall_sides=None, exit_walls=(),
                 obstacles=(),
                 targets=None, periodic_x: float | None = None, radii=None, masses=None, desired_speeds=None,
                 exits=(), removal_distance: float | None = None, reinjection: Reinjection | None = None,
                 wall_model: str = "projection", max_initial_overlap: float | None = 0.01,
                 bounds=None, seed: int | None = None, name: str = "custom", features=None):
        self._options = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        if not isinstance(params, SFMParams):
            raise InvalidParameter(f"params must be an SFMParams, got {type(params).__name__}")
        self.params = params
        self.positions = _array("positions", positions, (None, 2), limit=MAX_COORDINATE)
        n = self.positions.shape[0]
        self.velocities = np.zeros((n, 2)) if velocities is None else _array("velocities", velocities, (n, 2))
        drawn_radii, drawn_speeds = draw_heterogeneous(params, n, require_seed("seed", seed, allow_none=True))  # (None, None) unless params.*_sd > 0
        self.radii = _per_pedestrian("radii", drawn_radii if radii is None else radii, params.radius, n, "m")
        self.masses = _per_pedestrian("masses", masses, params.mass, n, "kg")
        self.desired_speeds = _per_pedestrian("desired_speeds", drawn_speeds if desired_speeds is None else desired_speeds,
                                              params.desired_speed, n, "m/s")
        for name_, arr, check in (("radii", self.radii, require_positive), ("masses", self.masses, require_positive),
                                  ("desired_speeds", self.desired_speeds, require_non_negative)):
            bad = np.flatnonzero(~(arr > 0.0) if check is require_positive else ~(arr >= 0.0))
            if len(bad):
                check(f"{name_}[{bad[0]}]", arr[bad[0]])
        if len(self.desired_speeds) and self.desired_speeds.max() > MAX_DESIRED_SPEED:
            i = int(np.argmax(self.desired_speeds))
            require_at_most(f"desired_speeds[{i}]", self.desired_speeds[i], MAX_DESIRED_SPEED, "m/s",
                            "sfm_env.params.MAX_DESIRED_SPEED")
        if np.any(2.0 * self.radii >= params.cutoff):
            i = int(np.argmax(self.radii))
            raise InvalidParameter(f"radii[{i}] = {self.radii[i]!r} m: the contact distance 2R must be below "
                                   f"the cut-off {params.cutoff} m")
        self.walls = encode_walls(walls, "walls", limit=MAX_COORDINATE)
        self.wall_sides = encode_wall_sides(wall_sides, self.walls.shape[0])
        self.exits = encode_walls(exits, "exits", limit=MAX_COORDINATE)
        self.target_spec = targets
        self.route_ptr, self.route_kind, self.route_a, self.route_b = encode_targets(targets, n)
        if periodic_x is not None:
            periodic_x = require_positive("periodic_x", periodic_x, "m")
            if self.exits.shape[0]:
                raise InvalidParameter("exits are not supported in a periodic scene (periodic_x is set)")
        self.periodic_x = periodic_x
        #: (K, 3) round obstacles: centre x, y and radius [m]
        self.obstacles = encode_obstacles(obstacles, limit=MAX_COORDINATE)
        #: (W + K, 2, 2) every static body the kernels see: the walls, then each obstacle as a
        #: segment of zero length at its centre
        self.boundary_segments = np.concatenate([self.walls, np.repeat(self.obstacles[:, None, :2], 2, axis=1)])
        #: (W,) 1.0 for the walls whose crossing is an evacuation (``exit_walls``)
        self.exit_walls = encode_exit_walls(exit_walls, self.walls, self.wall_sides, self.exits)
        #: (W + K, 5) what the kernels know of each of them: its side (see ``wall_sides``; 0 for
        #: obstacles), whether its ends a and b are free (1.0: a jamb's tip, touching no other wall;
        #: :func:`free_wall_ends`), its thickness [m] (0 for walls, an obstacle's radius) and whether
        #: it is an exit wall (1.0: a crossing is booked by the exit it lies on, not raised)
        self.wall_properties = np.concatenate([
            np.column_stack([self.wall_sides, free_wall_ends(self.walls, periodic_x), np.zeros(len(self.walls)),
                             self.exit_walls]),
            np.column_stack([np.zeros((len(self.obstacles), 3)), self.obstacles[:, 2],
                             np.zeros(len(self.obstacles))])]).astype(float)
        if features is not None and not isinstance(features, dict):
            raise InvalidParameter(f"features must be a dict of named geometry, got {features!r}")
        self.features = dict(features or {})
        self.removal_distance = (None if removal_distance is None
                                 else require_non_negative("removal_distance", removal_distance, "m"))
        if reinjection is not None and not isinstance(reinjection, Reinjection):
            raise InvalidParameter(f"reinjection must be a Reinjection or None, got {reinjection!r}")
        if reinjection is not None and not self.exits.shape[0]:
            raise InvalidParameter("reinjection needs at least one exit")
        self.reinjection = reinjection
        self.wall_model = require_choice("wall_model", wall_model, WALL_MODELS)
        self.seed = require_seed("seed", seed, allow_none=True)
        self.name = str(name)
        self.bounds = None
        if bounds is not None:
            try:
                (x0, x1), (y0, y1) = bounds
                ok = all(math.isfinite(float(b)) for b in (x0, x1, y0, y1)) and x1 > x0 and y1 > y0
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise InvalidParameter(f"bounds must be ((x_min, x_max), (y_min, y_max)) with max > min, got {bounds!r}")
            self.bounds = ((float(x0), float(x1)), (float(y0), float(y1)))
        self._check_outside_obstacles()
        if max_initial_overlap is not None:
            self._check_overlaps(require_non_negative("max_initial_overlap", max_initial_overlap, "m"))
        self._check_inside_bounds()

    @property
    def n_pedestrians(self) -> int:
        return self.positions.shape[0]

    def replace(self, **changes) -> "Scene":
        """A new scene with some constructor arguments changed (validated again), e.g.
        ``scene.replace(obstacles=[((18.5, 10.0), 0.4)], name="column")``."""
        unknown = sorted(set(changes) - set(self._options))
        if unknown:
            raise UnknownOption(f"Scene.replace() got unknown argument(s) {unknown}; valid: {sorted(self._options)}")
        return Scene(**{**self._options, **changes})

    def describe_wall(self, index: int) -> str:
        """A wall or obstacle of the kernels' boundary (:attr:`boundary_segments`) in words."""
        if index < len(self.walls):
            return f"wall {index} {self.walls[index].tolist()}"
        x, y, radius = self.obstacles[index - len(self.walls)]
        return f"obstacle {index - len(self.walls)} (disc at ({x:g}, {y:g}) m, radius {radius:g} m)"

    def permuted(self, order) -> "Scene":
        """The same scene with its pedestrians renumbered: pedestrian k of the result is pedestrian
        ``order[k]`` of this one (positions, velocities, radii, masses, desired speeds and targets
        move with it). The physics is unchanged; only the order of the force sums, hence round-off."""
        n = self.n_pedestrians
        order = np.asarray(order)
        if order.shape != (n,) or order.dtype.kind not in "iu" or not np.array_equal(np.sort(order), np.arange(n)):
            raise InvalidParameter(f"order must be a permutation of range({n}), got {order!r}")
        targets = self.target_spec if is_single_target(self.target_spec, n) else [self.target_spec[i] for i in order]
        return self.replace(positions=self.positions[order], velocities=self.velocities[order], targets=targets,
                            radii=self.radii[order], masses=self.masses[order],
                            desired_speeds=self.desired_speeds[order], max_initial_overlap=None)

    def subset(self, indices) -> "Scene":
        """The same scene with only the pedestrians ``indices`` (in that order): e.g. a tiny copy that
        compiles the kernels of a scene before it is timed."""
        indices = np.asarray(indices, dtype=np.int64).reshape(-1)
        n = self.n_pedestrians
        if len(indices) and (indices.min() < 0 or indices.max() >= n):
            raise InvalidParameter(f"subset indices must be in range({n}), got {indices!r}")
        targets = self.target_spec if is_single_target(self.target_spec, n) else [self.target_spec[i] for i in indices]
        return self.replace(positions=self.positions[indices], velocities=self.velocities[indices], targets=targets,
                            radii=self.radii[indices], masses=self.masses[indices],
                            desired_speeds=self.desired_speeds[indices])

    def sorted_spatially(self, strip: float = 0.4) -> tuple["Scene", np.ndarray]:
        """This scene renumbered so that neighbours are close in memory: cut along its longer extent
        into strips ``strip`` [m] wide (about one pedestrian), numbered strip by strip and, within a
        strip, along the shorter extent. Returns ``(scene, order)`` as :meth:`permuted` (``order[k]``:
        the old index of new pedestrian k).

        Why: the force kernel gathers every pedestrian's neighbours; in random order they are spread
        over memory (measured, 50,000 pedestrians at 7 p/m^2: 154 vs 99 ns per pedestrian-step,
        docs/performance.md), and the parallel kernel's blocks, ranges of indices, then become thin
        slabs across the short side (less data shared between the cores). Built-in scenes are
        already in lattice order; this is for large scenes made in random order."""
        strip = require_positive("strip", strip, "m")
        x = self.positions.copy()
        if self.periodic_x:
            x[:, 0] = np.mod(x[:, 0], self.periodic_x)
        if not len(x):
            return self.permuted(np.arange(0)), np.arange(0)
        extent_x = self.periodic_x or float(np.ptp(x[:, 0]))
        along, across = (0, 1) if extent_x >= float(np.ptp(x[:, 1])) else (1, 0)
        strips = np.floor((x[:, along] - x[:, along].min()) / strip)
        order = np.lexsort((x[:, across], strips))
        return self.permuted(order), order

    def wall_distances(self, points: np.ndarray) -> np.ndarray:
        """(N, W + K) distances [m] from points to each wall under this scene's wall model (negative:
        on the wrong side of a one-sided wall, within ``ONE_SIDED_REACH`` cut-offs; ``inf`` where a wall does not act) and to each obstacle's surface
        (negative inside it), in the order of :attr:`boundary_segments`."""
        measure = projection_distance if self.wall_model == "projection" else point_segment_distance
        pts = np.array(points, dtype=float).reshape(-1, 2)
        pts[:, 0] = wrap_x(pts[:, 0], period=self.periodic_x)
        columns = []
        for w, side in zip(self.walls, self.wall_sides):
            d = measure(pts, w)
            if side != 0.0:
                behind = side * side_of_line(pts, w) < 0.0  # acts there only within its reach
                d = np.where(behind, np.where(d < ONE_SIDED_REACH * self.params.cutoff, -d, np.inf), d)
            columns.append(d)
        for x, y, radius in self.obstacles:
            columns.append(norm_of(pts[:, 0] - x, pts[:, 1] - y) - radius)
        return np.stack(columns, axis=1) if columns else np.empty((len(pts), 0))

    def _check_overlaps(self, tol: float) -> None:
        """Refuse start overlaps deeper than ``tol`` [m]: pairs found with the engine's cell grid
        (O(N): 50,000 pedestrians in well under a second, where all pairs took 91 s and 1.35 GB)."""
        x, r = self.positions, self.radii
        n = len(x)
        if n > 1:
            i, j, overlap = overlapping_pairs(x, r, period=self.periodic_x or 0.0, tolerance=tol)
            if len(i):
                k = int(np.lexsort((j, i))[0])
                raise InvalidParameter(
                    f"pedestrians {i[k]} and {j[k]} overlap by {overlap[k]:.4g} m at start "
                    f"(> max_initial_overlap = {tol} m); move them apart or raise max_initial_overlap")
        if len(self.boundary_segments):
            wall_overlap = r[:, None] - self.wall_distances(x)
            bad = np.argwhere(wall_overlap > tol)
            if len(bad):
                i, w = map(int, bad[0])
                raise InvalidParameter(
                    f"pedestrian {i} at {tuple(x[i])} overlaps {self.describe_wall(w)} by "
                    f"{wall_overlap[i, w]:.4g} m at start (> max_initial_overlap = {tol} m)")

    def _check_outside_obstacles(self) -> None:
        if not len(self.obstacles) or not self.n_pedestrians:
            return
        inside = self.wall_distances(self.positions)[:, len(self.walls):] < 0.0
        if inside.any():
            i, k = map(int, np.argwhere(inside)[0])
            raise InvalidParameter(f"pedestrian {i} at {tuple(self.positions[i])} starts inside "
                                   f"{self.describe_wall(len(self.walls) + k)}; move it out")

    def _check_inside_bounds(self) -> None:
        if self.bounds is None:
            return
        for ax, (lo, hi) in enumerate(self.bounds):
            if ax == 0 and self.periodic_x:
                continue
            out = np.flatnonzero((self.positions[:, ax] < lo) | (self.positions[:, ax] > hi))
            if len(out):
                i = int(out[0])
                raise InvalidParameter(
                    f"pedestrian {i} at ({self.positions[i, 0]:g}, {self.positions[i, 1]:g}) is outside the walls "
                    f"({'xy'[ax]} must be within [{lo:g}, {hi:g}] m)")
