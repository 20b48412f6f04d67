"""The experiments of sfm_env.measure on small scenes whose answers are known."""
from __future__ import annotations

import math

import numpy as np
import pytest

from sfm_env.errors import InvalidParameter
from sfm_env.measure import corridor_run, evacuation_run, stationary_bottleneck_run
from sfm_env.trajectories import read_trajectories

TAU = 0.5  # paper relaxation time [s]
FARTHEST_CORNER = math.hypot(20.0 - 10.0 / 3.0, 10.0 / 3.0 - 9.84)  # (10/3, 10/3) to the door target [m]


@pytest.mark.parametrize("desired_speed", [2.0, 4.0])
def test_lone_pedestrian_evacuates_in_distance_over_speed_plus_tau(desired_speed):
    """One pedestrian at the room centre (10, 10), 10 m from the door line: v(t) = v_d (1 - exp(-t/tau))
    covers d in d / v_d + tau."""
    result = evacuation_run(desired_speed=desired_speed, n_pedestrians=1, fraction=1.0, t_max=30.0)
    assert result["evacuation_time"] == pytest.approx(10.0 / desired_speed + TAU, rel=0.02)
    assert result["n_evacuated"] == 1


def test_small_crowd_is_not_faster_than_its_farthest_member():
    """9 pedestrians on the 3 x 3 lattice: the last one out (a far corner) needs at least d / v_d + tau,
    and the door (one at a time) adds little at this density."""
    result = evacuation_run(desired_speed=2.0, n_pedestrians=9, fraction=1.0, t_max=30.0)
    free = FARTHEST_CORNER / 2.0 + TAU
    assert free - 0.05 <= result["evacuation_time"] < free + 2.0


def test_evacuation_with_the_capped_integrator_reports_how_often_the_cap_bit():
    """The authors' capped method (1 mm per 1e-4 s step = 10 m/s): walking at 2 m/s it never bites, so the
    evacuation equals plain Verlet's to the step; a desired speed above 10 m/s makes it bite."""
    plain = evacuation_run(desired_speed=2.0, n_pedestrians=9, fraction=1.0, t_max=30.0)
    capped = evacuation_run(desired_speed=2.0, n_pedestrians=9, fraction=1.0, t_max=30.0,
                            integrator="velocity_verlet_limited")
    assert "limited_velocities" not in plain and capped["limited_velocities"] == 0
    assert capped["evacuation_time"] == plain["evacuation_time"]
    fast = evacuation_run(desired_speed=12.0, n_pedestrians=1, fraction=1.0, t_max=30.0,
                          integrator="velocity_verlet_limited")
    assert fast["limited_velocities"] > 1000
    assert fast["evacuation_time"] > 10.0 / 10.0  # never faster than the cap's 10 m/s


def test_unfinished_evacuation_returns_inf():
    result = evacuation_run(desired_speed=1.0, n_pedestrians=9, t_max=3.0)
    assert result["evacuation_time"] == math.inf and result["n_evacuated"] < 8
    assert result["simulated_time"] == pytest.approx(3.0)


def test_recorded_evacuation_writes_pedpy_trajectories(tmp_path):
    path = tmp_path / "evac.txt"
    result = evacuation_run(desired_speed=4.0, n_pedestrians=4, fraction=1.0, t_max=20.0, trajectory_path=path,
                            frame_interval=0.2)
    rows, frame_rate = read_trajectories(path)
    assert frame_rate == pytest.approx(5.0)
    assert set(rows[:, 0].astype(int)) == {0, 1, 2, 3}
    first = rows[rows[:, 1] == 0]
    np.testing.assert_allclose(first[:, 2:], [[5, 5], [15, 5], [5, 15], [15, 15]], atol=1e-5)  # 2 x 2 lattice
    assert rows[:, 1].max() == pytest.approx(math.ceil(result["evacuation_time"] / 0.2), abs=1)
    pedpy = pytest.importorskip("pedpy", reason="PedPy not installed: only the plain-text reader was checked")
    data = pedpy.load_trajectory(trajectory_file=path, default_frame_rate=5.0, default_unit=pedpy.TrajectoryUnit.METER)
    assert data.frame_rate == pytest.approx(5.0)
    assert len(data.data) == len(rows)


