"""The opt-in fluctuation force m xi_i (SFMParams.fluctuation, sfm_env.fluctuation): its draws, its
schedule of whole intervals, its exact size in the force, the free walker's stationary variance,
bit-identity however a run is chunked and on several cores, and the refusals."""
import hashlib
import math

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams
from sfm_env.errors import InvalidParameter
from sfm_env.fluctuation import UNIFORMS_PER_DRAW, fluctuation_draws, interval_steps, stationary_variance
from sfm_env.kernels import force_law
from engine_helpers import random_cluster

SIGMA, INTERVAL = 0.4, 0.1


def walkers(n, *, params, spacing=2.0, seed=3, velocity=(1.0, 0.0)):
    """n pedestrians in a column ``spacing`` m apart (beyond the cut-off for 2 m), walking +x."""
    return sfm_env.Scene(params=params, positions=np.c_[np.zeros(n), spacing * np.arange(n)],
                         velocities=np.tile(velocity, (n, 1)), targets=sfm_env.Direction(1.0, 0.0), seed=seed)


def test_the_draws_are_a_function_of_seed_interval_and_pedestrian_with_mean_0_and_variance_sigma2_over_delta():
    a = fluctuation_draws(7, 3, 50, SIGMA, INTERVAL)
    np.testing.assert_array_equal(a, fluctuation_draws(7, 3, 50, SIGMA, INTERVAL))
    assert not np.array_equal(a, fluctuation_draws(7, 4, 50, SIGMA, INTERVAL))
    assert not np.array_equal(a, fluctuation_draws(8, 3, 50, SIGMA, INTERVAL))
    many = np.concatenate([fluctuation_draws(1, k, 1000, SIGMA, INTERVAL) for k in range(20)])  # 40,000 values
    scale = SIGMA / math.sqrt(INTERVAL)
    assert abs(many.mean()) < 5 * scale / math.sqrt(many.size)
    assert many.var() == pytest.approx(scale**2, rel=0.03)
    assert np.abs(many).max() <= scale * math.sqrt(12.0 / UNIFORMS_PER_DRAW) * UNIFORMS_PER_DRAW / 2


def test_the_force_is_the_desire_plus_m_xi_of_the_current_interval_exactly():
    p = SFMParams(fluctuation=SIGMA, fluctuation_interval=INTERVAL, desired_speed=1.2)
    on = sfm_env.Simulator(walkers(5, params=p, velocity=(0.3, 0.1)), dt=1e-3)
    off = sfm_env.Simulator(walkers(5, params=p.replace(fluctuation=0.0), velocity=(0.3, 0.1)), dt=1e-3)
    xi = fluctuation_draws(on.scene.seed, 0, 5, SIGMA, INTERVAL)
    np.testing.assert_array_equal(on.forces, off.forces + 70.0 * xi)
    on.step(interval_steps(INTERVAL, 1e-3) - 1)
    np.testing.assert_array_equal(on.desire.fluctuation, xi)  # the last step of interval 0 still holds its draw
    on.step(2)  # the first step of interval 1 draws anew
    xi1 = fluctuation_draws(on.scene.seed, 1, 5, SIGMA, INTERVAL)
    np.testing.assert_array_equal(on.desire.fluctuation, xi1)


def test_without_desire_the_velocity_is_the_sum_of_the_intervals_kicks():
    """tau = 1e9 s, v_d = 0: dv/dt = xi_k on each interval, so after K intervals v = v0 + Delta sum_k xi_k."""
    p = SFMParams(fluctuation=SIGMA, fluctuation_interval=INTERVAL, desired_speed=0.0, tau=1e9)
    sim = sfm_env.Simulator(walkers(4, params=p, velocity=(0.5, 0.0)), dt=1e-3)
    K = 7
    sim.run(K * INTERVAL)
    kicks = sum(fluctuation_draws(sim.scene.seed, k, 4, SIGMA, INTERVAL) for k in range(K)) * INTERVAL
    np.testing.assert_allclose(sim.velocities, np.array([0.5, 0.0]) + kicks, rtol=0, atol=1e-9)


def test_a_free_walkers_speed_deviation_has_the_stationary_variance_of_the_exact_ar1():
    """u = v - v_d e: u_{k+1} = a u_k + tau (1 - a) xi_k, variance (sigma^2/Delta) tau^2 (1 - a)/(1 + a)."""
    p = SFMParams(fluctuation=SIGMA, fluctuation_interval=INTERVAL, desired_speed=1.0, tau=0.5)
    sim = sfm_env.Simulator(walkers(100, params=p), dt=2e-3)
    sim.run(3.0)
    samples = []
    for _ in range(300):
        sim.run(INTERVAL)
        samples.append(sim.velocities - [1.0, 0.0])
    samples = np.array(samples)
    expected = stationary_variance(SIGMA, INTERVAL, 0.5)
    assert expected == pytest.approx(SIGMA**2 * 0.5 / 2, rel=0.01)  # Delta << tau: the white-noise limit
    assert samples.var(axis=(0, 1)) == pytest.approx([expected, expected], rel=0.1)
    assert abs(samples.mean()) < 0.02


