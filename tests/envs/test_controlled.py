"""Learners inside a crowd (``controlled=``, ``background=``): slot counts, the seeded choice, B = 1
equality of the dict env and make_vec, the background policy at work, bad values, the PettingZoo API."""
import importlib.util

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import api_test, parallel_api_test
from pettingzoo.utils.conversions import parallel_to_aec

import sfm_env
from sfm_env import InvalidParameter, PolicyError
from sfm_env.envs.crowd import choose_controlled
from sfm_env.policies import ConstantSpeedPolicy, DesireForcePolicy

ROOM = dict(n_pedestrians=30, desired_speed=2.0)
ENV_ID = "sfm_env/Bottleneck-v0"


class Recording:
    """A background policy that remembers how many rows it was given, and walks at ``speed``."""

    def __init__(self, speed=1.0):
        self.speed = speed
        self.rows = []

    def act(self, observations):
        self.rows.append(len(observations))
        return np.tile([self.speed, 0.0], (len(observations), 1))


def test_only_the_learners_are_agents_and_slots():
    env = sfm_env.envs.make(ENV_ID, controlled=10, **ROOM)
    obs, infos = env.reset(seed=4)
    assert env.possible_agents == [f"learner_{j}" for j in range(10)] and list(obs) == env.possible_agents
    assert len(env.controlled_indices) == 10 and len(set(env.controlled_indices.tolist())) == 10
    for name, i in zip(env.possible_agents, env.controlled_indices):
        assert np.array_equal(obs[name], env._observe()[i])  # the learner's own observation
    vec = sfm_env.make_vec(ENV_ID, num_envs=3, controlled=10, **ROOM)
    vobs, vinfos = vec.reset(seed=4)
    assert vec.num_envs == 30 and vobs.shape == (30, 39) and vinfos["pedestrians"].shape == (3, 10)
    assert vec.action_space.shape == (30, 2)
    assert len(sfm_env.envs.make(ENV_ID, controlled=0.2, **ROOM).possible_agents) == 6  # round(0.2 x 30)
    explicit = sfm_env.envs.make(ENV_ID, controlled=[7, 3, 12], **ROOM)
    explicit.reset(seed=0)
    assert explicit.controlled_indices.tolist() == [7, 3, 12]
    explicit.reset(seed=9)
    assert explicit.controlled_indices.tolist() == [7, 3, 12]  # explicit indices: every episode


def test_the_choice_is_a_function_of_the_reset_seed_in_both_envs():
    env = sfm_env.envs.make(ENV_ID, controlled=5, **ROOM)
    chosen = {}
    for seed in (0, 1, 2, 0):
        env.reset(seed=seed)
        chosen.setdefault(seed, env.controlled_indices.tolist())
        assert env.controlled_indices.tolist() == chosen[seed]
        assert chosen[seed] == choose_controlled(n_pedestrians=30, count=5, seed=seed).tolist()
    assert len({tuple(c) for c in chosen.values()}) == 3  # other seeds, other learners
    vec = sfm_env.make_vec(ENV_ID, num_envs=3, controlled=5, max_cycles=3, **ROOM)
    _, infos = vec.reset(seed=0)
    assert infos["pedestrians"].tolist() == [chosen[0], chosen[1], chosen[2]]
    for _ in range(3):  # max_cycles: every scene ends and is reset with the next seeds 3, 4, 5
        _, _, _, _, infos = vec.step(np.zeros((15, 2), np.float32))
    assert infos["seeds"].tolist() == [3, 4, 5]
    assert infos["pedestrians"].tolist() == [choose_controlled(n_pedestrians=30, count=5, seed=s).tolist()
                                             for s in (3, 4, 5)]


@pytest.mark.parametrize("reward", ["time", "shared"])
@pytest.mark.parametrize("background", [None, ConstantSpeedPolicy(1.2)], ids=["plain-sfm", "constant-1.2"])
def test_one_scene_vector_env_equals_the_pettingzoo_env_with_learners_in_a_crowd(reward, background):
    kwargs = dict(ROOM, controlled=6, reward=reward, background=background, max_cycles=120, start="jittered")
    env = sfm_env.envs.make(ENV_ID, **kwargs)
    vec = sfm_env.make_vec(ENV_ID, num_envs=1, **kwargs)
    obs, _ = env.reset(seed=11)
    vobs, vinfo = vec.reset(seed=11)
    assert np.array_equal(vinfo["pedestrians"][0], env.controlled_indices)
    assert np.array_equal(np.stack([obs[a] for a in env.possible_agents]), vobs)
    rng = np.random.default_rng(2)
    exits = steps = 0
    while env.agents:
        actions = np.c_[rng.uniform(1.5, 3.0, 6), rng.normal(0.0, 0.2, 6)].astype(np.float32)
        obs, rew, term, trunc, infos = env.step({a: actions[env.agent_index[a]] for a in env.agents})
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions)
        steps += 1
        if vinfo.get("_final_obs", np.zeros(1, bool)).any():
            vobs = vinfo["final_obs"]
        for name in obs:
            j = env.agent_index[name]
            assert np.array_equal(obs[name], vobs[j]), (name, steps)
            assert rew[name] == vrew[j] and term[name] == vterm[j] and trunc[name] == vtrunc[j]
            if "exit_time" in infos[name]:
                assert infos[name]["exit_time"] == vinfo["exit_time"][j]
                exits += 1
    assert exits >= 3 and steps > 20


