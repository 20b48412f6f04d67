"""Nobody leaves through a wall unnoticed (docs/model.md, "Walls" and "What is detected").

Two-sided walls (the paper's, every built-in scene but the corridor): a centre whose path crosses
a wall segment in a step raises SimulationUnstable in that step, naming the pedestrian, the wall,
the time and the position - unless it rounds a free end (a jamb's tip) within its radius. One-sided
walls act through the signed distance: a centre pushed beyond the line is pushed back.
"""
import math
import re

import numpy as np
import pytest

import sfm_env
from sfm_env import Direction, SFMParams
from sfm_env.geometry import free_wall_ends
from engine_helpers import single_pedestrian

JAMB_LOW = ((0.0, -5.0), (0.0, -0.5))  # a door wall along x = 0 with a gap y in (-0.5, 0.5)
JAMB_HIGH = ((0.0, 0.5), (0.0, 5.0))


def shot(*, start, velocity, walls, dt, wall_sides=None, periodic_x=None, params=None):
    """One pedestrian moving at ``velocity`` with no desire force and no social force (A = 0 would
    be refused by nothing, but a tiny A keeps the wall's push negligible)."""
    params = params or SFMParams(A=1e-9, k_n=0.0, k_t=0.0, tau=1e9)
    scene = single_pedestrian(params=params, position=start, velocity=velocity, walls=walls, target=None,
                              wall_sides=wall_sides, periodic_x=periodic_x, max_initial_overlap=None)
    return sfm_env.Simulator(scene, dt=dt, max_speed=1e3)


def test_a_centre_tunnelling_through_a_wall_is_raised_in_that_step():
    sim = shot(start=(-0.3, -2.0), velocity=(30.0, 0.0), walls=[JAMB_LOW, JAMB_HIGH], dt=0.02)
    with pytest.raises(sfm_env.SimulationUnstable) as caught:
        sim.run(1.0)
    error = caught.value
    assert error.pedestrian == 0 and error.wall == 0
    assert error.time == pytest.approx(0.02)  # the first step, which crossed x = 0
    assert error.position[0] > 0.0 and error.position[1] == pytest.approx(-2.0)
    assert "crossed wall 0" in str(error) and "more than half its radius" in str(error)
    assert error.suggested_dt == pytest.approx(0.25 * 0.23 / 30.0)


def test_passing_through_a_door_gap_is_not_a_crossing():
    sim = shot(start=(-0.3, 0.0), velocity=(30.0, 0.0), walls=[JAMB_LOW, JAMB_HIGH], dt=0.02)
    sim.run(0.1)
    assert sim.positions[0, 0] > 2.0


@pytest.mark.parametrize("inside_tip, raises", [(0.1, False), (0.22, False), (0.3, True), (1.0, True)])
def test_rounding_a_jambs_free_end_within_a_radius_is_allowed(inside_tip, raises):
    """The projection rule exerts nothing at segment ends, so a centre arriving at a jamb's tip
    diagonally may slip past it; more than a radius (0.23 m) inside the wall is an escape."""
    y = -0.5 - inside_tip  # crossing point, inside_tip m within the lower jamb from its free end
    sim = shot(start=(-0.3, y), velocity=(30.0, 0.0), walls=[JAMB_LOW, JAMB_HIGH], dt=0.02)
    assert free_wall_ends(sim.scene.walls).tolist() == [[True, True], [True, True]]
    if raises:
        with pytest.raises(sfm_env.SimulationUnstable, match="crossed wall 0"):
            sim.run(0.1)
    else:
        sim.run(0.1)


def test_joined_ends_leave_no_opening():
    """A corner where two walls meet is not a free end: crossing next to it is an escape."""
    walls = [((0.0, 0.0), (0.0, 5.0)), ((0.0, 0.0), (5.0, 0.0))]
    assert free_wall_ends(np.array(walls, float)).tolist() == [[False, True], [False, True]]
    sim = shot(start=(0.5, 0.1), velocity=(-30.0, 0.0), walls=walls, dt=0.02)
    with pytest.raises(sfm_env.SimulationUnstable, match="crossed wall 0"):
        sim.run(0.1)


def test_a_crossing_across_the_periodic_seam_is_caught():
    """The corridor's walls span one period; a centre crossing at x just below 0 (i.e. near L)."""
    walls = [((0.0, 0.0), (10.0, 0.0)), ((0.0, 5.0), (10.0, 5.0))]
    sim = shot(start=(0.05, 0.3), velocity=(-5.0, -30.0), walls=walls, dt=0.02, periodic_x=10.0)
    with pytest.raises(sfm_env.SimulationUnstable) as caught:
        sim.run(0.1)
    assert caught.value.wall == 0
    assert 9.0 < caught.value.position[0] < 10.0  # wrapped


