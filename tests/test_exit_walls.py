"""Exit walls: a wall lying on an exit whose crossing is an evacuation (the bottleneck's
``door_wall="exit"``, the authors' set-up), not an error; the default still raises."""
import numpy as np
import pytest

from sfm_env import InvalidParameter, Scene, SFMParams, SimulationUnstable, Simulator
from sfm_env.scenarios import bottleneck

SOFT_FAST = SFMParams(desired_speed=10.0, k_n=0.0)


def test_solid_door_wall_raises_the_push_through():
    with pytest.raises(SimulationUnstable) as failure:
        Simulator(bottleneck(params=SOFT_FAST, seed=2), dt=1e-4).run(2.0)
    assert failure.value.wall in (3, 4) and "crossed" in failure.value.reason


@pytest.mark.parametrize("dt", [1e-4, "local"])
def test_exit_door_wall_books_the_push_through_as_an_evacuation(dt):
    sim = Simulator(bottleneck(params=SOFT_FAST, seed=2, door_wall="exit"), dt=dt)
    sim.run(2.0)  # the solid wall raised at t = 1.17 s (pedestrian 164, wall 4)
    gap = (10.0 - 0.46, 10.0 + 0.46)
    out = np.flatnonzero(sim.evacuated)
    assert len(out) == sim.n_evacuated > 0
    # someone left through the wall, beside the gap, and is outside now
    through = [i for i in out if not gap[0] - 0.23 <= sim.positions[i, 1] <= gap[1] + 0.23]
    assert through and all(sim.positions[i, 0] > 20.0 for i in through)
    assert np.isfinite(sim.exit_times[out]).all() and (sim.exit_times[out] <= sim.time).all()


def _room(**options):
    walls = [((0.0, -1.0), (0.0, 1.0)), ((0.0, 1.0), (-2.0, 1.0))]
    return Scene(params=SFMParams(), positions=[(-1.0, 0.0)], walls=walls, exits=[((0.0, -3.0), (0.0, 3.0))],
                 targets=(1.0, 0.0), **options)


def test_exit_walls_are_validated():
    assert _room(exit_walls=[0]).wall_properties[:, 4].tolist() == [1.0, 0.0]
    with pytest.raises(InvalidParameter, match="does not lie on an exit"):
        _room(exit_walls=[1])
    with pytest.raises(InvalidParameter, match="one-sided"):
        _room(exit_walls=[0], wall_sides=[1, 0])
    with pytest.raises(InvalidParameter, match="wall indices"):
        _room(exit_walls=[2])
    with pytest.raises(InvalidParameter, match="door_wall"):
        bottleneck(door_wall="open")
