"""The local shared reward (``reward="local"``): minus the time inside of the alive agents within the
sensing circle, itself included; it lies between the selfish ``"time"`` and the crowd's ``"shared"``."""
import numpy as np
import pytest

import sfm_env
from sfm_env.envs.task import StepStart, neighbourhood_sums


def task_of(reward, sensing_radius=3.0):
    env = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=1, n_pedestrians=6, reward=reward,
                           sensing_radius=sensing_radius)
    return env.control.task


def outcome(reward, positions, alive, sensing_radius=3.0, period=None):
    task = task_of(reward, sensing_radius)
    start = StepStart(time=np.zeros(1), alive=alive, positions=positions, directions=None)
    exit_time = np.full(alive.shape, np.inf)
    exit_time[0, 0] = 0.04  # agent 0 leaves 0.04 s into the 0.1 s step
    evacuated = np.isfinite(exit_time)
    rewards, _ = task.outcome(start, time=np.array([0.1]), exit_time=exit_time, evacuated=evacuated,
                              positions=positions, period=period)
    return rewards[0]


def test_far_apart_agents_get_their_own_time_and_a_close_group_the_groups_sum():
    alive = np.array([[True, True, True, True, True, False]])
    # 0, 1 within 3 m of each other; 2 and 3 alone; 4 alone; 5 out (counts for nobody, gets 0)
    positions = np.array([[[0.0, 0.0], [2.0, 0.0], [10.0, 0.0], [20.0, 0.0], [30.0, 0.0], [2.5, 0.0]]])
    local = outcome("local", positions, alive)
    own = outcome("time", positions, alive)
    assert np.allclose(own, [-0.04, -0.1, -0.1, -0.1, -0.1, 0.0])
    assert np.allclose(local, [-0.14, -0.14, -0.1, -0.1, -0.1, 0.0])


def test_a_circle_holding_everyone_gives_the_shared_reward_and_a_tiny_one_the_time_reward():
    rng = np.random.default_rng(3)
    alive = np.array([[True, True, False, True, True, True]])
    positions = rng.uniform(0.0, 2.0, (1, 6, 2))
    assert np.allclose(outcome("local", positions, alive, sensing_radius=10.0),
                       outcome("shared", positions, alive))
    spread = positions * 100.0  # > 1 m apart
    assert np.allclose(outcome("local", spread, alive, sensing_radius=1.0), outcome("time", spread, alive))


def test_neighbourhoods_wrap_in_a_periodic_corridor():
    values = np.array([[1.0, 2.0, 4.0]])
    positions = np.array([[[0.2, 1.0], [27.9, 1.0], [14.0, 1.0]]])
    alive = np.ones((1, 3), bool)
    assert neighbourhood_sums(values, positions, alive, 1.0, 28.0).tolist() == [[3.0, 3.0, 4.0]]
    assert neighbourhood_sums(values, positions, alive, 1.0, 0.0).tolist() == [[1.0, 2.0, 4.0]]


def test_the_vector_env_trains_on_the_local_reward_and_its_returns_lie_between_selfish_and_shared():
    returns = {}
    for reward in ("time", "local", "shared"):
        vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, reward=reward, n_pedestrians=40,
                               max_cycles=20)
        vec.reset(seed=11)
        total = np.zeros((2, 40))
        for _ in range(20):
            _, rew, _, _, _ = vec.step(np.tile([[1.0, 0.0]], (80, 1)).astype(np.float32))
            total += np.asarray(rew).reshape(2, 40)
        returns[reward] = total
    assert np.all(returns["shared"] <= returns["local"] + 1e-12)
    assert np.all(returns["local"] <= returns["time"] + 1e-12)
    assert np.any(returns["local"] < returns["time"]) and np.any(returns["local"] > returns["shared"])


def test_an_unknown_reward_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="local"):
        task_of("nearby")


def test_the_team_reward_mixes_the_own_time_and_the_crowds_mean():
    alive = np.array([[True, True, True, True, True, False]])
    positions = np.zeros((1, 6, 2))
    own = outcome("time", positions, alive)
    shared = outcome("shared", positions, alive)
    for tau in (0.0, 0.3, 1.0):
        task = task_of("team")
        task.team_spirit = tau
        start = StepStart(time=np.zeros(1), alive=alive, positions=None, directions=None)
        exit_time = np.full(alive.shape, np.inf)
        exit_time[0, 0] = 0.04
        team, _ = task.outcome(start, time=np.array([0.1]), exit_time=exit_time, evacuated=np.isfinite(exit_time))
        assert np.allclose(team[0], (1 - tau) * own + tau * shared / 6)


@pytest.mark.parametrize("tau", [-0.1, 1.5, float("nan")])
def test_a_team_spirit_outside_zero_one_is_refused(tau):
    with pytest.raises(ValueError, match="team_spirit"):
        sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=1, n_pedestrians=6, reward="team", team_spirit=tau)


def test_the_crowd_reward_pays_everyone_the_crowds_time_and_needs_absorbing_exits():
    alive = np.array([[True, True, False, True, True, True]])  # agent 2 left in an earlier step
    positions = np.zeros((1, 6, 2))
    task = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=1, n_pedestrians=6, reward="crowd",
                            exit_mode="absorb").control.task
    start = StepStart(time=np.zeros(1), alive=alive, positions=None, directions=None)
    exit_time = np.full(alive.shape, np.inf)
    exit_time[0, 0] = 0.04
    exit_time[0, 2] = -1.0
    crowd, _ = task.outcome(start, time=np.array([0.1]), exit_time=exit_time, evacuated=np.isfinite(exit_time))
    assert np.allclose(crowd[0], -(0.04 + 4 * 0.1))  # the same for all, the one out included
    with pytest.raises(ValueError, match="absorb"):
        task_of("crowd")
