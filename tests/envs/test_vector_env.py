"""The vector env (``sfm_env.make_vec``) is the PettingZoo env's task over B scenes: the same
spaces, and with B = 1 the same episode bit for bit; slots, autoreset, seeds; action and exit modes."""
import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import parallel_api_test

import sfm_env
from sfm_env.policies import DesireForcePolicy, act_on_dict

ROOM = dict(n_pedestrians=25, desired_speed=2.0)


def varied_actions(rng, env):
    """Actions that still lead out (random around the plain SFM), in the env's action mode."""
    n = len(env.possible_agents)
    if env.action_mode == "relative":
        actions = np.c_[rng.uniform(1.5, 3.0, n), rng.normal(0.0, 0.2, n)]
    elif env.action_mode == "residual":
        actions = np.c_[rng.uniform(-0.3, 0.5, n), rng.normal(0.0, 0.1, n)]
    else:
        e = env.sim.target_directions()
        turn = rng.normal(0.0, 0.2, n)
        c, s = np.cos(turn), np.sin(turn)
        actions = rng.uniform(1.5, 3.0, n)[:, None] * np.c_[c * e[:, 0] - s * e[:, 1], s * e[:, 0] + c * e[:, 1]]
    return actions.astype(np.float32)


@pytest.mark.parametrize("reward", ["time", "shared", "local", "progress"])
@pytest.mark.parametrize("action_mode", ["relative", "velocity", "residual"])
def test_one_scene_vector_env_equals_the_pettingzoo_env_bit_for_bit(reward, action_mode):
    kwargs = dict(ROOM, reward=reward, action_mode=action_mode, max_cycles=80)
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", **kwargs)
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=1, **kwargs)
    obs, _ = env.reset(seed=5)
    vobs, vinfo = vec.reset(seed=5)
    assert vec.single_observation_space == env.observation_space("ped_0")
    assert vec.single_action_space == env.action_space("ped_0")
    assert np.array_equal(np.stack([obs[a] for a in env.possible_agents]), vobs)
    rng = np.random.default_rng(1)
    exits = 0
    while env.agents:
        actions = varied_actions(rng, env)
        listed = [env.agent_index[a] for a in env.agents]
        obs, rew, term, trunc, infos = env.step({env.possible_agents[i]: actions[i] for i in listed})
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions)
        if vinfo.get("_final_obs", np.zeros(1, bool)).any():
            vobs = vinfo["final_obs"]  # the scene ended and was reset: compare its last observations
        for i in listed:
            name = env.possible_agents[i]
            assert np.array_equal(obs[name], vobs[i]), (name, env.cycles)
            assert rew[name] == vrew[i] and term[name] == vterm[i] and trunc[name] == vtrunc[i]
            if "exit_time" in infos[name]:
                assert infos[name]["exit_time"] == vinfo["exit_time"][i]
                exits += 1
    assert exits > 5


@pytest.mark.parametrize("reward", ["crowd", "time"])
def test_absorbing_vector_env_equals_the_absorbing_pettingzoo_env(reward):
    """exit_mode="absorb": every slot stays until its scene ends (the PettingZoo env's agents stay in
    env.agents), rewards of those out as the task pays them (the crowd's with reward="crowd")."""
    kwargs = dict(ROOM, reward=reward, exit_mode="absorb", max_cycles=60)
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", **kwargs)
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=1, **kwargs)
    env.reset(seed=5)
    vec.reset(seed=5)
    rng = np.random.default_rng(2)
    out_rewards, out_before = [], set()
    while env.agents:
        actions = varied_actions(rng, env)
        obs, rew, term, trunc, infos = env.step({a: actions[env.agent_index[a]] for a in env.agents})
        vobs, vrew, vterm, vtrunc, vinfo = vec.step(actions)
        if vinfo.get("_final_obs", np.zeros(1, bool)).any():
            vobs = vinfo["final_obs"]
        for name in obs:
            i = env.agent_index[name]
            assert np.array_equal(obs[name], vobs[i]) and rew[name] == vrew[i]
            assert term[name] == vterm[i] and trunc[name] == vtrunc[i]
            if name in out_before:  # out before this step
                out_rewards.append(rew[name])
        out_before = {name for name in obs if not infos[name]["alive"]}
        assert len(set(term.values())) == 1 and len(set(trunc.values())) == 1  # everyone ends together
    assert out_rewards  # someone left before the end
    if reward == "crowd":
        assert min(out_rewards) < 0.0  # those out still pay the crowd's time
    else:
        assert set(out_rewards) == {0.0}


def test_slots_autoreset_and_alive_mask():
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=3, max_cycles=40, n_pedestrians=16, desired_speed=3.0)
    obs, info = vec.reset(seed=0)
    assert obs.shape == (48, vec.single_observation_space.shape[0]) and obs.dtype == np.float32
    assert vec.metadata["autoreset_mode"].name == "SAME_STEP" and vec.num_envs == 48 and vec.n_scenes == 3
    plain = np.tile([3.0, 0.0], (48, 1))
    dead_before = np.zeros(48, bool)
    for step in range(40):
        obs, rew, term, trunc, info = vec.step(plain)
        assert obs.dtype == np.float32 and rew.dtype == np.float32 and vec.observation_space.contains(obs)
        assert not (rew[dead_before] != 0).any()  # dead slots earn nothing
        dead_before = ~info["alive"]
        if step == 39:
            assert trunc.any() and info["_final_obs"].all()  # every scene hit max_cycles and was reset
            assert info["alive"].all() and (vec.cycles == 0).all()
            assert list(info["seeds"]) == [3, 4, 5]
    assert term.sum() + trunc.sum() > 0


