"""Stability estimates and dt="auto": the safety factor, the estimate against measured blow-ups,
and automatic steps that stay stable on the stability-map grid (fast subset; full grid slow)."""
import itertools

import numpy as np
import pytest

from sfm_env import InvalidParameter, SFMParams, SimulationUnstable, Simulator
from sfm_env import stability
from sfm_env.scenarios import bottleneck, corridor

K_N = (0.0, 1.2e4, 1.2e5, 1.2e6)
K_T = (2.4e5, 1.2e6, 2.4e6)
INTEGRATORS = ("velocity_verlet", "semi_implicit_euler", "split", "split_implicit")


def _stiff_corridor(**params):
    return corridor(params=SFMParams(**params), density=7.0, length=12.0, width=4.0, seed=0)


def test_auto_dt_is_safety_times_the_limit_with_its_own_lookahead():
    sim = Simulator(_stiff_corridor(k_t=2.4e6), dt="auto")
    top = max(np.hypot(*sim.velocities.T).max(), sim.desired_speed.max())
    lookahead = stability.auto_lookahead(dt=sim.dt, top_speed=top)
    limit = stability.state_dt_limit(sim, lookahead=lookahead)
    assert sim.dt <= stability.SAFETY * limit  # consistent: safe for the approach it allows
    assert sim.dt_history == [(0.0, sim.dt)]
    sim.step(100)  # warm starts from the step in use converge to the consistent limit
    for _ in range(3):
        sim.dt = stability.choose_dt(sim)
    top = max(np.hypot(*sim.velocities.T).max(), sim.desired_speed.max())
    limit = stability.state_dt_limit(sim, lookahead=stability.auto_lookahead(dt=sim.dt, top_speed=top))
    assert 0.8 * stability.SAFETY * limit < sim.dt <= stability.SAFETY * limit


def test_auto_lookahead_covers_the_approach_between_evaluations():
    assert stability.auto_lookahead(dt=1e-5, top_speed=1.0) == stability.LOOKAHEAD
    # two pedestrians at 6 m/s closing for AUTO_INTERVAL steps of 2.5 ms
    assert stability.auto_lookahead(dt=2.5e-3, top_speed=6.0) == pytest.approx(2 * 6.0 * 2.5e-3 * stability.AUTO_INTERVAL)


def test_auto_survives_the_stiffest_bottleneck_start():
    """Found by the slow grid: the lattice start has no contact, so a fixed 1 cm look-ahead let
    Euler pick 2.5 ms and blow up at the first collisions (k_n = 1.2e6, k_t = 2.4e6, v_d = 6)."""
    scene = bottleneck(params=SFMParams(k_n=1.2e6, k_t=2.4e6, desired_speed=6.0), seed=0)
    sim = Simulator(scene, dt="auto", integrator="semi_implicit_euler")
    sim.run(1.0)
    steps = [dt for _, dt in sim.dt_history]
    assert np.isfinite(sim.velocities).all()
    assert max(steps) == pytest.approx(0.25 * sim.skin / 6.0)  # free walking: the skin cap
    assert min(steps) < 2e-4  # the collisions at k_n = 1.2e6, k_t = 2.4e6


def test_split_limit_ignores_friction():
    sim = Simulator(_stiff_corridor(k_t=2.4e6), dt="auto", integrator="split")
    assert stability.state_dt_limit(sim) > 5.0 * stability.state_dt_limit(sim, integrator="velocity_verlet")


def test_estimate_brackets_the_measured_verlet_limit():
    """Verlet is stable at SAFETY x the estimate and blows up at 8 x the estimate."""
    scene = _stiff_corridor(k_t=2.4e6)
    limit = stability.state_dt_limit(Simulator(scene, dt=1e-4))
    Simulator(scene, dt=stability.SAFETY * limit).run(0.05)
    with pytest.raises(SimulationUnstable):
        Simulator(scene, dt=8.0 * limit).run(0.05)


def test_theoretical_limit_limits():
    p = SFMParams(A=0.0, k_t=0.0, tau=1e9)
    # one spring k_n between two masses m: omega^2 = 2 k_n/m, dt < 2/omega
    expected = 2.0 / np.sqrt(2.0 * p.k_n / p.mass)
    assert stability.theoretical_dt_limit(params=p, integrator="velocity_verlet", overlap=0.01, contacts=1) == \
        pytest.approx(expected, rel=1e-4)


def test_dt_auto_rejects_other_strings():
    with pytest.raises(InvalidParameter):
        Simulator(_stiff_corridor(), dt="fast")


def test_suggested_dt_is_below_the_failed_step():
    with pytest.raises(SimulationUnstable) as failure:
        Simulator(_stiff_corridor(k_t=2.4e6), dt=2e-3).run(0.05)
    assert 0.0 < failure.value.suggested_dt <= 1e-3


