"""The corridor's start modes (``corridor(start=..., jitter=...)``) and the shared random placement."""
import numpy as np
import pytest

import sfm_env
from sfm_env.measure import corridor_run
from sfm_env.scenarios.corridor import DEFAULT_JITTER, corridor_lattice
from sfm_env.scenarios.placement import START_MARGIN, random_positions

corridor = sfm_env.scenarios.corridor
RADIUS = sfm_env.SFMParams().radius


def periodic_min_distance(positions: np.ndarray, period: float) -> float:
    """Smallest centre-to-centre distance [m], minimum image in x (all pairs)."""
    gap = positions[:, None, :] - positions[None, :, :]
    gap[..., 0] -= period * np.round(gap[..., 0] / period)
    distance = np.sqrt((gap ** 2).sum(-1))
    np.fill_diagonal(distance, np.inf)
    return float(distance.min())


@pytest.mark.parametrize("start", ["lattice", "jittered", "random"])
@pytest.mark.parametrize("density", [0.5, 2.0, 7.0])
def test_every_start_places_the_density_inside_the_corridor(start, density):
    scene = corridor(density=density, start=start, seed=3)
    assert scene.n_pedestrians == round(density * 28 * 22)
    x, y = scene.positions.T
    assert x.min() >= -DEFAULT_JITTER and x.max() <= 28 + DEFAULT_JITTER  # periodic x: wrapped at the first drift
    assert y.min() > RADIUS and y.max() < 22 - RADIUS


def test_default_start_is_the_lattice_jittered_by_a_centimetre():
    default = corridor(density=5.0, seed=2)
    assert np.array_equal(default.positions, corridor(density=5.0, seed=2, start="lattice").positions)
    rng = np.random.default_rng(2)
    lattice = corridor_lattice(n=3080, length=28, width=22, rng=rng, jitter=0.0)
    assert np.abs(default.positions - lattice).max() <= 0.01


@pytest.mark.parametrize("jitter", [0.05, DEFAULT_JITTER, 0.3])
def test_jittered_start_moves_each_lattice_point_by_at_most_the_jitter(jitter):
    kwargs = dict(density=3.0, seed=4, start="jittered")
    scene = corridor(**kwargs, jitter=jitter) if jitter != DEFAULT_JITTER else corridor(**kwargs)
    lattice = corridor_lattice(n=scene.n_pedestrians, length=28, width=22, rng=np.random.default_rng(0), jitter=0.0)
    offset = np.abs(scene.positions - lattice)
    assert offset.max() <= jitter and offset.max() > 0.9 * jitter  # the stated jitter, used in full


@pytest.mark.parametrize("density", [0.5, 1.0, 2.0])
def test_random_start_has_no_overlap_where_the_density_allows(density):
    scene = corridor(density=density, start="random", seed=5)
    assert periodic_min_distance(scene.positions, 28.0) >= 2 * RADIUS + START_MARGIN


def test_random_start_above_the_packing_limit_keeps_the_stated_distance():
    scene = corridor(density=6.0, start="random", seed=0, length=10.0, width=8.0)
    spacing = np.sqrt(4 * 0.4 * 10.0 * 8.0 / (np.pi * scene.n_pedestrians))
    assert spacing < 2 * RADIUS  # overlaps are unavoidable at this density ...
    assert periodic_min_distance(scene.positions, 10.0) >= spacing  # ... but no closer than the spacing


def test_random_start_is_uniform_not_a_lattice():
    x, y = corridor(density=1.0, start="random", seed=0).positions.T
    counts, _, _ = np.histogram2d(x, y, bins=(4, 4), range=((0, 28), (0.24, 21.76)))
    assert counts.min() > 0.7 * counts.mean() and counts.max() < 1.3 * counts.mean()
    assert len(np.unique(np.round(y, 3))) > 0.9 * len(y)  # no rows


@pytest.mark.parametrize("start", ["jittered", "random"])
def test_same_seed_same_start_other_seed_other_start(start):
    first = corridor(density=4.0, start=start, seed=7)
    assert np.array_equal(first.positions, corridor(density=4.0, start=start, seed=7).positions)
    assert np.array_equal(first.velocities, corridor(density=4.0, start=start, seed=7).velocities)
    assert np.abs(first.positions - corridor(density=4.0, start=start, seed=8).positions).max() > 0.05


