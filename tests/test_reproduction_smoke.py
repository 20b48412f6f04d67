"""Smoke tests of the figure scripts (``baselines/fig_*.py --quick --smoke``): tiny scenes, seconds."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from sfm_env.sweep import read_table

BASELINES = Path(__file__).resolve().parents[1] / "baselines"


def run_script(name: str, out: Path) -> str:
    done = subprocess.run([sys.executable, str(BASELINES / name), "--quick", "--smoke", "--out", str(out),
                           "--no-progress"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_evacuation_figure_script_smoke(tmp_path):
    stdout = run_script("fig_evacuation_time.py", tmp_path)
    assert (tmp_path / "figures" / "evacuation_time_vs_vd-smoke.png").stat().st_size > 10_000
    table = read_table(tmp_path / "sweeps" / "evacuation-smoke" / "results.csv")
    assert len(table) == 4 and not any(r["error"] for r in table)
    # 25 pedestrians: 20 out after roughly (farthest distance ~16 m) / v_d plus queueing
    slow, fast = ([r["evacuation_time"] for r in table if r["desired_speed"] == v] for v in (2.0, 6.0))
    assert all(6.0 < t < 30.0 and math.isfinite(t) for t in slow)
    assert all(t < s for t, s in zip(fast, slow))
    assert "CPU hours" in stdout  # the full-mode cost estimate is printed


def test_evacuation_figure_from_the_committed_tables_runs_nothing(tmp_path):
    done = subprocess.run([sys.executable, str(BASELINES / "fig_evacuation_time.py"), "--from-tables", "--out",
                           str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert (tmp_path / "figures" / "evacuation_time_vs_vd.png").stat().st_size > 10_000
    assert not (tmp_path / "sweeps").exists()  # nothing was run
    # every curve has the paper's 10 seeds at each of the 12 v_d (printed "(10)" per point)
    curves = [line for line in done.stdout.splitlines() if "evacuation_time vs desired_speed" in line]
    assert len(curves) == 7 and all(line.count("(10)") == 12 for line in curves)
    refused = subprocess.run([sys.executable, str(BASELINES / "fig_evacuation_time.py"), "--from-tables", "--quick",
                              "--out", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert refused.returncode != 0 and "--from-tables" in refused.stderr


@pytest.mark.parametrize("script, figure", [("fig_velocity_profiles.py", "corridor_velocity_profile_strain_rate"),
                                            ("fig_blocking.py", "blocking_probability_vs_vd")])
def test_stationary_figure_scripts_smoke(tmp_path, script, figure):
    run_script(script, tmp_path)
    assert (tmp_path / "figures" / f"{figure}-smoke.png").stat().st_size > 10_000


def test_figure_modes_medium_sits_between_quick_and_full():
    sys.path.insert(0, str(BASELINES))
    try:
        import _common
    finally:
        sys.path.remove(str(BASELINES))
    assert [_common.parse_mode("x", flags).mode for flags in ([], ["--medium"], ["--quick"], ["--quick", "--smoke"])] \
        == ["full", "medium", "quick", "smoke"]
    seeds = _common.STATIONARY_SEEDS
    assert seeds["quick"] <= seeds["medium"] < seeds["full"]
    assert _common.STATIONARY_FIXED["quick"]["duration"] < _common.STATIONARY_FIXED["medium"]["duration"] \
        < _common.STATIONARY_FIXED["full"]["duration"]
    medium_corridor = _common.CORRIDOR_FIXED["medium"]
    assert (medium_corridor["length"], medium_corridor["width"]) == (28.0, 22.0)  # the paper's corridor
    assert _common.FINE_DT < medium_corridor["dt"] and _common.FINE_DT < _common.FULL_STEP["dt"]
    full = _common.parse_mode("x", ["--dt", "1e-4", "--duration", "300"])
    assert full.tag == "full-300s-dt0.0001"
    assert _common.with_overrides(full, _common.STATIONARY_FIXED["full"])["dt"] == 1e-4
    assert _common.with_overrides(full, _common.STATIONARY_FIXED["full"])["duration"] == 300.0
    assert "duration" not in _common.with_overrides(full, {"t_max": 600.0})
    parts = _common.bottleneck_steps("full", {"desired_speed": [2.0], "k_n": [0.0, 6e4, 1.2e5, 1.2e6]})
    assert parts == [({"desired_speed": [2.0], "k_n": [0.0, 6e4]}, {}),
                     ({"desired_speed": [2.0], "k_n": [1.2e5, 1.2e6]}, _common.FULL_STEP)]
    assert _common.bottleneck_steps("medium", {"k_n": [0.0]}) == [({"k_n": [0.0]}, {})]


def unstable_above_fine_step(*, k_n, dt, seed):
    """A stand-in experiment: blows up at steps above 2.5e-4 s for k_n > 0, else returns dt."""
    from sfm_env.errors import SimulationUnstable

    if k_n > 0 and dt > 2.5e-4:
        raise SimulationUnstable(time=0.1, pedestrian=0, reason="speed 99 m/s > limit 50 m/s", dt=dt,
                                 suggested_dt=1e-4)
    return {"used_dt": dt}


def test_run_sweep_reruns_unstable_runs_at_the_fine_step(tmp_path):
    sys.path.insert(0, str(BASELINES))
    try:
        import _common
    finally:
        sys.path.remove(str(BASELINES))
    args = _common.parse_mode("x", ["--out", str(tmp_path), "--no-progress"])
    rows = _common.run_sweep(args, name="fallback", experiment=unstable_above_fine_step, grid={"k_n": [0.0, 1.0]},
                             seeds=2, fixed={"dt": 1e-3})
    used = sorted((r["k_n"], r["seed"], r["used_dt"]) for r in rows)
    assert used == [(0.0, 0, 1e-3), (0.0, 1, 1e-3), (1.0, 0, _common.FINE_DT), (1.0, 1, _common.FINE_DT)]
    assert not any(r["error"] for r in rows)
    table = read_table(tmp_path / "sweeps" / "fallback-full" / "results.csv")
    assert len(table) == 6 and sum(bool(r["error"]) for r in table) == 2  # the failed runs stay on record


def test_folder_table_lists_every_run_of_a_shared_folder_in_a_fixed_order(tmp_path):
    """Two scripts sharing a sweep folder: results.csv must hold both grids' runs, sorted by arguments."""
    from sfm_env.sweep import sweep

    def experiment(*, k_n, seed):
        return {"twice": 2.0 * k_n + seed}

    sys.path.insert(0, str(BASELINES))
    try:
        import _common
    finally:
        sys.path.remove(str(BASELINES))
    sweep(experiment=experiment, grid={"k_n": [10.0, 2.0]}, seeds=1, out_dir=tmp_path, progress=False, workers=1)
    sweep(experiment=experiment, grid={"k_n": [5.0]}, seeds=[0, 1], out_dir=tmp_path, progress=False, workers=1)
    assert len(read_table(tmp_path / "results.csv")) == 2  # the sweep's own table: its last call only
    _common.write_folder_table(tmp_path)
    table = read_table(tmp_path / "results.csv")
    assert [(r["k_n"], r["seed"], r["twice"]) for r in table] == [(2.0, 0, 4.0), (5.0, 0, 10.0), (5.0, 1, 11.0),
                                                                 (10.0, 0, 20.0)]


