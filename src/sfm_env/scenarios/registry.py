"""The scene registry: every built-in scene declares here its builder, its environment id and
defaults, and a description; the CLI (``sfm-env run NAME``), the scene files (``builtin = NAME``),
the PettingZoo ids, the sweeps' experiments (``scene=NAME``) and the docs all read it.

A new scene is one module in :mod:`sfm_env.scenarios` with a decorated builder::

    @register_scene(name="bottleneck_column", env_id="sfm_env/BottleneckColumn-v0",
                    description="...", env_defaults={"max_cycles": 3000},
                    validated_steps=(ValidatedStep(1e-3, "docs/accuracy.md ...", k_n_min=1.2e5),))
    @reject_unknown_options
    def bottleneck_column(*, params=None, seed=0, ...) -> Scene: ...

(the package imports every module it holds, so nothing else needs an edit). A builder is
keyword-only, takes ``params`` (an :class:`~sfm_env.SFMParams` or None) and ``seed``, and its
other keyword arguments are the scene's options, with their defaults. ``validated_steps`` are
the larger-than-paper steps validated for the scene (:class:`sfm_env.stability.ValidatedStep`,
each with its parameter region and the evidence's location): the envs' default step reads them
(:func:`sfm_env.stability.validated_dt`); a scene that declares none runs at the paper's 1e-4 s.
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
    validated_steps: tuple = ()  # of sfm_env.stability.ValidatedStep, tried in order

    @property
    def options(self) -> dict:
        """The scene's options and their defaults (the builder's keyword arguments but params/seed)."""
        return {name: p.default for name, p in inspect.signature(self.builder).parameters.items()
                if p.kind is p.KEYWORD_ONLY and name not in ("params", "seed")}

    def build(self, *, params=None, seed: int = 0, **options):
        """The scene with these parameters, seed and options."""
        return self.builder(params=params, seed=seed, **options)


_SCENES: dict[str, SceneSpec] = {}


def register_scene(*, name: str, description: str, env_id: str | None = None, env_defaults: dict | None = None,
                   validated_steps=()):
    """Decorator: register a scene builder under ``name`` (and, with ``env_id``, as a PettingZoo env),
    with the steps validated for it (:class:`sfm_env.stability.ValidatedStep`, first match wins)."""
    from ..stability import ValidatedStep

    validated_steps = tuple(validated_steps)
    for step in validated_steps:
        if not isinstance(step, ValidatedStep):
            raise InvalidParameter(f"scene {name!r}: validated_steps must be sfm_env.stability.ValidatedStep, "
                                   f"got {step!r}")

    def decorator(builder):
        if name in _SCENES and _SCENES[name].builder is not builder:
            raise InvalidParameter(f"scene {name!r} is registered twice")
        _SCENES[name] = SceneSpec(name=name, builder=builder, env_id=env_id, description=description,
                                  env_defaults=dict(env_defaults or {}), validated_steps=validated_steps)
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


def registered_scene(name) -> SceneSpec | None:
    """The registered scene ``name``, or None (a scene file's name, say); the built-in scenes are
    registered on first use."""
    import sfm_env.scenarios  # noqa: F401  (imports every scene module: each registers itself)

    return _SCENES.get(name) if isinstance(name, str) else None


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
