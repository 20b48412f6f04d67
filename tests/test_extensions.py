"""The two extensions the architecture was proven on (docs/architecture.md): an overlap-dependent
body stiffness (k_n2) and a scene with a round column before the door - plus the registry every
scene goes through."""
import json
import math
from pathlib import Path

import numpy as np
import pettingzoo
import pytest

import sfm_env
from sfm_env import SFMParams, stability
from sfm_env.scenarios import registry
from engine_helpers import single_pedestrian

WALL_X0 = [((0.0, -10.0), (0.0, 10.0))]
SUBWAY_WINTER = dict(k_n=96.1, k_n2=12694.1)  # the Beijing-subway fit: F_n = (96.1 + 12694.1 g) g [N], g [m]


# ---------------------------------------------------------------------------- (a) k_n2
def overlap_at_rest(*, A, B, k_n, k_n2, push):
    """Root of A exp(g/B) + (k_n + k_n2 g) g = push (bisection)."""
    lo, hi = 0.0, 0.23
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if A * math.exp(mid / B) + (k_n + k_n2 * mid) * mid > push:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("stiffness", [SUBWAY_WINTER, dict(k_n=97.0, k_n2=29378.9), dict(k_n=1.2e5, k_n2=2e6)])
def test_rest_against_a_wall_with_the_quadratic_spring(stiffness):
    """v_d = 20 pressed into a wall: A exp(g/B) + (k_n + k_n2 g) g = m v_d/tau for the overlap g."""
    p = SFMParams(desired_speed=20.0, **stiffness)
    scene = single_pedestrian(params=p, position=(0.5, 0.0), walls=WALL_X0, target=(-5.0, 0.0))
    sim = sfm_env.Simulator(scene)
    sim.run(20.0)
    g = overlap_at_rest(A=p.A, B=p.B, push=p.mass * p.desired_speed / p.tau, **stiffness)
    assert g > 0.005
    assert p.radius - sim.positions[0, 0] == pytest.approx(g, abs=1e-6)
    linear = overlap_at_rest(A=p.A, B=p.B, push=p.mass * p.desired_speed / p.tau, k_n=stiffness["k_n"], k_n2=0.0)
    assert g < linear  # the quadratic term stiffens the contact


def test_quadratic_body_force_is_the_pair_force_too():
    p = SFMParams(A=0.0, k_t=0.0, **SUBWAY_WINTER)
    g = 0.04
    scene = sfm_env.Scene(params=p, positions=[(0.0, 0.0), (0.46 - g, 0.0)], targets=None, max_initial_overlap=0.05)
    f = sfm_env.Simulator(scene).forces
    assert f[0, 0] == pytest.approx(-(96.1 + 12694.1 * g) * g, rel=1e-12)
    assert f[1, 0] == -f[0, 0]


def test_k_n2_zero_is_bit_for_bit_the_paper():
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=4.0), seed=0, n_pedestrians=49)
    explicit = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=4.0, k_n2=0.0), seed=0, n_pedestrians=49)
    runs = []
    for s in (scene, explicit):
        sim = sfm_env.Simulator(s)
        sim.run(2.0)
        runs.append(sim.positions)
    assert np.array_equal(*runs)


def test_stability_estimate_uses_the_local_stiffness():
    """One contact of overlap g with a wall: omega^2 = (A/B e^(g/B) + k_n + 2 k_n2 g)/m."""
    p = SFMParams(k_n=1.2e5, k_n2=3e6, k_t=0.0, tau=1e9)
    g = 0.05
    scene = single_pedestrian(params=p, position=(p.radius - g, 0.0), walls=WALL_X0, max_initial_overlap=0.1)
    sim = sfm_env.Simulator(scene)
    limit = stability.state_dt_limit(sim, integrator="split", lookahead=0.0)
    stiffness = p.A / p.B * math.exp(g / p.B) + p.k_n + 2 * p.k_n2 * g
    assert limit == pytest.approx(2.0 / math.sqrt(stiffness / p.mass), rel=1e-5)


