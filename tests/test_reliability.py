"""Defects found by the fuzz campaign of the public API, each pinned by a test that failed before
its fix: dt="auto" in chunks, the neighbour grid at huge extents, per-pedestrian targets with
N = 2, the start-overlap check's O(N^2) memory."""
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import Route, Scene, SFMParams, Simulator
from sfm_env.kernels.neighbors import build_neighbor_list, overlapping_pairs
from engine_helpers import all_pairs_list

P = SFMParams()


# ---------------------------------------------------------------------------- dt = "auto" in chunks
def test_auto_dt_in_chunks_is_the_run_of_one_call_bit_for_bit():
    """30 x run(0.1) once took 34,336 steps (one run(3.0): 4,636): the step shortened to land on a
    chunk's end became the next chunk's start. Then the landing steps made the chunked run a
    different one (3.5 mm apart after 1 s). Now the steps are chosen every AUTO_INTERVAL steps
    counted from the start and never shortened: the same steps, the same bits."""
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=4.0), seed=0)
    whole = Simulator(scene, dt="auto")
    whole.run(3.0)
    chunked = Simulator(scene, dt="auto")
    for _ in range(30):
        chunked.run(0.1)
    assert chunked.steps == whole.steps and chunked.time == whole.time
    assert 3.0 - 1e-9 <= whole.time < 3.0 + whole.dt  # the first step boundary at or after the end
    assert chunked.dt_history == whole.dt_history
    np.testing.assert_array_equal(chunked.positions, whole.positions)
    np.testing.assert_array_equal(chunked.velocities, whole.velocities)
    stepped = Simulator(scene, dt="auto")
    stepped.step(7)
    stepped.step(whole.steps - 7)
    np.testing.assert_array_equal(stepped.positions, whole.positions)


def test_fixed_dt_in_chunks_is_the_same_run_bit_for_bit():
    """A run is a function of its inputs, not of how it is chunked (docs/architecture.md, "Determinism"):
    200 x run(0.01) equals one run(2.0) in every position, velocity and exit time, with exits and the
    authors' door wall (soft crowd at v_d = 10: pedestrians pushed through it in the first 2 s)."""
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=10.0, k_n=0.0), seed=1, door_wall="exit")
    whole = Simulator(scene, dt=1e-4)
    whole.run(2.0)
    chunked = Simulator(scene, dt=1e-4)
    for _ in range(200):
        chunked.run(0.01)
    assert chunked.steps == whole.steps and chunked.time == whole.time
    assert whole.n_evacuated > 5
    np.testing.assert_array_equal(chunked.positions, whole.positions)
    np.testing.assert_array_equal(chunked.velocities, whole.velocities)
    np.testing.assert_array_equal(chunked.exit_times, whole.exit_times)


def test_auto_dt_never_shortens_a_step_to_land():
    scene = sfm_env.scenarios.bottleneck(params=SFMParams(desired_speed=4.0), seed=0, n_pedestrians=9)
    sim = Simulator(scene, dt="auto")
    sim.run(0.0105)
    assert 0.0105 <= sim.time < 0.0105 + sim.dt and sim.dt == sim.dt_history[-1][1]
    sim.run(0.0105)  # counted from the end asked for, not from the overshoot
    assert 0.021 <= sim.time < 0.021 + sim.dt


# ---------------------------------------------------------------------------- neighbour grid
def _touching_square(n_side=5, spacing=0.45):
    return np.array([[i * spacing, j * spacing] for i in range(n_side) for j in range(n_side)], float)


def _half_list_pairs(x, reach):
    active = np.ones(len(x), dtype=np.bool_)
    lists = build_neighbor_list(x, active, reach, 0.0, np.zeros((0, 2, 2)), np.zeros(0), 0.0)
    ptr, index = lists.ptr, lists.index
    rows = np.repeat(np.arange(len(x)), np.diff(ptr))
    return {(int(i), int(j)) for i, j in zip(rows, index)}


