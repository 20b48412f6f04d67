"""``sfm_env/Corridor-v0``: the paper's periodic corridor, each pedestrian an agent (truncation only)."""
from __future__ import annotations

from .. import scenarios
from .base import DOCSTRING_TEMPLATE, SFMParallelEnv


class CorridorEnv(SFMParallelEnv):
    metadata = {**SFMParallelEnv.metadata, "name": "sfm_corridor_v0"}
    default_max_cycles = 500  # 50 s at control_interval = 0.1 s
    default_reward = "progress"

    def make_scene(self, *, params, seed, **options):
        return scenarios.corridor(params=params, seed=seed, **options)


CorridorEnv.__doc__ = "Periodic corridor (SPEC §2) as a PettingZoo ParallelEnv.\n" + DOCSTRING_TEMPLATE.format(
    description="A corridor periodic in x (``length``, default 28 m) between walls y = 0 and ``width`` "
                "(default 22 m), at global density ``density`` (p/m^2); everyone heads +x. No exits: "
                "episodes end by truncation only. Use a small ``length``/``width`` for fast tests.",
    scene_options="``density``, ``length``, ``width``, ``wall_model``, ``initial_speed_sigma``",
    max_cycles=CorridorEnv.default_max_cycles, reward=CorridorEnv.default_reward)
