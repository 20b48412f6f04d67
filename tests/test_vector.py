"""Batched scenes evolve exactly as the same scenes stepped one by one; the vector env's API."""
from __future__ import annotations

import functools

import numpy as np
import pytest

import sfm_env
from sfm_env.vector import BatchedSimulator


def bottlenecks(*speeds):
    return [sfm_env.scenarios.bottleneck(seed=seed, params=sfm_env.SFMParams(desired_speed=speed))
            for seed, speed in enumerate(speeds)]


def step_one_by_one(scenes, chunks):
    sims = [sfm_env.Simulator(scene, parallel=False) for scene in scenes]
    for sim in sims:
        for n in chunks:
            sim.step(n)
    return sims


@pytest.mark.parametrize("make_scenes", [
    lambda: bottlenecks(1.0, 2.0, 4.0),
    lambda: [sfm_env.scenarios.corridor(density=3.0, seed=seed, length=12.0, width=10.0) for seed in range(3)],
])
@pytest.mark.parametrize("parallel", [False, True])
def test_batched_scenes_equal_the_same_scenes_one_by_one(make_scenes, parallel):
    chunks = (10, 1500, 1500)
    scenes = make_scenes()
    batch = BatchedSimulator(scenes, parallel=parallel)
    for n in chunks:
        batch.step(n)
    for b, sim in enumerate(step_one_by_one(scenes, chunks)):
        assert np.array_equal(batch.sims[b].positions, sim.positions)
        assert np.array_equal(batch.sims[b].velocities, sim.velocities)
        assert batch.sims[b].time == sim.time
    assert batch.positions.shape == (3, scenes[0].n_pedestrians, 2)
    assert not np.array_equal(batch.positions[0], batch.positions[1])  # the scenes are independent


def test_the_parallel_region_takes_the_state_records_in_engine_state_order():
    """``advance_batch_parallel`` hands the state over as ``*stacked``: the parallel region's parameters
    after the call record must be :class:`EngineState`'s fields, in its order (a new record there needs
    its parameter here), then the lists."""
    import inspect

    from sfm_env.kernels.state import EngineState, Outcome
    from sfm_env.vector import BATCH_SETTINGS, BatchCall, _advance_scenes_parallel

    names = list(inspect.signature(_advance_scenes_parallel.py_func).parameters)
    assert names == ["call", *EngineState._fields, "lists"]
    assert BatchCall._fields == BATCH_SETTINGS + Outcome._fields


def test_batched_exits_are_booked_like_one_by_one():
    scenes = bottlenecks(4.0, 4.0)
    batch = BatchedSimulator(scenes)
    batch.step(25000)  # 2.5 s: the first pedestrians are out
    for b, sim in enumerate(step_one_by_one(scenes, (25000,))):
        assert sim.n_evacuated > 0
        # the one-by-one run returns to Python at each exit (an extra list rebuild: round-off only)
        assert [i for _, i in batch.sims[b].exit_events] == [i for _, i in sim.exit_events]
        np.testing.assert_allclose([t for t, _ in batch.sims[b].exit_events], [t for t, _ in sim.exit_events],
                                   atol=1e-3)


def test_batch_refuses_scenes_of_other_geometry():
    with pytest.raises(sfm_env.InvalidParameter, match="geometry"):
        BatchedSimulator([sfm_env.scenarios.bottleneck(seed=0), sfm_env.scenarios.bottleneck(seed=0, door_width=1.2)])
    with pytest.raises(sfm_env.InvalidParameter, match="re-injection"):
        BatchedSimulator([sfm_env.scenarios.bottleneck(seed=0, reinject=True)])

