"""``sfm_env/Bottleneck-v0``: the paper's evacuation room, each pedestrian an agent."""
from __future__ import annotations

from .. import scenarios
from .base import DOCSTRING_TEMPLATE, SFMParallelEnv


class BottleneckEnv(SFMParallelEnv):
    metadata = {**SFMParallelEnv.metadata, "name": "sfm_bottleneck_v0"}
    default_max_cycles = 3000  # 300 s at control_interval = 0.1 s
    default_reward = "time"

    def make_scene(self, *, params, seed, **options):
        return scenarios.bottleneck(params=params, seed=seed, **options)


BottleneckEnv.__doc__ = "Bottleneck evacuation (SPEC §2) as a PettingZoo ParallelEnv.\n" + DOCSTRING_TEMPLATE.format(
    description="A 20 m x 20 m room with a 0.92 m door; 225 pedestrians (``n_pedestrians``) start on a "
                "lattice and leave through the door. Agents terminate when their centre crosses x = 20 m.",
    scene_options="``n_pedestrians``, ``door_width``, ``wall_model``, ``removal_distance``, "
                  "``initial_speed_sigma``, ``reinject``",
    max_cycles=BottleneckEnv.default_max_cycles, reward=BottleneckEnv.default_reward)
