"""Declarative scene files (TOML, Python 3.11 ``tomllib``): a built-in scene with options, or a
custom room with walls, exits, a route and a crowd rectangle. Format: docs/scene_files.md.

    id = "sfm_env/WideDoorBottleneck-v0"     # optional: registered as an env id
    description = "..."
    [params]                                  # SFMParams fields
    desired_speed = 2.0
    [env]                                     # env defaults (control_interval, max_cycles, reward...)
    max_cycles = 1500
    [scene]
    builtin = "bottleneck"                    # any registered scene; other keys are its options
    door_width = 1.38
"""
from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from .scenarios.registry import scene_names, scene_spec
from .errors import (InvalidParameter, InvalidType, SFMError, UnknownOption, require_at_most, require_finite,
                     require_integer, require_non_negative, require_seed)
from .geometry import Route, encode_walls, first_unenclosed
from .params import SFMParams
from .scene import MAX_COORDINATE, MAX_PEDESTRIANS, Scene

TOP_KEYS = {"id", "description", "params", "env", "scene"}
CUSTOM_KEYS = {"walls", "wall_sides", "obstacles", "exits", "route", "removal_distance", "wall_model", "crowd"}
CROWD_KEYS = {"n_pedestrians", "x_range", "y_range", "initial_speed_sigma"}
#: largest scene file read [bytes]: a scene is a few kB; reading /dev/zero must not run out of memory
MAX_FILE_BYTES = 1_000_000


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
            return scene_spec(self.scene["builtin"]).build(params=params, seed=seed, **{**options, **overrides})
        crowd = dict(options.get("crowd", {}))
        unknown = sorted(set(overrides) - {"n_pedestrians"})
        if unknown:
            raise UnknownOption(f"scene file {self.path}: unknown option(s) {unknown}; a custom scene takes "
                                f"n_pedestrians and the SFMParams fields")
        crowd.update(overrides)
        return custom_scene(params=params, seed=seed, name=self.path.stem, where=f"scene file {self.path}",
                            **{k: v for k, v in options.items() if k != "crowd"}, crowd=crowd)


def _reject_unknown(table: dict, valid: set, where: str, path) -> None:
    unknown = sorted(set(table) - valid)
    if unknown:
        raise UnknownOption(f"scene file {path}: unknown key(s) {unknown} in {where}; valid: {sorted(valid)}")


def _require_table(value, where: str, path) -> dict:
    if not isinstance(value, dict):
        raise InvalidParameter(f"scene file {path}: {where} must be a table, got {value!r}")
    return value


def read_scene_text(path: Path) -> str:
    """The file's text, at most :data:`MAX_FILE_BYTES` (a larger or unreadable file is an error)."""
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise InvalidParameter(f"scene file {str(path)!r} does not exist") from None
    except OSError as error:
        raise InvalidParameter(f"scene file {str(path)!r} cannot be read: {error}") from None
    if len(raw) > MAX_FILE_BYTES:
        raise InvalidParameter(f"scene file {path} is larger than {MAX_FILE_BYTES} bytes "
                               f"(sfm_env.scene_files.MAX_FILE_BYTES): not a scene file")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as error:
        raise InvalidParameter(f"scene file {path} is not UTF-8 text: {error}") from None


