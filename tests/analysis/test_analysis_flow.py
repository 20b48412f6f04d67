import numpy as np
import pytest

from sfm_env.analysis import (
    FLOW,
    LOCAL_DENSITY,
    MEAN_VX,
    N_INSIDE,
    jamarat_reference,
    local_density_and_flow,
    mean_velocity_x,
    strain_rate,
    velocity_profile,
)


def shear_snapshot(y_values, *, slope=0.1, offset=0.2):
    """Pedestrians at the given y with v_x = slope * y + offset, v_y = 1 (ignored)."""
    y = np.asarray(y_values, dtype=float)
    positions = np.column_stack([np.linspace(0.0, 27.0, y.size), y])
    velocities = np.column_stack([slope * y + offset, np.ones_like(y)])
    return positions, velocities


def test_mean_velocity_x_with_and_without_mask():
    velocities = np.array([[1.0, 5.0], [2.0, 0.0], [6.0, 0.0]])
    assert mean_velocity_x(velocities=velocities) == pytest.approx(3.0)
    assert mean_velocity_x(velocities=velocities, mask=[True, True, False]) == pytest.approx(1.5)
    assert np.isnan(mean_velocity_x(velocities=velocities, mask=np.zeros(3, bool)))


def test_linear_shear_profile_gives_exact_bin_means_pooled_over_snapshots():
    bins = np.arange(22)
    first = shear_snapshot(np.concatenate([bins + 0.25, bins + 0.75]))
    second = shear_snapshot(np.concatenate([bins + 0.1, bins + 0.9, [22.0, -1.0, 30.0]]))
    centres, mean_vx, counts = velocity_profile(
        positions=[first[0], second[0]], velocities=[first[1], second[1]]
    )
    np.testing.assert_allclose(centres, bins + 0.5)
    np.testing.assert_allclose(mean_vx[:-1], 0.1 * (bins[:-1] + 0.5) + 0.2, atol=1e-12)
    # last bin also holds y = 22 exactly (v_x = 2.4); y = -1 and y = 30 are ignored
    assert mean_vx[-1] == pytest.approx((4 * (0.1 * 21.5 + 0.2) + 2.4) / 5)
    assert counts.tolist() == [4] * 21 + [5]


def test_single_snapshot_profile_and_empty_bins_are_nan():
    positions, velocities = shear_snapshot([0.5, 0.5, 2.5])
    centres, mean_vx, counts = velocity_profile(
        positions=positions, velocities=velocities, y_min=0.0, y_max=4.0, bin_width=1.0
    )
    assert counts.tolist() == [2, 0, 1, 0]
    np.testing.assert_allclose(mean_vx[[0, 2]], [0.25, 0.45])
    assert np.isnan(mean_vx[[1, 3]]).all()
    with pytest.raises(ValueError, match="integer"):
        velocity_profile(positions=positions, velocities=velocities, y_max=22.0, bin_width=0.7)
    with pytest.raises(ValueError, match="matching"):
        velocity_profile(positions=positions, velocities=velocities[:2])


def test_strain_rate_of_linear_and_parabolic_profiles():
    centres = np.arange(22) + 0.5
    assert strain_rate(bin_centres=centres, mean_vx=0.1 * centres + 0.2) == pytest.approx(0.1)
    parabola = 1.0 - ((centres - 11.0) / 11.0) ** 2
    expected = ((1 - (0.5 / 11) ** 2) - (1 - (10.5 / 11) ** 2)) / 10.0
    assert strain_rate(bin_centres=centres, mean_vx=parabola) == pytest.approx(expected)
    with_gap = parabola.copy()
    with_gap[0] = np.nan
    assert np.isnan(strain_rate(bin_centres=centres, mean_vx=with_gap))
    with pytest.raises(ValueError, match="no bin"):
        strain_rate(bin_centres=centres, mean_vx=parabola, centre_y=40.0)


def test_local_density_and_flow_of_hand_placed_pedestrians():
    positions = np.array([[14.0, 11.0], [14.5, 11.0], [14.9, 11.0], [13.0, 11.5], [15.2, 11.0]])
    velocities = np.array([[1.0, 0.0], [0.5, 0.0], [0.3, 9.0], [7.0, 0.0], [7.0, 0.0]])
    result = local_density_and_flow(positions=positions, velocities=velocities)
    assert result[N_INSIDE] == 3
    assert result[LOCAL_DENSITY] == pytest.approx(3 / np.pi)
    assert result[MEAN_VX] == pytest.approx(0.6)
    assert result[FLOW] == pytest.approx(1.8 / np.pi)


def test_local_density_wraps_across_the_periodic_boundary():
    positions = np.array([[27.8, 11.0], [0.9, 11.3], [26.0, 11.0]])
    velocities = np.array([[1.0, 0.0], [2.0, 0.0], [5.0, 0.0]])
    kwargs = dict(positions=positions, velocities=velocities, centre=(0.5, 11.0))
    assert local_density_and_flow(**kwargs, periodic_x=28.0)[N_INSIDE] == 2
    assert local_density_and_flow(**kwargs)[N_INSIDE] == 1


def test_local_flow_averages_snapshots_and_is_zero_when_empty():
    inside = (np.array([[14.0, 11.0], [14.2, 11.0]]), np.array([[1.0, 0.0], [2.0, 0.0]]))
    empty = (np.array([[1.0, 1.0]]), np.array([[3.0, 0.0]]))
    result = local_density_and_flow(
        positions=[inside[0], empty[0]], velocities=[inside[1], empty[1]]
    )
    assert result[LOCAL_DENSITY] == pytest.approx(1 / np.pi)
    assert result[MEAN_VX] == pytest.approx(1.5)
    assert result[FLOW] == pytest.approx(result[LOCAL_DENSITY] * result[MEAN_VX])
    nobody = local_density_and_flow(positions=empty[0], velocities=empty[1])
    assert nobody[FLOW] == 0.0 and nobody[LOCAL_DENSITY] == 0.0 and np.isnan(nobody[MEAN_VX])


def test_jamarat_reference_has_the_documented_shape():
    density, flow = jamarat_reference()
    peak = int(np.argmax(flow))
    assert flow[peak] == pytest.approx(1.8, abs=0.05)
    assert density[peak] == pytest.approx(4.0, abs=0.5)
    high = (density >= 7.0) & (density <= 9.0)
    assert np.all(np.abs(flow[high] - 0.5) <= 0.15)
    assert flow[0] == 0.0 and np.all(np.diff(density) > 0)
