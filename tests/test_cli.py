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


# ---------------------------------------------------------------------------- sfm-env evaluate: user policies
POLICY_MODULE = '''
import numpy as np


class Walk:
    def __init__(self, speed=1.5):
        self.speed = speed

    def act(self, observations):
        return np.tile([self.speed, 0.0], (len(observations), 1))


class Raises:
    def act(self, observations):
        raise ZeroDivisionError("my policy divided by zero")


class ReturnsNone:
    def act(self, observations):
        return None


class OneRow:
    def act(self, observations):
        return np.array([[1.5, 0.0]])
'''


@pytest.fixture
def policy_folder(tmp_path, monkeypatch):
    """A folder holding mypol_cwd.py, made the working folder, and not on sys.path (as for the
    console script, whose sys.path[0] is its own bin folder)."""
    import sys

    (tmp_path / "mypol_cwd.py").write_text(POLICY_MODULE)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", ".", str(tmp_path))])
    monkeypatch.delitem(sys.modules, "mypol_cwd", raising=False)
    return tmp_path


EVALUATE = ["evaluate", "sfm_env/Bottleneck-v0", "--seeds", "0", "--set", "n_pedestrians=9", "--json"]


def test_evaluate_finds_a_policy_module_in_the_working_folder(policy_folder, capsys):
    """`sfm-env evaluate --policy mypol:MyPolicy` next to mypol.py said "No module named 'mypol'"."""
    import sys

    assert main(EVALUATE + ["--policy", "mypol_cwd:Walk", "--policy-arg", "speed=2.0"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert 1.0 < result["evacuation_times"][0] < 60.0
    assert str(policy_folder) not in sys.path  # restored after the command


@pytest.mark.parametrize("arguments, expected", [
    (["--policy", "mypol_cwd:Raises"], "raised in act(): ZeroDivisionError: my policy divided by zero"),
    (["--policy", "mypol_cwd:ReturnsNone"], "act() must return (9, 2) real numbers"),
    (["--policy", "mypol_cwd:OneRow"], "act() must return (9, 2) real numbers, one action per agent"),
    (["--policy", "mypol_cwd:Walk", "--policy-arg", "sped=2.0"], "does not take --policy-arg {'sped': 2.0}"),
    (["--policy", "constant", "--policy-arg", "sped=2.0"], "does not take --policy-arg {'sped': 2.0}"),
])
def test_a_failing_policy_is_one_line_and_exit_status_2(policy_folder, capsys, arguments, expected):
    """A policy that raised, returned None or got a mistyped --policy-arg ended in a traceback; one
    that returned one row for 9 agents was applied to one agent and a t_e was printed."""
    assert main(EVALUATE + arguments) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith("sfm-env: error:") and expected in line, line


def test_run_writes_into_folders_that_do_not_exist_yet(tmp_path, capsys):
    """--video into a folder that did not exist ended in imageio's FileNotFoundError after the run."""
    out, video = tmp_path / "new" / "traj.txt", tmp_path / "other" / "deeper" / "run.gif"
    assert main(["run", "bottleneck", "--n-pedestrians", "4", "--t-max", "0.3", "--no-progress",
                 "--out", str(out), "--video", str(video), "--record-interval", "0.1"]) == 0
    assert out.stat().st_size > 0 and video.stat().st_size > 0
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["run", "bottleneck", "--n-pedestrians", "4", "--t-max", "0.3", "--no-progress",
                 "--out", str(blocker / "traj.txt")]) == 2
    assert "cannot create its folder" in capsys.readouterr().err


def test_run_shorter_than_the_record_interval_still_runs(tmp_path, capsys):
    """--duration 0.05 with --out and the 0.1 s record interval ran nothing (0 steps)."""
    assert main(["run", "corridor", "--density", "1", "--duration", "0.05", "--no-progress",
                 "--out", str(tmp_path / "t.txt")]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["simulated_time"] == pytest.approx(0.05) and summary["steps"] == 500
