"""Every force term against an analytic or exact answer (docs/model.md, "Equation of motion")."""
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import Direction, SFMParams
from engine_helpers import forces_with, random_cluster, single_pedestrian

WALL_X0 = [((0.0, -10.0), (0.0, 10.0))]  # a wall along x = 0


def relaxation_error(dt, integrator):
    scene = single_pedestrian(target=Direction(1.0, 0.0))
    sim = sfm_env.Simulator(scene, dt=dt, integrator=integrator)
    sim.run(1.0)
    exact = 1.0 * (1.0 - math.exp(-sim.time / 0.5))  # v_d (1 - e^(-t/tau))
    return abs(sim.velocities[0, 0] - exact) / exact, sim


@pytest.mark.parametrize("integrator", ["velocity_verlet", "semi_implicit_euler"])
def test_free_relaxation_to_desired_speed(integrator):
    err, sim = relaxation_error(1e-4, integrator)
    assert err < 1e-3
    assert sim.velocities[0, 1] == 0.0
    # x(t) = v_d (t - tau (1 - e^(-t/tau)))
    t = sim.time
    assert sim.positions[0, 0] == pytest.approx(t - 0.5 * (1 - math.exp(-t / 0.5)), rel=1e-3)


@pytest.mark.parametrize("integrator", ["velocity_verlet", "semi_implicit_euler"])
def test_relaxation_error_is_first_order(integrator):
    """Both schemes are first order on dv/dt = (v_d - v)/tau: LAMMPS-style Verlet evaluates the
    velocity-dependent force with the half-kicked velocity and reuses it for the next half kick."""
    e1, _ = relaxation_error(2e-3, integrator)
    e2, _ = relaxation_error(1e-3, integrator)
    order = math.log2(e1 / e2)
    assert 0.95 < order < 1.05


def test_rest_against_wall_social_force_balance():
    """v_d = 1: A exp((R - d)/B) = m v_d/tau  ->  d = R + B ln(A tau/(m v_d)) = 0.4427 m."""
    scene = single_pedestrian(position=(1.0, 0.0), walls=WALL_X0, target=(-5.0, 0.0))
    sim = sfm_env.Simulator(scene)
    sim.run(20.0)  # the oscillation about the rest point decays as exp(-t/(2 tau))
    d_expected = 0.23 + 0.08 * math.log(2000 * 0.5 / (70 * 1.0))
    assert d_expected == pytest.approx(0.4427, abs=1e-4)
    assert sim.positions[0, 0] == pytest.approx(d_expected, abs=1e-6)
    assert abs(sim.velocities[0, 0]) < 1e-6


def test_rest_against_wall_body_force_shares_load():
    """v_d = 20: A exp(x/B) + k_n x = m v_d/tau for the overlap x."""
    p = SFMParams(desired_speed=20.0)
    scene = single_pedestrian(params=p, position=(0.5, 0.0), walls=WALL_X0, target=(-5.0, 0.0))
    sim = sfm_env.Simulator(scene)
    sim.run(20.0)
    lo, hi = 0.0, 0.2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if 2000 * math.exp(mid / 0.08) + 1.2e5 * mid > 70 * 20 / 0.5:
            hi = mid
        else:
            lo = mid
    overlap = 0.5 * (lo + hi)
    assert overlap > 0.005  # the body force really carries part of the 2800 N
    assert 0.23 - sim.positions[0, 0] == pytest.approx(overlap, abs=1e-6)
    # without the body force the pedestrian would sink deeper: x = B ln(2800/A)
    assert overlap < 0.08 * math.log(2800 / 2000)


@pytest.mark.parametrize("wall_model", ["projection", "segment"])
def test_wall_friction_brakes_at_the_exact_rate(wall_model):
    """Overlap delta against a wall, sliding at v_t: one Euler step changes v_t by -k_t delta v_t dt/m."""
    delta, vt, dt = 0.02, 1.5, 1e-6
    scene = single_pedestrian(position=(0.0, 0.23 - delta), velocity=(vt, 0.0),
                              walls=[((-10.0, 0.0), (10.0, 0.0))], max_initial_overlap=0.05,
                              wall_model=wall_model)
    sim = sfm_env.Simulator(scene, dt=dt, integrator="semi_implicit_euler")
    sim.step(1)
    expected = vt - 2.4e5 * delta * vt / 70.0 * dt
    assert sim.velocities[0, 0] < vt  # brakes, never pushes
    assert sim.velocities[0, 0] == pytest.approx(expected, rel=1e-12)
    # normal force: social + body, pushing away from the wall
    fy = 2000 * math.exp(delta / 0.08) + 1.2e5 * delta
    assert sim.velocities[0, 1] == pytest.approx(fy / 70.0 * dt, rel=1e-12)
    # moving the other way, friction still opposes the motion
    scene2 = single_pedestrian(position=(0.0, 0.23 - delta), velocity=(-vt, 0.0),
                               walls=[((-10.0, 0.0), (10.0, 0.0))], max_initial_overlap=0.05)
    sim2 = sfm_env.Simulator(scene2, dt=dt, integrator="semi_implicit_euler")
    sim2.step(1)
    assert sim2.velocities[0, 0] == pytest.approx(-expected, rel=1e-12)


