"""Every registered scene (:mod:`sfm_env.scenarios.registry`) as a PettingZoo parallel env: one
generic class, :class:`SceneEnv`, specialised per scene by :func:`env_class` (its name, defaults
and docstring come from the registry; no file per scene)."""
from __future__ import annotations

from ..scenarios.registry import scene_spec
from .base import DOCSTRING_TEMPLATE, SFMParallelEnv


class SceneEnv(SFMParallelEnv):
    """A registered scene as an env; see :func:`env_class` (and ``help`` of its result) for the docs."""

    scene_name: str = ""

    def __init__(self, **kwargs):
        spec = scene_spec(self.scene_name)
        super().__init__(**{**spec.env_defaults, **kwargs})

    def make_scene(self, *, params, seed, **options):
        return scene_spec(self.scene_name).build(params=params, seed=seed, **options)


_CLASSES: dict[str, type] = {}


def env_class(scene_name: str) -> type:
    """The env class of a registered scene (e.g. ``env_class("bottleneck")``, registered as
    ``sfm_env/Bottleneck-v0``), with the Gymnasium-style docstring of that scene."""
    if scene_name not in _CLASSES:
        spec = scene_spec(scene_name)
        camel = "".join(part.capitalize() for part in spec.name.split("_"))
        metadata_name = (spec.env_id or f"sfm_env/{camel}-v0").split("/")[-1].replace("-", "_").lower()
        cls = type(f"{camel}Env", (SceneEnv,), {
            "scene_name": spec.name,
            "metadata": {**SFMParallelEnv.metadata, "name": f"sfm_{metadata_name}"},
            "__module__": __name__,
        })
        defaults = {**{"max_cycles": SFMParallelEnv.default_max_cycles, "reward": SFMParallelEnv.default_reward},
                    **spec.env_defaults}
        cls.__doc__ = (f"``{spec.env_id}``: the {spec.name} scene as a PettingZoo ParallelEnv.\n"
                       + DOCSTRING_TEMPLATE.format(
                           description=spec.description,
                           scene_options=", ".join(f"``{name}`` (default {default!r})"
                                                   for name, default in spec.options.items()),
                           max_cycles=defaults["max_cycles"], reward=defaults["reward"]))
        _CLASSES[scene_name] = cls
    return _CLASSES[scene_name]