def test_dense_crowd_pushing_someone_through_a_two_sided_wall_is_raised_with_the_diagnosis():
    """The fuzz campaign's case: 10 m x 10 m at 9 p/m^2 lost pedestrian 899 at y = 16.9 without a word."""
    scene = sfm_env.scenarios.corridor(density=9.0, length=10.0, width=10.0, seed=0, one_sided_walls=False)
    sim = sfm_env.Simulator(scene)
    with pytest.raises(sfm_env.SimulationUnstable) as caught:
        sim.run(1.0)
    error = caught.value
    assert error.pedestrian == 899 and error.wall == 1 and error.time < 0.1
    assert error.position[1] >= 10.0
    # the step is stable: a smaller one would not help, and the message says so
    assert "smaller step will not help" in str(error) and "one-sided" in str(error)
    assert error.suggested_dt == sim.dt


def test_the_corridors_one_sided_walls_hold_the_same_crowd():
    scene = sfm_env.scenarios.corridor(density=9.0, length=10.0, width=10.0, seed=0)
    assert scene.wall_sides.tolist() == [1.0, -1.0]
    sim = sfm_env.Simulator(scene)
    deepest = 0.0
    for _ in range(20):
        sim.run(0.05)
        y = sim.positions[:, 1]
        deepest = max(deepest, -y.min(), y.max() - 10.0)
    assert deepest < scene.params.radius
    assert ((y > -0.05) & (y < 10.05)).all()


def test_a_v_d_10_soft_bottleneck_push_through_the_door_wall_is_raised():
    """k_n = 0, v_d = 10: the crowd presses pedestrian 164 through the door wall 0.5 m from the gap
    within 2 s (with the paper's projection rule it then counted as evacuated)."""
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=10.0, k_n=0.0), seed=0)
    with pytest.raises(sfm_env.SimulationUnstable) as caught:
        sfm_env.Simulator(scene).run(3.0)
    error = caught.value
    assert error.pedestrian == 164 and error.wall == 4
    assert error.position[0] >= 20.0 and error.position[1] > 10.46 + scene.params.radius


def test_a_small_fast_evacuation_rounding_the_jambs_runs_clean():
    """25 pedestrians at v_d = 6, k_n = 0: one slips past a jamb's tip 2.5 mm inside its extent."""
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=6.0, k_n=0.0), seed=0, n_pedestrians=25)
    t_e = sfm_env.Simulator(scene).run_until_evacuated(fraction=0.8, t_max=60.0)
    assert math.isfinite(t_e)


def test_parallel_kernel_reports_the_same_crossing():
    scene = sfm_env.scenarios.corridor(density=9.0, length=10.0, width=10.0, seed=0, one_sided_walls=False)
    errors = []
    for parallel in (False, True):
        with pytest.raises(sfm_env.SimulationUnstable) as caught:
            sfm_env.Simulator(scene, parallel=parallel).run(0.2)
        errors.append(caught.value)
    assert (errors[0].pedestrian, errors[0].wall, errors[0].time) == (errors[1].pedestrian, errors[1].wall,
                                                                      errors[1].time)


@pytest.mark.parametrize("integrator", ["semi_implicit_euler", "split", "split_implicit"])
def test_every_integrator_detects_the_crossing(integrator):
    sim = shot(start=(-0.3, -2.0), velocity=(30.0, 0.0), walls=[JAMB_LOW, JAMB_HIGH], dt=0.02)
    sim = sfm_env.Simulator(sim.scene, dt=0.02, integrator=integrator, max_speed=1e3)
    with pytest.raises(sfm_env.SimulationUnstable, match="crossed wall 0"):
        sim.run(0.2)


# ---------------------------------------------------------------------------- one-sided walls
def test_one_sided_wall_pushes_a_centre_beyond_its_line_back_with_the_deeper_overlap():
    """F = [A e^((R - d)/B) + k_n (R - d)] n_inside with the signed distance d < 0."""
    p = SFMParams(k_t=0.0)
    wall = [((-5.0, 0.0), (5.0, 0.0))]  # walkable side: left of a->b, i.e. y > 0
    d = -0.05
    scene = single_pedestrian(params=p, position=(0.0, d), walls=wall, wall_sides=[1], max_initial_overlap=None)
    f = sfm_env.Simulator(scene).forces[0]
    overlap = p.radius - d
    assert f[0] == pytest.approx(0.0, abs=1e-9)
    assert f[1] == pytest.approx(p.A * math.exp(overlap / p.B) + p.k_n * overlap, rel=1e-12)


def test_one_sided_wall_on_its_walkable_side_is_bit_for_bit_the_two_sided_one():
    p = SFMParams()
    wall = [((-5.0, 0.0), (5.0, 0.0))]
    forces = []
    for sides in (None, [1]):
        scene = single_pedestrian(params=p, position=(0.3, 0.1), velocity=(0.7, -0.2), walls=wall, wall_sides=sides,
                                  target=Direction(1.0, 0.0), max_initial_overlap=None)
        forces.append(sfm_env.Simulator(scene).forces[0])
    assert forces[0].tolist() == forces[1].tolist()


