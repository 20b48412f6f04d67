"""Smoke tests of the CEM baseline, sfm_env.evaluate, the policies and the scene files."""
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import sfm_env
from sfm_env.evaluation import add_evaluate_arguments, run_evaluate
from sfm_env.policies import DensityAwarePolicy, DesireForcePolicy, LinearPolicy, RandomPolicy
from sfm_env.scene_files import load_scene_file

ROOT = Path(__file__).resolve().parents[2]


def test_cem_smoke():
    spec = importlib.util.spec_from_file_location("train_cem", ROOT / "baselines" / "train_cem.py")
    cem = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(cem)
    baseline, best, params = cem.train(n_pedestrians=6, horizon=5, iterations=1, population=2, seeds=(0,),
                                       log=lambda *_: None)
    assert baseline == pytest.approx(-6 * 0.5, rel=1e-9)  # nobody out in 0.5 s: 6 people x 0.5 s inside
    assert best >= baseline and params.shape == (2 * 39 + 2,)


def test_evaluate_default_policy_matches_the_simulator():
    result = sfm_env.evaluate(DesireForcePolicy(), "sfm_env/Bottleneck-v0", seeds=[0, 1], n_pedestrians=20,
                              desired_speed=2.0, dt="paper")
    times = []
    for seed in (0, 1):
        scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=2.0), n_pedestrians=20, seed=seed)
        times.append(sfm_env.Simulator(scene, dt=1e-4).run_until_evacuated(fraction=0.8, t_max=60.0))
    assert result.evacuation_times == times and np.isfinite(times).all()
    assert result.mean == pytest.approx(np.mean(times)) and len(result.exit_curves[0]) == 16  # ceil(0.8 x 20)


def test_evaluate_cli_arguments(capsys):
    import argparse

    args = add_evaluate_arguments(argparse.ArgumentParser()).parse_args(
        ["sfm_env/SmallRoom-v0", "--policy", "density", "--set", "n_pedestrians=10", "--json"])
    result = run_evaluate(args)
    assert '"mean"' in capsys.readouterr().out and np.isfinite(result.mean) and result.mean > 0


def test_policies_act_on_batches():
    obs = np.zeros((3, 39), np.float32)
    obs[:, 2] = 1.5
    obs[:, -1] = [0.0, 1.0, 3.0]
    np.testing.assert_array_equal(DesireForcePolicy().act(obs), [[1.5, 0]] * 3)
    np.testing.assert_array_equal(DensityAwarePolicy(threshold=2.0, slow_factor=0.5).act(obs)[:, 0], [1.5, 1.5, 0.75])
    np.testing.assert_array_equal(LinearPolicy(np.zeros(80), scale=np.ones(39)).act(obs), [[1.5, 0]] * 3)
    a = RandomPolicy(max_speed=2.0, seed=1).act(obs)
    assert a.shape == (3, 2) and (a[:, 0] <= 2.0).all() and np.array_equal(a, RandomPolicy(max_speed=2.0, seed=1).act(obs))


def test_scene_files_load_and_reject_typos(tmp_path):
    room = load_scene_file(ROOT / "envs" / "small_room.toml")
    scene = room.make_scene(params=sfm_env.SFMParams(), seed=0)
    assert scene.n_pedestrians == 30 and len(scene.walls) == 6 and room.id == "sfm_env/SmallRoom-v0"
    wide = load_scene_file(ROOT / "envs" / "wide_door.toml").make_scene(params=sfm_env.SFMParams(), seed=0)
    gap = sorted(w[1] for w in wide.walls.tolist() if w[0][0] == w[1][0] == 20.0)
    assert gap[0][1] == pytest.approx(10 - 0.69) and gap[1][1] == pytest.approx(20.0)
    bad = tmp_path / "bad.toml"
    bad.write_text('[scene]\nbuiltin = "bottleneck"\n[params]\ndesired_sped = 2.0\n')
    with pytest.raises(sfm_env.UnknownOption, match="desired_sped"):
        load_scene_file(bad)
