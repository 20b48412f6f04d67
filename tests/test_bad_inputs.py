"""Every bad input is an SFMError subclass that is also the matching builtin error, with a message
naming the value - never a numpy/Python error from deep inside, never NaN downstream.

The cases are those a fuzz campaign of the public API found escaping as plain Python errors (or
accepted silently), plus their neighbours.
"""
import numpy as np
import pettingzoo
import pytest

import sfm_env
from sfm_env import Reinjection, Route, Scene, SFMParams, Simulator, scenarios

P = SFMParams()
XY = np.array([[1.0, 1.0], [3.0, 3.0]])


def two(**options):
    return Scene(params=P, positions=XY, **options)


def sim2(**options):
    return Simulator(two(), **options)


def small_bottleneck():
    return Simulator(scenarios.bottleneck(n_pedestrians=4))


def env(**options):
    return pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=4, **options)


def stepped_env(actions, seed=0):
    e = env()
    e.reset(seed=seed)
    return e.step(actions(e) if callable(actions) else actions)


def vec_env(**options):
    return sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=4, **options)


def stepped_vec(actions):
    v = vec_env()
    v.reset(seed=0)
    return v.step(actions)


class _OneRow:
    def act(self, observations):
        return np.array([[1.0, 0.0]])


def scene_file(text):
    import tempfile
    from pathlib import Path

    from sfm_env.scene_files import load_scene_file

    path = Path(tempfile.mkdtemp()) / "scene.toml"
    path.write_text(text)
    return load_scene_file(path)


EXIT_WALL = dict(walls=[((5.0, 0.0), (5.0, 4.0))], exits=[((5.0, 0.0), (5.0, 4.0))])


