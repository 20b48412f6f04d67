import json

import numpy as np
import pytest

from sfm_env.cli import build_parser, main


def test_run_bottleneck_prints_summary_and_writes_files(tmp_path, capsys):
    out, plot = tmp_path / "run.npz", tmp_path / "final.png"
    code = main(["run", "bottleneck", "--n-pedestrians", "25", "--desired-speed", "2", "--k-n", "1.2e5",
                 "--seed", "3", "--no-progress", "--out", str(out), "--plot", str(plot)])
    assert code == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["n_pedestrians"] == 25 and summary["n_evacuated"] == 20
    assert 2.0 < summary["evacuation_time"] < 60.0
    assert summary["params"]["desired_speed"] == 2.0 and summary["steps"] > 0
    data = np.load(out)
    assert data["frame_rate"] == pytest.approx(10.0)
    assert data["frame"].max() >= int(summary["evacuation_time"] * 10) - 1
    assert plot.stat().st_size > 1000


def test_run_corridor_pedpy_text(tmp_path, capsys):
    out = tmp_path / "traj.txt"
    assert main(["run", "corridor", "--density", "1", "--duration", "0.3", "--no-progress",
                 "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["n_pedestrians"] == 616 and summary["simulated_time"] == pytest.approx(0.3)
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# framerate") and len([l for l in lines if not l.startswith("#")]) == 616 * 4


def test_reduced_flag_and_errors(capsys):
    assert main(["run", "bottleneck", "--n-pedestrians", "4", "--reduced", "14.3", "685", "68.6",
                 "--t-max", "0.5", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["reduced"]["K"] == pytest.approx(685)
    assert summary["evacuation_time"] is None  # not reached by t_max
    assert main(["run", "bottleneck", "--tau", "-1", "--no-progress"]) == 2
    assert "SFMParams.tau must be > 0" in capsys.readouterr().err


def test_help_documents_units():
    text = build_parser()._subparsers._group_actions[0].choices["run"].format_help()
    for phrase in ("[kg/s^2]", "[m/s]", "[s]", "[p/m^2]", "--plot", "--out"):
        assert phrase in text


def test_run_writes_gif_video(tmp_path, capsys):
    video = tmp_path / "run.gif"
    assert main(["run", "corridor", "--density", "1", "--duration", "0.2", "--record-interval", "0.1",
                 "--no-progress", "--video", str(video)]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["video"] == str(video)
    import imageio.v2 as imageio
    frames = imageio.mimread(video)
    assert len(frames) == 3 and frames[0].ndim == 3


def test_evaluate_and_sweep_subcommands_exist():
    choices = build_parser()._subparsers._group_actions[0].choices
    assert {"run", "evaluate", "sweep"} <= set(choices)


def test_evaluate_subcommand_runs(capsys):
    assert main(["evaluate", "sfm_env/Bottleneck-v0", "--seeds", "0", "--set", "n_pedestrians=9",
                 "--set", "desired_speed=2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert len(result["evacuation_times"]) == 1 and 1.0 < result["evacuation_times"][0] < 60.0


def test_run_with_the_capped_integrator_reports_how_often_it_capped(capsys):
    """--integrator velocity_verlet_limited (the authors' corridor method): the JSON says how many
    velocities the cap rescaled; at a step far beyond the friction limit it is most of them."""
    assert main(["run", "corridor", "--density", "5", "--length", "10", "--width", "6", "--k-t", "2.4e7",
                 "--dt", "1e-3", "--integrator", "velocity_verlet_limited", "--duration", "0.2",
                 "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["integrator"] == "velocity_verlet_limited" and summary["limited_velocities"] > 1000
    assert main(["run", "corridor", "--density", "1", "--duration", "0.05", "--no-progress"]) == 0
    assert "limited_velocities" not in json.loads(capsys.readouterr().out)
