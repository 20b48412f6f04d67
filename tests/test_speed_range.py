"""The opt-in speed-dependent social range (docs/model.md, "Opt-in terms"): i sees j as if
``T_r max(0, v_i . e_ij)`` closer, against an analytic answer, the brute-force oracle and the
stability estimate; T_r = 0 leaves the anisotropic and the validated runs bit for bit."""
import hashlib
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import Direction, SFMParams
from sfm_env.errors import InvalidParameter
from sfm_env.kernels import force_law, stiffness
from sfm_env.kernels.state import model_record
from engine_helpers import check_forces_against_oracle, random_cluster
from test_anisotropy import weight
from test_physics import pair_geometry, spec_forces

A, B, R_IJ = 2000.0, 0.08, 0.46


def spec_range_forces(x, v, p, period):
    """Independent O(N^2) numpy oracle: :func:`test_physics.spec_forces` with the social term on i
    ``w_i A exp((R_ij - r_ij + T_r max(0, v_i . e_ij))/B)``, ``e_ij = (x_j - x_i)/r_ij`` and the
    anisotropic weight w_i of :func:`test_anisotropy.weight` (e_i = v_i / max(|v_i|, V_MIN))."""
    r, n = pair_geometry(x, period)
    toward = -np.einsum("ik,ijk->ij", v, n)  # v_i . e_ij [m/s]
    e = v / np.maximum(np.hypot(v[:, 0], v[:, 1]), force_law.V_MIN)[:, None]
    cos_phi = -np.einsum("ik,ijk->ij", e, n)
    social = weight(cos_phi, p.anisotropy) * p.A * np.exp((R_IJ - r + p.range_time * np.maximum(toward, 0.0)) / p.B)
    iso_social = p.A * np.exp((R_IJ - r) / p.B)
    delta = (social - iso_social)[..., None] * n
    delta[r >= p.cutoff] = 0.0
    return spec_forces(x, v, p, period) + delta.sum(axis=1)


def pair_forces(range_time, velocity_0, velocity_1=(0.0, 0.0), gap=0.6):
    """Forces on 0 at the origin and 1 at x = -gap (no body force or friction, no desire)."""
    p = SFMParams(range_time=range_time, k_n=0.0, k_t=0.0)
    scene = sfm_env.Scene(params=p, positions=[(0.0, 0.0), (-gap, 0.0)], velocities=[velocity_0, velocity_1])
    return sfm_env.Simulator(scene).forces


def social(shift=0.0, gap=0.6):
    return A * math.exp((R_IJ - gap + shift) / B)


@pytest.mark.parametrize("speed", [0.4, 1.3])
def test_walking_straight_at_a_neighbour_sees_it_closer_by_range_time_times_the_speed(speed):
    """0 walks -x, straight at 1 (at rest): 0 feels A exp((R - r + T_r u)/B), 1 the plain force."""
    t_r = 0.15
    f = pair_forces(t_r, (-speed, 0.0))
    assert f[0] == pytest.approx([social(t_r * speed), 0.0], rel=1e-12, abs=1e-9)
    assert f[1] == pytest.approx([-social(), 0.0], rel=1e-12, abs=1e-9)
    assert abs(f[0, 0] + f[1, 0]) > 100.0  # Newton's third law broken on purpose (the social term only)


def test_walking_away_beside_at_rest_and_slow_motion():
    t_r = 0.2
    # walking away (+x) or beside (+y): no shift
    assert pair_forces(t_r, (1.0, 0.0))[0] == pytest.approx([social(), 0.0], rel=1e-12, abs=1e-9)
    assert pair_forces(t_r, (0.0, 1.0))[0] == pytest.approx([social(), 0.0], rel=1e-12, abs=1e-9)
    # both walk -x at 1 m/s: 0 toward 1 (shifted), 1 away from 0 (plain)
    f = pair_forces(t_r, (-1.0, 0.0), (-1.0, 0.0))
    assert f[0, 0] == pytest.approx(social(t_r), rel=1e-12) and f[1, 0] == pytest.approx(-social(), rel=1e-12)
    # below V_MIN the shift is still T_r v . e_ij (v = s e exactly): continuous through V_MIN
    slow = 0.3 * force_law.V_MIN
    assert pair_forces(t_r, (-slow, 0.0))[0, 0] == pytest.approx(social(t_r * slow), rel=1e-12)
    # at a slant: only the component toward the neighbour counts
    f = pair_forces(t_r, (-0.6, 0.8))
    assert f[0, 0] == pytest.approx(social(t_r * 0.6), rel=1e-12)


