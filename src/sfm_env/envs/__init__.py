"""PettingZoo parallel environments of sfm_env, registered on import with ``pettingzoo.register``.

    >>> import pettingzoo, sfm_env
    >>> env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=50)
    >>> env = sfm_env.envs.make("sfm_env/SceneFile-v0", scene="envs/wide_door.toml")
    >>> env = sfm_env.envs.make(task="guides")   # a task of sfm_env.tasks: 10 learners in a 225 crowd

Entry points are strings, so the env classes (and gymnasium's spaces) load on first ``make``.
Scene files in the repository's ``envs/`` folder that declare an ``id`` are registered too.
"""
from __future__ import annotations

import functools
import warnings
from pathlib import Path

import pettingzoo

#: ids not from the scene registry
SCENE_FILE_ID = "sfm_env/SceneFile-v0"
#: the repository's scene folder (present in a source checkout / editable install)
SCENE_DIR = Path(__file__).resolve().parents[3] / "envs"
_REGISTERED: dict[str, str | Path] = {}


def _scene_file_env(path: Path, **kwargs):
    from .scene_file import SceneFileEnv

    return SceneFileEnv(scene=path, **kwargs)


def _conflicting_id(env_id: str, paths: list, **kwargs):
    from ..errors import InvalidParameter

    raise InvalidParameter(f"environment id {env_id!r} is declared by several scene files: "
                           f"{[str(p) for p in paths]}; give each file its own id")


def register_scene_file(path) -> str | None:
    """Register a scene file under the ``id = "..."`` it declares; returns the id (None: no id, not registered).

    The file is checked whole (:func:`~sfm_env.scene_files.load_scene_file`); an id that is
    already registered (a built-in one, or another file's) is refused with an
    :class:`~sfm_env.InvalidParameter` naming both."""
    from ..errors import InvalidParameter
    from ..scene_files import load_scene_file

    spec = load_scene_file(path)
    if spec.id is None:
        return None
    owner = _REGISTERED.get(spec.id)
    if owner is not None:
        if isinstance(owner, Path) and owner.resolve() == Path(path).resolve():
            return spec.id
        raise InvalidParameter(f"scene file {path} declares id {spec.id!r}, already registered by {owner}; "
                               f"give it another id")
    pettingzoo.register("parallel", spec.id, entry_point=functools.partial(_scene_file_env, Path(path)))
    _REGISTERED[spec.id] = Path(path)
    return spec.id


def _register_folder(folder: Path) -> None:
    """Register the scene files of ``folder`` that declare an id, at import: only their ``id`` is read
    now (the file is checked whole when the env is made). A file that cannot be parsed is skipped
    with a warning, never breaking ``import sfm_env``; an id declared by two files is registered as
    an error naming both; a file claiming a built-in id is skipped with a warning."""
    from ..scene_files import parse_scene_file

    declared: dict[str, list[Path]] = {}
    for path in sorted(folder.glob("*.toml")):
        try:
            env_id = parse_scene_file(path).get("id")
        except Exception as error:  # noqa: BLE001 - a broken file must not break the import
            warnings.warn(f"sfm_env: skipping scene file {path}: {error}", stacklevel=3)
            continue
        if env_id is None:
            continue
        if env_id in builtin_ids():
            warnings.warn(f"sfm_env: skipping scene file {path}: it declares the built-in id {env_id!r}", stacklevel=3)
            continue
        declared.setdefault(env_id, []).append(path)
    for env_id, paths in declared.items():
        if env_id in _REGISTERED:
            continue
        if len(paths) > 1:
            warnings.warn(f"sfm_env: environment id {env_id!r} is declared by {len(paths)} scene files "
                          f"{[str(p) for p in paths]}; none is registered under it", stacklevel=3)
            entry = functools.partial(_conflicting_id, env_id, paths)
        else:
            entry = functools.partial(_scene_file_env, paths[0])
        pettingzoo.register("parallel", env_id, entry_point=entry)
        _REGISTERED[env_id] = paths[0] if len(paths) == 1 else tuple(paths)


def _make_scene_env(scene_name: str, **kwargs):
    from .scene_env import env_class

    return env_class(scene_name)(**kwargs)


def builtin_ids() -> dict[str, str]:
    """The env ids of the registered scenes (:mod:`sfm_env.scenarios.registry`) and the scene-file env."""
    from ..scenarios import registry

    ids = {spec.env_id: spec.name for spec in registry.all_scenes() if spec.env_id}
    ids[SCENE_FILE_ID] = "scene file"
    return ids


def register_envs() -> None:
    """Register every registered scene's env id, the scene-file env and the ``envs/*.toml`` files
    with an id (idempotent)."""
    from ..scenarios import registry

    for spec in registry.all_scenes():
        if spec.env_id and spec.env_id not in _REGISTERED:
            pettingzoo.register("parallel", spec.env_id, entry_point=functools.partial(_make_scene_env, spec.name))
            _REGISTERED[spec.env_id] = spec.name
    if SCENE_FILE_ID not in _REGISTERED:
        pettingzoo.register("parallel", SCENE_FILE_ID, entry_point="sfm_env.envs.scene_file:SceneFileEnv")
        _REGISTERED[SCENE_FILE_ID] = "sfm_env.envs.scene_file:SceneFileEnv"
    if SCENE_DIR.is_dir():
        _register_folder(SCENE_DIR)


def registered_ids() -> list[str]:
    """Every env id this package registered with PettingZoo."""
    return sorted(_REGISTERED)


def make(env_id: str | None = None, *, task: str | None = None, **kwargs):
    """``pettingzoo.make("parallel", env_id, **kwargs)`` for an sfm_env id (an unknown id is an
    :class:`~sfm_env.UnknownOption` listing the registered ones). ``task="stiff"`` (a name of
    :mod:`sfm_env.tasks`) takes the task's env id and settings, ``kwargs`` overriding them."""
    if task is not None:
        from ..tasks import get_task

        env_id, kwargs = get_task(task).resolve(env_id, kwargs)
    elif env_id is None:
        from ..errors import InvalidParameter

        raise InvalidParameter("make needs an env id (e.g. 'sfm_env/Bottleneck-v0') or task= (a name of "
                               "sfm_env.tasks)")
    if env_id not in _REGISTERED:
        from ..errors import UnknownOption

        raise UnknownOption(f"unknown environment id {env_id!r}; sfm_env registers {registered_ids()}")
    return pettingzoo.make("parallel", env_id, **kwargs)


register_envs()
