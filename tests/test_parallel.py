"""The parallel force kernel equals the serial one bit for bit, whatever the block count."""
from __future__ import annotations

import numpy as np
import pytest

import sfm_env
from sfm_env.kernels.parallel import force_scratch, scratch_for
from engine_helpers import forces_with

LENGTH = 20.0  # periodic corridor length [m] of the random scenes
WIDTH = 16.0  # corridor width [m]


def random_dense_scene(*, density: float, seed: int, periodic: bool, k_n: float = 1.2e5):
    """Uniformly random (overlapping) pedestrians at ``density`` [p/m^2] between two walls,
    heading +x (periodic) or to a point (open ends), random velocities (sigma 0.5 m/s)."""
    rng = np.random.default_rng(seed)
    n = int(density * LENGTH * WIDTH)
    positions = np.c_[rng.uniform(0.0, LENGTH, n), rng.uniform(0.3, WIDTH - 0.3, n)]
    target = sfm_env.geometry.Direction(1.0, 0.0) if periodic else (LENGTH + 5.0, WIDTH / 2)
    return sfm_env.Scene(params=sfm_env.SFMParams(k_n=k_n), positions=positions,
                         velocities=rng.normal(0.0, 0.5, (n, 2)),
                         walls=[((0.0, 0.0), (LENGTH, 0.0)), ((0.0, WIDTH), (LENGTH, WIDTH))],
                         targets=target, periodic_x=LENGTH if periodic else None, max_initial_overlap=None)


def forces_of(scene, *, parallel):
    # random positions may nearly coincide: the overlap guard is off here (tested separately)
    return sfm_env.Simulator(scene, parallel=parallel, min_distance_fraction=0.0).forces


def assert_bitwise_equal(a, b):
    """The same bits (the parallel pass adds in the serial kernel's order), on a dense scene."""
    assert np.abs(a).max() > 1e3  # dense: contact forces of kN
    assert np.array_equal(a, b)


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("seed", [0, 1])
def test_parallel_forces_equal_serial_on_random_dense_scenes(periodic, seed):
    scene = random_dense_scene(density=8.0, seed=seed, periodic=periodic)
    serial = forces_of(scene, parallel=False)
    assert_bitwise_equal(serial, forces_of(scene, parallel=True))


def test_parallel_forces_equal_serial_without_contact_forces():
    scene = random_dense_scene(density=6.0, seed=3, periodic=True, k_n=0.0)
    assert_bitwise_equal(forces_of(scene, parallel=False), forces_of(scene, parallel=True))


def forces_with_scratch(sim, partial):
    """The simulator's force kernel on its current state with the given parallel scratch."""
    code, out = forces_with(sim, partial=partial, min_distance_fraction=0.0)
    assert code == 0
    return out


@pytest.mark.parametrize("blocks", [1, 2, 3, 7, 64])
def test_parallel_forces_equal_serial_for_any_block_count(blocks):
    scene = random_dense_scene(density=8.0, seed=2, periodic=True)
    sim = sfm_env.Simulator(scene, parallel=True, min_distance_fraction=0.0)  # lists built for the parallel pass
    serial = forces_with_scratch(sim, None)
    first = forces_with_scratch(sim, scratch_for(sim.n_pedestrians, blocks))
    assert_bitwise_equal(serial, first)
    assert np.array_equal(first, forces_with_scratch(sim, scratch_for(sim.n_pedestrians, blocks)))


def test_the_parallel_pass_refuses_lists_built_without_its_buffers():
    scene = random_dense_scene(density=2.0, seed=2, periodic=True)
    sim = sfm_env.Simulator(scene, parallel=False, min_distance_fraction=0.0)
    with pytest.raises(ValueError, match="incoming"):
        forces_with(sim, partial=scratch_for(sim.n_pedestrians, 2))


def test_parallel_state_at_a_later_instability_matches_serial():
    """The parallel Verlet loop already opens step n + 1 in step n's force pass; when step n's
    closing kick turns out too fast it takes the opening back: the same step, culprit and state."""
    scene = random_dense_scene(density=8.0, seed=1, periodic=True)
    reports = []
    for parallel in (False, True):
        sim = sfm_env.Simulator(scene, parallel=parallel, min_distance_fraction=0.0, max_speed=4.0)
        with pytest.raises(sfm_env.SimulationUnstable) as error:
            sim.step(200)
        reports.append((error.value.pedestrian, sim.steps, sim.positions, sim.velocities))
    (serial_i, serial_steps, serial_x, serial_v), (i, steps, x, v) = reports
    assert (i, steps) == (serial_i, serial_steps) and steps > 2  # not the first steps of the call
    np.testing.assert_allclose(x, serial_x, rtol=0, atol=1e-12)  # the opening taken back: to round-off
    np.testing.assert_allclose(v, serial_v, rtol=0, atol=1e-9)


def test_parallel_evacuation_exits_match_serial():
    """Exit bookkeeping sees the positions before each drift also when the drift is done by the
    parallel force pass: the same exit times."""
    scene = sfm_env.scenarios.bottleneck(seed=0, n_pedestrians=100)
    exits = []
    for parallel in (False, True):
        sim = sfm_env.Simulator(scene, parallel=parallel)
        sim.step(30000)
        exits.append([(i, t) for t, i in sim.exit_events])
    assert len(exits[0]) >= 2 and exits[0] == exits[1]


