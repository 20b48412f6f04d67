"""sfm_env.tasks: the registry, its seed sets, the constructors' task=, sfm-env evaluate --task and
--policy ppo:FOLDER."""
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

import sfm_env
from sfm_env import InvalidParameter, UnknownOption
from sfm_env.cli import main
from sfm_env.tasks import TASKS, BenchmarkTask, get_task, register_task

TRAINED = Path(__file__).resolve().parents[1] / "baselines" / "trained"
HAS_SB3 = importlib.util.find_spec("stable_baselines3") is not None


def test_the_registry_holds_the_benchmark_tasks_with_their_numbers():
    assert {"stiff", "soft", "column", "guides", "wuppertal"} <= set(TASKS)
    stiff, soft = get_task("stiff"), get_task("soft")
    assert stiff.kwargs() == dict(n_pedestrians=225, desired_speed=4.0, k_n=1.2e5, start="jittered",
                                  integrator="split_implicit", max_cycles=1500)
    assert soft.kwargs() == dict(n_pedestrians=225, desired_speed=4.0, k_n=0.0, start="jittered",
                                 integrator="split_implicit", max_cycles=3000)
    assert get_task("column").env_id == "sfm_env/BottleneckColumn-v0"
    assert get_task("guides").kwargs()["controlled"] == 10
    assert get_task("wuppertal").env_id == "sfm_env/WuppertalBottleneck-v0"
    assert stiff.kwargs(control_interval=0.5)["max_cycles"] == 300  # max_time 150 s in 0.5 s steps
    assert stiff.kwargs(max_cycles=7)["max_cycles"] == 7


@pytest.mark.parametrize("name", sorted(TASKS))
def test_seed_sets_are_disjoint_and_the_test_seeds_are_the_benchmarks(name):
    task = get_task(name)
    train, validation, test = task.train_seeds, set(task.validation_seeds), set(task.test_seeds)
    assert not validation & test and not any(s in train for s in validation | test)
    assert len(validation) >= 10 and len(test) >= 10 and 0 in train
    assert task.test_seeds == tuple(range(1_000_000, 1_000_010))  # docs/benchmark.md's held-out seeds


def test_the_stiff_task_step_survives_the_rush_that_breaks_verlet_at_2_ms():
    """Everyone at the agents' top speed (8 m/s) straight for the door, 10 s in 4 scenes: the task's
    split_implicit 10 ms holds (0 of 400 evacuations unstable, docs/accuracy.md), velocity Verlet at 2 ms
    pushes a pedestrian through a door jamb when the crowd first hits the door wall."""
    def rush(**overrides):
        vec = sfm_env.make_vec(task="stiff", num_envs=4, on_unstable="raise", **overrides)
        vec.reset(seed=0)
        actions = np.tile(np.float32([vec.template.max_desired_speed, 0.0]), (vec.num_envs, 1))
        for _ in range(100):
            vec.step(actions)
        return vec

    assert rush().template.dt == 1e-2
    with pytest.raises(sfm_env.SimulationUnstable, match="crossed wall"):
        rush(integrator="velocity_verlet", dt=2e-3)


def test_register_task_refuses_overlapping_seeds_and_names_taken():
    with pytest.raises(InvalidParameter, match="must be disjoint; \\[5\\]"):
        register_task(BenchmarkTask(name="overlap", env_id="sfm_env/Bottleneck-v0", env_kwargs={}, max_time=1.0,
                                    validation_seeds=(5,), test_seeds=(70,), train_seeds=range(0, 10)))
    assert "overlap" not in TASKS
    with pytest.raises(InvalidParameter, match="'stiff' is already registered"):
        register_task(BenchmarkTask(name="stiff", env_id="sfm_env/Bottleneck-v0", env_kwargs={}, max_time=1.0))