@pytest.mark.parametrize("far", [1e19, 3e9, 1e300])
def test_a_pedestrian_thrown_far_away_leaves_the_pair_list_intact(far):
    """One pedestrian at (1e19, 1e19) made the list empty (integer overflow of the grid size), which
    silently zeroed every pair force (25 touching pedestrians: forces off by 1.2e4 N)."""
    x = np.vstack([_touching_square(), [[far, far]]])
    reach = 0.94
    found = _half_list_pairs(x, reach)
    brute = {(i, j) for i in range(len(x)) for j in range(i + 1, len(x)) if np.hypot(*(x[i] - x[j])) < reach}
    assert found == brute and len(found) > 40


def test_non_finite_positions_do_not_crash_the_grid():
    x = np.vstack([_touching_square(), [[np.nan, 0.0], [np.inf, -np.inf]]])
    found = _half_list_pairs(x, 0.94)
    assert all(i < 25 and j < 25 for i, j in found) and len(found) > 40


def test_a_one_step_blow_up_is_reported_as_unstable_not_a_numpy_error():
    """B = 1e-3 with two pedestrians 0.1 m overlapped: exp(100) in one step - it used to end in
    numpy's 'negative dimensions are not allowed' while building the grid."""
    scene = Scene(params=SFMParams(B=1e-3), positions=[[0.0, 0.0], [0.36, 0.0]], max_initial_overlap=None)
    with pytest.raises(sfm_env.SimulationUnstable, match="speed|non-finite"):
        Simulator(scene).step(5)


def blow_up(_):
    """A worker's job that blows up (the scene of the test above)."""
    scene = Scene(params=SFMParams(B=1e-3), positions=[[0.0, 0.0], [0.36, 0.0]], max_initial_overlap=None)
    Simulator(scene).step(5)


def test_an_instability_in_a_worker_process_arrives_as_itself_with_its_attributes():
    """SimulationUnstable's __init__ takes keywords only: unpickling it from ``args`` broke a process pool
    ('BrokenProcessPool ... __init__() takes 1 positional argument') where one run of a sweep blew up."""
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    error = sfm_env.SimulationUnstable(time=1.5, pedestrian=3, reason="speed 60 m/s", dt=1e-3, wall=2,
                                       position=(0.5, 1.0), hint="try less")
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error) and str(back) == str(error)
    assert (back.time, back.pedestrian, back.dt, back.wall, back.position) == (1.5, 3, 1e-3, 2, (0.5, 1.0))
    with ProcessPoolExecutor(1) as pool:
        with pytest.raises(sfm_env.SimulationUnstable, match="speed|non-finite"):
            pool.submit(blow_up, None).result()


def test_coordinates_beyond_the_float_resolution_limit_are_refused():
    with pytest.raises(sfm_env.InvalidParameter, match="MAX_COORDINATE"):
        Scene(params=P, positions=[[1e19, 1e19]])


# ---------------------------------------------------------------------------- targets with N = 2
def test_two_pedestrians_with_a_point_each():
    """targets=[(9, 9), (1, 1)] was read as one segment for both (nobody moved toward its point)."""
    scene = Scene(params=P, positions=[[0.0, 0.0], [5.0, 5.0]], targets=[(9.0, 9.0), (1.0, 1.0)])
    sim = Simulator(scene)
    sim.run(0.5)
    v = sim.velocities
    assert v[0, 0] > 0.3 and v[0, 1] > 0.3 and v[1, 0] < -0.3 and v[1, 1] < -0.3


def test_two_pedestrians_without_targets():
    scene = Scene(params=P, positions=[[0.0, 0.0], [5.0, 5.0]], targets=[None, None])
    assert scene.route_kind.tolist() == [0, 0]