CASES = {
    # parameters
    "SFMParams(foo=1)": lambda: SFMParams(foo=1),
    "SFMParams(mass='x')": lambda: SFMParams(mass="x"),
    "SFMParams(mass=True)": lambda: SFMParams(mass=True),
    "SFMParams(mass=[1])": lambda: SFMParams(mass=[1]),
    "SFMParams(desired_speed=1e300)": lambda: SFMParams(desired_speed=1e300),
    "SFMParams.replace(foo=1)": lambda: P.replace(foo=1),
    "from_reduced(A='x')": lambda: SFMParams.from_reduced(A="x", K=1, K_c=1),
    "from_reduced(foo=2)": lambda: SFMParams.from_reduced(A=1, K=1, K_c=1, foo=2),
    # built-in scenes
    "bottleneck(seed=-1)": lambda: scenarios.bottleneck(seed=-1),
    "bottleneck(seed=1.5)": lambda: scenarios.bottleneck(seed=1.5),
    "bottleneck(seed='a')": lambda: scenarios.bottleneck(seed="a"),
    "bottleneck(n_pedestrians='10')": lambda: scenarios.bottleneck(n_pedestrians="10"),
    "bottleneck(n_pedestrians=True)": lambda: scenarios.bottleneck(n_pedestrians=True),
    "bottleneck(n_pedestrians=10**9)": lambda: scenarios.bottleneck(n_pedestrians=10**9),
    "bottleneck(door_width=nan)": lambda: scenarios.bottleneck(door_width=float("nan")),
    "bottleneck(initial_speed_sigma=-0.1)": lambda: scenarios.bottleneck(initial_speed_sigma=-0.1),
    "bottleneck(initial_speed_sigma=1e300)": lambda: scenarios.bottleneck(initial_speed_sigma=1e300),
    "bottleneck(reinject='yes')": lambda: scenarios.bottleneck(reinject="yes"),
    "bottleneck(params='x')": lambda: scenarios.bottleneck(params="x"),
    "bottleneck(P) positional": lambda: scenarios.bottleneck(P),
    "corridor(width=0.4)": lambda: scenarios.corridor(width=0.4),
    "corridor(density=1e307)": lambda: scenarios.corridor(density=1e307),
    "corridor(density='x')": lambda: scenarios.corridor(density="x"),
    "corridor(seed=-1)": lambda: scenarios.corridor(seed=-1),
    "corridor(initial_speed_sigma=-0.1)": lambda: scenarios.corridor(initial_speed_sigma=-0.1),
    "corridor(width=1e300)": lambda: scenarios.corridor(width=1e300),
    "corridor(1e5 x 1e5)": lambda: scenarios.corridor(length=1e5, width=1e5, density=0.5),
    "corridor(one_sided_walls='x')": lambda: scenarios.corridor(one_sided_walls="x"),
    # custom scenes
    "Scene(positions=None)": lambda: Scene(params=P, positions=None),
    "Scene(positions='abc')": lambda: Scene(params=P, positions="abc"),
    "Scene(positions 3-D)": lambda: Scene(params=P, positions=[[0, 0, 0]]),
    "Scene(positions 1e19)": lambda: Scene(params=P, positions=[[1e19, 1e19]]),
    "Scene(positions 3e9 apart)": lambda: Scene(params=P, positions=[[0, 0], [3e9, 0]]),
    "Scene(velocities wrong shape)": lambda: two(velocities=[[0, 0]]),
    "Scene(radii wrong length)": lambda: two(radii=[0.2, 0.2, 0.2]),
    "Scene(radii='x')": lambda: two(radii="x"),
    "Scene(radii=[-1, 0.2])": lambda: two(radii=[-1, 0.2]),
    "Scene(masses=0)": lambda: two(masses=0),
    "Scene(desired_speeds=-1)": lambda: two(desired_speeds=-1),
    "Scene(desired_speeds=1e300)": lambda: two(desired_speeds=1e300),
    "Scene(walls=None)": lambda: two(walls=None),
    "Scene(walls=5)": lambda: two(walls=5),
    "Scene(walls='x')": lambda: two(walls="x"),
    "Scene(walls=[1, 2])": lambda: two(walls=[1, 2]),
    "Scene(walls zero length)": lambda: two(walls=[((0, 0), (0, 0))]),
    "Scene(walls at 1e19)": lambda: two(walls=[((0, 0), (1e19, 0))]),
    "Scene(exits=None)": lambda: two(exits=None),
    "Scene(targets=5)": lambda: two(targets=5),
    "Scene(targets='x')": lambda: two(targets="x"),
    "Scene(targets={'a': 1})": lambda: two(targets={"a": 1}),
    "Scene(targets: 3 for 2)": lambda: two(targets=[(1, 1)] * 3),
    "Scene(targets ambiguous tuple, N=2)": lambda: two(targets=((9, 9), (1, 1))),
    "Direction('a', 1)": lambda: two(targets=sfm_env.Direction("a", 1)),
    "Route()": lambda: Route(),
    "Route(point, point)": lambda: two(targets=Route((1, 1), (2, 2))),
    "Scene(periodic_x=-1)": lambda: two(periodic_x=-1),
    "Scene(periodic_x='x')": lambda: two(periodic_x="x"),
    "Scene(removal_distance='x')": lambda: two(removal_distance="x"),
    "Scene(reinjection='x')": lambda: two(reinjection="x"),
    "Reinjection(x_range=(1,))": lambda: Reinjection(x_range=(1,)),
    "Reinjection(x_range=('a', 'b'))": lambda: Reinjection(x_range=("a", "b")),
    "Scene(wall_model=None)": lambda: two(wall_model=None),
    "Scene(wall_model=[])": lambda: two(wall_model=[]),
    "Scene(max_initial_overlap=-1)": lambda: two(max_initial_overlap=-1),
    "Scene(bounds='x')": lambda: two(bounds="x"),
    "Scene(seed='x')": lambda: two(seed="x"),
    "Scene(seed=-1)": lambda: two(seed=-1),
    "Scene(foo=1)": lambda: two(foo=1),
    "Scene(params=None)": lambda: Scene(params=None, positions=XY),
    "Scene(exit_walls=[0, 0])": lambda: two(exit_walls=[0, 0], **EXIT_WALL),
    # simulator
    "Simulator('x')": lambda: Simulator("x"),
    "Simulator(dt=0)": lambda: sim2(dt=0),
    "Simulator(dt=nan)": lambda: sim2(dt=float("nan")),
    "Simulator(dt='fast')": lambda: sim2(dt="fast"),
    "Simulator(dt=[1])": lambda: sim2(dt=[1]),
    "Simulator(dt=1e300)": lambda: sim2(dt=1e300),
    "Simulator(integrator=['a'])": lambda: sim2(integrator=["a"]),
    "Simulator(integrator=None)": lambda: sim2(integrator=None),
    "Simulator(skin=0)": lambda: sim2(skin=0),
    "Simulator(max_speed=-1)": lambda: sim2(max_speed=-1),
    "Simulator(min_distance_fraction='x')": lambda: sim2(min_distance_fraction="x"),
    "Simulator(seed=-1)": lambda: sim2(seed=-1),
    "Simulator(seed='x')": lambda: sim2(seed="x"),
    "Simulator(parallel='yes')": lambda: sim2(parallel="yes"),
    "Simulator(periodic 0.5 m)": lambda: Simulator(two(periodic_x=0.5)),
    "step(n=nan)": lambda: sim2().step(n=float("nan")),
    "step(n=inf)": lambda: sim2().step(n=float("inf")),
    "step(n=-1)": lambda: sim2().step(n=-1),
    "step(n=1.5)": lambda: sim2().step(n=1.5),
    "step(n='3')": lambda: sim2().step(n="3"),
    "step(n=None)": lambda: sim2().step(n=None),
    "run(-1)": lambda: sim2().run(-1),
    "run(nan)": lambda: sim2().run(float("nan")),
    "run(inf)": lambda: sim2().run(float("inf")),
    "run('x')": lambda: sim2().run("x"),
    "run(progress='x')": lambda: sim2().run(0.01, progress="x"),
    "run_until_evacuated without exits": lambda: sim2().run_until_evacuated(),
    "run_until_evacuated(fraction=0)": lambda: small_bottleneck().run_until_evacuated(fraction=0),
    "run_until_evacuated(fraction=2)": lambda: small_bottleneck().run_until_evacuated(fraction=2),
    "run_until_evacuated(fraction='x')": lambda: small_bottleneck().run_until_evacuated(fraction="x"),
    "run_until_evacuated(t_max=inf)": lambda: small_bottleneck().run_until_evacuated(t_max=float("inf")),
    "set_desire(speed wrong shape)": lambda: sim2().set_desire(speed=[1.0]),
    "set_desire(speed='x')": lambda: sim2().set_desire(speed="x"),
    "set_desire(speed=1e300)": lambda: sim2().set_desire(speed=[1e300, 1e300]),
    "set_desire(mode='x')": lambda: sim2().set_desire(mode="x"),
    "set_desire(mode=[])": lambda: sim2().set_desire(mode=[]),
    "set_desire(heading=None, relative)": lambda: sim2().set_desire(heading=None, mode="relative"),
    # environments
    "make(max_cycles='x')": lambda: env(max_cycles="x"),
    "make(max_cycles=0)": lambda: env(max_cycles=0),
    "make(max_cycles=1.5)": lambda: env(max_cycles=1.5),
    "make(dt=0)": lambda: env(dt=0),
    "make(dt='x')": lambda: env(dt="x"),
    "make(control_interval not a multiple of dt)": lambda: env(control_interval=0.1, dt=0.03),
    "make(action_mode='x')": lambda: env(action_mode="x"),
    "make(action_mode=[])": lambda: env(action_mode=[]),
    "make(reward=[])": lambda: env(reward=[]),
    "make(n_neighbors=-1)": lambda: env(n_neighbors=-1),
    "make(n_neighbors=1.5)": lambda: env(n_neighbors=1.5),
    "make(n_neighbors='x')": lambda: env(n_neighbors="x"),
    "make(sensing_radius=0.5)": lambda: env(sensing_radius=0.5),
    "make(render_mode=[])": lambda: env(render_mode=[]),
    "make(color_by=[])": lambda: env(color_by=[]),
    "make(seed=-1)": lambda: env(seed=-1),
    "make(seed='x')": lambda: env(seed="x"),
    "make(foo=1)": lambda: env(foo=1),
    "make(k_n=-1)": lambda: env(k_n=-1),
    "make(integrator='x')": lambda: env(integrator="x"),
    "make(max_desired_speed=1e300)": lambda: env(max_desired_speed=1e300),
    "make(control_interval=1e300)": lambda: env(control_interval=1e300),
    "make(control_interval=1e300, dt='local')": lambda: env(control_interval=1e300, dt="local"),
    "make(n_neighbors=10**6)": lambda: env(n_neighbors=10**6),
    "make(params=1)": lambda: env(params=1),
    "step(action ['1', '0'])": lambda: stepped_env(lambda e: {a: ["1", "0"] for a in e.agents}),
    "step(action complex)": lambda: stepped_env(lambda e: {a: np.array([1 + 1j, 0]) for a in e.agents}),
    "step(action [True, False])": lambda: stepped_env(lambda e: {a: [True, False] for a in e.agents}),
    # the batched env
    "make_vec(integrator='velocity_verlet_limited')": lambda: vec_env(integrator="velocity_verlet_limited"),
    "make_vec(dt='local')": lambda: vec_env(dt="local"),
    "make_vec(on_unstable='x')": lambda: vec_env(on_unstable="x"),
    "make_vec.step((2, N) transposed)": lambda: stepped_vec(np.zeros((2, 8))),
    "make_vec.step((2N,) flat)": lambda: stepped_vec(np.zeros(16)),
    "make_vec.step((B, N, 2))": lambda: stepped_vec(np.zeros((2, 4, 2))),
    "make_vec.step(strings)": lambda: stepped_vec(np.full((8, 2), "1")),
    "make_vec.step(complex)": lambda: stepped_vec(np.ones((8, 2), complex)),
    "make_vec.step(booleans)": lambda: stepped_vec(np.ones((8, 2), bool)),
    "make_vec.step(ragged)": lambda: stepped_vec([[1.0, 0.0]] * 7 + [[1.0]]),
    "make_vec.step(None)": lambda: stepped_vec(None),
    "BatchedSimulator.from_simulators(capped)": lambda: sfm_env.vector.BatchedSimulator.from_simulators(
        [Simulator(scenarios.bottleneck(n_pedestrians=4), dt=1e-3, integrator="velocity_verlet_limited")]),
    # local time stepping
    "LocalSteps(six positional values)": lambda: sfm_env.stability.LocalSteps(1e-3, 1.0, 5, 1e-3, 1, 2),
    "LocalSteps(1e-3)": lambda: sfm_env.stability.LocalSteps(1e-3),
    "LocalSteps(dt_max=1e-9)": lambda: sfm_env.stability.LocalSteps(dt_max=1e-9),
    "LocalSteps(safety=1e-9)": lambda: sfm_env.stability.LocalSteps(safety=1e-9),
    "LocalSteps(foo=1)": lambda: sfm_env.stability.LocalSteps(foo=1),
    # scene files
    "load_scene_file(None)": lambda: sfm_env.scene_files.load_scene_file(None),
    "load_scene_file(5)": lambda: sfm_env.scene_files.load_scene_file(5),
    "scene file: builtin + seed": lambda: scene_file('[scene]\nbuiltin = "bottleneck"\nseed = 5\n'),
    "scene file: builtin + params": lambda: scene_file('[scene]\nbuiltin = "bottleneck"\nparams = 1\n'),
    "scene file: builtin + unknown option": lambda: scene_file('[scene]\nbuiltin = "bottleneck"\nfoo = 1\n'),
    "sfm_env.envs.make(unknown id)": lambda: sfm_env.envs.make("sfm_env/Nope-v0"),
    "reset(seed=-1)": lambda: stepped_env({}, seed=-1),
    "reset(seed='x')": lambda: stepped_env({}, seed="x"),
    "reset(seed=1.5)": lambda: stepped_env({}, seed=1.5),
    "step(actions as a list)": lambda: stepped_env([1, 2]),
    "step(actions=None)": lambda: stepped_env(None),
    "step(action 'x')": lambda: stepped_env(lambda e: {a: "x" for a in e.agents}),
    "step(action of 3 numbers)": lambda: stepped_env(lambda e: {a: [1, 2, 3] for a in e.agents}),
    "step(action nan)": lambda: stepped_env(lambda e: {a: [float("nan"), 0] for a in e.agents}),
    "step(unknown agent)": lambda: stepped_env({"ped_99": [1, 0]}),
    "step(agent 0)": lambda: stepped_env({0: [1, 0]}),
    "step before reset": lambda: env().step({}),
    # evaluation and sweeps
    "evaluate(policy='x')": lambda: sfm_env.evaluate("x", "sfm_env/Bottleneck-v0", seeds=[0], n_pedestrians=4),
    "evaluate(seeds=[])": lambda: sfm_env.evaluate(sfm_env.policies.DesireForcePolicy(), "sfm_env/Bottleneck-v0",
                                                   seeds=[], n_pedestrians=4),
    "evaluate(seeds='x')": lambda: sfm_env.evaluate(sfm_env.policies.DesireForcePolicy(), "sfm_env/Bottleneck-v0",
                                                    seeds="x", n_pedestrians=4),
    "evaluate(a policy returning 1 row for 4 agents)": lambda: sfm_env.evaluate(_OneRow(), "sfm_env/Bottleneck-v0",
                                                                                 seeds=[0], n_pedestrians=4),
}