def test_the_background_policy_drives_the_other_pedestrians():
    recording = Recording(speed=0.0)
    env = sfm_env.envs.make(ENV_ID, controlled=5, background=recording, **ROOM)
    env.reset(seed=0)
    start = env.sim.positions.copy()
    for _ in range(40):
        env.step({a: np.array([2.0, 0.0], np.float32) for a in env.agents})
    assert recording.rows[:3] == [25, 25, 25]  # one row per background pedestrian, every step
    background = ~env._is_learner
    moved = np.linalg.norm(env.sim.positions - start, axis=1)
    # standing background (v_d = 0) barely moves; the learners walk at 2 m/s for 4 s
    assert moved[background].mean() < 0.5 < moved[env.controlled_indices].mean()
    plain = sfm_env.evaluate(DesireForcePolicy(), ENV_ID, seeds=[0], controlled=5, **ROOM)
    slow = sfm_env.evaluate(DesireForcePolicy(), ENV_ID, seeds=[0], controlled=5,
                            background=ConstantSpeedPolicy(1.0), **ROOM)
    assert slow.evacuation_times[0] > plain.evacuation_times[0] + 1.0  # a 1 m/s crowd is slower out
    vec_recording = Recording(speed=0.0)
    vec = sfm_env.make_vec(ENV_ID, num_envs=2, controlled=5, background=vec_recording, **ROOM)
    vec.reset(seed=0)
    vec.step(np.tile([2.0, 0.0], (10, 1)))
    assert vec_recording.rows == [50]  # both scenes' 25 background pedestrians in one call


def test_a_background_in_another_action_mode_and_a_mode_that_cannot_mix():
    # residual learners among a crowd read in "relative" (ConstantSpeedPolicy's mode): the crowd stands
    env = sfm_env.envs.make(ENV_ID, controlled=5, action_mode="residual", background=ConstantSpeedPolicy(0.0),
                            background_action_mode="relative", **ROOM)
    env.reset(seed=0)
    start = env.sim.positions.copy()
    for _ in range(30):
        env.step({a: np.zeros(2, np.float32) for a in env.agents})
    moved = np.linalg.norm(env.sim.positions - start, axis=1)
    assert moved[~env._is_learner].mean() < 0.5 < moved[env.controlled_indices].mean()
    with pytest.raises(InvalidParameter, match="background_action_mode='velocity' cannot be mixed"):
        sfm_env.envs.make(ENV_ID, controlled=5, background=ConstantSpeedPolicy(1.0),
                          background_action_mode="velocity", **ROOM)


def test_everyone_controlled_by_index_is_todays_env_bit_for_bit():
    plain = sfm_env.envs.make(ENV_ID, reward="shared", **ROOM)
    every = sfm_env.envs.make(ENV_ID, reward="shared", controlled=list(range(30)), **ROOM)
    obs_a, _ = plain.reset(seed=3)
    obs_b, _ = every.reset(seed=3)
    total_a = total_b = 0.0
    while plain.agents:
        obs_a, rew_a, *_ = plain.step({a: np.array([2.5, 0.1], np.float32) for a in plain.agents})
        obs_b, rew_b, *_ = every.step({a: np.array([2.5, 0.1], np.float32) for a in every.agents})
        total_a += sum(rew_a.values())
        total_b += sum(rew_b.values())
        assert [o.tobytes() for o in obs_a.values()] == [o.tobytes() for o in obs_b.values()]
    assert total_a == total_b and not every.agents