def test_the_constructors_take_a_task_and_its_overrides():
    env = sfm_env.envs.make(task="stiff", n_pedestrians=20)
    assert env.params.k_n == 1.2e5 and env.params.desired_speed == 4.0 and env.max_cycles == 1500
    assert len(env.possible_agents) == 20 and env.integrator == "split_implicit" and env.dt == 1e-2
    assert "split_implicit 10 ms" in env.dt_source  # validated up to 9 m/s; the agents' top is 8 m/s
    faster = sfm_env.envs.make(task="stiff", n_pedestrians=20, max_desired_speed=10.0)  # 10 ms is 5 % fast at 10 m/s
    assert faster.dt == 6.25e-3 and "split_implicit 6.25 ms" in faster.dt_source
    assert sfm_env.envs.make(task="stiff", n_pedestrians=20, integrator="velocity_verlet").dt == 1e-3
    assert sfm_env.envs.make(task="column", n_pedestrians=20).dt == 1e-3  # no split_implicit step on its scene
    soft = sfm_env.envs.make(task="soft", n_pedestrians=20)  # the step validated for k_n = 0, v_max = 8 m/s
    assert soft.params.k_n == 0.0 and soft.max_desired_speed == 8.0
    assert soft.integrator == "split_implicit" and soft.dt == 2e-3 and "split_implicit 2 ms" in soft.dt_source
    verlet = sfm_env.envs.make(task="soft", n_pedestrians=20, integrator="velocity_verlet")  # its own validated step
    assert verlet.dt == 5e-4 and "velocity Verlet 0.5 ms" in verlet.dt_source
    guides = sfm_env.envs.make(task="guides", n_pedestrians=40)
    assert len(guides.possible_agents) == 10 and guides.reward_kind == "shared"
    vec = sfm_env.make_vec(task="guides", num_envs=3, n_pedestrians=40)
    obs, infos = vec.reset(seed=0)
    assert vec.num_envs == 30 and obs.shape == (30, 39) and infos["pedestrians"].shape == (3, 10)
    column = sfm_env.make_vec(task="column", num_envs=2, n_pedestrians=20)
    assert column.env_id == "sfm_env/BottleneckColumn-v0" and column.num_envs == 40
    assert sfm_env.envs.make(task="stiff", env_id="sfm_env/Bottleneck-v0", n_pedestrians=9).max_cycles == 1500
    with pytest.raises(InvalidParameter, match="task 'stiff' runs on 'sfm_env/Bottleneck-v0', got env id "
                                               "'sfm_env/Corridor-v0'"):
        sfm_env.make_vec("sfm_env/Corridor-v0", task="stiff")
    with pytest.raises(UnknownOption, match="unknown task 'stif'; tasks: \\['column', 'guides'"):
        sfm_env.envs.make(task="stif")
    with pytest.raises(InvalidParameter, match="needs an env id"):
        sfm_env.make_vec()


def test_score_on_a_seed_set_by_name(monkeypatch):
    tiny = BenchmarkTask(name="tiny-score", env_id="sfm_env/Bottleneck-v0", max_time=40.0,
                         env_kwargs=dict(n_pedestrians=12, desired_speed=2.0, start="jittered"))
    monkeypatch.setitem(TASKS, tiny.name, tiny)
    with pytest.raises(InvalidParameter, match="seed set must be one of"):
        tiny.seeds("holdout")
    score = tiny.score(sfm_env.policies.DesireForcePolicy(), seeds=list(tiny.validation_seeds[:3]))
    assert len(score["times"]) == 3 and score["std"] == pytest.approx(np.std(score["times"], ddof=1), abs=2e-3)
    result = sfm_env.evaluate(sfm_env.policies.DesireForcePolicy(), task=tiny.name, seeds=[500_000])
    assert result.task == "tiny-score" and result.settings["max_cycles"] == 400
    assert result.evacuation_times[0] == score["times"][0] or abs(result.evacuation_times[0] - score["times"][0]) < 1e-3