def test_starts_differ_from_each_other():
    lattice, jittered, random = (corridor(density=4.0, start=s, seed=1).positions for s in
                                 ("lattice", "jittered", "random"))
    assert np.abs(lattice - jittered).max() > 0.1 and np.abs(lattice - random).max() > 1.0


@pytest.mark.parametrize("kwargs, match", [
    (dict(start="crystal"), "start must be one of .*'crystal'"),
    (dict(start=None), "start must be one of"),
    (dict(start="jittered", jitter=-0.1), "jitter must be >= 0"),
    (dict(start="jittered", jitter=float("nan")), "jitter"),
    (dict(start="jittered", jitter=5.0), "jitter must be <= .*spacing"),
    (dict(start="lattice", jitter=0.1), "jitter applies to start='jittered' only"),
    (dict(start="random", jitter=0.1), "jitter applies to start='jittered' only"),
])
def test_bad_start_options_are_invalid_parameters(kwargs, match):
    with pytest.raises(sfm_env.InvalidParameter, match=match):
        corridor(density=2.0, **kwargs)


def test_jitter_of_another_type_is_an_sfm_error():
    with pytest.raises(sfm_env.SFMError, match="jitter"):
        corridor(density=2.0, start="jittered", jitter="wide")


def test_random_placement_that_cannot_fit_raises():
    with pytest.raises(sfm_env.InvalidParameter, match="could not place 50 pedestrians"):
        random_positions(n=50, radius=RADIUS, rng=np.random.default_rng(0), box=((0, 3), (0, 3)), tries=2000)


def test_random_placement_across_the_periodic_seam():
    rng = np.random.default_rng(0)
    placed = random_positions(n=30, radius=RADIUS, rng=rng, box=((0.0, 4.0), (0.0, 4.0)), period_x=4.0)
    assert periodic_min_distance(placed, 4.0) >= 2 * RADIUS + START_MARGIN
    assert placed[:, 0].min() < 0.24 or placed[:, 0].max() > 3.76  # no x margin in a periodic box


def test_start_reaches_the_env_the_sweep_and_the_cli(tmp_path):
    observations = {}
    for start in ("lattice", "random"):
        env = sfm_env.envs.make("sfm_env/Corridor-v0", density=1.0, length=6.0, width=4.0, start=start)
        try:
            observations[start], _ = env.reset(seed=0)
        finally:
            env.close()
    assert len(observations["random"]) == len(observations["lattice"]) == 24
    assert any(not np.array_equal(observations["random"][agent], observations["lattice"][agent])
               for agent in observations["random"])
    from sfm_env.sweep import check_arguments
    check_arguments(corridor_run, {"start": "random", "jitter": 0.1, "time_series_from": 0.0})
    from sfm_env.cli import main
    assert main(["run", "corridor", "--density", "1", "--length", "6", "--width", "4", "--start", "jittered",
                 "--jitter", "0.1", "--duration", "0.01", "--no-progress"]) in (0, None)


def test_corridor_run_time_series_leaves_the_averages_unchanged():
    kwargs = dict(density=5.0, length=6.0, width=4.0, duration=2.0, t_stationary=1.0, sample_interval=0.5, dt=1e-3,
                  k_n=0.0, start="jittered")
    plain, with_series = corridor_run(**kwargs), corridor_run(**kwargs, time_series_from=0.0)
    assert all(plain[key] == with_series[key] for key in plain)
    assert [k for k in with_series if k.startswith("flow_t")] == [f"flow_t{t:g}" for t in np.arange(0, 2.01, 0.5)]
    assert np.mean([with_series[f"flow_t{t:g}"] for t in (1.0, 1.5, 2.0)]) == pytest.approx(with_series["flow"])
    assert with_series["mean_vx_t0"] == pytest.approx(0.0, abs=0.1)  # the start's small random velocities
    with pytest.raises(sfm_env.InvalidParameter, match="time_series_from"):
        corridor_run(**kwargs, time_series_from=-1.0)
