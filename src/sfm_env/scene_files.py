"""Declarative scene files (TOML, Python 3.11 ``tomllib``): a built-in scene with options, or a
custom room with walls, exits, a route and a crowd rectangle. Format: docs/scene_files.md.

    id = "sfm_env/WideDoorBottleneck-v0"     # optional: registered as an env id
    description = "..."
    [params]                                  # SFMParams fields
    desired_speed = 2.0
    [env]                                     # env defaults (control_interval, max_cycles, reward...)
    max_cycles = 1500
    [scene]
    builtin = "bottleneck"                    # or "corridor"; other keys are its options
    door_width = 1.38
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from . import scenarios
from .errors import InvalidParameter, UnknownOption, require_non_negative
from .geometry import Route
from .params import SFMParams
from .scene import Scene

BUILTINS = {"bottleneck": scenarios.bottleneck, "corridor": scenarios.corridor}
TOP_KEYS = {"id", "description", "params", "env", "scene"}
CUSTOM_KEYS = {"walls", "exits", "route", "removal_distance", "wall_model", "crowd"}
CROWD_KEYS = {"n_pedestrians", "x_range", "y_range", "initial_speed_sigma"}


@dataclass(frozen=True)
class SceneFile:
    """A parsed scene file: ``make_scene(params=, seed=, **overrides)`` builds its :class:`Scene`."""

    path: Path
    id: str | None
    description: str
    params: dict
    env: dict
    scene: dict = field(repr=False)

    def make_scene(self, *, params: SFMParams, seed: int, **overrides) -> Scene:
        options = {k: v for k, v in self.scene.items() if k != "builtin"}
        if "builtin" in self.scene:
            return BUILTINS[self.scene["builtin"]](params=params, seed=seed, **{**options, **overrides})
        crowd = dict(options.get("crowd", {}))
        unknown = sorted(set(overrides) - {"n_pedestrians"})
        if unknown:
            raise UnknownOption(f"scene file {self.path}: unknown option(s) {unknown}; a custom scene takes "
                                f"n_pedestrians and the SFMParams fields")
        crowd.update(overrides)
        return custom_scene(params=params, seed=seed, name=self.path.stem, **{k: v for k, v in options.items()
                                                                               if k != "crowd"}, crowd=crowd)


def _reject_unknown(table: dict, valid: set, where: str, path) -> None:
    unknown = sorted(set(table) - valid)
    if unknown:
        raise UnknownOption(f"scene file {path}: unknown key(s) {unknown} in {where}; valid: {sorted(valid)}")


def load_scene_file(path) -> SceneFile:
    """Parse and check a scene file (raises :class:`InvalidParameter` naming the file and key)."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidParameter(f"scene file {str(path)!r} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise InvalidParameter(f"scene file {path} is not valid TOML: {error}") from None
    _reject_unknown(data, TOP_KEYS, "the top level", path)
    scene = data.get("scene")
    if not isinstance(scene, dict):
        raise InvalidParameter(f"scene file {path} needs a [scene] table")
    if "builtin" in scene:
        if scene["builtin"] not in BUILTINS:
            raise InvalidParameter(f"scene file {path}: [scene] builtin must be one of {sorted(BUILTINS)}, "
                                   f"got {scene['builtin']!r}")
    else:
        _reject_unknown(scene, CUSTOM_KEYS, "[scene]", path)
        _reject_unknown(scene.get("crowd", {}), CROWD_KEYS, "[scene.crowd]", path)
        for key in ("walls", "exits", "route", "crowd"):
            if key not in scene:
                raise InvalidParameter(f"scene file {path}: a custom [scene] needs {key!r}")
    params = data.get("params", {})
    _reject_unknown(params, {f.name for f in dataclasses.fields(SFMParams)}, "[params]", path)
    SFMParams(**params)  # validates the names and values now
    return SceneFile(path=path, id=data.get("id"), description=data.get("description", ""), params=params,
                     env=data.get("env", {}), scene=scene)


def lattice_in_rectangle(*, n: int, x_range, y_range, radius: float) -> np.ndarray:
    """n centres on the first cells of the coarsest square-ish lattice filling the rectangle [m]."""
    (x0, x1), (y0, y1) = x_range, y_range
    w, h = x1 - x0, y1 - y0
    if not (w > 0 and h > 0):
        raise InvalidParameter(f"crowd rectangle x_range {x_range}, y_range {y_range} is empty")
    nx = max(1, int(math.ceil(math.sqrt(n * w / h))))
    ny = int(math.ceil(n / nx))
    spacing = min(w / nx, h / ny)
    if spacing < 2.0 * radius:
        raise InvalidParameter(f"{n} pedestrians do not fit x_range {x_range}, y_range {y_range} without overlap "
                               f"(lattice spacing {spacing:.3g} m < 2R = {2 * radius:.3g} m)")
    gx, gy = np.meshgrid(x0 + (np.arange(nx) + 0.5) * w / nx, y0 + (np.arange(ny) + 0.5) * h / ny)
    return np.c_[gx.ravel(), gy.ravel()][:n]


def custom_scene(*, params: SFMParams, seed: int, walls, exits, route, crowd: dict, removal_distance=None,
                 wall_model: str = "projection", name: str = "custom") -> Scene:
    """A room from a scene file: a lattice crowd in a rectangle heading along ``route`` (list of targets)."""
    n = crowd.get("n_pedestrians")
    if not isinstance(n, int) or n < 1:
        raise InvalidParameter(f"[scene.crowd] n_pedestrians must be a positive integer, got {n!r}")
    positions = lattice_in_rectangle(n=n, x_range=crowd["x_range"], y_range=crowd["y_range"], radius=params.radius)
    rng = np.random.default_rng(seed)
    sigma = require_non_negative("initial_speed_sigma", crowd.get("initial_speed_sigma", 0.1), "m/s")
    velocities = rng.normal(0.0, sigma, (n, 2))
    stages = [tuple(map(tuple, s)) if isinstance(s[0], list) else tuple(s) for s in route]
    return Scene(params=params, positions=positions, velocities=velocities, walls=walls, exits=exits,
                 targets=Route(*stages), removal_distance=removal_distance, wall_model=wall_model,
                 seed=int(rng.integers(2**63)), name=name)