def test_run_auto_ends_at_the_first_step_boundary_after_the_duration():
    sim = Simulator(_stiff_corridor(), dt="auto", integrator="split")
    sim.run(0.1)
    assert 0.1 - 1e-9 <= sim.time < 0.1 + sim.dt  # no step shortened to land (chunking changes nothing)
    assert len(sim.dt_history) >= sim.steps / stability.AUTO_INTERVAL


def _auto_survives(scene, integrator, duration, *, fine_dt=None, dt="auto"):
    """dt="auto" (or ``dt``: "local") runs ``duration`` with finite velocities. With ``fine_dt``, a wall crossing is
    accepted when it is physical: the same pedestrian crosses the same wall at a fixed step 10x
    below the state's stability estimate (the crowd pushed it through; docs/model.md "Nobody
    leaves through a wall unnoticed") — a step-size artefact of "auto" would vanish there."""
    sim = Simulator(scene, dt=dt, integrator=integrator)
    try:
        sim.run(duration)
    except SimulationUnstable as error:
        if fine_dt is None or error.wall is None or "crossed" not in error.reason:
            raise
        fine = Simulator(scene, dt=fine_dt, integrator=integrator)
        with pytest.raises(SimulationUnstable) as again:
            fine.run(min(duration, error.time + 0.5))
        assert again.value.wall == error.wall and again.value.pedestrian == error.pedestrian, (error, again.value)
        assert abs(again.value.time - error.time) < 0.5
        return
    assert np.isfinite(sim.velocities).all()


@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("k_n, k_t", [(1.2e6, 2.4e6), (0.0, 2.4e5)])
def test_auto_stable_fast_subset(integrator, k_n, k_t):
    _auto_survives(_stiff_corridor(k_n=k_n, k_t=k_t), integrator, 0.05)


@pytest.mark.parametrize("k_n, k_t", [(1.2e6, 2.4e6), (0.0, 2.4e5)])
def test_local_stable_fast_subset(k_n, k_t):
    _auto_survives(_stiff_corridor(k_n=k_n, k_t=k_t), "velocity_verlet", 0.05, dt="local")
    _auto_survives(bottleneck(params=SFMParams(k_n=k_n, k_t=k_t, desired_speed=6.0), seed=0), "velocity_verlet", 1.0,
                   dt="local")


@pytest.mark.slow
@pytest.mark.parametrize("k_n, k_t", list(itertools.product(K_N, K_T)))
def test_local_stable_full_grid(k_n, k_t):
    """The stability grid with local time stepping (same scenes and the same physical wall-crossing rule)."""
    _auto_survives(corridor(params=SFMParams(k_n=k_n, k_t=k_t), density=7.0, length=28.0, width=8.0, seed=0),
                   "velocity_verlet", 1.0, dt="local")
    _auto_survives(bottleneck(params=SFMParams(k_n=k_n, k_t=k_t, desired_speed=6.0), seed=0), "velocity_verlet", 3.0,
                   fine_dt=1e-5, dt="local")


@pytest.mark.slow
@pytest.mark.parametrize("integrator", INTEGRATORS)
@pytest.mark.parametrize("k_n, k_t", list(itertools.product(K_N, K_T)))
def test_auto_stable_full_grid(integrator, k_n, k_t):
    _auto_survives(corridor(params=SFMParams(k_n=k_n, k_t=k_t), density=7.0, length=28.0, width=8.0, seed=0),
                   integrator, 1.0)
    # soft crowds at v_d = 6 with stiff friction push pedestrian 89 through the door wall at ~2.7 s at
    # any stable step (measured down to 1e-5 s): physical, so accepted when a fine step repeats it
    _auto_survives(bottleneck(params=SFMParams(k_n=k_n, k_t=k_t, desired_speed=6.0), seed=0), integrator, 3.0,
                   fine_dt=1e-5)


def test_auto_skin_grows_with_the_step_within_its_range():
    low, high = stability.AUTO_SKIN_RANGE
    assert stability.auto_skin(dt=1e-4, desired_speed=1.0) == low  # the paper's step keeps the paper's skin
    # 2 x 25 steps x 5e-4 s x 4 m/s = 0.1 m
    assert stability.auto_skin(dt=5e-4, desired_speed=1.0) == pytest.approx(0.1, rel=1e-12)
    assert stability.auto_skin(dt=1e-2, desired_speed=6.0) == high
    sim = Simulator(_stiff_corridor(), dt=5e-4, skin="auto")
    assert sim.skin == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(InvalidParameter):
        Simulator(_stiff_corridor(), dt=5e-4, skin="large")


def test_auto_skin_rebuilds_less_and_keeps_the_physics():
    """A larger skin lists more far pairs but the same interacting ones: equal up to round-off
    (summation order), with fewer rebuilds."""
    scene = _stiff_corridor()
    fixed = Simulator(scene, dt=1e-3)
    auto = Simulator(scene, dt=1e-3, skin="auto")
    fixed.run(0.05)
    auto.run(0.05)
    assert auto.rebuilds < fixed.rebuilds / 2
    np.testing.assert_allclose(auto.positions, fixed.positions, atol=1e-9)