def test_pair_friction_relaxes_relative_tangential_velocity():
    """Two bodies overlapping by delta, sliding past each other: d(dv_t)/dt = -2 k_t delta dv_t/m."""
    delta, u, dt = 0.03, 0.8, 1e-6
    p = SFMParams(A=0.0, k_n=0.0)  # no normal force: the contact persists while they slide
    x = [(0.0, 0.0), (0.46 - delta, 0.0)]
    v = [(0.0, u), (0.0, -u)]
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=None, max_initial_overlap=0.05)
    sim = sfm_env.Simulator(scene, dt=dt, integrator="semi_implicit_euler")
    sim.step(1)
    rel = sim.velocities[0, 1] - sim.velocities[1, 1]
    assert rel == pytest.approx(2 * u * (1 - 2 * 2.4e5 * delta / 70 * dt), rel=1e-12)
    sim.run(0.05)  # ~10 relaxation times 1/(2 k_t delta/m)
    assert abs(sim.velocities[0, 1] - sim.velocities[1, 1]) < 1e-3 * 2 * u  # driven to zero
    assert np.abs(sim.velocities.sum(axis=0)).max() < 1e-12  # momentum kept


def test_newtons_third_law_and_momentum_conservation():
    x, v = random_cluster(n=120, box=5.0, seed=3)
    p = SFMParams(k_n=1.2e5, k_t=2.4e5)
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=None, max_initial_overlap=None)
    sim = sfm_env.Simulator(scene, dt=1e-4)
    f = sim.forces
    assert np.abs(f).max() > 1e3  # a real, dense, contact-laden cluster
    assert np.abs(f.sum(axis=0)).max() < 1e-9 * np.abs(f).sum()
    momentum0 = (70.0 * sim.velocities).sum(axis=0)
    sim.run(0.2)
    momentum = (70.0 * sim.velocities).sum(axis=0)
    assert np.abs(momentum - momentum0).max() < 1e-8


def test_desire_force_off_for_target_none_and_on_for_points():
    scene = sfm_env.Scene(params=SFMParams(), positions=[(0, 0), (5, 5)], targets=[None, (5.0, 0.0)])
    sim = sfm_env.Simulator(scene)
    f = sim.forces
    social = 2000 * math.exp((0.46 - math.hypot(5, 5)) / 0.08) if math.hypot(5, 5) < 0.88 else 0.0
    assert social == 0.0
    assert np.all(f[0] == 0.0)
    assert f[1] == pytest.approx([0.0, -70.0 * 1.0 / 0.5])  # toward (5, 0) at v_d = 1


def test_segment_target_points_to_nearest_point_and_route_advances():
    route = sfm_env.Route(((20.0, 9.84), (20.0, 10.16)), ((40.0, 0.0), (40.0, 20.0)))
    scene = sfm_env.Scene(params=SFMParams(), positions=[(10.0, 15.0), (19.995, 10.0)], targets=route)
    sim = sfm_env.Simulator(scene)
    f = sim.forces / 140.0
    e = np.array([10.0, 10.16 - 15.0])
    assert f[0] == pytest.approx(e / np.hypot(*e))
    assert f[1] == pytest.approx([1.0, 0.0])
    sim.set_desire(speed=np.array([0.0, 1.0]))
    sim.run(0.2)  # pedestrian 1 crosses x = 20 and heads for the far line (+x)
    assert sim.positions[1, 0] > 20.0 and sim.route_stage[1] == 1 and sim.route_stage[0] == 0


def test_social_force_reaches_to_the_cutoff_only():
    p = SFMParams(k_n=0.0, k_t=0.0)
    for d, expected in ((0.87, 2000 * math.exp((0.46 - 0.87) / 0.08)), (0.89, 0.0)):
        scene = sfm_env.Scene(params=p, positions=[(0, 0), (d, 0)], targets=None)
        f = sfm_env.Simulator(scene).forces
        assert f[1, 0] == pytest.approx(expected, rel=1e-12, abs=0.0)
        assert f[0, 0] == -f[1, 0]


