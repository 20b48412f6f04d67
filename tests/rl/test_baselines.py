"""baselines/train_ppo.py runs end to end at a tiny size (skipped without the [rl] extra)."""
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

BASELINES = Path(__file__).resolve().parents[2] / "baselines"


@pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                    reason="stable-baselines3 is not installed (pip install 'sfm_env[rl]', CPU build of torch first)")
def test_train_ppo_writes_a_curve_and_a_model(tmp_path):
    out = tmp_path / "ppo"
    args = ["--task", "stiff", "--decisions", "20000", "--eval-every", "20000", "--eval-seeds", "1", "--scenes", "1",
            "--n-steps", "16", "--batch-size", "900", "--epochs", "1", "--out", str(out)]
    done = subprocess.run([sys.executable, str(BASELINES / "train_ppo.py"), *args], cwd=BASELINES, capture_output=True,
                          text=True, timeout=900, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert done.returncode == 0, done.stderr[-4000:]
    result = json.loads((out / "result.json").read_text())
    assert result["decisions"] >= 20000 and result["task"] == "stiff"
    lines = (out / "curve.csv").read_text().splitlines()
    assert lines[0].startswith("decisions,") and len(lines) >= 3  # header, the untrained policy, one more
    assert all(0.0 < float(line.split(",")[3]) < 150.0 for line in lines[1:])  # t_e of 180 out, finite
    assert (out / "model.zip").exists() and (out / "vecnormalize.pkl").exists()


def test_policy_benchmark_scores_every_policy_on_the_held_out_seeds_with_changed_settings(tmp_path, monkeypatch):
    """The benchmark's table at a tiny size: hand-made grids, the --set override reaching every
    policy's env, the JSON the docs' table is built from (no extra needed: CEM/PPO rows not asked)."""
    monkeypatch.syspath_prepend(str(BASELINES))
    import policy_benchmark
    from sfm_env.tasks import TASKS, BenchmarkTask

    tiny = BenchmarkTask(name="tiny", env_id="sfm_env/Bottleneck-v0", max_time=40.0,
                         env_kwargs=dict(n_pedestrians=20, desired_speed=4.0, k_n=1.2e5, start="jittered"),
                         test_seeds=(1_000_000, 1_000_001))
    monkeypatch.setitem(TASKS, "tiny", tiny)
    monkeypatch.setattr(policy_benchmark, "SPEEDS", (1.0, 2.0))
    monkeypatch.setattr(policy_benchmark, "DENSITY_SETTINGS", ((3.0, 0.3),))
    out = tmp_path / "tiny.json"
    policy_benchmark.main(["--task", "tiny", "--set", "wall_model=segment", "--out", str(out)])
    result = json.loads(out.read_text())
    assert result["settings"]["wall_model"] == "segment" and result["eval_seeds"] == [1_000_000, 1_000_001]
    rows = result["policies"]
    assert list(rows)[0] == "SFM (v_d everywhere)" and len(rows) == 3
    best = next(v for k, v in rows.items() if k.startswith("best constant"))
    assert best["mean"] == pytest.approx(min(best["grid"].values()), abs=1e-3) and set(best["grid"]) == {"1.0", "2.0"}
    for row in rows.values():
        assert len(row["times"]) == 2 and all(0.0 < t < 40.0 for t in row["times"])
        assert row["mean"] == pytest.approx(sum(row["times"]) / 2, abs=1e-3)
    # the override changed the physics: the paper's walls give other evacuation times
    plain = tiny.score(policy_benchmark.DesireForcePolicy())
    assert plain["times"] != rows["SFM (v_d everywhere)"]["times"]


def test_policy_benchmark_only_some_rows_on_given_seeds_and_its_default_out_is_outside_docs(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BASELINES))
    import policy_benchmark
    from sfm_env.tasks import TASKS, BenchmarkTask

    monkeypatch.setitem(TASKS, "tiny", BenchmarkTask(name="tiny", env_id="sfm_env/Bottleneck-v0", max_time=40.0,
                                                     env_kwargs=dict(n_pedestrians=20, desired_speed=4.0)))
    monkeypatch.setattr(policy_benchmark, "SPEEDS", (1.5,))
    assert policy_benchmark.DEFAULT_OUT.parts[-2:] == ("runs", "benchmark")
    monkeypatch.setattr(policy_benchmark, "DEFAULT_OUT", tmp_path / "runs")
    policy_benchmark.main(["--task", "tiny", "--only", "constant", "--seeds", "3", "4", "5"])
    result = json.loads((tmp_path / "runs" / "tiny.json").read_text())
    assert result["eval_seeds"] == [3, 4, 5] and list(result["policies"]) == ["best constant speed (1.5 m/s of 1)"]
    policy_benchmark.main(["--task", "tiny", "--only", "sfm", "--seeds", "validation", "--out", str(tmp_path / "v.json")])
    assert json.loads((tmp_path / "v.json").read_text())["eval_seeds"] == list(range(500_000, 500_010))
    with pytest.raises(SystemExit, match="nothing to score"):
        policy_benchmark.main(["--task", "tiny", "--only", "ppo", "--out", str(tmp_path / "x.json")])


def test_policy_benchmark_chooses_the_grid_on_the_validation_seeds_and_scores_the_choice_on_the_test_seeds(
        tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(BASELINES))
    import policy_benchmark
    from sfm_env.tasks import TASKS, BenchmarkTask

    tiny = BenchmarkTask(name="tiny", env_id="sfm_env/Bottleneck-v0", max_time=40.0,
                         env_kwargs=dict(n_pedestrians=20, desired_speed=4.0), validation_seeds=(7, 8),
                         test_seeds=(11, 12))
    monkeypatch.setitem(TASKS, "tiny", tiny)
    monkeypatch.setattr(policy_benchmark, "SPEEDS", (0.8, 2.0))
    out = tmp_path / "sel.json"
    policy_benchmark.main(["--task", "tiny", "--only", "constant", "--select-on", "validation", "--out", str(out)])
    result = json.loads(out.read_text())
    (name, row), = result["policies"].items()
    assert result["select_on"] == "validation" and "chosen on the validation seeds" in name
    validation = {v: tiny.score(policy_benchmark.ConstantSpeedPolicy(v), seeds="validation")["mean"] for v in (0.8, 2.0)}
    best = min(validation, key=validation.get)
    assert row["grid"] == {str(v): round(m, 3) for v, m in validation.items()}
    assert row["times"] == tiny.score(policy_benchmark.ConstantSpeedPolicy(best), seeds="test")["times"]
