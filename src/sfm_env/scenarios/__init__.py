"""Built-in scenes: the paper's :func:`bottleneck` and :func:`corridor`, and every other scene
module of this package (each registers its builder in :mod:`.registry`; all are imported here, so
a new scene is one new module). ``scenarios.<name>`` is each scene's builder."""
from __future__ import annotations

import importlib
import pkgutil

from .registry import all_scenes, build_scene, register_scene, scene_names, scene_spec

for _module in pkgutil.iter_modules(__path__):
    if _module.name != "registry" and not _module.name.startswith("_"):
        importlib.import_module(f"{__name__}.{_module.name}")
for _spec in all_scenes():
    globals()[_spec.builder.__name__] = _spec.builder

__all__ = ["build_scene", "register_scene", "scene_names", "scene_spec"] + [s.builder.__name__ for s in all_scenes()]
