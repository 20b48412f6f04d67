"""Properties: whatever a user builds, a Scene/Simulator either refuses it with an SFMError that has
a message, or runs 100 steps with every value finite and every centre inside the scene's bounds;
whatever a policy passes to the batched env's ``step``, it is refused with an SFMError or the
observations are finite and inside the observation space; whatever a scene file holds, it is
refused with an SFMError or builds a valid scene."""
import json
import math
import warnings

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="property tests need hypothesis (the [test] extra)")
from hypothesis import HealthCheck, event, given, settings, strategies as st  # noqa: E402

import sfm_env  # noqa: E402
from sfm_env import SFMParams, Scene, Simulator  # noqa: E402

BOX = 6.0
WALLS = [((0.0, 0.0), (BOX, 0.0)), ((BOX, 0.0), (BOX, BOX)), ((BOX, BOX), (0.0, BOX)), ((0.0, BOX), (0.0, 0.0))]
weird = st.sampled_from([0.0, -1.0, math.nan, math.inf, 1e300, 1e-300, "x", None, True])


def sometimes_weird(values):
    return st.one_of(values, values, values, weird)


params_strategy = st.fixed_dictionaries({}, optional={
    "mass": sometimes_weird(st.floats(20.0, 150.0)),
    "radius": sometimes_weird(st.floats(0.1, 0.3)),
    "tau": sometimes_weird(st.floats(0.05, 2.0)),
    "desired_speed": sometimes_weird(st.floats(0.0, 12.0)),
    "A": sometimes_weird(st.floats(0.0, 5000.0)),
    "B": sometimes_weird(st.floats(0.01, 0.3)),
    "k_n": sometimes_weird(st.floats(0.0, 2e6)),
    "k_t": sometimes_weird(st.floats(0.0, 5e6)),
})


@st.composite
def scenes(draw):
    n = draw(st.integers(0, 12))
    positions = draw(st.lists(st.tuples(st.floats(-1.0, BOX + 1.0), st.floats(-1.0, BOX + 1.0)),
                              min_size=n, max_size=n))
    velocities = draw(st.lists(st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0)), min_size=n, max_size=n))
    target = draw(st.sampled_from([None, (BOX / 2, BOX / 2), ((0.5, 0.5), (5.5, 0.5)), sfm_env.Direction(1.0, 0.3)]))
    return dict(positions=positions if n else np.zeros((0, 2)), velocities=velocities if n else None,
                targets=target, walls=WALLS, bounds=((0.0, BOX), (0.0, BOX)),
                max_initial_overlap=draw(st.sampled_from([0.01, 0.1, None])),
                wall_model=draw(st.sampled_from(["projection", "segment"])))


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(params=params_strategy, scene=scenes(),
       dt=st.one_of(st.floats(1e-5, 0.05), weird, st.just("auto")),
       integrator=st.sampled_from(["velocity_verlet", "semi_implicit_euler", "split", "split_implicit"]))
def test_an_sfm_error_or_100_finite_steps_inside_the_walls(params, scene, dt, integrator):
    try:
        sim = Simulator(Scene(params=SFMParams(**params), **scene), dt=dt, integrator=integrator)
        sim.step(100)
    except sfm_env.SFMError as error:
        assert str(error)
        assert isinstance(error, (ValueError, TypeError, RuntimeError))
        return
    x, v = sim.positions, sim.velocities
    assert np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(sim.forces).all()
    inside = (x >= 0.0) & (x <= BOX)
    assert inside[sim.active].all(), x[~inside.all(axis=1)]


# ---------------------------------------------------------------------------- the batched env's step
B, N = 2, 4
_VECTOR_ENVS = {}


def vector_env(action_mode):
    """One small batched env per action mode, made once (each example resets it)."""
    if action_mode not in _VECTOR_ENVS:
        _VECTOR_ENVS[action_mode] = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=B, n_pedestrians=N,
                                                     action_mode=action_mode, max_cycles=3)
    return _VECTOR_ENVS[action_mode]


action_numbers = st.one_of(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.integers(-10, 10),
                           st.floats(allow_nan=True, allow_infinity=True),
                           st.sampled_from([1e300, -1e300, 1e-300, 0.0]))
action_shapes = st.one_of(st.just((B * N, 2)), st.sampled_from([(2, B * N), (B * N * 2,), (B, N, 2), (B * N, 3),
                                                                (B * N, 1), (B * N + 1, 2), (), (0, 2)]))
action_dtypes = st.one_of(st.sampled_from([np.float32, np.float64]),
                          st.sampled_from([np.float16, np.int64, np.int8, np.uint8, bool, np.complex128, str, object]))


@st.composite
def batched_actions(draw):
    shape = draw(action_shapes)
    size = int(np.prod(shape))
    numbers = draw(st.sampled_from([st.floats(-5.0, 5.0), action_numbers]))  # clean, or with weird values
    values = np.array(draw(st.lists(numbers, min_size=size, max_size=size)), dtype=object).reshape(shape)
    dtype = draw(action_dtypes)
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            array = values.astype(dtype)
        except (OverflowError, ValueError, TypeError):  # inf or nan as an integer
            array = values
    return draw(st.sampled_from([array, array.tolist()]))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(actions=batched_actions(), action_mode=st.sampled_from(["relative", "velocity", "residual"]),
       steps=st.integers(1, 3))