def test_wall_projection_rule_at_the_door():
    """Projection: no jamb force on a pedestrian centred in the gap, nothing beyond a segment's end.
    Segment model: the jamb corners repel with A exp((R - d)/B), d the distance to the corner."""
    jambs = [((20.0, 0.0), (20.0, 9.54)), ((20.0, 10.46), (20.0, 20.0))]
    p = SFMParams(k_n=0.0, k_t=0.0)
    for position in ((20.0, 10.0), (20.0, 9.9), (19.8, 9.7)):
        scene = single_pedestrian(params=p, position=position, walls=jambs)
        assert np.all(sfm_env.Simulator(scene).forces == 0.0)
    scene = single_pedestrian(params=p, position=(20.0, 9.9), walls=jambs, wall_model="segment")
    f = sfm_env.Simulator(scene).forces[0]
    expected = 2000 * math.exp((0.23 - 0.36) / 0.08) - 2000 * math.exp((0.23 - 0.56) / 0.08)
    assert f[0] == pytest.approx(0.0, abs=1e-12)
    assert f[1] == pytest.approx(expected, rel=1e-12)
    # a pedestrian level with the jamb feels the same perpendicular force under both rules
    for model in ("projection", "segment"):
        scene = single_pedestrian(params=p, position=(19.6, 5.0), walls=jambs, wall_model=model)
        f = sfm_env.Simulator(scene).forces[0]
        assert f == pytest.approx([-2000 * math.exp((0.23 - 0.4) / 0.08), 0.0], rel=1e-12)


def _forces_with_lists(scene, lists):
    sim = sfm_env.Simulator(scene)
    _, f = forces_with(sim, lists=lists, min_distance_fraction=0.0)
    return sim, f


@pytest.mark.parametrize("periodic", [None, 6.0])
def test_neighbor_list_forces_equal_brute_force(periodic):
    """Verlet/cell list forces == all-pairs forces, and == an independent numpy evaluation."""
    from engine_helpers import all_pairs_list

    x, v = random_cluster(n=150, box=6.0, seed=11, min_gap=0.2)
    p = SFMParams()
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=Direction(1.0, 0.0),
                          periodic_x=periodic if periodic else None, max_initial_overlap=None)
    period = periodic or 0.0
    if periodic:  # the grid needs period >= 3 (cutoff + skin): use a smaller skin on this small box
        scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=Direction(1.0, 0.0),
                              periodic_x=9.0, max_initial_overlap=None)
        period = 9.0
    sim = sfm_env.Simulator(scene)
    cell = sim.forces
    ptr, idx, sh = all_pairs_list(len(x), np.ones(len(x), bool), sim.bodies.x, period)
    brute_lists = (ptr, idx, sh) + tuple(sim.neighbor_lists)[3:]
    _, brute = _forces_with_lists(scene, brute_lists)
    # bit for bit: the sums run in partner order and a listed pair beyond the cut-off adds an exact
    # zero, so the cell list's extra pairs change nothing (kernels/forces.py)
    assert np.array_equal(cell, brute)
    expected = spec_forces(x, v, p, period)
    assert np.abs(cell - expected).max() <= 1e-9 * np.abs(expected).max()


def pair_geometry(x, period):
    """(r, n): every pair's distance [m] (inf on the diagonal) and unit vector n_ij from j to i (minimum image)."""
    d = x[:, None, :] - x[None, :, :]
    if period:
        d[..., 0] -= period * np.rint(d[..., 0] / period)
    r = np.hypot(d[..., 0], d[..., 1])
    np.fill_diagonal(r, np.inf)
    return r, d / r[..., None]


def spec_forces(x, v, p, period):
    """Independent O(N^2) numpy evaluation of the model's formula (docs/model.md): pairs + desire toward +x."""
    r, n = pair_geometry(x, period)
    t = np.stack([-n[..., 1], n[..., 0]], axis=-1)
    overlap = 0.46 - r
    g = np.maximum(overlap, 0.0)
    dv = v[None, :, :] - v[:, None, :]  # v_j - v_i
    pair = (p.A * np.exp(overlap / p.B) + p.k_n * g)[..., None] * n \
        + (p.k_t * g * np.einsum("ijk,ijk->ij", dv, t))[..., None] * t
    pair[r >= p.cutoff] = 0.0
    return pair.sum(axis=1) + 70.0 / 0.5 * (np.array([1.0, 0.0]) - v)


