"""Local time stepping (``dt="local"``): one class is velocity Verlet to the bit, momentum and
Newton's third law hold across classes, exits / re-injection / walls keep working, bad options
are refused, and the classes follow the contacts."""
import numpy as np
import pytest

from sfm_env import InvalidParameter, Scene, SFMParams, SimulationUnstable, Simulator
from sfm_env.errors import InvalidType
from sfm_env.scenarios import bottleneck, corridor
from sfm_env.stability import LocalSteps


def _one_class(**options):
    return LocalSteps(dt_max=1e-4, max_level=0, **options)


@pytest.mark.parametrize("scene, steps", [
    (bottleneck(params=SFMParams(desired_speed=4.0), seed=1), 4000),
    (corridor(params=SFMParams(), density=7.0, length=12.0, width=4.0, seed=0), 500),
], ids=["bottleneck", "corridor"])
def test_one_class_is_velocity_verlet_to_the_bit(scene, steps):
    verlet = Simulator(scene, dt=1e-4)
    local = Simulator(scene, dt="local", skin=0.06, local_steps=_one_class())
    verlet.step(steps)
    local.step(steps)
    assert np.array_equal(verlet.positions, local.positions)
    assert np.array_equal(verlet.velocities, local.velocities)
    assert np.array_equal(verlet.exit_times, local.exit_times)
    assert verlet.time == local.time
    assert local.physics_steps == steps * scene.n_pedestrians  # every pedestrian drifts once per step
    times, coarse, counts = local.step_classes
    assert np.all(coarse == 1e-4) and np.all(counts[:, 1:] == 0)