def test_seeds_make_episodes_reproducible_and_copies_differ_in_start():
    a = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=16, start="jittered")
    b = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=16, start="jittered")
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert np.array_equal(oa, ob)
    x = a.batch.positions
    assert not np.allclose(x[0], x[1])  # the copies start from different positions
    for _ in range(5):
        ra = a.step(np.tile([1.0, 0.0], (32, 1)))
        rb = b.step(np.tile([1.0, 0.0], (32, 1)))
        assert all(np.array_equal(u, v) for u, v in zip(ra[:4], rb[:4]))


def test_residual_zero_is_the_plain_sfm_bit_for_bit():
    def exits(action_mode, policy):
        env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", action_mode=action_mode, max_cycles=150, **ROOM)
        obs, _ = env.reset(seed=3)
        out = {}
        while env.agents:
            obs, _, _, _, infos = env.step(policy(obs))
            out.update({a: i["exit_time"] for a, i in infos.items() if "exit_time" in i})
        return out

    plain = exits("relative", lambda obs: act_on_dict(DesireForcePolicy(), obs))
    residual = exits("residual", lambda obs: {a: np.zeros(2, np.float32) for a in obs})
    assert plain == residual and len(plain) > 15


def test_absorb_keeps_every_agent_until_the_last_is_out():
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", exit_mode="absorb", max_cycles=400, n_pedestrians=9,
                          desired_speed=2.0)
    obs, _ = env.reset(seed=0)
    frozen = {}
    while env.agents:
        assert len(env.agents) == 9
        obs, rew, term, trunc, infos = env.step({a: np.array([2.0, 0.0], np.float32) for a in env.agents})
        for a, info in infos.items():
            if not info["alive"]:
                if a in frozen:
                    assert np.array_equal(obs[a], frozen[a]) and rew[a] == 0.0
                frozen.setdefault(a, obs[a])
    assert all(term.values()) and len(frozen) == 9
    parallel_api_test(pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", exit_mode="absorb", n_pedestrians=9,
                                      max_cycles=30), num_cycles=30)


def test_an_unstable_step_truncates_when_asked():
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=225, k_n=0.0, desired_speed=10.0,
                          dt="paper", on_unstable="truncate", max_cycles=40)
    obs, _ = env.reset(seed=0)
    for _ in range(40):
        obs, rew, term, trunc, infos = env.step({})
        if any("unstable" in i for i in infos.values()):
            break
    assert all(trunc[a] or term[a] for a in trunc) and any(trunc.values()) and not env.agents
    assert "crossed" in next(iter(infos.values()))["unstable"]
    with pytest.raises(sfm_env.SimulationUnstable):
        strict = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=225, k_n=0.0, desired_speed=10.0,
                                 dt="paper", max_cycles=40)
        strict.reset(seed=0)
        for _ in range(40):
            strict.step({})


def test_the_env_step_defaults_to_the_validated_one():
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9).dt == 1e-3
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n=0.0).dt == 5e-4
    # the step must hold for the speeds the agents can ask for (max_desired_speed), not only the scene's
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n=0.0, desired_speed=4.0,
                           max_desired_speed=10.5).dt == 1e-4
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n=1.2e6).dt == 2e-3
    fast = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n=1.2e6, desired_speed=6.0)
    assert fast.max_desired_speed == 12.0 and fast.dt == 1e-3  # 2 ms holds to 10 m/s only
    assert pettingzoo.make("parallel", "sfm_env/BottleneckColumn-v0", n_pedestrians=9, k_n=1.2e6).dt == 1e-3
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n=2.62e4).dt == 1e-4
    assert pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, dt="paper").dt == 1e-4
    assert pettingzoo.make("parallel", "sfm_env/Corridor-v0", density=9.0).dt == 2.5e-4
    with pytest.raises(sfm_env.InvalidParameter, match="paper"):
        pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, dt="fast")


@pytest.mark.parametrize("actions, received", [
    (np.zeros((2, 18)), "shape (2, 18) of float64"),  # transposed
    (np.zeros(36), "shape (36,) of float64"),  # flat
    (np.full((18, 2), "1"), "<U1"),
    (np.ones((18, 2), complex), "complex128"),
])
def test_step_takes_exactly_num_envs_by_2_real_numbers(actions, received):
    """A transposed (2, N) or flat (2N,) array was reshaped into actions, strings were parsed and
    complex numbers lost their imaginary part (a ComplexWarning only)."""
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=9)
    vec.reset(seed=0)
    with pytest.raises(sfm_env.InvalidParameter) as failure:
        vec.step(actions)
    assert "(18, 2) array of real numbers" in str(failure.value) and received in str(failure.value)
    assert vec.step([[1.0, 0.0]] * 18)[0].shape == (18, vec.single_observation_space.shape[0])  # lists are fine


def test_make_vec_refuses_local_steps_when_made_not_at_reset():
    with pytest.raises(sfm_env.InvalidParameter, match="dt='local'"):
        sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=9, dt="local")


UNSTABLE = dict(n_pedestrians=25, dt=0.02, desired_speed=8.0, k_n=1.2e6, max_cycles=30)  # blows up at cycle ~11


def test_on_unstable_raise_is_honoured_by_the_vector_env():
    """on_unstable="raise" was silently ignored: the batched env always truncated."""
    plain = np.tile([8.0, 0.0], (50, 1))
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, **UNSTABLE)
    assert vec.on_unstable == "truncate"  # the batched env's default: a training run survives
    vec.reset(seed=0)
    flagged = [vec.step(plain)[4]["unstable"].any() for _ in range(30)]
    assert any(flagged)
    strict = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, on_unstable="raise", **UNSTABLE)
    strict.reset(seed=0)
    with pytest.raises(sfm_env.SimulationUnstable):
        for _ in range(30):
            strict.step(plain)