def crowd(*, sigma=SIGMA, parallel=False, chunks=(600,)):
    """30 pedestrians of the validated set on a 0.45 m lattice (in contact range), walking +x."""
    p = SFMParams.validated().replace(fluctuation=sigma)
    x = np.c_[np.tile(np.arange(6) * 0.45, 5), np.repeat(np.arange(5) * 0.45, 6)]
    scene = sfm_env.Scene(params=p, positions=x, velocities=np.zeros((30, 2)), targets=sfm_env.Direction(1.0, 0.0),
                          seed=11)
    sim = sfm_env.Simulator(scene, dt=1e-3, parallel=parallel)
    for c in chunks:
        sim.step(c)
    return sim.positions, sim.velocities


def test_a_crowd_is_bit_identical_however_the_run_is_chunked_and_on_several_cores():
    x, v = crowd()
    for other in (crowd(chunks=(1, 99, 100, 37, 263, 100)), crowd(parallel=True)):
        np.testing.assert_array_equal(other[0], x)
        np.testing.assert_array_equal(other[1], v)
    assert np.abs(crowd(sigma=0.0)[0] - x).max() > 1e-3  # and the draws act


def test_off_the_term_holds_no_draws_and_on_it_is_declared_random():
    sim = sfm_env.Simulator(walkers(3, params=SFMParams()), dt=1e-3)
    assert sim.desire.fluctuation.shape == (0, 2)
    term = force_law.term("fluctuation")
    assert term.random and not term.velocity_dependent and force_law.RANDOM_TERMS == ("fluctuation",)
    assert not term.is_on(SFMParams(fluctuation_interval=0.5)) and term.is_on(SFMParams(fluctuation=0.1))


@pytest.mark.parametrize("options", [dict(dt="auto"), dict(dt="local"), dict(dt=1e-3, integrator="split"),
                                     dict(dt=1e-3, integrator="split_implicit")])
def test_schedules_without_whole_fixed_steps_and_the_split_integrators_refuse_it(options):
    scene = walkers(3, params=SFMParams(fluctuation=0.2))
    with pytest.raises(InvalidParameter, match="fluctuation"):
        sfm_env.Simulator(scene, **options)
    sfm_env.Simulator(scene, dt=1e-3, integrator="semi_implicit_euler")  # a fixed global step: drawn


def test_a_batch_refuses_it():
    from sfm_env.vector import BatchedSimulator

    with pytest.raises(InvalidParameter, match="fluctuation"):
        BatchedSimulator([walkers(3, params=SFMParams(fluctuation=0.2))] * 2, dt=1e-3)
    with pytest.raises(InvalidParameter, match="a batch does not draw the force term 'fluctuation'"):
        sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=10, fluctuation=0.2)  # at construction


@pytest.mark.parametrize("bad", [dict(fluctuation=-0.1), dict(fluctuation=math.nan), dict(fluctuation=math.inf),
                                 dict(fluctuation_interval=0.0), dict(fluctuation_interval=-1.0)])
def test_bad_values_are_refused_by_name(bad):
    with pytest.raises(InvalidParameter, match=next(iter(bad))):
        SFMParams(**bad)


def test_off_it_leaves_the_range_search_set_bit_for_bit():
    """Digests of the forces and of the positions after 0.3 s at 1 ms of the range search's set (validated
    before this term), recorded with the code before the term existed (commit 34eefb0)."""
    from sfm_env.validation.calibration import RANGE_BEST, candidate_params

    x, v = random_cluster(n=150, box=6.0, seed=7, min_gap=0.2)
    p = candidate_params(RANGE_BEST)
    assert p.fluctuation == 0.0
    scene = sfm_env.Scene(params=p, positions=x, velocities=v, targets=sfm_env.Direction(1.0, 0.0),
                          max_initial_overlap=None)
    sim = sfm_env.Simulator(scene, dt=1e-3)
    forces = sim.forces.copy()
    sim.run(0.3)
    digest = (hashlib.sha256(forces.tobytes()).hexdigest()[:16] + " "
              + hashlib.sha256(np.ascontiguousarray(sim.bodies.x).tobytes()).hexdigest()[:16])
    assert digest == "624b1bba09c103c8 344de7115f509751"


def seeded_episode(seed, steps=40):
    """Observations of a Wuppertal-bottleneck env of 20 pedestrians with the validated set (fluctuation on)."""
    import dataclasses

    from sfm_env.envs import make

    env = make("sfm_env/WuppertalBottleneck-v0", **dataclasses.asdict(SFMParams.validated()), n_pedestrians=20,
               dt=1e-3)
    obs, _ = env.reset(seed=seed)
    seen = []
    for _ in range(steps):
        if not env.agents:
            break
        obs, *_ = env.step({a: np.zeros_like(env.action_space(a).sample()) for a in env.agents})
        seen.append(np.concatenate([obs[a].ravel() for a in sorted(obs)]))
    return env, seen


def test_the_validated_set_with_its_fluctuation_runs_in_the_pettingzoo_env_seeded_for_a_whole_episode():
    from pettingzoo.test import parallel_api_test

    env, first = seeded_episode(3)
    assert env.sim.desire.fluctuation.shape == (20, 2)  # the term is on in the env's simulator
    parallel_api_test(env, num_cycles=30)
    _, again = seeded_episode(3)
    _, other = seeded_episode(4)
    assert len(first) == len(again) and all(np.array_equal(a, b) for a, b in zip(first, again))
    assert not all(np.array_equal(a, b) for a, b in zip(first, other))
