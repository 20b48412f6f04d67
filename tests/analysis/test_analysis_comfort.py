import numpy as np
import pytest

from analysis_lattices import RADIUS
from sfm_env.analysis import DEFAULT_THRESHOLDS, body_force_magnitudes, count_above_force

K_N = 1.2e5  # kg/s^2


def test_pair_overlap_gives_hooke_force_on_both():
    positions = np.array([[0.0, 0.0], [0.44, 0.0], [3.0, 3.0]])
    forces = body_force_magnitudes(positions=positions, radii=RADIUS, k_n=K_N)
    np.testing.assert_allclose(forces, [K_N * 0.02, K_N * 0.02, 0.0])


def test_squeezed_middle_pedestrian_has_zero_net_but_double_total_force():
    positions = np.array([[0.0, 1.0], [0.44, 1.0], [0.88, 1.0]])
    net = body_force_magnitudes(positions=positions, radii=RADIUS, k_n=K_N)
    total = body_force_magnitudes(positions=positions, radii=RADIUS, k_n=K_N, net=False)
    np.testing.assert_allclose(net, [2400.0, 0.0, 2400.0], atol=1e-9)
    np.testing.assert_allclose(total, [2400.0, 4800.0, 2400.0])


def test_perpendicular_contacts_add_as_vectors():
    positions = np.array([[0.0, 0.0], [0.44, 0.0], [0.0, 0.44]])
    forces = body_force_magnitudes(positions=positions, radii=RADIUS, k_n=K_N)
    assert forces[0] == pytest.approx(2400.0 * np.sqrt(2.0))


def test_compression_dependent_stiffness_and_periodic_pair():
    positions = np.array([[0.1, 0.0], [27.7, 0.0]])  # 0.4 m apart across x = 28
    forces = body_force_magnitudes(
        positions=positions, radii=RADIUS, k_n=96.1, k_n2=12694.1, periodic_x=28.0
    )
    np.testing.assert_allclose(forces, (96.1 + 12694.1 * 0.06) * 0.06)


def test_count_above_force_uses_strict_thresholds():
    counts = count_above_force(body_force_magnitudes=np.array([0.0, 5.0, 5.1, 25.0, 61.0]))
    assert counts == {5.0: 3, 20.0: 2, 30.0: 1, 60.0: 1}
    assert tuple(counts) == DEFAULT_THRESHOLDS
    assert count_above_force(body_force_magnitudes=[10.0], thresholds=(1.0,)) == {1.0: 1}


def test_the_read_out_is_the_engines_body_force():
    """The same overlap in the simulator (A = 0, no friction) and in the read-out."""
    import sfm_env

    p = sfm_env.SFMParams(A=0.0, k_t=0.0, k_n=96.1, k_n2=12694.1)
    positions = np.array([[0.0, 0.0], [0.41, 0.0]])
    scene = sfm_env.Scene(params=p, positions=positions, radii=RADIUS, targets=None, max_initial_overlap=0.1)
    engine = np.hypot(*sfm_env.Simulator(scene).forces.T)
    np.testing.assert_allclose(body_force_magnitudes(positions=positions, radii=RADIUS, k_n=96.1, k_n2=12694.1),
                               engine, rtol=1e-13)