def test_k_n2_reaches_the_cli_and_the_env(capsys):
    from sfm_env.cli import main

    assert main(["run", "bottleneck", "--n-pedestrians", "9", "--k-n2", "12694.1", "--t-max", "1", "--no-progress"]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["params"]["k_n2"] == 12694.1
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, k_n2=12694.1)
    assert env.params.k_n2 == 12694.1
    with pytest.raises(sfm_env.InvalidParameter, match="k_n2"):
        SFMParams(k_n2=-1.0)


# ---------------------------------------------------------------------------- (b) a column before the door
def test_the_column_scene_is_the_paper_bottleneck_plus_a_disc():
    plain = sfm_env.scenarios.bottleneck(seed=3)
    column = sfm_env.scenarios.bottleneck_column(seed=3)
    assert column.obstacles.tolist() == [[18.5, 10.0, 0.4]]
    assert np.array_equal(column.walls, plain.walls) and np.array_equal(column.velocities, plain.velocities)
    moved = np.flatnonzero(np.any(column.positions != plain.positions, axis=1))
    assert len(moved) == 1  # the one lattice point the column covers, moved off it
    d = np.hypot(*(column.positions - [18.5, 10.0]).T)
    assert d.min() >= 0.4 + 0.23  # nobody starts in or against the column
    assert column.features["door"] == plain.features["door"]


@pytest.mark.parametrize("direction", np.arange(12) * math.pi / 6)
def test_pedestrians_shot_at_the_column_at_10_m_s_never_enter_it(direction):
    """From every side, at 10 m/s with v_d = 10 toward the column's centre, at the default step:
    the centre never gets within the column's radius (it cannot be clipped: it is round)."""
    centre, radius = np.array([5.0, 5.0]), 0.4
    start = centre + 2.0 * np.array([math.cos(direction), math.sin(direction)])
    heading = (centre - start) / 2.0
    p = SFMParams(desired_speed=10.0)
    scene = sfm_env.Scene(params=p, positions=[start], velocities=[10.0 * heading], targets=[tuple(centre)],
                          obstacles=[(tuple(centre), radius)])
    sim = sfm_env.Simulator(scene)
    closest = np.inf
    for _ in range(100):
        sim.run(0.01)
        closest = min(closest, float(np.hypot(*(sim.positions[0] - centre))))
    assert radius < closest < radius + p.radius  # it touched, and was held off


def test_a_column_pushes_radially_with_the_wall_law():
    p = SFMParams(k_t=0.0)
    g = 0.03  # overlap with the column's surface
    centre, radius = np.array([0.0, 0.0]), 0.5
    where = np.array([math.cos(0.7), math.sin(0.7)]) * (radius + p.radius - g)
    scene = sfm_env.Scene(params=p, positions=[where], targets=None, obstacles=[(tuple(centre), radius)],
                          max_initial_overlap=0.05)
    f = sfm_env.Simulator(scene).forces[0]
    magnitude = p.A * math.exp(g / p.B) + p.k_n * g
    assert f == pytest.approx(magnitude * where / np.hypot(*where), rel=1e-12)


def test_starting_inside_an_obstacle_is_an_error():
    with pytest.raises(sfm_env.InvalidParameter, match="inside obstacle 0"):
        sfm_env.Scene(params=SFMParams(), positions=[(0.1, 0.0)], obstacles=[((0.0, 0.0), 0.5)],
                      max_initial_overlap=None)
    with pytest.raises(sfm_env.InvalidParameter, match="obstacles\\[0\\]"):
        sfm_env.Scene(params=SFMParams(), positions=[(3.0, 0.0)], obstacles=[((0.0, 0.0), -0.5)])