def test_the_batched_env_step_refuses_or_returns_observations_in_its_space(actions, action_mode, steps):
    vec = vector_env(action_mode)
    vec.reset(seed=0)
    try:
        for _ in range(steps):
            observations, rewards, terminations, truncations, infos = vec.step(actions)
    except sfm_env.SFMError as error:
        event(f"refused: {type(error).__name__}")
        assert str(error) and isinstance(error, (ValueError, TypeError))
        assert not isinstance(error, sfm_env.SimulationUnstable)
        return
    assert observations.dtype == np.float32 and observations.shape == (B * N, vec.single_observation_space.shape[0])
    assert np.isfinite(observations).all() and vec.observation_space.contains(observations)
    assert rewards.dtype == np.float32 and np.isfinite(rewards).all()
    event("stepped")
    assert np.shape(actions) == (B * N, 2)  # only the documented shape is accepted


# ---------------------------------------------------------------------------- the scene-file loader
toml_keys = st.sampled_from(["n_pedestrians", "door_width", "density", "seed", "params", "foo", "start",
                             "initial_speed_sigma", "x_range", "walls"])
toml_scalars = st.one_of(st.integers(-3, 40), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
                         st.sampled_from(["lattice", "jittered", "x", "", "bottleneck"]),
                         st.sampled_from([10**12, 1e300, -1e300, 1e-300]))
toml_values = st.recursive(toml_scalars, lambda inner: st.lists(inner, max_size=4), max_leaves=12)
points = st.tuples(st.floats(-1.0, 13.0), st.floats(-1.0, 7.0))
segments = st.tuples(points, points).map(lambda ab: [list(ab[0]), list(ab[1])])
ROOM_WALLS = [[[0.0, 0.0], [12.0, 0.0]], [[0.0, 6.0], [12.0, 6.0]], [[0.0, 0.0], [0.0, 6.0]],
              [[12.0, 0.0], [12.0, 6.0]]]


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf") if math.isinf(value) else repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return str(value)


def toml_table(name, table) -> str:
    return f"[{name}]\n" + "".join(f"{key} = {toml_value(value)}\n" for key, value in table.items())


@st.composite
def scene_file_texts(draw):
    """``(clean, TOML text)``: a valid file (clean), or one with a single part corrupted (so that one
    defect is not hidden behind another's refusal)."""
    corrupt = draw(st.sampled_from(["nothing", "nothing", "id", "params", "env", "walls", "exits", "route",
                                    "removal_distance", "crowd", "builtin", "options"]))

    def part(name, values, others):
        return others if corrupt == name else values

    parts = []
    if draw(st.booleans()):
        env_id = draw(part("id", st.just("test/Prop-v0"), st.sampled_from(["no-slash", "a/b/c", 5])))
        parts.append(f"id = {toml_value(env_id)}\n")
    if draw(st.booleans()):
        params = draw(st.dictionaries(part("params", st.sampled_from(["desired_speed", "tau"]),
                                           st.sampled_from(["desired_speed", "k_n", "tau", "mass", "nope"])),
                                      part("params", st.floats(0.5, 3.0), toml_scalars), max_size=3))
        parts.append(toml_table("params", params))
    if corrupt == "env":
        parts.append(toml_table("env", draw(st.dictionaries(
            st.sampled_from(["max_cycles", "dt", "reward", "control_interval", "nope"]), toml_scalars, min_size=1,
            max_size=2))))
    if draw(st.booleans()) or corrupt in ("builtin", "options"):  # a built-in scene, small
        options = {"builtin": draw(part("builtin", st.sampled_from(["bottleneck", "bottleneck_column"]), weird)),
                   "n_pedestrians": draw(st.integers(1, 12))}
        if draw(st.booleans()):
            options["door_width"] = draw(st.floats(0.6, 2.0))
        if corrupt == "options":
            options.update(draw(st.dictionaries(toml_keys, toml_values, min_size=1, max_size=2)))
        parts.append(toml_table("scene", {k: v for k, v in options.items() if v is not None}))
    else:  # a custom room
        scene = {"walls": draw(part("walls", st.just(ROOM_WALLS), st.one_of(st.lists(segments, max_size=5),
                                                                             toml_values))),
                 "exits": draw(part("exits", st.just([[[8.0, 0.0], [8.0, 6.0]]]), toml_values)),
                 "route": draw(part("route", st.just([[10.0, 3.0]]), st.one_of(st.lists(points.map(list), max_size=3),
                                                                              toml_values)))}
        if draw(st.booleans()) or corrupt == "removal_distance":
            scene["removal_distance"] = draw(part("removal_distance", st.floats(0.5, 3.0), toml_scalars))
        crowd = {"n_pedestrians": draw(st.integers(1, 30)), "x_range": [0.5, 6.0], "y_range": [0.5, 5.5]}
        if corrupt == "crowd":
            crowd[draw(st.sampled_from(sorted(crowd)))] = draw(st.one_of(
                toml_values, st.lists(st.floats(-1.0, 13.0), max_size=3)))
        parts.append(toml_table("scene", scene) + toml_table("scene.crowd", crowd))
    return corrupt == "nothing", "".join(parts)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(case=scene_file_texts())
def test_a_scene_file_is_refused_with_an_sfm_error_or_builds_a_valid_scene(tmp_path, case):
    from sfm_env.scene_files import load_scene_file

    clean, text = case
    path = tmp_path / "scene.toml"
    path.write_text(text)
    try:
        spec = load_scene_file(path)
        scene = spec.make_scene(params=SFMParams(**spec.params), seed=1)
    except sfm_env.SFMError as error:
        event(f"refused: {type(error).__name__}")
        assert not clean, f"a valid scene file was refused: {error}\n{text}"
        assert str(error) and isinstance(error, (ValueError, TypeError))
        return
    event("built")
    assert isinstance(scene, Scene) and scene.n_pedestrians >= 1
    assert np.isfinite(scene.positions).all() and np.isfinite(scene.velocities).all()
