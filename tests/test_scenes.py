"""The paper's scenes (docs/model.md, "Scenes") and scene validation."""
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams
from sfm_env.scenarios.bottleneck import bottleneck_walls


def test_bottleneck_geometry_and_start():
    scene = sfm_env.scenarios.bottleneck(seed=0)
    assert scene.n_pedestrians == 225
    xs = np.unique(np.round(scene.positions[:, 0], 6))
    assert len(xs) == 15 and xs[0] == pytest.approx(20 / 30) and xs[-1] == pytest.approx(20 - 20 / 30)
    walls = scene.walls.tolist()
    assert [[20.0, 0.0], [20.0, 9.54]] in walls and [[20.0, 10.46], [20.0, 20.0]] in walls
    assert [[40.0, 0.0], [40.0, 20.0]] in walls and [[0.0, 0.0], [40.0, 0.0]] in walls
    assert scene.exits.tolist() == [[[20.0, 0.0], [20.0, 20.0]]]
    # desire: nearest point of x = 20, y in [9.84, 10.16], then the far line
    assert scene.route_kind.tolist()[:2] == [2, 2]
    assert scene.route_a[0].tolist() == [20.0, 9.84] and scene.route_b[0].tolist() == [20.0, 10.16]
    v = scene.velocities
    assert 0.05 < v.std() < 0.15 and np.abs(v.mean()) < 0.03
    other = sfm_env.scenarios.bottleneck(seed=1)
    assert not np.array_equal(other.velocities, v)
    assert np.array_equal(sfm_env.scenarios.bottleneck(seed=0).velocities, v)


def test_door_gap_is_two_diameters():
    walls = bottleneck_walls()
    lo = [w for w in walls if w[0][0] == 20.0 and w[1][1] < 10][0]
    hi = [w for w in walls if w[0][0] == 20.0 and w[0][1] > 10][0]
    assert hi[0][1] - lo[1][1] == pytest.approx(0.92)


def test_corridor_density_and_geometry():
    scene = sfm_env.scenarios.corridor(density=7.0, seed=0)
    assert scene.n_pedestrians == round(7 * 28 * 22) == 4312
    assert scene.periodic_x == 28.0 and scene.exits.shape[0] == 0
    assert scene.positions[:, 1].min() > 0.23 and scene.positions[:, 1].max() < 22 - 0.23
    assert scene.route_kind.tolist() == [3] * 4312  # a fixed direction (+x)
    assert sfm_env.scenarios.corridor(density=9.0).n_pedestrians == 5544


def test_unknown_scene_option_is_an_sfm_error():
    with pytest.raises(sfm_env.UnknownOption, match="door_widht") as err:
        sfm_env.scenarios.bottleneck(door_widht=1.0)
    assert isinstance(err.value, sfm_env.SFMError) and "door_width" in str(err.value)
    with pytest.raises(sfm_env.SFMError, match="densty"):
        sfm_env.scenarios.corridor(densty=3.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(n_pedestrians=0), "n_pedestrians"),
    (dict(n_pedestrians=2000), "does not fit"),
    (dict(door_width=-1.0), "door_width"),
    (dict(wall_model="corners"), "wall_model"),
])
def test_bottleneck_bad_options(kwargs, match):
    with pytest.raises(sfm_env.InvalidParameter, match=match):
        sfm_env.scenarios.bottleneck(**kwargs)


def test_corridor_bad_density():
    for bad in (0.0, -1.0, math.nan, 50.0):
        with pytest.raises(sfm_env.InvalidParameter, match="density"):
            sfm_env.scenarios.corridor(density=bad)