@pytest.mark.parametrize("integrator", ["velocity_verlet", "split"])
def test_parallel_trajectory_is_the_serial_one_bit_for_bit(integrator):
    scene = sfm_env.scenarios.corridor(density=7.0, seed=0, length=12.0, width=10.0)
    runs = []
    for parallel in (True, True, False):
        sim = sfm_env.Simulator(scene, integrator=integrator, parallel=parallel)
        sim.step(300)
        assert sim.rebuilds > 2  # across rebuilds and seam crossings
        runs.append((sim.positions, sim.velocities))
    for x, v in runs[1:]:
        assert np.array_equal(runs[0][0], x) and np.array_equal(runs[0][1], v)


def test_parallel_reports_the_same_overlapping_pedestrian():
    scene = sfm_env.scenarios.corridor(density=4.0, seed=5, length=LENGTH, width=WIDTH)  # a lattice
    positions = scene.positions.copy()
    positions[900] = positions[300] + (0.01, 0.0)  # closer than 0.1 (R_i + R_j); row 300 lists it
    crowded = sfm_env.Scene(params=scene.params, positions=positions, velocities=scene.velocities,
                            walls=scene.walls.tolist(), targets=sfm_env.geometry.Direction(1.0, 0.0),
                            periodic_x=LENGTH, max_initial_overlap=None)
    culprits = []
    for parallel in (False, True):
        with pytest.raises(sfm_env.SimulationUnstable) as error:
            sfm_env.Simulator(crowded, parallel=parallel).forces
        culprits.append(error.value.pedestrian)
    assert culprits[0] == culprits[1] == 300


def test_parallel_auto_weighs_the_force_pass_and_rejects_unknown_values():
    import numba

    small = sfm_env.Simulator(sfm_env.scenarios.corridor(density=7.0, seed=0, length=4.0, width=3.0),
                              parallel="auto")
    big = sfm_env.Simulator(sfm_env.scenarios.corridor(density=7.0, seed=0, length=20.0, width=5.5),
                            parallel="auto")
    assert small._partial is None  # 84 pedestrians: below the break-even work
    assert (big._partial is not None) == (numba.get_num_threads() > 1)
    assert force_scratch(parallel=True, n_pedestrians=225).shape == (numba.get_num_threads(), 0)
    with pytest.raises(sfm_env.errors.InvalidParameter, match="parallel"):
        force_scratch(parallel="yes", n_pedestrians=225)


@pytest.mark.parametrize("periodic", [True, False])
def test_parallel_neighbour_list_build_is_identical_to_serial(periodic):
    from sfm_env.kernels.neighbors import build_neighbor_list, wrap_periodic
    from sfm_env.kernels.parallel import build_neighbor_list_parallel

    scene = random_dense_scene(density=7.0, seed=4, periodic=periodic)
    x = scene.positions.copy()
    active = np.ones(len(x), dtype=np.bool_)
    active[::7] = False  # holes, as evacuees leave
    period = LENGTH if periodic else 0.0
    wrap_periodic(x, active, period)
    thickness = scene.wall_properties[:, 3]
    serial = build_neighbor_list(x, active, 0.94, period, scene.walls, thickness, 0.94, True)
    for blocks in (1, 3, 8):
        parallel = build_neighbor_list_parallel(x, active, 0.94, period, scene.walls, thickness, 0.94, blocks)
        for a, b in zip(serial[:7], parallel[:7]):  # the lists and their inverse (the rest is scratch)
            assert a.dtype == b.dtype and np.array_equal(a, b)
    ptr, index = serial.ptr, serial.index
    assert all((np.diff(index[ptr[i]:ptr[i + 1]]) > 0).all() for i in range(len(x)))  # rows in partner order
    for j in range(len(x)):  # the inverse names every slot whose partner is j, in slot order
        slots = serial.in_pair[serial.in_ptr[j]:serial.in_ptr[j + 1]]
        assert np.array_equal(slots, np.flatnonzero(index == j))
    assert serial[0][-1] > 3 * len(x)  # dense: a real list


@pytest.mark.parametrize("integrator", ["velocity_verlet", "semi_implicit_euler"])
def test_parallel_time_loop_reports_the_same_too_fast_pedestrian(integrator):
    scene = sfm_env.scenarios.corridor(density=4.0, seed=5, length=LENGTH, width=WIDTH)
    velocities = scene.velocities.copy()
    velocities[[410, 1200]] = (300.0, 0.0)  # far above the 50 m/s guard
    fast = sfm_env.Scene(params=scene.params, positions=scene.positions, velocities=velocities,
                         walls=scene.walls.tolist(), targets=sfm_env.geometry.Direction(1.0, 0.0),
                         periodic_x=LENGTH)
    culprits = []
    for parallel in (False, True):
        with pytest.raises(sfm_env.SimulationUnstable) as error:
            sfm_env.Simulator(fast, parallel=parallel, integrator=integrator).step(3)
        culprits.append((error.value.pedestrian, error.value.time))
    assert culprits[0] == culprits[1] and culprits[0][0] == 410
