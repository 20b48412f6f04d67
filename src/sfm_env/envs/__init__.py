"""PettingZoo parallel environments of sfm_env, registered on import with ``pettingzoo.register``.

    >>> import pettingzoo, sfm_env
    >>> env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=50)
    >>> env = sfm_env.envs.make("sfm_env/SceneFile-v0", scene="envs/wide_door.toml")

Entry points are strings, so the env classes (and gymnasium's spaces) load on first ``make``.
Scene files in the repository's ``envs/`` folder that declare an ``id`` are registered too.
"""
from __future__ import annotations

import functools
from pathlib import Path

import pettingzoo

BUILTIN_IDS = {
    "sfm_env/Bottleneck-v0": "sfm_env.envs.bottleneck:BottleneckEnv",
    "sfm_env/Corridor-v0": "sfm_env.envs.corridor:CorridorEnv",
    "sfm_env/SceneFile-v0": "sfm_env.envs.scene_file:SceneFileEnv",
}
#: the repository's scene folder (present in a source checkout / editable install)
SCENE_DIR = Path(__file__).resolve().parents[3] / "envs"
_REGISTERED: dict[str, str | Path] = {}


def _scene_file_env(path: Path, **kwargs):
    from .scene_file import SceneFileEnv

    return SceneFileEnv(scene=path, **kwargs)


def register_scene_file(path) -> str | None:
    """Register a scene file under the ``id = "..."`` it declares; returns the id (None: no id, not registered)."""
    from ..scene_files import load_scene_file

    spec = load_scene_file(path)
    if spec.id and spec.id not in _REGISTERED:
        pettingzoo.register("parallel", spec.id, entry_point=functools.partial(_scene_file_env, Path(path)))
        _REGISTERED[spec.id] = Path(path)
    return spec.id


def register_envs() -> None:
    """Register the built-in ids and the ``envs/*.toml`` files with an id (idempotent)."""
    for env_id, entry_point in BUILTIN_IDS.items():
        if env_id not in _REGISTERED:
            pettingzoo.register("parallel", env_id, entry_point=entry_point)
            _REGISTERED[env_id] = entry_point
    if SCENE_DIR.is_dir():
        for path in sorted(SCENE_DIR.glob("*.toml")):
            register_scene_file(path)


def registered_ids() -> list[str]:
    """Every env id this package registered with PettingZoo."""
    return sorted(_REGISTERED)


def make(env_id: str, **kwargs):
    """``pettingzoo.make("parallel", env_id, **kwargs)`` for an sfm_env id."""
    return pettingzoo.make("parallel", env_id, **kwargs)


register_envs()
