"""Property: whatever a user builds, a Scene/Simulator either refuses it with an SFMError that has
a message, or runs 100 steps with every value finite and every centre inside the scene's bounds."""
import math

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis", reason="property tests need hypothesis (the [test] extra)")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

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