def test_stationary_bottleneck_samples_and_outflow():
    """49 pedestrians at v_d = 4 with re-injection: samples at t = 4, 6, 8, 10; people stream out."""
    result = stationary_bottleneck_run(desired_speed=4.0, n_pedestrians=49, duration=10.0, t_stationary=4.0,
                                       sample_interval=2.0)
    assert result["n_samples"] == 4
    assert 2.0 < result["outflow"] < 10.0  # projection walls: the 0.92 m door passes ~5 p/s (180 in ~35 s at v_d = 2)
    assert 0.3 < result["mean_vx"] < 4.0  # the crowd heads to the door at x = 20 (+x)
    assert 0.0 <= result["blocking_probability"] <= 1.0
    # an arch on the near-door jambs also touches the whole wall: the whole-wall reading can only be higher
    assert result["blocking_probability"] <= result["blocking_probability_whole_wall"] <= 1.0
    assert result["mean_degree"] >= 0.0 and result["mean_overlap"] >= 0.0


def test_near_door_mean_vx_averages_only_the_crowd_at_the_door():
    """The near-door reading (docs/reproduction.md §2): a radius holding the whole room gives mean_vx to the
    last bit; a small one averages fewer pedestrians; the other read-outs do not change; bad radii raise."""
    common = dict(desired_speed=4.0, n_pedestrians=49, duration=10.0, t_stationary=4.0, sample_interval=2.0)
    plain = stationary_bottleneck_run(**common)
    whole = stationary_bottleneck_run(**common, near_door_radius=100.0)
    assert "mean_vx_near_door" not in plain
    assert whole["mean_vx_near_door"] == whole["mean_vx"] == plain["mean_vx"] and whole["n_near_door"] == 49
    assert {k: v for k, v in whole.items() if "near_door" not in k} == plain
    near = stationary_bottleneck_run(**common, near_door_radius=3.0)
    assert 0 < near["n_near_door"] < 49 and math.isfinite(near["mean_vx_near_door"])
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(InvalidParameter, match="near_door_radius"):
            stationary_bottleneck_run(**common, near_door_radius=bad)


def test_within_radius_selects_centres_strictly_inside():
    from sfm_env.analysis import within_radius

    mask = within_radius(positions=[[0.0, 0.0], [3.0, 4.0], [2.9, 4.0], [10.0, 0.0]], centre=(0.0, 0.0), radius=5.0)
    assert mask.tolist() == [True, False, True, False]
    with pytest.raises(InvalidParameter, match="radius"):
        within_radius(positions=[[0.0, 0.0]], centre=(0.0, 0.0), radius=0.0)


def test_sample_times_must_fit_the_duration():
    with pytest.raises(InvalidParameter):
        stationary_bottleneck_run(duration=5.0, t_stationary=10.0, n_pedestrians=4)


def test_frictionless_dilute_corridor_walks_at_the_desired_speed():
    """rho = 0.5 p/m^2, k_n = k_t = 0: no contacts, v_x -> v_d (1 - exp(-t/tau)): flat profile at 1 m/s."""
    result = corridor_run(density=0.5, k_n=0.0, k_t=0.0, length=8.0, width=4.0, duration=5.0, t_stationary=3.0,
                          sample_interval=0.5)
    assert result["n_pedestrians"] == 16 and result["n_samples"] == 5
    assert result["mean_vx"] == pytest.approx(1.0, abs=0.01)
    assert result["mean_degree"] == 0.0 and result["mean_overlap"] == 0.0
    assert abs(result["strain_rate"]) < 0.01
    assert result["flow"] == pytest.approx(result["local_density"] * 1.0, rel=0.02)
    assert sorted(k for k in result if k.startswith("vx_profile_y")) == [f"vx_profile_y{y}" for y in
                                                                        ("0.5", "1.5", "2.5", "3.5")]


def test_dense_corridor_with_friction_is_slower_at_the_wall():
    """rho = 6 p/m^2 with the paper's friction: contacts everywhere, wall friction brakes the
    boundary layer, so the centre moves faster than the wall bin (strain rate > 0) and below v_d."""
    result = corridor_run(density=6.0, length=6.0, width=6.0, duration=3.0, t_stationary=2.0, sample_interval=0.5)
    assert result["mean_degree"] > 2.0
    assert result["mean_vx"] < 0.9
    assert result["vx_profile_y2.5"] > result["vx_profile_y0.5"]
    assert result["strain_rate"] > 0.0