@pytest.mark.parametrize("ambiguous", [((9.0, 9.0), (1.0, 1.0)), np.array([[9.0, 9.0], [1.0, 1.0]])])
def test_an_ambiguous_pair_of_points_says_how_to_disambiguate(ambiguous):
    with pytest.raises(sfm_env.InvalidParameter, match="ambiguous.*list of one target per pedestrian"):
        Scene(params=P, positions=[[0.0, 0.0], [5.0, 5.0]], targets=ambiguous)


def test_one_segment_for_two_pedestrians_as_a_route():
    scene = Scene(params=P, positions=[[0.0, 0.0], [5.0, 5.0]], targets=Route(((9.0, 9.0), (1.0, 1.0))))
    assert scene.route_kind.tolist() == [2, 2]
    three = Scene(params=P, positions=[[0.0, 0.0], [5.0, 5.0], [2.0, 7.0]], targets=((9.0, 9.0), (1.0, 1.0)))
    assert three.route_kind.tolist() == [2, 2, 2]  # with N != 2 a pair of points is a segment, as documented


# ---------------------------------------------------------------------------- start overlaps
@pytest.mark.parametrize("periodic", [None, 6.0, 1.0])
def test_cell_list_overlap_check_equals_all_pairs(periodic):
    rng = np.random.default_rng(3)
    x = rng.uniform(0.0, 6.0, (400, 2))
    r = rng.uniform(0.18, 0.26, 400)
    i, j, overlap = overlapping_pairs(x, r, period=periodic or 0.0, tolerance=0.01)
    found = {(int(a), int(b)): o for a, b, o in zip(i, j, overlap)}
    d = x[:, None, :] - x[None, :, :]
    if periodic:
        d[..., 0] -= periodic * np.rint(d[..., 0] / periodic)
    brute = r[:, None] + r[None, :] - np.hypot(d[..., 0], d[..., 1])
    expected = {(a, b) for a in range(400) for b in range(a + 1, 400) if brute[a, b] > 0.01}
    assert set(found) == expected and len(expected) > 50
    for (a, b), o in found.items():
        assert o == pytest.approx(brute[a, b], abs=1e-12)


def test_start_overlap_check_of_a_million_pedestrians_is_linear():
    """All pairs at N = 50,000 took 91 s and 1.35 GB; a million raised MemoryError."""
    side = 1000
    grid = np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2) * 0.5 + 0.25
    scene = Scene(params=P, positions=grid)
    assert scene.n_pedestrians == side * side
    grid[123456] = grid[123457] + [0.1, 0.0]
    with pytest.raises(sfm_env.InvalidParameter, match="overlap by 0.36 m"):
        Scene(params=P, positions=grid)


def test_all_pairs_oracle_still_lists_every_pair():
    ptr, idx, _ = all_pairs_list(4, np.ones(4, bool), np.zeros((4, 2)), 0.0)
    assert ptr.tolist() == [0, 3, 5, 6, 6] and idx.tolist() == [1, 2, 3, 2, 3, 3]


# ---------------------------------------------------------------------------- third fuzz round (#28)
def test_the_batched_env_refuses_the_capped_integrator_the_pettingzoo_env_runs_it():
    """make_vec(integrator="velocity_verlet_limited") froze every pedestrian (the batch's guards carry
    no cap, so the cap was 0 m per step); the PettingZoo env with the same arguments walks."""
    kwargs = dict(n_pedestrians=9, desired_speed=1.0, integrator="velocity_verlet_limited", dt=1e-3)
    with pytest.raises(sfm_env.InvalidParameter, match="velocity_verlet_limited.*not batched"):
        sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, **kwargs)
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", **kwargs)
    env.reset(seed=0)
    for _ in range(20):
        env.step({})
    assert np.hypot(*env.sim.velocities.T).mean() > 0.5