def test_a_start_on_the_wrong_side_of_a_one_sided_wall_is_refused():
    with pytest.raises(sfm_env.InvalidParameter, match="wall 0"):
        single_pedestrian(position=(0.0, -1.0), walls=[((-5.0, 0.0), (5.0, 0.0))], wall_sides=[1])


def test_a_centre_a_radius_beyond_a_one_sided_wall_is_unstable():
    sim = shot(start=(0.0, 0.3), velocity=(0.0, -30.0), walls=[((-5.0, 0.0), (5.0, 0.0))], dt=0.02,
               wall_sides=[1])
    with pytest.raises(sfm_env.SimulationUnstable, match="beyond the line of one-sided wall 0") as caught:
        sim.run(0.1)
    assert caught.value.wall == 0


@pytest.mark.parametrize("k_n2", [0.0, 5e6])
def test_the_diagnosis_of_a_centre_pushed_beyond_a_wall_states_the_walls_whole_push(k_n2):
    """The hint names the wall's push when the centre reaches its line, A e^(R/B) + (k_n + k_n2 R) R:
    every position-dependent term (once written without k_n2)."""
    from sfm_env.kernels.forces import UNSTABLE_OVERLAP

    p = SFMParams(k_t=0.0, k_n2=k_n2)
    scene = single_pedestrian(params=p, position=(0.0, 0.5), walls=[((-5.0, 0.0), (5.0, 0.0))], wall_sides=[1],
                              max_initial_overlap=None)
    sim = sfm_env.Simulator(scene, dt=1e-6)
    sim.bodies.x[0] = (0.0, -0.3)  # a centre more than its radius beyond the line, as a crowd can push it
    push = p.A * math.exp(p.radius / p.B) + (p.k_n + p.k_n2 * p.radius) * p.radius
    with pytest.raises(sfm_env.SimulationUnstable, match=re.escape(f"is {push:.3g} N")):
        sim.report_instability(0, UNSTABLE_OVERLAP, 0)


@pytest.mark.parametrize("bad", [[2], [0.5], ["left"], [True], 1, [1, 1]])
def test_wall_sides_are_validated(bad):
    with pytest.raises(sfm_env.InvalidParameter, match="wall_sides"):
        single_pedestrian(position=(0.0, 1.0), walls=[((-5.0, 0.0), (5.0, 0.0))], wall_sides=bad)


def test_a_centre_on_a_wall_line_up_to_round_off_is_reported_not_pushed_along_the_wall():
    """Found by the property test: a centre on the line x = 0 of a wall from (0, 6) to (0, 0) has a
    projection distance of ~2e-16 m, not 0 - its 'normal' then points along the wall (a 1e5 N
    push in y) and the pedestrian later leaves the room unreported. Within 1 nm is on the line."""
    box = [((0.0, 0.0), (6.0, 0.0)), ((6.0, 0.0), (6.0, 6.0)), ((6.0, 6.0), (0.0, 6.0)), ((0.0, 6.0), (0.0, 0.0))]
    for integrator in ("velocity_verlet", "semi_implicit_euler", "split", "split_implicit"):
        scene = sfm_env.Scene(params=SFMParams(), positions=[(0.0, 1.0), (2.0, 1.0)], targets=None, walls=box,
                              bounds=((0.0, 6.0), (0.0, 6.0)), max_initial_overlap=None)
        sim = sfm_env.Simulator(scene, dt=1e-5, integrator=integrator)
        with pytest.raises(sfm_env.SimulationUnstable, match="on the line of wall 3") as error:
            sim.step(10)
        assert error.value.pedestrian == 0


def test_a_one_sided_wall_reaches_behind_it_only_within_the_cut_off():
    """Behind a one-sided wall a start is an impossible overlap within its reach (two cut-offs, more
    than the kernels' neighbour reach); farther behind (another room beyond a solid block) the wall
    does not act and the start is accepted."""
    params = sfm_env.SFMParams()
    wall = [((0.0, 0.0), (10.0, 0.0))]
    near, far = (5.0, -1.5 * params.cutoff), (5.0, -12.0)
    scene = sfm_env.Scene(params=params, positions=[(5.0, 1.0)], walls=wall, wall_sides=[1])
    d = scene.wall_distances(np.array([near, far]))[:, 0]
    assert d[0] == pytest.approx(-1.5 * params.cutoff) and d[1] == np.inf
    sfm_env.Scene(params=params, positions=[far], walls=wall, wall_sides=[1])  # accepted: out of reach
    with pytest.raises(sfm_env.InvalidParameter, match="overlaps wall 0"):
        sfm_env.Scene(params=params, positions=[near], walls=wall, wall_sides=[1])
