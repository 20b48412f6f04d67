"""The opt-in model terms (docs/model.md, "Opt-in terms"): the anisotropic social force against an
analytic answer and the brute-force oracle, and the heterogeneous pedestrians' draws."""
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import Direction, SFMParams
from sfm_env.errors import InvalidParameter
from sfm_env.kernels.force_law import V_MIN
from sfm_env.params import TRUNCATION, draw_heterogeneous
from engine_helpers import check_forces_against_oracle, random_cluster
from test_parallel import random_dense_scene
from test_physics import pair_geometry, spec_forces


def weight(cos_phi, lam):
    return lam + (1.0 - lam) * 0.5 * (1.0 + cos_phi)


def spec_anisotropic_forces(x, v, p, period):
    """Independent O(N^2) numpy oracle of the anisotropic model: :func:`test_physics.spec_forces` with
    the social term on i weighted by lambda + (1 - lambda)(1 + cos phi)/2, cos phi = e_i . (x_j - x_i)/r,
    e_i = v_i / max(|v_i|, V_MIN)."""
    r, n = pair_geometry(x, period)
    e = v / np.maximum(np.hypot(v[:, 0], v[:, 1]), V_MIN)[:, None]
    cos_phi = -np.einsum("ik,ijk->ij", e, n)
    social = weight(cos_phi, p.anisotropy) * p.A * np.exp((0.46 - r) / p.B)
    isotropic = spec_forces(x, v, p, period)
    iso_social = p.A * np.exp((0.46 - r) / p.B)
    delta = ((social - iso_social)[..., None] * n)
    delta[r >= p.cutoff] = 0.0
    return isotropic + delta.sum(axis=1)


def pair_forces(lam, ahead_velocity, behind_velocity=(0.0, 0.0), gap=0.6):
    """Forces on two pedestrians on the x axis: 0 at the origin, 1 at x = -gap (behind 0 when 0 walks +x)."""
    p = SFMParams(anisotropy=lam, k_n=0.0, k_t=0.0)
    scene = sfm_env.Scene(params=p, positions=[(0.0, 0.0), (-gap, 0.0)], velocities=[ahead_velocity, behind_velocity])
    return sfm_env.Simulator(scene).forces  # no targets: no desire force


@pytest.mark.parametrize("lam", [0.0, 0.3])
def test_weight_from_behind_and_ahead(lam):
    """0 walks +x at 1 m/s with 1 behind it: 0 feels lambda of the push (its neighbour is behind,
    cos phi = -1); 1, walking +x too, has 0 ahead (cos phi = +1) and feels all of it."""
    social = 2000.0 * math.exp((0.46 - 0.6) / 0.08)
    f = pair_forces(lam, (1.0, 0.0), (1.0, 0.0))
    assert f[0] == pytest.approx([lam * social, 0.0], rel=1e-12, abs=1e-9)
    assert f[1] == pytest.approx([-social, 0.0], rel=1e-12, abs=1e-9)
    # walking the other way (-x): now 1 is ahead of 0 and 0 feels everything, 1 only lambda
    f = pair_forces(lam, (-1.0, 0.0), (-1.0, 0.0))
    assert f[0] == pytest.approx([social, 0.0], rel=1e-12)
    assert f[1] == pytest.approx([-lam * social, 0.0], rel=1e-12, abs=1e-9)


def test_weight_sideways_and_at_rest():
    """A neighbour beside (cos phi = 0) and a pedestrian at rest (no front): weight (1 + lambda)/2;
    below V_MIN the direction fades continuously."""
    lam = 0.2
    social = 2000.0 * math.exp((0.46 - 0.6) / 0.08)
    f = pair_forces(lam, (0.0, 1.0), (0.0, 0.0))
    assert f[0] == pytest.approx([0.5 * (1 + lam) * social, 0.0], rel=1e-12)
    assert f[1] == pytest.approx([-0.5 * (1 + lam) * social, 0.0], rel=1e-12)
    slow = 0.5 * V_MIN  # 0 walks away from 1 at half V_MIN: cos phi = -1/2
    f = pair_forces(lam, (slow, 0.0), (0.0, 0.0))
    assert f[0, 0] == pytest.approx(weight(-0.5, lam) * social, rel=1e-12)