@pytest.mark.parametrize("option, limit", [("dt_max", "LOCAL_MIN_DT_MAX"), ("safety", "LOCAL_MIN_SAFETY")])
def test_local_steps_that_cannot_finish_are_refused_naming_the_limit(option, limit):
    """dt="local" with LocalSteps(dt_max=1e-9) or safety=1e-9 ran on for 10 minutes (14 GB)."""
    from sfm_env import stability

    with pytest.raises(sfm_env.InvalidParameter, match=f"LocalSteps.{option} must be >= .*{limit}") as failure:
        stability.LocalSteps(**{option: 1e-9})
    assert "1e-09" in str(failure.value)
    assert stability.LocalSteps(**{option: getattr(stability, limit)})  # the limit itself is accepted


def test_local_steps_take_keyword_arguments_only():
    from sfm_env.stability import LocalSteps

    with pytest.raises(sfm_env.UnknownOption, match="keyword arguments only.*dt_max.*6 positional"):
        LocalSteps(1e-3, 1.0, 5, 1e-3, 1, 2)
    assert LocalSteps(dt_max=1e-3, safety=0.5).safety == 0.5


def _long_room(length, gap=0.0):
    """A 6 m wide room ``length`` m long, its far wall open over ``gap`` m."""
    walls = [((0.0, 0.0), (length, 0.0)), ((0.0, 6.0), (length, 6.0)), ((0.0, 0.0), (0.0, 6.0)),
             ((length, 0.0), (length, 6.0 - gap))]
    return sfm_env.scene_files.custom_scene(params=P, seed=0, walls=walls, exits=[((8.0, 0.0), (8.0, 6.0))],
                                            route=[(20.0, 3.0)],
                                            crowd=dict(n_pedestrians=20, x_range=[0.3, 6.0], y_range=[0.3, 5.7]))


def test_an_enclosed_room_with_a_wall_5e5_m_long_is_accepted():
    """The flood fill's grid coarsens in large rooms (0.87 m cells here); walls were rasterised by the
    cell centres within the clearance (0.21 m), so they leaked between centres and this closed room
    was refused as "the walls do not enclose the crowd"."""
    assert _long_room(5e5).n_pedestrians == 20
    with pytest.raises(sfm_env.InvalidParameter, match="do not enclose"):
        _long_room(5e5, gap=4.0)  # a real opening is still found on the coarse grid
    with pytest.raises(sfm_env.InvalidParameter, match="do not enclose"):
        _long_room(30.0, gap=0.6)  # and, on the fine grid, one just wider than a pedestrian


# ---------------------------------------------------------------------------- third fuzz round, engine side
def test_act_on_dict_refuses_a_policy_with_the_wrong_number_of_rows():
    """Baselines and benchmarks call act_on_dict directly: one row for nine agents was zipped onto the
    first agent, the rest walked on."""
    from sfm_env.errors import PolicyError
    from sfm_env.policies import act_on_dict

    class OneRow:
        def act(self, observations):
            return np.zeros((1, 2))

    with pytest.raises(PolicyError, match=r"\(9, 2\).*\(1, 2\)"):
        act_on_dict(OneRow(), {f"ped_{i}": np.zeros(4, np.float32) for i in range(9)})


def test_a_pedestrian_beyond_the_local_step_ladder_is_reported_not_stepped_for_ever():
    """A limit below dt_max / 2^30 (or not a number) once took class 60: steps of 1e-20 s, a run
    that never ends. It is now the pedestrian assign_classes reports."""
    from sfm_env.kernels.local_steps import MAX_LADDER_HALVINGS, assign_classes

    for bad in (1e-14, math.nan):
        limits = np.array([1e-3, 2e-4, bad, 5e-4])
        cls = np.zeros(4, np.int64)
        big, top, stiff = assign_classes(limits, np.ones(4, np.bool_), 1.0, 1e-2, 1e-2, 10, np.zeros(4), cls)
        assert stiff == 2
    _, _, stiff = assign_classes(np.array([1e-3, 1e-2 * 0.5 ** MAX_LADDER_HALVINGS]), np.ones(2, np.bool_), 1.0, 1e-2,
                                 1e-2, 10, np.zeros(2), np.zeros(2, np.int64))
    assert stiff == -1