@pytest.mark.parametrize("periodic", [None, 9.0])
@pytest.mark.parametrize("anisotropy", [1.0, 0.3])
def test_speed_range_forces_equal_the_oracle(periodic, anisotropy):
    """Cell list and all-pairs list against the numpy oracle (contacts, friction, periodic images),
    alone and with the anisotropic weight."""
    p = SFMParams(anisotropy=anisotropy, range_time=0.12)
    x, v, expected = check_forces_against_oracle(p, spec_range_forces, periodic)
    plain = spec_range_forces(x, v, p.replace(range_time=0.0), periodic or 0.0)
    assert np.abs(plain - expected).max() > 100.0  # the range matters here


def test_zero_range_time_leaves_the_anisotropic_and_validated_runs_bit_for_bit():
    """Digests of the forces and of the positions after 0.3 s at 1 ms, recorded with the code before
    the term existed (commit 339aabb; the walls search's set, validated then): the anisotropic branch
    gained the term without moving a bit."""
    from sfm_env.validation.calibration import WALLS_BEST, candidate_params

    x, v = random_cluster(n=150, box=6.0, seed=7, min_gap=0.2)
    digests = []
    for p in (SFMParams(anisotropy=0.4), candidate_params(WALLS_BEST)):
        scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=Direction(1.0, 0.0), max_initial_overlap=None)
        sim = sfm_env.Simulator(scene, dt=1e-3)
        forces = sim.forces.copy()
        sim.run(0.3)
        digests.append(hashlib.sha256(forces.tobytes()).hexdigest()[:16] + " "
                       + hashlib.sha256(np.ascontiguousarray(sim.bodies.x).tobytes()).hexdigest()[:16])
    assert digests == ["32be3098bf28200e 3be42451f5b5ab7b", "327777ac857d68a2 f66e27651c4b8bd0"]


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_bad_range_time_is_refused(bad):
    with pytest.raises(InvalidParameter, match="range_time"):
        SFMParams(range_time=bad)


def test_speed_range_refuses_local_steps_and_split_integrators():
    scene = sfm_env.Scene(params=SFMParams(range_time=0.1), positions=[(0.0, 0.0)])
    with pytest.raises(InvalidParameter, match="range_time"):
        sfm_env.Simulator(scene, dt="local")
    with pytest.raises(InvalidParameter, match="no exact or implicit flow for the force term 'speed_range'"):
        sfm_env.Simulator(scene, dt=1e-3, integrator="split")


def test_the_stability_estimate_counts_the_amplified_force_and_its_rate():
    """A pair 0.5 m apart, 0 walking at 1 m/s: omega^2 grows by exactly a = exp(T_r |v|/B) and the
    rate by a f_social T_r/B (w = 1/m_i + 1/m_j), so dt="auto" shrinks."""
    t_r, speed = 0.1, 1.0
    rates = []
    for tr in (0.0, t_r):
        scene = sfm_env.Scene(params=SFMParams(range_time=tr), positions=[(0.0, 0.0), (0.5, 0.0)],
                              velocities=[(speed, 0.0), (0.0, 0.0)])
        sim = sfm_env.Simulator(scene, dt=1e-3)
        rates.append(stiffness.contact_rates(sim.bodies, sim.neighbor_lists, sim.boundary, sim.model, 0.0))
    a = math.exp(t_r * speed / B)
    (omega_plain, rate_plain), (omega_range, rate_range) = rates
    assert omega_range[0] == pytest.approx(a * omega_plain[0], rel=1e-12)
    assert omega_range[1] == pytest.approx(a * omega_plain[1], rel=1e-12)
    extra = a * force_law.social_magnitude(R_IJ - 0.5, model_record(SFMParams())) * t_r / B * (2 / 70.0)
    assert rate_range[0] - rate_plain[0] == pytest.approx(extra, rel=1e-9)
    auto = [sfm_env.Simulator(sfm_env.Scene(params=SFMParams(range_time=tr), positions=[(0.0, 0.0), (0.5, 0.0)],
                                            velocities=[(speed, 0.0), (0.0, 0.0)]), dt="auto").dt for tr in (0.0, t_r)]
    assert auto[1] < auto[0]
