"""PettingZoo API conformance of every registered sfm_env id."""
import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, parallel_api_test
from pettingzoo.utils.conversions import parallel_to_aec

import sfm_env
from sfm_env.envs import registered_ids

from env_cases import SMALL


def test_every_registered_id_has_a_small_test_scene():
    assert sorted(SMALL) == [env_id for env_id in registered_ids() if env_id.startswith("sfm_env/")]
    assert {"sfm_env/Bottleneck-v0", "sfm_env/Corridor-v0"} <= set(pettingzoo.parallel_registry)


@pytest.mark.parametrize("env_id", sorted(SMALL))
def test_parallel_api(env_id):
    env = pettingzoo.make("parallel", env_id, max_cycles=25, **SMALL[env_id])
    parallel_api_test(env, num_cycles=25)


@pytest.mark.parametrize("env_id", sorted(SMALL))
def test_aec_api(env_id):
    env = parallel_to_aec(sfm_env.envs.make(env_id, max_cycles=8, **SMALL[env_id]))
    api_test(env, num_cycles=8)


@pytest.mark.parametrize("action_mode", ["relative", "velocity"])
def test_observations_are_float32_in_the_shared_space(action_mode):
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", n_pedestrians=20, action_mode=action_mode)
    obs, _ = env.reset(seed=3)
    space = env.observation_space("ped_0")
    assert space is env.observation_space("ped_7") and space.shape == (39,) and space.dtype == np.float32
    for _ in range(3):
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})
    assert all(o.dtype == np.float32 and space.contains(o) for o in obs.values())
    assert env.state().shape == env.state_space.shape and env.state_space.contains(env.state())


def test_observation_content_of_a_corner_pedestrian():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", n_pedestrians=225, initial_speed_sigma=0.0)
    obs, _ = env.reset(seed=0)
    o = obs["ped_0"].astype(float)  # lattice cell (0, 0): centre (2/3, 2/3) m
    c = 20.0 / 15 / 2
    np.testing.assert_allclose(o[0:2], 0.0)
    assert o[2] == 1.0  # v_d
    np.testing.assert_allclose(o[3:5], [20.0 - c, 9.84 - c], rtol=1e-6)
    np.testing.assert_allclose(o[5], np.hypot(20.0 - c, 9.84 - c), rtol=1e-6)
    # nearest neighbours: the lattice spacing 4/3 m to +x and +y (two), then the diagonal
    assert sorted(np.abs(o[6:8]).tolist() + np.abs(o[11:13]).tolist()) == pytest.approx([0, 0, 2 * c, 2 * c])
    np.testing.assert_allclose(np.abs(o[16:18]), [2 * c, 2 * c], rtol=1e-6)
    assert o[6 + 4] == o[11 + 4] == o[16 + 4] == 1.0
    np.testing.assert_allclose(np.hypot(*o[-3:-1]), c, rtol=1e-6)  # nearest wall 2/3 m away
    assert o[-1] == 0.0  # nobody within 1 m


def test_unknown_option_and_bad_control_interval():
    with pytest.raises(sfm_env.UnknownOption, match="door_wdith"):
        sfm_env.envs.make("sfm_env/Bottleneck-v0", door_wdith=1.0)
    with pytest.raises(sfm_env.InvalidParameter, match="whole number"):
        sfm_env.envs.make("sfm_env/Bottleneck-v0", control_interval=0.10005)


def test_rgb_frame():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", n_pedestrians=20, render_mode="rgb_array", color_by="contacts")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.std() > 0