def test_scene_validation_messages():
    p = SFMParams()
    with pytest.raises(sfm_env.InvalidParameter, match=r"positions\[1, 0\] = nan"):
        sfm_env.Scene(params=p, positions=[(0, 0), (math.nan, 1)])
    with pytest.raises(sfm_env.InvalidParameter, match="shape"):
        sfm_env.Scene(params=p, positions=[(0, 0, 0)])
    with pytest.raises(sfm_env.InvalidParameter, match=r"velocities"):
        sfm_env.Scene(params=p, positions=[(0, 0)], velocities=[(math.inf, 0)])
    with pytest.raises(sfm_env.InvalidParameter, match="pedestrians 0 and 1 overlap by 0.26"):
        sfm_env.Scene(params=p, positions=[(0, 0), (0.2, 0)])
    with pytest.raises(sfm_env.InvalidParameter, match="overlaps wall"):
        sfm_env.Scene(params=p, positions=[(0.1, 1.0)], walls=[((0, 0), (0, 5))])
    with pytest.raises(sfm_env.InvalidParameter, match="outside the walls"):
        sfm_env.Scene(params=p, positions=[(25.0, 1.0)], walls=[((0, 0), (0, 5))], bounds=((0, 20), (0, 20)))
    with pytest.raises(sfm_env.InvalidParameter, match=r"radii\[1\]"):
        sfm_env.Scene(params=p, positions=[(0, 0), (3, 3)], radii=[0.2, -0.1])
    with pytest.raises(sfm_env.InvalidParameter, match=r"masses\[0\]"):
        sfm_env.Scene(params=p, positions=[(0, 0)], masses=[0.0])
    with pytest.raises(sfm_env.InvalidParameter, match="zero length"):
        sfm_env.Scene(params=p, positions=[(0, 0)], walls=[((1, 1), (1, 1))])
    with pytest.raises(sfm_env.InvalidParameter, match="targets must be one target or a list of 2"):
        sfm_env.Scene(params=p, positions=[(0, 0), (3, 3)], targets=[(1, 1)] * 3)
    with pytest.raises(sfm_env.InvalidParameter, match=r"targets\[0\]"):
        sfm_env.Scene(params=p, positions=[(0, 0)], targets=["door"])
    with pytest.raises(sfm_env.InvalidParameter, match="params"):
        sfm_env.Scene(params={"A": 1}, positions=[(0, 0)])
    # overlapping start accepted when allowed
    sfm_env.Scene(params=p, positions=[(0, 0), (0.2, 0)], max_initial_overlap=None)


def test_simulator_argument_validation():
    scene = sfm_env.scenarios.bottleneck(n_pedestrians=4)
    for bad in (0.0, -1e-4, math.nan, "fast"):
        with pytest.raises(sfm_env.InvalidParameter, match="dt"):
            sfm_env.Simulator(scene, dt=bad)
    with pytest.raises(sfm_env.InvalidParameter, match="integrator"):
        sfm_env.Simulator(scene, integrator="rk4")
    short = sfm_env.scenarios.corridor(density=1.0, length=2.0, width=4.0)
    with pytest.raises(sfm_env.InvalidParameter, match="periodic_x"):
        sfm_env.Simulator(short)
    sim = sfm_env.Simulator(scene)
    with pytest.raises(sfm_env.InvalidParameter, match="duration"):
        sim.run(-1.0)
    with pytest.raises(sfm_env.InvalidParameter, match="fraction"):
        sim.run_until_evacuated(fraction=1.5)
    with pytest.raises(sfm_env.InvalidParameter, match="exits"):
        sfm_env.Simulator(sfm_env.scenarios.corridor(density=1.0)).run_until_evacuated()


def test_unstable_step_is_reported_not_hidden():
    """A dense, stiff cluster at a huge step blows up: SimulationUnstable names time, pedestrian, dt."""
    scene = sfm_env.scenarios.corridor(density=8.0, length=9.0, width=4.0, seed=1,
                                       params=SFMParams(k_n=1.2e6, k_t=2.4e6))
    sim = sfm_env.Simulator(scene, dt=5e-3)
    with pytest.raises(sfm_env.SimulationUnstable) as err:
        sim.run(2.0)
    e = err.value
    assert 0 < e.time <= 2.0 and 0 <= e.pedestrian < scene.n_pedestrians and e.dt == 5e-3
    assert e.suggested_dt < 5e-3
    assert "unstable" in str(e) and "pedestrian" in str(e) and "dt" in str(e)
    assert isinstance(e, sfm_env.SFMError)


def test_no_velocity_cap_hides_fast_motion():
    """A free pedestrian may exceed its desired speed if pushed; only impossible speeds raise."""
    scene = sfm_env.Scene(params=SFMParams(), positions=[(0, 0)], velocities=[(30.0, 0.0)],
                          targets=sfm_env.Direction(1, 0))
    sim = sfm_env.Simulator(scene)
    sim.step(10)
    assert sim.velocities[0, 0] > 29.0  # relaxing from 30 m/s, not clipped
    sim = sfm_env.Simulator(scene, max_speed=20.0)
    with pytest.raises(sfm_env.SimulationUnstable, match="speed"):
        sim.step(1)