def test_the_column_scene_runs_from_the_cli_the_env_and_a_sweep(tmp_path, capsys):
    from sfm_env.cli import main
    from sfm_env.sweep import sweep

    assert main(["run", "bottleneck_column", "--n-pedestrians", "25", "--column-diameter", "0.6",
                 "--desired-speed", "2", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["scene"] == "bottleneck_column" and math.isfinite(summary["evacuation_time"])
    env = pettingzoo.make("parallel", "sfm_env/BottleneckColumn-v0", n_pedestrians=16)
    obs, _ = env.reset(seed=0)
    assert len(obs) == 16
    rows = sweep(experiment="evacuation", grid={"desired_speed": [2.0]}, fixed={"scene": "bottleneck_column",
                 "n_pedestrians": 16, "column_distance": 2.0, "t_max": 60.0}, out_dir=tmp_path, workers=1,
                 progress=False)
    assert not rows[0]["error"] and math.isfinite(rows[0]["evacuation_time"])
    with pytest.raises(sfm_env.UnknownOption, match="column_distance"):
        sweep(experiment="evacuation", grid={"desired_speed": [2.0]}, fixed={"column_distance": 2.0},
              out_dir=tmp_path / "plain", workers=1, progress=False)


# ---------------------------------------------------------------------------- the registry
@pytest.mark.parametrize("name", registry.scene_names())
def test_every_registered_scene_builds_runs_and_is_reachable(name):
    spec = registry.scene_spec(name)
    small = {"n_pedestrians": 16} if "n_pedestrians" in spec.options else {"density": 1.0, "length": 8.0, "width": 4.0}
    scene = spec.build(params=SFMParams(), seed=1, **small)
    sim = sfm_env.Simulator(scene)
    sim.step(50)
    assert np.isfinite(sim.positions).all()
    assert spec.env_id in sfm_env.envs.registered_ids()
    env = pettingzoo.make("parallel", spec.env_id, **small)
    assert spec.description in type(env).__doc__
    from sfm_env.cli import build_parser

    run = build_parser()._subparsers._group_actions[0].choices["run"]
    (scene_argument,) = [a for a in run._actions if a.dest == "scene"]
    assert name in scene_argument.choices
    assert getattr(sfm_env.scenarios, name) is spec.builder
    for option in spec.options:
        assert option in registry.option_descriptions(spec.builder), f"{name}: document option {option}"


def test_a_scene_file_may_build_on_any_registered_scene(tmp_path):
    from sfm_env.scene_files import load_scene_file

    path = tmp_path / "column.toml"
    path.write_text('[scene]\nbuiltin = "bottleneck_column"\nn_pedestrians = 16\ncolumn_diameter = 0.5\n')
    scene = load_scene_file(path).make_scene(params=SFMParams(), seed=0)
    assert scene.obstacles[0, 2] == 0.25


def test_an_unknown_scene_names_the_registered_ones():
    with pytest.raises(sfm_env.UnknownOption, match="bottleneck_column"):
        registry.scene_spec("nope")


# ---------------------------------------------------------------------------- validated steps
def test_a_scene_declares_its_validated_step_in_its_own_registration(monkeypatch):
    """The recipe: a new scene with a validated step is one decorated builder; the env's default
    step reads the declaration (nothing in stability.py names a scene)."""
    from sfm_env.envs.scene_env import SceneEnv
    from sfm_env.stability import PAPER_DT, ValidatedStep, validated_dt

    monkeypatch.setattr(registry, "_SCENES", dict(registry._SCENES))  # the test scene leaves with the test

    @registry.register_scene(name="test_room", description="a test room",
                             validated_steps=(ValidatedStep(5e-4, "this test", k_n_min=1e5),))
    def test_room(*, params=None, seed=0):
        return sfm_env.scenarios.bottleneck(params=params, seed=seed, n_pedestrians=9)

    assert validated_dt(scene_name="test_room", params=SFMParams())[0] == 5e-4
    assert validated_dt(scene_name="test_room", params=SFMParams(k_n=5e4)) == (
        PAPER_DT, "the paper's step (no larger step validated for this scene and parameters)")
    env = type("TestRoomEnv", (SceneEnv,), {"scene_name": "test_room"})()
    assert env.dt == 5e-4 and "k_n >= 100000" in env.dt_source and "this test" in env.dt_source
    source = (Path(sfm_env.__file__).parent / "stability.py").read_text()
    assert not any(f'"{name}"' in source for name in registry.scene_names())


@pytest.mark.parametrize("params, density, covered", [
    (SFMParams(), 7.0, True), (SFMParams(), 9.0, False), (SFMParams(k_t=2.5e5), 7.0, False),
    (SFMParams(k_n2=1.0), 7.0, False), (SFMParams(k_n=1e4), 7.0, False),
])
def test_a_validated_step_covers_exactly_its_region(params, density, covered):
    from sfm_env.stability import ValidatedStep

    step = ValidatedStep(1e-3, "test", k_n_min=1e5, k_t_max=2.4e5, density_max=8.0)
    scene = sfm_env.scenarios.corridor(params=params, density=density, length=8.0, width=4.0)
    assert step.covers(params, scene) is covered
    assert not step.covers(SFMParams(), sfm_env.scenarios.bottleneck(n_pedestrians=9))  # no period, no density
    assert step.region == "k_n >= 100000, k_t <= 240000, k_n2 = 0, density < 8"


@pytest.mark.parametrize("params, top_speed, covered", [
    (SFMParams(k_n=0.0, desired_speed=4.0), None, True), (SFMParams(k_n=0.0, desired_speed=4.0), 8.0, True),
    (SFMParams(k_n=0.0, desired_speed=4.0), 8.5, False), (SFMParams(k_n=0.0, desired_speed=9.0), None, False),
    (SFMParams(k_n=1.0, desired_speed=4.0), None, False),
])
def test_a_validated_step_bounds_k_n_and_the_top_desired_speed(params, top_speed, covered):
    """``k_n_max`` and ``desired_speed_max``: the speeds an env's agents can ask for
    (``max_desired_speed``) count, not only the scene's own."""
    from sfm_env.stability import ValidatedStep

    step = ValidatedStep(5e-4, "test", k_n_max=0.0, desired_speed_max=8.0)
    assert step.covers(params, desired_speed=top_speed) is covered
    scene = sfm_env.scenarios.bottleneck(params=params, n_pedestrians=9)
    assert step.covers(params, scene, desired_speed=top_speed) is covered
    assert step.region == "k_n = 0, k_n2 = 0, desired speeds <= 8 m/s"
    assert ValidatedStep(2e-3, "t", k_n_min=6e5, k_n_max=1.2e6).region == "k_n >= 600000, k_n <= 1.2e+06, k_n2 = 0"
    with pytest.raises(sfm_env.InvalidParameter, match="k_n_max"):
        ValidatedStep(1e-3, "bad", k_n_min=2.0, k_n_max=1.0)
    with pytest.raises(sfm_env.InvalidParameter, match="desired_speed_max"):
        ValidatedStep(1e-3, "bad", desired_speed_max=0.0)


def test_a_validated_step_covers_only_its_own_integrator():
    """A step validated with one integrator says nothing of another's: velocity Verlet's runs never
    take the split_implicit step, and an integrator without a step of its own gets the paper's."""
    from sfm_env.stability import PAPER_DT, ValidatedStep, validated_dt

    step = ValidatedStep(2e-3, "test", k_n_max=0.0, integrator="split_implicit")
    soft = SFMParams(k_n=0.0)
    assert step.covers(soft, integrator="split_implicit") and not step.covers(soft)
    assert step.region == "integrator split_implicit, k_n = 0, k_n2 = 0"
    assert validated_dt(scene_name="bottleneck", params=soft, integrator="split_implicit")[0] == 2e-3
    assert validated_dt(scene_name="bottleneck", params=soft)[0] == 5e-4
    assert validated_dt(scene_name="bottleneck", params=soft, integrator="split")[0] == PAPER_DT
    assert validated_dt(scene_name="bottleneck", params=SFMParams(), integrator="split_implicit")[0] == 1e-2
    assert validated_dt(scene_name="bottleneck", params=SFMParams(), integrator="split_implicit",
                        desired_speed=10.0)[0] == 6.25e-3
    assert validated_dt(scene_name="bottleneck", params=SFMParams(k_n=6e5), integrator="split_implicit")[0] == PAPER_DT
    with pytest.raises(sfm_env.InvalidParameter, match="ValidatedStep.integrator"):
        ValidatedStep(1e-3, "bad", integrator="rk4")


def test_a_validated_step_must_be_declared_as_one():
    with pytest.raises(sfm_env.InvalidParameter, match="ValidatedStep"):
        registry.register_scene(name="bad", description="", validated_steps=[(1e-3, "k_n >= 1.2e5")])
    with pytest.raises(sfm_env.InvalidParameter, match="dt"):
        sfm_env.stability.ValidatedStep(-1.0, "negative")