def sweep_case(tmp_path, **options):
    from sfm_env.sweep import sweep

    defaults = dict(experiment="evacuation", grid={"desired_speed": [1.0]}, out_dir=tmp_path / "sweep",
                    progress=False, workers=1)
    return sweep(**{**defaults, **options})


SWEEP_CASES = {
    "grid={'desired_speed': 'abc'}": dict(grid={"desired_speed": "abc"}),
    "grid={'foo': [1]} (unknown argument)": dict(grid={"foo": [1]}),
    "grid=[1]": dict(grid=[1]),
    "seeds=0": dict(seeds=0),
    "seeds=-1": dict(seeds=-1),
    "seeds=['a']": dict(seeds=["a"]),
    "workers=0": dict(workers=0),
    "workers='x'": dict(workers="x"),
    "experiment='nope'": dict(experiment="nope"),
    "backend=[]": dict(backend=[]),
}


def assert_sfm_error(call):
    with pytest.raises(sfm_env.SFMError) as caught:
        call()
    error = caught.value
    assert isinstance(error, (ValueError, TypeError, RuntimeError)), type(error).__mro__
    assert str(error), "the message must say what was wrong"
    return error


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input_is_an_sfm_error(name):
    assert_sfm_error(CASES[name])


@pytest.mark.parametrize("name", sorted(SWEEP_CASES))
def test_bad_sweep_input_is_an_sfm_error(name, tmp_path):
    assert_sfm_error(lambda: sweep_case(tmp_path, **SWEEP_CASES[name]))


