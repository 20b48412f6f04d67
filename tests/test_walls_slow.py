"""Slow: an independent wall audit (tests/wall_audit.py, numpy) over whole runs where walls are
pushed hardest - bottleneck evacuations at v_d = 10 (default dt and dt="auto") and dense corridors.
A run either completes with nobody ever beyond a wall, or stops with the wall crossing the audit
sees too."""
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams
from wall_audit import advance_by, audit, run_for, run_until_out

pytestmark = pytest.mark.slow
DOOR = (9.54, 10.46)


@pytest.mark.parametrize("dt", [1e-4, "auto"])
@pytest.mark.parametrize("k_n", [1.2e5, 1.2e6])
def test_stiff_evacuations_at_v_d_10_never_put_anyone_beyond_a_wall(k_n, dt):
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=10.0, k_n=k_n), seed=0)
    sim = sfm_env.Simulator(scene, dt=dt)
    report = audit(sim, advance=advance_by, until=run_until_out(0.8, 200.0), every=0.002)
    assert sim.n_evacuated >= 180
    assert report.max_depth == 0.0 and report.longest_beyond == 0.0 and not report.out_of_bounds
    ys = np.array([p[1] for p in report.exit_points])
    radius = scene.params.radius
    assert ys.min() > DOOR[0] - radius and ys.max() < DOOR[1] + radius  # out through the door, nowhere else


@pytest.mark.parametrize("dt", [1e-4, "auto"])
def test_a_soft_evacuation_at_v_d_10_stops_at_the_crossing_the_audit_sees(dt):
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=10.0, k_n=0.0), seed=0)
    sim = sfm_env.Simulator(scene, dt=dt)
    with pytest.raises(sfm_env.SimulationUnstable) as caught:
        audit(sim, advance=advance_by, until=run_until_out(0.8, 200.0), every=0.002)
    error = caught.value
    assert error.wall is not None and "crossed wall" in str(error)
    wall = scene.walls[error.wall]
    x = sim.positions[error.pedestrian]
    # independently: the centre is on the outside of the door wall, within that jamb's extent, more
    # than a radius from its free end
    assert x[0] >= 20.0 and wall[0, 0] == wall[1, 0] == 20.0
    lo, hi = sorted((wall[0, 1], wall[1, 1]))
    assert lo + scene.params.radius < x[1] < hi or lo < x[1] < hi - scene.params.radius


@pytest.mark.parametrize("one_sided", [True, False])
def test_the_paper_corridor_at_9_per_m2_keeps_everyone_between_its_walls(one_sided):
    scene = sfm_env.scenarios.corridor(density=9.0, seed=0, one_sided_walls=one_sided)
    sim = sfm_env.Simulator(scene, dt=2.5e-4)
    report = audit(sim, advance=advance_by, until=run_for(5.0), every=0.005)
    assert not report.out_of_bounds and report.max_depth < scene.params.radius
    y = sim.positions[:, 1]
    assert ((y >= -scene.params.radius) & (y <= 22.0 + scene.params.radius)).all()


def test_a_stiff_friction_corridor_with_one_sided_walls_holds_its_crowd():
    """k_t = 2.4e6, k_n = 1.2e6 at 9 p/m^2: with two-sided walls 19 pedestrians left through them in
    the start transient (at any stable step); one-sided walls push them back."""
    scene = sfm_env.scenarios.corridor(density=9.0, seed=0, params=SFMParams(k_n=1.2e6, k_t=2.4e6))
    sim = sfm_env.Simulator(scene, dt="auto")
    report = audit(sim, advance=advance_by, until=run_for(0.5), every=0.002)
    assert not report.out_of_bounds and report.max_depth < 0.05
    two_sided = sfm_env.scenarios.corridor(density=9.0, seed=0, params=SFMParams(k_n=1.2e6, k_t=2.4e6),
                                           one_sided_walls=False)
    with pytest.raises(sfm_env.SimulationUnstable, match="smaller step will not help"):
        sfm_env.Simulator(two_sided, dt="auto").run(0.5)