def test_isotropic_lambda_is_the_paper_bit_for_bit():
    x, v = random_cluster(n=120, box=6.0, seed=4, min_gap=0.2)
    forces = []
    for p in (SFMParams(), SFMParams(anisotropy=1.0)):
        scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=Direction(1.0, 0.0), max_initial_overlap=None)
        forces.append(sfm_env.Simulator(scene).forces)
    assert np.array_equal(forces[0], forces[1])


@pytest.mark.parametrize("periodic", [None, 9.0])
def test_anisotropic_forces_equal_the_oracle(periodic):
    """Cell list and all-pairs list against the numpy oracle (contacts, friction, periodic images)."""
    p = SFMParams(anisotropy=0.25)
    x, v, expected = check_forces_against_oracle(p, spec_anisotropic_forces, periodic)
    assert np.abs(spec_forces(x, v, p, periodic or 0.0) - expected).max() > 100.0  # the weight matters here


@pytest.mark.parametrize("terms", [dict(anisotropy=0.4), dict(range_time=0.1), dict(anisotropy=0.4, range_time=0.1)])
def test_direction_dependent_parallel_pass_equals_serial(terms):
    """The direction-dependent pair block (anisotropy, speed-dependent range: tests/test_speed_range.py)."""
    scene = random_dense_scene(density=8.0, seed=0, periodic=False)
    scene = sfm_env.Scene(**{**scene._options, "params": SFMParams(**terms)})
    forces = [sfm_env.Simulator(scene, parallel=par, min_distance_fraction=0.0).forces for par in (False, True)]
    assert np.abs(forces[0]).max() > 1e3
    assert np.array_equal(forces[0], forces[1])


@pytest.mark.parametrize("bad", [-0.1, 1.5, float("nan"), float("inf")])
def test_lambda_outside_zero_one_is_refused(bad):
    with pytest.raises(InvalidParameter, match="anisotropy"):
        SFMParams(anisotropy=bad)


@pytest.mark.parametrize("options", [{"integrator": "split"}, {"integrator": "split_implicit"}, {"dt": "local"}])
def test_anisotropy_refuses_integrators_that_assume_a_position_only_social_force(options):
    scene = sfm_env.Scene(params=SFMParams(anisotropy=0.5), positions=[(0.0, 0.0)])
    with pytest.raises(InvalidParameter, match="anisotrop"):  # split: by the term's declaration (no flow)
        sfm_env.Simulator(scene, **options)


def test_heterogeneous_draws_are_seeded_truncated_and_off_by_default():
    p = SFMParams(desired_speed=1.2, desired_speed_sd=0.2, radius_sd=0.02)
    radii, speeds = draw_heterogeneous(p, 4000, 3)
    assert np.array_equal(radii, draw_heterogeneous(p, 4000, 3)[0])
    assert not np.array_equal(speeds, draw_heterogeneous(p, 4000, 4)[1])
    assert speeds.mean() == pytest.approx(1.2, abs=0.01) and speeds.std() == pytest.approx(0.2 * 0.94, rel=0.05)
    assert speeds.min() >= 1.2 - TRUNCATION * 0.2 - 1e-12 and speeds.max() <= 1.2 + TRUNCATION * 0.2 + 1e-12
    assert radii.min() >= 0.23 - TRUNCATION * 0.02 - 1e-12
    assert draw_heterogeneous(SFMParams(), 10, 0) == (None, None)
    scene = sfm_env.Scene(params=p, positions=np.c_[np.arange(50.0), np.zeros(50)], seed=3)
    assert np.array_equal(scene.desired_speeds, draw_heterogeneous(p, 50, 3)[1])
    fixed = sfm_env.Scene(params=p, positions=[(0.0, 0.0)], radii=0.3, desired_speeds=1.0, seed=3)
    assert fixed.radii[0] == 0.3 and fixed.desired_speeds[0] == 1.0  # explicit values win


@pytest.mark.parametrize("fields", [{"radius_sd": 0.2}, {"radius_sd": 0.1, "cutoff": 0.8},
                                    {"desired_speed_sd": -0.1}, {"desired_speed": 99.0, "desired_speed_sd": 1.0}])
def test_bad_heterogeneity_is_refused(fields):
    with pytest.raises(InvalidParameter):
        SFMParams(**fields)