def _closed_cluster(seed=0, n=48):
    """A free group (no walls, no targets: no external force): a loose lattice of pedestrians with
    random velocities, and every sixth one pressed 3 cm into a neighbour - deep contacts (fine
    classes) among free walkers (the coarse class)."""
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    positions = np.array([(i % side, i // side) for i in range(n)], float) * 1.2
    positions[::6] += (0.76, 0.0)  # 1.2 - 0.76 = 0.44 m from the next one: 2 cm overlap
    velocities = rng.normal(0.0, 0.5, (n, 2))
    masses = rng.uniform(50.0, 90.0, n)
    return Scene(params=SFMParams(k_n=1.2e6, k_t=2.4e5), positions=positions, velocities=velocities, masses=masses,
                 targets=None, max_initial_overlap=0.05)


def test_momentum_is_conserved_across_classes():
    scene = _closed_cluster()
    sim = Simulator(scene, dt="local")
    p0 = (scene.masses[:, None] * sim.velocities).sum(axis=0)
    sim.run(0.1)
    times, steps, counts = sim.step_classes
    assert ((counts > 0).sum(axis=1)[:4] >= 2).all()  # several classes at once (the contacts last ~40 ms)
    assert (counts > 0).sum(axis=1).max() >= 3
    p1 = (scene.masses[:, None] * sim.velocities).sum(axis=0)
    scale = (scene.masses[:, None] * np.abs(scene.velocities)).sum()
    np.testing.assert_allclose(p1, p0, atol=1e-12 * scale)
    assert 0.1 - 1e-9 <= sim.time < 0.1 + sim.dt


def test_each_pair_obeys_newtons_third_law_in_the_level_passes():
    """One deep contact among loners (no walls, no targets): the pair is sub-cycled, the loners are
    not, and the total momentum stays put to round-off although the bodies drift at different rates."""
    loners = [(3.0 + 1.5 * (k % 5), 1.5 * (k // 5)) for k in range(20)]
    rng = np.random.default_rng(1)
    scene = Scene(params=SFMParams(k_n=1.2e6), positions=[(0.0, 0.0), (0.42, 0.0)] + loners,
                  velocities=rng.normal(0.0, 0.4, (22, 2)), masses=rng.uniform(50.0, 90.0, 22), targets=None,
                  max_initial_overlap=0.05)
    sim = Simulator(scene, dt="local")
    p0 = (scene.masses[:, None] * scene.velocities).sum(axis=0)
    sim.run(0.2)
    _, _, counts = sim.step_classes
    assert counts[0, 0] == 20 and counts[0, 1:].sum() == 2  # the contact pair is finer than the loners
    p1 = (scene.masses[:, None] * sim.velocities).sum(axis=0)
    np.testing.assert_allclose(p1, p0, atol=1e-12)


def test_free_walkers_take_the_coarse_step_and_the_jam_fine_ones():
    sim = Simulator(bottleneck(params=SFMParams(desired_speed=4.0), seed=0), dt="local")
    sim.run(8.0)
    times, steps, counts = sim.step_classes
    assert counts.sum(axis=1).max() <= sim.n_pedestrians
    assert np.all(np.diff(counts.sum(axis=1)) <= 0)  # the active ones (evacuees leave 3 m out)
    early = times < 0.5
    assert counts[early, 0].min() == sim.n_pedestrians  # the lattice start: no contact, one class
    assert steps[early].max() == pytest.approx(sim.local_steps.dt_max)
    late = (times > 6.0) & (times < 7.9)  # before the landing steps of the end of run()
    assert counts[late, 1:].sum(axis=1).min() > 0  # the jam at the door is sub-cycled
    assert counts[late, 0].mean() > 0.3 * sim.n_pedestrians  # ... and the room mostly is not
    top = np.array([np.flatnonzero(c)[-1] for c in counts])
    finest = (steps * 0.5 ** top)[late].min()
    assert sim.physics_steps < 0.5 * sim.n_pedestrians * sim.time / finest  # under half of a uniform finest step


def test_evacuation_books_every_exit_at_its_own_substep():
    sim = Simulator(bottleneck(params=SFMParams(desired_speed=2.0), seed=0), dt="local")
    t_e = sim.run_until_evacuated(0.8)
    assert sim.n_evacuated >= 180 and np.isfinite(t_e)
    times = np.array([t for t, _ in sim.exit_events])
    assert np.all(np.diff(times) >= 0)
    exited = np.flatnonzero(sim.evacuated)
    np.testing.assert_array_equal(np.sort([i for _, i in sim.exit_events]), np.sort(exited))
    np.testing.assert_array_equal(np.sort(times), np.sort(sim.exit_times[exited]))
    uniform = Simulator(bottleneck(params=SFMParams(desired_speed=2.0), seed=0), dt=1e-3, skin="auto")
    assert t_e == pytest.approx(uniform.run_until_evacuated(0.8), rel=0.2)  # one seed: chaos; accuracy: benchmarks


def test_reinjection_keeps_working():
    sim = Simulator(bottleneck(params=SFMParams(desired_speed=4.0), seed=0, reinject=True), dt="local")
    sim.run(25.0)
    assert sim.n_evacuated > 20
    assert sim.active.all()
    assert (sim.positions[:, 0] < 20.0).all()  # every one re-injected into the room


def test_a_wall_crossing_is_caught_in_the_drift_it_happens():
    scene = Scene(params=SFMParams(), positions=[(0.0, 0.0)], velocities=[(40.0, 0.0)],
                  walls=[((0.5, -1.0), (0.5, 1.0))], targets=None)
    with pytest.raises(SimulationUnstable) as failure:
        Simulator(scene, dt="local", max_speed=100.0).run(0.1)
    assert failure.value.wall == 0 and "crossed" in failure.value.reason


@pytest.mark.parametrize("options, error", [
    (dict(dt="local", integrator="split"), InvalidParameter),
    (dict(dt="local", parallel=True), InvalidParameter),
    (dict(dt=1e-4, local_steps=LocalSteps()), InvalidParameter),
    (dict(dt="local", local_steps={"safety": 0.5}), InvalidType),
    (dict(dt="locally"), InvalidParameter),
])
def test_bad_local_options_are_refused(options, error):
    with pytest.raises(error):
        Simulator(bottleneck(seed=0), **options)


@pytest.mark.parametrize("field, value", [("safety", 0.0), ("safety", 3.0), ("safety", float("nan")),
                                          ("dt_max", -1e-3), ("dt_max", 2.0), ("max_level", -1),
                                          ("max_level", 17), ("max_level", 2.5)])
def test_bad_local_steps_name_the_value(field, value):
    with pytest.raises(InvalidParameter) as failure:
        LocalSteps(**{field: value})
    assert field in str(failure.value)


def test_a_run_in_chunks_is_the_run_of_one_call_bit_for_bit():
    """The classes, their hysteresis, the classification times and the split carry over from call
    to call and no step is shortened to land: 7 x run(0.3) (and steps of 100 coarse steps, across
    the kernel's 4096-step calls) take the steps of one run(2.1)."""
    scene = bottleneck(params=SFMParams(desired_speed=4.0), seed=0)
    whole = Simulator(scene, dt="local")
    whole.run(2.1)
    assert 2.1 - 1e-9 <= whole.time < 2.1 + whole.dt
    chunked = Simulator(scene, dt="local")
    for _ in range(7):
        chunked.run(0.3)
    stepped = Simulator(scene, dt="local")
    while stepped.steps < whole.steps:
        stepped.step(min(100, whole.steps - stepped.steps))
    for sim in (chunked, stepped):
        assert sim.steps == whole.steps and sim.time == whole.time
        np.testing.assert_array_equal(sim.positions, whole.positions)
        np.testing.assert_array_equal(sim.velocities, whole.velocities)
        np.testing.assert_array_equal(sim.step_classes[2], whole.step_classes[2])


def test_one_class_is_velocity_verlet_past_the_kernels_call_length():
    """5000 steps of 25 pedestrians (the kernel runs 4096 coarse steps per call): once 8e-10 m apart."""
    from sfm_env.simulator import LOCAL_CHUNK

    scene = bottleneck(params=SFMParams(desired_speed=4.0), seed=0, n_pedestrians=25)
    verlet = Simulator(scene, dt=1e-4)
    local = Simulator(scene, dt="local", skin=0.06, local_steps=_one_class())
    verlet.step(LOCAL_CHUNK + 904)
    local.step(LOCAL_CHUNK + 904)
    assert np.array_equal(verlet.positions, local.positions) and verlet.time == local.time


def test_cli_runs_local_steps(capsys):
    import json

    from sfm_env.cli import main
    assert main(["run", "bottleneck", "--n-pedestrians", "25", "--desired-speed", "2", "--dt", "local",
                 "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["dt_mode"] == "local" and summary["n_evacuated"] == 20
    assert summary["physics_steps"] > 0 and 0 < summary["dt"] <= LocalSteps().dt_max


def test_env_with_local_steps_passes_the_api_tests_and_is_seeded():
    import pettingzoo
    from pettingzoo.test import api_test, parallel_api_test
    from pettingzoo.utils.conversions import parallel_to_aec

    def make():
        return pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=16, dt="local", max_cycles=20)

    parallel_api_test(make(), num_cycles=20)
    api_test(parallel_to_aec(make()), num_cycles=20)
    runs = []
    for _ in range(2):
        env = make()
        env.reset(seed=4)
        positions = []
        while env.agents:
            env.step({a: env.action_space(a).sample() * 0 + env.action_space(a).low for a in env.agents})
            positions.append(env.sim.positions.copy())
        runs.append(np.array(positions))
    assert np.array_equal(runs[0], runs[1])
    assert 20 * env.control_interval - 1e-9 <= env.sim.time < 20 * env.control_interval + env.sim.dt
