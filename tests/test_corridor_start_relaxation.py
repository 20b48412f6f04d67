"""baselines/corridor_start_relaxation.py (relaxation read-outs of a corridor time series) and
fig_fundamental_diagram.py --table (the one FD table, seeds pooled)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from baseline_scripts import load_baseline as load


@pytest.fixture(scope="module")
def relaxation():
    return load("corridor_start_relaxation")


def test_running_mean_is_trailing(relaxation):
    assert relaxation.running_mean(np.array([1.0, 3.0, 5.0, 7.0]), width=2).tolist() == [1.0, 2.0, 4.0, 6.0]


def test_relaxation_time_of_an_exponential_approach(relaxation):
    t = np.arange(0.0, 51.0)
    vx = 0.5 * (1.0 - np.exp(-t / 4.0))  # within 5 % of 0.5 from t = 4 ln 20 = 12 s; the 5 s mean a bit later
    assert 12.0 < relaxation.relaxation_time(t, vx, tolerance=0.05) < 18.0
    assert math.isnan(relaxation.relaxation_time(t, t + 1.0, tolerance=1e-6))  # never settles: NaN
    assert relaxation.trend(t, vx, low=30.0, high=50.0) == pytest.approx(0.0, abs=0.1)
    assert relaxation.trend(t, 1.0 + 0.01 * t, low=30.0, high=50.0) == pytest.approx(100 * 0.1 / 1.4)


def test_summary_reads_the_series_columns(relaxation):
    row = {"error": "", "start": "random", "density": 5.0, "k_n": 0.0, "k_t": None, "seed": 0, "flow": 2.0,
           "t_stationary": 30.0, "duration": 50.0, "wall_time_s": 1.0, "limited_velocities_stationary": 0}
    for t in range(51):
        row[f"flow_t{t}"], row[f"mean_vx_t{t}"] = (1.0 if t < 10 else 2.0), (0.1 if t < 10 else 0.3)
    summary, = relaxation.summarise([row, {**row, "error": "SimulationUnstable"}], tolerance=0.05)
    assert summary["flow_10_30"] == summary["flow_30_40"] == summary["flow_40_50"] == 2.0
    assert summary["vx_10"] == 0.3 and summary["t_relax"] == 14.0  # the 5 s mean leaves 0.1 behind at t = 14
    assert "| 0 | default | 5 | random |" in relaxation.markdown([summary])


def test_fd_table_figure_pools_seeds(tmp_path, capsys):
    from sfm_env.sweep import write_table

    folder = tmp_path / "sweeps" / "fundamental-diagram"
    folder.mkdir(parents=True)
    rows = [{"experiment": "corridor", "error": "", "density": 5.0, "k_n": 0, "k_t": None, "seed": s,
             "start": "random", "integrator": None, "dt": 0.001, "flow": 4.0 + s} for s in range(3)]
    rows.append({**rows[0], "start": "lattice", "flow": 9.0})  # another start: not drawn
    write_table(folder / "results.csv", rows)
    load("fig_fundamental_diagram").main(["--table", "--out", str(tmp_path), "--k", "137"])
    printed = capsys.readouterr().out
    assert "K=137 K_c=0: 5: 5 ± 0.47 (n=3; velocity_verlet 0.001)" in printed
    assert (tmp_path / "figures" / "fundamental_diagram-full-table-random-K137.png").exists()


def test_fd_table_figure_takes_the_accurate_runs_where_a_capped_point_has_them(tmp_path, capsys):
    from sfm_env.sweep import write_table

    folder = tmp_path / "sweeps" / "fundamental-diagram"
    folder.mkdir(parents=True)
    common = {"experiment": "corridor", "error": "", "k_n": 0, "k_t": 2.4e6, "start": "random"}
    capped = {**common, "integrator": "velocity_verlet_limited", "dt": 0.0001}
    rows = [{**capped, "density": 8.0, "seed": s, "flow": 1.3, "limited_velocities_stationary": 10} for s in range(3)]
    rows += [{**capped, "density": 9.0, "seed": s, "flow": 0.9, "limited_velocities_stationary": 1e7} for s in range(3)]
    rows += [{**common, "integrator": None, "dt": 2.5e-5, "density": 9.0, "seed": s, "flow": 1.2 + 0.1 * s,
              "limited_velocities_stationary": None} for s in range(3)]
    write_table(folder / "results.csv", rows)
    load("fig_fundamental_diagram").main(["--table", "--out", str(tmp_path), "--k", "1371"])
    printed = capsys.readouterr().out
    assert "8: 1.3 ± 0 (n=3; velocity_verlet_limited 0.0001)" in printed  # no accurate run: the capped point
    assert "9: 1.3 ± 0.047 (n=3; velocity_verlet 2.5e-05)" in printed  # the accurate runs, not the capped
    assert printed.count("not used: capped rho = 9") == 3