def test_evaluate_scores_the_whole_crowd_after_the_learners_are_out():
    """A learner that walks as the plain SFM changes nothing: the t_e of the crowd (the background
    run on alone once the learner is out) is the all-agents t_e bit for bit."""
    env = sfm_env.envs.make(ENV_ID, **ROOM)
    env.reset(seed=0)
    first = None
    while first is None:
        _, _, _, _, infos = env.step({})
        first = next((env.agent_index[a] for a, info in infos.items() if "exit_time" in info), None)
    learner = sfm_env.envs.make(ENV_ID, controlled=[first], **ROOM)
    learner.reset(seed=0)
    while learner.agents:
        learner.step({a: np.array([2.0, 0.0], np.float32) for a in learner.agents})
    assert learner.sim.n_evacuated < 24  # out before 80 % of the crowd: the rest is step_crowd's
    assert learner.step_crowd() is True
    with pytest.raises(InvalidParameter, match="still in env.agents"):
        env.reset(seed=0)
        env.step_crowd()
    everyone = sfm_env.evaluate(DesireForcePolicy(), ENV_ID, seeds=[0], **ROOM)
    inside = sfm_env.evaluate(DesireForcePolicy(), ENV_ID, seeds=[0], controlled=[first], **ROOM)
    assert inside.evacuation_times == everyone.evacuation_times
    assert inside.shared_returns == pytest.approx(everyone.shared_returns, rel=1e-12)


@pytest.mark.parametrize("controlled, message", [
    (0, "controlled = 0 learners must be in [1, 30]"),
    (31, "controlled = 31 learners must be in [1, 30]"),
    (-2, "controlled = -2 learners"),
    (0.0, "controlled = 0.0 as a fraction"),
    (1.5, "controlled = 1.5 as a fraction"),
    (float("nan"), "controlled = nan as a fraction"),
    ([1, 4, 1], "controlled index 1 is given more than once"),
    ([0, 30], "controlled index 30 is outside the scene's pedestrians 0..29"),
    ([-1, 2], "controlled index -1 is outside"),
    ([1.5, 2], "controlled indices must be integers, got [1.5, 2]"),
    ([], "non-empty sequence"),
    (True, "got True"),
    ("10", "got '10'"),
    ({"k": 3}, "controlled must be"),
])
def test_bad_controlled_values_are_named(controlled, message):
    for make in (lambda: sfm_env.envs.make(ENV_ID, controlled=controlled, **ROOM),
                 lambda: sfm_env.make_vec(ENV_ID, num_envs=2, controlled=controlled, **ROOM)):
        with pytest.raises(InvalidParameter) as caught:
            make()
        assert message in str(caught.value)


def test_a_bad_background_is_named():
    with pytest.raises(InvalidParameter, match="background must be None .* or a policy with act"):
        sfm_env.envs.make(ENV_ID, controlled=3, background="constant", **ROOM)

    class OneRow:
        def act(self, observations):
            return np.array([[1.0, 0.0]])

    env = sfm_env.envs.make(ENV_ID, controlled=3, background=OneRow(), **ROOM)
    env.reset(seed=0)
    with pytest.raises(PolicyError, match=r"background policy .*OneRow: act\(\) must return \(27, 2\)"):
        env.step({})


def test_parallel_api_with_ten_learners():
    parallel_api_test(sfm_env.envs.make(ENV_ID, controlled=10, max_cycles=25, **ROOM), num_cycles=25)
    parallel_api_test(sfm_env.envs.make(ENV_ID, controlled=10, max_cycles=25, exit_mode="absorb",
                                        background=ConstantSpeedPolicy(1.5), **ROOM), num_cycles=25)


def test_aec_api_with_ten_learners():
    api_test(parallel_to_aec(sfm_env.envs.make(ENV_ID, controlled=10, max_cycles=8, **ROOM)), num_cycles=8)


def test_pettingzoo_make_takes_controlled():
    env = pettingzoo.make("parallel", ENV_ID, controlled=10, **ROOM)
    env.reset(seed=0)
    assert len(env.agents) == 10


HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None


@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 is not installed (pip install 'sfm_env[rl]')")
def test_the_sb3_adapter_and_the_supersuit_recipe_see_only_the_learners():
    from stable_baselines3 import PPO

    from sfm_env.rl.sb3 import sb3_vec_env, supersuit_vec_env

    venv = sb3_vec_env(sfm_env.make_vec(ENV_ID, num_envs=2, controlled=3, action_mode="residual", reward="shared",
                                        **ROOM))
    assert venv.num_envs == 6 and venv.reset().shape == (6, 39)
    PPO("MlpPolicy", venv, n_steps=8, batch_size=24, n_epochs=1, seed=0, device="cpu").learn(48)
    chain = supersuit_vec_env(sfm_env.envs.make(ENV_ID, controlled=3, action_mode="residual", **ROOM), copies=2)
    assert chain.num_envs == 6 and chain.reset().shape == (6, 39)
    _, rewards, _, _ = chain.step(np.zeros((6, 2), np.float32))
    assert rewards.shape == (6,) and (rewards < 0).all()