def test_evacuation_counts_and_exit_times():
    scene = sfm_env.scenarios.bottleneck(n_pedestrians=25, params=SFMParams(desired_speed=2.0), seed=0)
    sim = sfm_env.Simulator(scene)
    t_e = sim.run_until_evacuated(fraction=0.8, t_max=120.0)
    assert sim.n_evacuated >= 20
    times = np.sort(sim.exit_times)
    assert t_e == times[19] and math.isfinite(t_e) and 2.0 < t_e < 60.0
    assert np.isinf(sim.exit_times).sum() == 25 - sim.n_evacuated
    out = sim.evacuated
    assert np.all(sim.positions[out, 0] > 20.0)  # they really crossed x = 20 ...
    assert np.all(sim.positions[~out, 0] < 20.0)
    assert len(sim.exit_events) == sim.n_evacuated
    # removed once 3 m beyond the door, never before
    sim.run(10.0)
    gone = ~sim.active
    assert gone.any() and np.all(sim.evacuated[gone])
    assert np.all(sim.positions[gone, 0] > 23.0)


def test_t_max_gives_inf():
    scene = sfm_env.scenarios.bottleneck(n_pedestrians=25, seed=0)
    assert sfm_env.Simulator(scene).run_until_evacuated(t_max=1.0) == math.inf


def test_reinjection_keeps_the_room_full():
    scene = sfm_env.scenarios.bottleneck(n_pedestrians=100, reinject=True, params=SFMParams(desired_speed=3.0),
                                         seed=4)
    sim = sfm_env.Simulator(scene)
    sim.run(25.0)
    assert sim.n_evacuated > 10 and sim.active.all()
    x = sim.positions
    assert np.all(x[:, 0] < 20.5)  # everyone is back in (or at the door of) the room
    reinjected = {i for _, i in sim.exit_events}
    for i in reinjected:
        assert sim.exit_times[i] <= sim.time
    with pytest.raises(sfm_env.InvalidParameter, match="re-injection"):
        sim.run_until_evacuated()


def test_same_seed_same_trajectory():
    def run(seed):
        sim = sfm_env.Simulator(sfm_env.scenarios.bottleneck(n_pedestrians=64, seed=seed,
                                                             params=SFMParams(desired_speed=3.0)))
        sim.run(3.0)
        return sim.positions
    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_permuted_scene_is_the_same_physics_renumbered():
    rng = np.random.default_rng(3)
    grid = np.array([(x, y) for x in np.arange(1.0, 9.0, 0.6) for y in np.arange(1.0, 9.0, 0.6)])
    n = len(grid)
    targets = [(10.0, float(y)) if i % 2 else sfm_env.geometry.Direction(0.0, 1.0) for i, y in
               enumerate(rng.uniform(0, 10, n))]  # per-pedestrian targets must move with them
    scene = sfm_env.Scene(params=SFMParams(), positions=grid + rng.normal(0, 0.05, (n, 2)),
                          velocities=rng.normal(0, 0.3, (n, 2)), radii=rng.uniform(0.2, 0.26, n),
                          desired_speeds=rng.uniform(0.5, 2.0, n), targets=targets,
                          walls=[((0, 0), (10, 0)), ((0, 10), (10, 10))], max_initial_overlap=None)
    order = rng.permutation(n)
    renumbered = scene.permuted(order)
    for field in ("positions", "velocities", "radii", "desired_speeds"):
        assert np.array_equal(getattr(renumbered, field), getattr(scene, field)[order])
    sims = [sfm_env.Simulator(s) for s in (scene, renumbered)]
    np.testing.assert_allclose(sims[1].forces, sims[0].forces[order], rtol=1e-12, atol=1e-9)
    for sim in sims:
        sim.step(300)
    np.testing.assert_allclose(sims[1].positions, sims[0].positions[order], rtol=0, atol=1e-9)
    with pytest.raises(sfm_env.errors.InvalidParameter, match="permutation"):
        scene.permuted(np.zeros(n, int))


def test_sorted_spatially_puts_neighbours_next_to_each_other():
    corridor = sfm_env.scenarios.corridor(density=7.0, seed=0, length=30.0, width=5.5)
    shuffled = corridor.permuted(np.random.default_rng(0).permutation(corridor.n_pedestrians))
    ordered, order = shuffled.sorted_spatially()
    assert np.array_equal(ordered.positions, shuffled.positions[order])
    step = np.abs(np.diff(ordered.positions[:, 0]))  # strips cut the long (x) side: x changes little

    def median_step(p):
        return float(np.median(np.hypot(*np.diff(p, axis=0).T)))
    assert median_step(ordered.positions) < 0.5 < median_step(shuffled.positions)
    assert np.median(step) < 0.4  # numbered across the 5.5 m side, strip by strip along the 30 m one
    with pytest.raises(sfm_env.errors.InvalidParameter, match="strip"):
        shuffled.sorted_spatially(strip=0.0)


def test_bottleneck_door_feature_knows_its_centre_and_width():
    door = sfm_env.scenarios.bottleneck().features["door"]
    assert door.centre == pytest.approx((20.0, 10.0))
    assert door.width == pytest.approx(0.92)