def scene_path(path) -> Path:
    """``path`` as a :class:`~pathlib.Path` (a str or os.PathLike), else :class:`InvalidType`."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidType(f"a scene file must be given as a path (str or os.PathLike), got {path!r}")
    return Path(path)


def parse_scene_file(path) -> dict:
    """The TOML tables of a scene file with its ``id`` and ``description`` checked (no scene built)."""
    path = scene_path(path)
    try:
        data = tomllib.loads(read_scene_text(path))
    except tomllib.TOMLDecodeError as error:
        raise InvalidParameter(f"scene file {path} is not valid TOML: {error}") from None
    _reject_unknown(data, TOP_KEYS, "the top level", path)
    env_id = data.get("id")
    if env_id is not None and (not isinstance(env_id, str) or "/" not in env_id or env_id.count("/") != 1):
        raise InvalidParameter(f"scene file {path}: id must be a string 'namespace/Name-vN' (e.g. "
                               f"'sfm_env/SmallRoom-v0'), got {env_id!r}")
    if not isinstance(data.get("description", ""), str):
        raise InvalidParameter(f"scene file {path}: description must be a string, got {data['description']!r}")
    return data


def load_scene_file(path) -> SceneFile:
    """Parse and check a scene file (raises :class:`InvalidParameter` naming the file and key).

    Every value is checked here, and the scene is built once (seed 0) so that a start outside the
    walls, walls that do not enclose the crowd or a crowd that does not fit are reported when the
    file is loaded, not in the middle of a training run."""
    path = scene_path(path)
    data = parse_scene_file(path)
    scene = _require_table(data.get("scene"), "[scene]", path)
    if "builtin" in scene:
        if not isinstance(scene["builtin"], str) or scene["builtin"] not in scene_names():
            raise InvalidParameter(f"scene file {path}: [scene] builtin must be one of {scene_names()}, "
                                   f"got {scene['builtin']!r}")
        for key in ("seed", "params"):
            if key in scene:
                raise UnknownOption(f"scene file {path}: [scene] {key} = {scene[key]!r} is not a scene option: the "
                                    f"seed is the env's (reset(seed=...) or [env] seed), the model parameters go "
                                    f"in [params]")
        _reject_unknown(scene, {"builtin", *scene_spec(scene["builtin"]).options}, "[scene]", path)
    else:
        _reject_unknown(scene, CUSTOM_KEYS, "[scene]", path)
        for key in ("walls", "exits", "route", "crowd"):
            if key not in scene:
                raise InvalidParameter(f"scene file {path}: a custom [scene] needs {key!r}")
        _reject_unknown(_require_table(scene["crowd"], "[scene.crowd]", path), CROWD_KEYS, "[scene.crowd]", path)
    params = _require_table(data.get("params", {}), "[params]", path)
    _reject_unknown(params, {f.name for f in dataclasses.fields(SFMParams)}, "[params]", path)
    env = _require_table(data.get("env", {}), "[env]", path)
    from .envs.base import ENV_OPTIONS  # the env's own keyword arguments

    _reject_unknown(env, set(ENV_OPTIONS), "[env]", path)
    for key, value in env.items():
        _check_env_value(key, value, ENV_OPTIONS[key], path)
    spec = SceneFile(path=path, id=data.get("id"), description=data.get("description", ""), params=params,
                     env=env, scene=scene)
    try:
        spec.make_scene(params=SFMParams(**params), seed=0)
    except SFMError as error:
        text = str(error)
        raise type(error)(text if str(path) in text else f"scene file {path}: {text}") from None
    return spec


def _check_env_value(key: str, value, annotation: str, path) -> None:
    """An [env] value of the type the environment's argument is annotated with (``float``, ``int``,
    ``str``, optionally ``| None``); the values themselves are checked when the env is made."""
    kinds = {part.strip() for part in annotation.split("|")}
    ok = ((value is None and "None" in kinds)
          or ("bool" in kinds and isinstance(value, bool))
          or ("str" in kinds and isinstance(value, str))
          or ("int" in kinds and isinstance(value, int) and not isinstance(value, bool))
          or ("float" in kinds and isinstance(value, (int, float)) and not isinstance(value, bool)))
    if not ok:
        raise InvalidParameter(f"scene file {path}: [env] {key} must be {annotation}, got {value!r}")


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


def _range(value, name: str, where: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise InvalidParameter(f"{where}: [scene.crowd] {name} must be [low, high] in m, got {value!r}")
    ends = (require_finite(f"{where}: {name}[0]", value[0]), require_finite(f"{where}: {name}[1]", value[1]))
    for k, x in enumerate(ends):
        require_at_most(f"{where}: [scene.crowd] |{name}[{k}]|", abs(x), MAX_COORDINATE, "m",
                        "sfm_env.scene.MAX_COORDINATE")
    return ends


def _targets(route, where: str) -> list:
    if not isinstance(route, (list, tuple)) or not route:
        raise InvalidParameter(f"{where}: route must be a non-empty list of targets (segments, then a final point "
                               f"or segment), got {route!r}")
    stages = []
    for k, stage in enumerate(route):
        if not isinstance(stage, (list, tuple)) or not stage:
            raise InvalidParameter(f"{where}: route[{k}] must be a point [x, y] or a segment [[x1, y1], [x2, y2]], "
                                   f"got {stage!r}")
        nested = [isinstance(part, (list, tuple)) for part in stage]
        if any(nested) and not all(nested):  # e.g. [[], 0]: neither a point nor a segment
            raise InvalidParameter(f"{where}: route[{k}] must be a point [x, y] or a segment [[x1, y1], [x2, y2]], "
                                   f"got {stage!r} (points mixed with numbers)")
        stages.append(tuple(map(tuple, stage)) if all(nested) else tuple(stage))
    return stages


def custom_scene(*, params: SFMParams, seed: int, walls, exits, route, crowd: dict, removal_distance=None,
                 wall_model: str = "projection", wall_sides=None, obstacles=(), name: str = "custom",
                 where: str = "custom scene") -> Scene:
    """A room from a scene file: a lattice crowd in a rectangle heading along ``route`` (list of targets).

    The walls must enclose the crowd: a start from which a pedestrian could walk off to infinity (an
    open room, or a crowd placed outside the walls) is an error; with ``removal_distance`` the
    exits count as closing the room (who crosses one is removed beyond it)."""
    n = require_integer(f"{where}: [scene.crowd] n_pedestrians", crowd.get("n_pedestrians"), minimum=1,
                        maximum=MAX_PEDESTRIANS)
    x_range = _range(crowd.get("x_range"), "x_range", where)
    y_range = _range(crowd.get("y_range"), "y_range", where)
    positions = lattice_in_rectangle(n=n, x_range=x_range, y_range=y_range, radius=params.radius)
    seed = require_seed("seed", seed)
    rng = np.random.default_rng(seed)
    sigma = require_non_negative(f"{where}: initial_speed_sigma", crowd.get("initial_speed_sigma", 0.1), "m/s")
    velocities = rng.normal(0.0, sigma, (n, 2))
    wall_array = encode_walls(walls, f"{where}: walls")
    exit_array = encode_walls(exits, f"{where}: exits")
    barriers = np.concatenate([wall_array, exit_array]) if removal_distance is not None else wall_array
    opening = first_unenclosed(positions, barriers, clearance=0.9 * params.radius)
    if opening is not None:
        raise InvalidParameter(
            f"{where}: the walls do not enclose the crowd - from {tuple(round(float(c), 3) for c in opening)} a "
            f"pedestrian can walk off to infinity (the crowd rectangle x {x_range}, y {y_range} is outside the "
            f"walls, or the walls leave a gap wider than a pedestrian{'' if removal_distance is not None else ' and no removal_distance removes those who leave'})")
    points = wall_array.reshape(-1, 2)
    bounds = ((float(points[:, 0].min()), float(points[:, 0].max())),
              (float(points[:, 1].min()), float(points[:, 1].max()))) if removal_distance is None and len(points) else None
    return Scene(params=params, positions=positions, velocities=velocities, walls=walls, wall_sides=wall_sides,
                 obstacles=obstacles, exits=exits, targets=Route(*_targets(route, where)), removal_distance=removal_distance,
                 wall_model=wall_model, bounds=bounds, seed=int(rng.integers(2**63)), name=name)
