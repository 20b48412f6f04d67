"""Episode semantics: bit-identity with the plain Simulator, exits, determinism, SuperSuit."""
import numpy as np
import pytest

import sfm_env
from sfm_env.policies import DesireForcePolicy, act_on_dict

ROOM = dict(n_pedestrians=30, desired_speed=2.0)


def run_default_episode(env, seed):
    obs, _ = env.reset(seed=seed)
    trace, exits = [], {}
    policy = DesireForcePolicy()
    while env.agents:
        obs, rew, term, trunc, infos = env.step(act_on_dict(policy, obs))
        trace.append((sorted(obs), np.stack(list(obs.values())), np.array(list(rew.values()))))
        exits.update({a: i["exit_time"] for a, i in infos.items() if "exit_time" in i})
    return trace, exits


def test_default_policy_is_bit_identical_to_the_plain_simulator():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", max_cycles=150, **ROOM)
    _, exits = run_default_episode(env, seed=4)
    sim = sfm_env.Simulator(sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=2.0),
                                                         n_pedestrians=30, seed=4), dt=env.dt)
    sim.run_until_evacuated(fraction=1.0, t_max=15.0)
    expected = sim.exit_times
    assert np.isfinite(expected).sum() >= 25  # most of the room is out within 15 s
    got = np.full(30, np.inf)
    for agent, t in exits.items():
        got[env.agent_index[agent]] = t
    np.testing.assert_array_equal(got, expected)  # bit for bit, inf where not out


def test_same_seed_same_episode():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", max_cycles=40, reward="shared", **ROOM)
    first, exits1 = run_default_episode(env, seed=2)
    second, exits2 = run_default_episode(env, seed=2)
    assert exits1 == exits2 and len(exits1) > 0
    assert len(first) == len(second) == 40
    for (a1, o1, r1), (a2, o2, r2) in zip(first, second):
        assert a1 == a2
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
    third, _ = run_default_episode(env, seed=3)
    assert not np.array_equal(first[0][1], third[0][1])


def test_agents_leave_exactly_when_they_cross_the_door_and_never_return():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", max_cycles=400, **ROOM)
    obs, _ = env.reset(seed=0)
    gone = set()
    while env.agents:
        before = set(env.agents)
        t0 = env.sim.time
        obs, rew, term, trunc, infos = env.step({})  # missing agents follow the plain SFM
        assert set(obs) == before and not (set(obs) & gone)
        x = env.sim.positions
        for agent in before:
            i = env.agent_index[agent]
            if term[agent]:
                assert t0 < infos[agent]["exit_time"] <= env.sim.time + 1e-12
                assert rew[agent] == pytest.approx(-(infos[agent]["exit_time"] - t0))
                assert env.sim.evacuated[i] and (x[i, 0] >= 20.0 or not env.sim.active[i])
                gone.add(agent)
            else:
                assert x[i, 0] < 20.0 and rew[agent] == pytest.approx(-0.1) and infos[agent] == {}
        assert set(env.agents) == before - gone
    assert len(gone) == 30
    assert env.step({}) == ({}, {}, {}, {}, {})


def test_time_limit_truncates_everyone_and_corridor_never_terminates():
    env = sfm_env.envs.make("sfm_env/Corridor-v0", density=1.0, length=8.0, width=4.0, max_cycles=5)
    env.reset(seed=0)
    for cycle in range(5):
        _, rew, term, trunc, _ = env.step({})
        assert not any(term.values())
        assert all(trunc.values()) == (cycle == 4)
    assert env.agents == [] and 0.0 < np.mean(list(rew.values())) < 0.1 + 1e-9  # progress along +x, <= v_d dt


def test_nan_action_names_the_agent_and_actions_are_clipped():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", **ROOM)
    env.reset(seed=0)
    with pytest.raises(sfm_env.InvalidParameter, match="ped_3"):
        env.step({"ped_3": np.array([np.nan, 0.0], np.float32)})
    env.step({a: np.array([100.0, 10.0], np.float32) for a in env.agents})
    assert np.all(env.sim.desired_speed == np.float32(4.0))  # clipped to v_max = 2 v_d


def test_supersuit_black_death_vector_env_runs_an_episode():
    ss = pytest.importorskip("supersuit")
    env = sfm_env.envs.make("sfm_env/SmallRoom-v0", n_pedestrians=8, max_cycles=60)
    vec = ss.pettingzoo_env_to_vec_env_v1(ss.black_death_v3(env))
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (8, 39)
    done_steps = 0
    for _ in range(60):
        obs, rew, term, trunc, _ = vec.step(np.tile([1.5, 0.0], (8, 1)).astype(np.float32))
        done_steps += int(np.any(term))
        if np.all(term | trunc):
            break
    assert obs.dtype == np.float32 and done_steps > 0
