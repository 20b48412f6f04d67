"""The scene registry: every built-in scene declares here its builder, its environment id and
defaults, and a description; the CLI (``sfm-env run NAME``), the scene files (``builtin = NAME``),
the PettingZoo ids, the sweeps' experiments (``scene=NAME``) and the docs all read it.

A new scene is one module in :mod:`sfm_env.scenarios` with a decorated builder::

    @register_scene(name="bottleneck_column", env_id="sfm_env/BottleneckColumn-v0",
                    description="...", env_defaults={"max_cycles": 3000})
    @reject_unknown_options
    def bottleneck_column(*, params=None, seed=0, ...) -> Scene: ...

(the package imports every module it holds, so nothing else needs an edit). A builder is
keyword-only, takes ``params`` (an :class:`~sfm_env.SFMParams` or None) and ``seed``, and its
other keyword arguments are the scene's options, with their defaults.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Callable

from ..errors import InvalidParameter, UnknownOption


@dataclass(frozen=True)
class SceneSpec:
    """One registered scene."""

    name: str
    builder: Callable = field(repr=False)
    env_id: str | None
    description: str
    env_defaults: dict = field(default_factory=dict)

    @property
    def options(self) -> dict:
        """The scene's options and their defaults (the builder's keyword arguments but params/seed)."""
        return {name: p.default for name, p in inspect.signature(self.builder).parameters.items()
                if p.kind is p.KEYWORD_ONLY and name not in ("params", "seed")}

    def build(self, *, params=None, seed: int = 0, **options):
        """The scene with these parameters, seed and options."""
        return self.builder(params=params, seed=seed, **options)


_SCENES: dict[str, SceneSpec] = {}


def register_scene(*, name: str, description: str, env_id: str | None = None, env_defaults: dict | None = None):
    """Decorator: register a scene builder under ``name`` (and, with ``env_id``, as a PettingZoo env)."""
    def decorator(builder):
        if name in _SCENES and _SCENES[name].builder is not builder:
            raise InvalidParameter(f"scene {name!r} is registered twice")
        _SCENES[name] = SceneSpec(name=name, builder=builder, env_id=env_id, description=description,
                                  env_defaults=dict(env_defaults or {}))
        return builder

    return decorator


def scene_names() -> list[str]:
    """The registered scene names."""
    return sorted(_SCENES)


def scene_spec(name: str) -> SceneSpec:
    """The registered scene ``name`` (an :class:`~sfm_env.UnknownOption` listing them otherwise)."""
    if not isinstance(name, str) or name not in _SCENES:
        raise UnknownOption(f"unknown scene {name!r}; registered scenes: {scene_names()}")
    return _SCENES[name]


def build_scene(name: str, *, params=None, seed: int = 0, **options):
    """Build the registered scene ``name``."""
    return scene_spec(name).build(params=params, seed=seed, **options)


def all_scenes() -> list[SceneSpec]:
    return [_SCENES[name] for name in scene_names()]


def option_descriptions(builder: Callable) -> dict[str, str]:
    """``{option: description}`` from the ``name : description`` lines of a builder's docstring
    (continuation lines joined), for the CLI's help and the env docstrings."""
    found: dict[str, str] = {}
    current = None
    for line in (builder.__doc__ or "").splitlines():
        stripped = line.strip()
        head, sep, rest = stripped.partition(" : ")
        if sep and head.isidentifier() and line.startswith("    ") and not line.startswith("        "):
            current = head
            found[current] = rest.strip()
        elif current and stripped and line.startswith("        "):
            found[current] += " " + stripped
        else:
            current = None
    return found