def test_pair_loop_handles_rows_longer_than_a_block():
    """An all-pairs list of 300 pedestrians: row 0 lists 299 partners, more than PAIR_BLOCK."""
    from sfm_env.kernels.forces import PAIR_BLOCK
    from engine_helpers import all_pairs_list

    x, v = random_cluster(n=300, box=9.0, seed=5, min_gap=0.2)
    p = SFMParams()
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=Direction(1.0, 0.0), max_initial_overlap=None)
    sim = sfm_env.Simulator(scene)
    ptr, idx, sh = all_pairs_list(len(x), np.ones(len(x), bool), sim.bodies.x, 0.0)
    assert ptr[1] - ptr[0] > PAIR_BLOCK
    _, forces = _forces_with_lists(scene, (ptr, idx, sh) + tuple(sim.neighbor_lists)[3:])
    expected = spec_forces(x, v, p, 0.0)
    assert np.abs(forces - expected).max() <= 1e-9 * np.abs(expected).max()


def test_neighbor_list_survives_long_runs_periodic():
    """After many steps (list rebuilt many times, positions crossing the period) forces still
    equal the all-pairs evaluation."""
    from engine_helpers import all_pairs_list

    scene = sfm_env.scenarios.corridor(density=3.0, length=9.0, width=4.0, seed=2)
    sim = sfm_env.Simulator(scene)
    sim.run(1.0)
    assert sim.rebuilds > 2
    cell = sim.forces
    ptr, idx, sh = all_pairs_list(scene.n_pedestrians, sim.bodies.active, sim.bodies.x, 9.0)
    _, f = forces_with(sim, lists=(ptr, idx, sh) + tuple(sim.neighbor_lists)[3:], min_distance_fraction=0.0)
    assert np.array_equal(cell, f)


def _scaled_run(scale_length, scale_mass, vd=2.0):
    """A small room with a door; lengths x scale_length, mass x scale_mass, same reduced numbers."""
    base = SFMParams(desired_speed=vd)
    red = base.reduced()
    B = base.B * scale_length
    p = SFMParams.from_reduced(**red, mass=base.mass * scale_mass, radius=base.radius * scale_length,
                               tau=base.tau, desired_speed=vd * scale_length, B=B,
                               cutoff=base.cutoff * scale_length)
    rng = np.random.default_rng(5)
    gx, gy = np.meshgrid(np.arange(5) * 0.7 + 0.8, np.arange(5) * 0.7 + 0.8)
    x = np.c_[gx.ravel(), gy.ravel()] * scale_length
    v = rng.normal(0, 0.1, x.shape) * scale_length
    s = scale_length
    walls = [((0, 0), (6 * s, 0)), ((0, 4 * s), (6 * s, 4 * s)), ((0, 0), (0, 4 * s)),
             ((4 * s, 0), (4 * s, 1.54 * s)), ((4 * s, 2.46 * s), (4 * s, 4 * s))]
    target = ((4 * s, 1.84 * s), (4 * s, 2.16 * s))
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, walls=walls, targets=target)
    sim = sfm_env.Simulator(scene, dt=1e-4, skin=0.06 * scale_length)
    sim.run(1.5)
    return sim, p


def test_dimensionless_scaling_law():
    """Same (A, K, K_c), v_d tau/B and lengths/B -> the same trajectory in reduced units."""
    sim1, p1 = _scaled_run(1.0, 1.0)
    sim2, p2 = _scaled_run(2.0, 3.0)
    assert p1.reduced() == pytest.approx(p2.reduced())
    assert p2.k_n != p1.k_n and p2.A != p1.A
    f = sim1.forces
    assert np.abs(f).max() > 100.0  # pedestrians are interacting (pressing toward the door)
    x1 = sim1.positions / p1.B
    x2 = sim2.positions / p2.B
    assert np.abs(x1 - x2).max() < 1e-8
    assert np.abs(sim1.velocities / p1.desired_speed - sim2.velocities / p2.desired_speed).max() < 1e-8


def test_target_directions_are_the_desire_directions():
    route = sfm_env.Route(((20.0, 9.84), (20.0, 10.16)), ((40.0, 0.0), (40.0, 20.0)))
    scene = sfm_env.Scene(params=SFMParams(), positions=[(10.0, 15.0), (25.0, 3.0), (5.0, 5.0)],
                          targets=[route, route, None])
    e = sfm_env.Simulator(scene).target_directions()
    d = np.array([10.0, 10.16 - 15.0])
    assert e[0] == pytest.approx(d / np.hypot(*d))
    d1 = np.array([20.0 - 25.0, 9.84 - 3.0])  # stage 0 until the door line is crossed
    assert e[1] == pytest.approx(d1 / np.hypot(*d1))
    assert np.all(e[2] == 0.0)