def test_column_figure_script_smoke(tmp_path):
    stdout = run_script("fig_column.py", tmp_path)
    assert (tmp_path / "figures" / "evacuation_time_column-smoke.png").stat().st_size > 10_000
    table = read_table(tmp_path / "sweeps" / "column-bottleneck-smoke" / "results.csv")
    assert len(table) == 4 and not any(r["error"] for r in table)
    assert {r["scene"] for r in table} == {"bottleneck", "bottleneck_column"}
    assert "with the column" in stdout


def test_evacuation_factors_script_shows_the_evacuees_push_back():
    """baselines/evacuation_factors.py at two seeds: removing evacuees at the door line speeds the
    low-speed evacuation by ~10 % (docs/reproduction.md, §1, the low-speed residual)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("evacuation_factors", BASELINES / "evacuation_factors.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    r = module.main(["--seeds", "2", "--variants", "as run", "removed at the door"])
    kept, removed = r["as run"]["t_e"][0], r["removed at the door"]["t_e"][0]
    assert 105.0 < kept < 125.0 and removed < 0.95 * kept
    assert r["as run"]["not_reached"] == 0 and r["as run"]["first"][0] < 3.0


def test_regime_table_script_runs_a_tiny_grid():
    """baselines/regime_table.py (docs/environment.md, "Which settings show faster-is-slower") at 20
    pedestrians: one row per (N, k_n), one cell per v_d, finite times, faster walking -> sooner out."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("regime_table", BASELINES / "regime_table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    table = module.main(["--sizes", "20", "--k-n", "1.2e5", "--speeds", "1", "4", "--seeds", "2"])
    (cells,) = table.values()
    slow, fast = cells
    assert 0.0 < fast[0] < slow[0] < 60.0 and all(math.isfinite(c[1]) for c in cells)