def test_sfm_env_evaluate_task_prints_the_mean_the_sample_std_and_the_settings(capsys):
    assert main(["evaluate", "--task", "stiff", "--seeds", "2000000", "2000001", "--set", "n_pedestrians=40"]) == 0
    out = capsys.readouterr().out
    assert "task stiff (sfm_env/Bottleneck-v0) policy=desire: t_e(0.8) = " in out
    times = [float(t) for t in out.split("[")[-1].split("]")[0].split(", ")]
    mean, std = np.mean(times), np.std(times, ddof=1)
    assert f"= {mean:.2f} +- {std:.2f} s (mean +- sample std) over 2 seeds [2000000, 2000001]" in out
    assert ("settings: n_pedestrians=40, desired_speed=4.0, k_n=120000.0, start='jittered', "
            "integrator='split_implicit', max_cycles=1500") in out
    assert main(["evaluate", "--task", "stiff", "--seeds", "2000000", "--set", "n_pedestrians=40", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["task"] == "stiff" and summary["settings"]["k_n"] == 1.2e5 and summary["sample_std"] == 0.0


def test_sfm_env_evaluate_with_learners_and_a_background(capsys):
    assert main(["evaluate", "--task", "guides", "--seeds", "7", "--set", "n_pedestrians=40", "--background",
                 "constant", "--background-arg", "speed=1.5", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["settings"]["controlled"] == 10 and summary["settings"]["background"] == "CheckedPolicy"
    assert 5.0 < summary["evacuation_times"][0] < 150.0
    assert main(["evaluate", "--seed-set", "test"]) == 2
    assert "--seed-set test needs a --task" in capsys.readouterr().err


def test_a_ppo_folder_without_the_rl_extra_is_one_line_naming_it(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "stable_baselines3", None)  # import stable_baselines3 -> ImportError
    assert main(["evaluate", "--task", "stiff", "--seeds", "0", "--policy",
                 f"ppo:{TRAINED / 'ppo-stiff-shared'}"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "needs stable-baselines3 and torch: pip install 'sfm_env[rl]'" in line
    assert main(["evaluate", "--task", "stiff", "--seeds", "0", "--policy", f"ppo:{TRAINED}"]) == 2
    error = capsys.readouterr().err
    assert f"PPO folder {str(TRAINED)!r} lacks" in error and "model.zip" in error


@pytest.mark.skipif(not HAS_SB3, reason="stable-baselines3 is not installed (pip install 'sfm_env[rl]')")
def test_a_trained_ppo_folder_is_a_policy_from_the_cli(capsys):
    """The committed stiff model scored from the shell gives the t_e of the model loaded by hand (SB3's
    PPO.load and the pickled VecNormalize, as baselines/train_ppo.py saved them) in residual mode."""
    import pickle

    from stable_baselines3 import PPO

    folder = TRAINED / "ppo-stiff-shared"
    settings = ["--set", "n_pedestrians=60"]
    assert main(["evaluate", "--task", "stiff", "--seeds", "1000000", "--policy", f"ppo:{folder}", "--json",
                 *settings]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["settings"]["action_mode"] == "residual"
    model = PPO.load(folder / "model.zip", device="cpu")
    with open(folder / "vecnormalize.pkl", "rb") as f:
        normalizer = pickle.load(f)

    class ByHand:
        def act(self, observations):
            return model.predict(normalizer.normalize_obs(np.asarray(observations, np.float32)), deterministic=True)[0]

    by_hand = sfm_env.evaluate(ByHand(), task="stiff", seeds=[1000000], action_mode="residual", n_pedestrians=60)
    plain = sfm_env.evaluate(sfm_env.policies.DesireForcePolicy(), task="stiff", seeds=[1000000], n_pedestrians=60)
    assert summary["evacuation_times"] == by_hand.evacuation_times != plain.evacuation_times
    with pytest.raises(InvalidParameter, match="acts in action_mode='residual', but the env was asked for "
                                               "action_mode='relative'"):
        sfm_env.evaluate(sfm_env.policies.make_policy(f"ppo:{TRAINED / 'ppo-stiff-shared'}"), task="stiff",
                         seeds=[0], action_mode="relative", n_pedestrians=9)
