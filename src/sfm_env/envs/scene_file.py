"""``sfm_env/SceneFile-v0`` (``scene="envs/....toml"``) and the ids declared by scene files."""
from __future__ import annotations

from ..errors import InvalidParameter
from ..scene_files import load_scene_file
from .base import DOCSTRING_TEMPLATE, SFMParallelEnv


class SceneFileEnv(SFMParallelEnv):
    metadata = {**SFMParallelEnv.metadata, "name": "sfm_scene_file_v0"}

    def __init__(self, *, scene=None, **kwargs):
        if scene is None:
            raise InvalidParameter("SceneFile-v0 needs scene='path/to/scene.toml'")
        self.scene_file = load_scene_file(scene)
        self.metadata = {**self.metadata, "name": self.scene_file.path.stem}
        super().__init__(**{**self.scene_file.env, **self.scene_file.params, **kwargs})

    def make_scene(self, *, params, seed, **options):
        return self.scene_file.make_scene(params=params, seed=seed, **options)


SceneFileEnv.__doc__ = "A scene file (docs/scene_files.md) as a PettingZoo ParallelEnv.\n" + DOCSTRING_TEMPLATE.format(
    description="The scene declared in the TOML file ``scene``; its [params] and [env] tables are defaults "
                "that keyword arguments override.",
    scene_options="a built-in scene's options, or ``n_pedestrians`` for a custom room",
    max_cycles=SFMParallelEnv.default_max_cycles, reward=SFMParallelEnv.default_reward)