def test_sweep_out_dir_that_is_a_file(tmp_path):
    target = tmp_path / "file"
    target.write_text("x")
    error = assert_sfm_error(lambda: sweep_case(tmp_path, out_dir=target))
    assert str(target) in str(error)


def test_sweep_table_that_is_a_folder_is_refused_before_running(tmp_path):
    """results.csv as a folder ended the sweep, after every run, in IsADirectoryError."""
    (tmp_path / "sweep" / "results.csv").mkdir(parents=True)
    error = assert_sfm_error(lambda: sweep_case(tmp_path))
    assert "results.csv" in str(error) and "is a directory" in str(error)
    assert not list((tmp_path / "sweep" / "runs").glob("*.json"))  # refused before any run


def test_a_bad_grid_value_becomes_an_error_row_not_a_traceback(tmp_path, capsys):
    from sfm_env.cli import main

    assert main(["sweep", "--experiment", "evacuation", "--grid", "desired_speed=abc", "--set", "n_pedestrians=4",
                 "--out", str(tmp_path / "s"), "--workers", "1", "--no-progress"]) == 0
    from sfm_env.sweep import read_table

    (row,) = read_table(tmp_path / "s" / "results.csv")
    assert "desired_speed" in row["error"] and "abc" in row["error"]


def test_cli_out_to_a_directory_is_an_error_before_running(tmp_path, capsys):
    from sfm_env.cli import main

    assert main(["run", "corridor", "--density", "1", "--duration", "0.01", "--out", str(tmp_path),
                 "--no-progress"]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_unknown_option_names_the_valid_ones():
    error = assert_sfm_error(lambda: two(foo=1))
    assert isinstance(error, TypeError) and "walls" in str(error)
    error = assert_sfm_error(lambda: SFMParams(foo=1))
    assert isinstance(error, TypeError) and "k_n" in str(error)
