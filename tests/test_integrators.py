"""Integrators: convergence order (free relaxation, two-body contact), momentum of the split
friction sweep, a stiff case that only the split integrators survive, and the stiff-friction
accuracy of split_implicit."""
import math

import numpy as np
import pytest

from sfm_env import SFMParams, Scene, SimulationUnstable, Simulator
from sfm_env.geometry import Direction
from sfm_env.scenarios import corridor

INTEGRATORS = ("velocity_verlet", "semi_implicit_euler", "split", "split_implicit")


def _free_walker(dt, integrator):
    """One pedestrian from rest, desire v_d = 1 m/s along +x, tau = 0.5 s, run for 1 s."""
    scene = Scene(params=SFMParams(), positions=[[0.0, 0.0]], targets=Direction(1.0, 0.0))
    sim = Simulator(scene, dt=dt, integrator=integrator)
    sim.run(1.0)
    return sim.positions[0, 0], sim.velocities[0, 0]


def _two_body(dt, integrator):
    """Two overlapping pedestrians (no desire) sliding past each other for 8 ms (still in contact: the kink of g would spoil the order): spring, social force and friction."""
    params = SFMParams(k_n=1.2e5, k_t=2.4e5)
    scene = Scene(params=params, positions=[[0.0, 0.0], [0.44, 0.0]], velocities=[[0.0, 0.5], [0.0, -0.5]],
                  targets=None, max_initial_overlap=0.05)
    sim = Simulator(scene, dt=dt, integrator=integrator)
    sim.run(0.008)
    return np.r_[sim.positions.ravel(), sim.velocities.ravel()]


def _observed_order(errors):
    return math.log2(errors[0] / errors[1])


@pytest.mark.parametrize("integrator, order", [("velocity_verlet", 1), ("semi_implicit_euler", 1), ("split", 2),
                                               ("split_implicit", 2)])
def test_free_relaxation_order(integrator, order):
    tau = 0.5
    exact_x = 1.0 - tau * (1.0 - math.exp(-1.0 / tau))
    errors = [abs(_free_walker(dt, integrator)[0] - exact_x) for dt in (0.02, 0.01)]
    assert abs(_observed_order(errors) - order) < 0.15


def test_split_free_relaxation_velocity_is_exact():
    _, vx = _free_walker(0.05, "split")
    assert vx == pytest.approx(1.0 - math.exp(-2.0), abs=1e-12)


@pytest.mark.parametrize("integrator, order", [("velocity_verlet", 1), ("semi_implicit_euler", 1), ("split", 2),
                                               ("split_implicit", 1)])  # backward-Euler friction
def test_two_body_order(integrator, order):
    states = [_two_body(dt, integrator) for dt in (1e-3, 5e-4, 2.5e-4)]
    errors = [np.abs(states[0] - states[1]).max(), np.abs(states[1] - states[2]).max()]
    assert abs(_observed_order(errors) - order) < 0.25


@pytest.mark.parametrize("integrator", ["split", "split_implicit"])
def test_split_keeps_momentum(integrator):
    scene = Scene(params=SFMParams(k_t=2.4e6), positions=[[0.0, 0.0], [0.44, 0.0], [0.2, 0.4]],
                  velocities=[[0.0, 0.5], [0.0, -0.5], [1.0, 0.0]], targets=None, max_initial_overlap=0.05)
    sim = Simulator(scene, dt=2e-3, integrator=integrator)
    sim.run(0.1)
    assert np.abs(sim.velocities.sum(axis=0) - [1.0, 0.0]).max() < 1e-12


@pytest.mark.parametrize("integrator", ["split", "split_implicit"])
def test_stiff_friction_breaks_verlet_not_split(integrator):
    params = SFMParams(k_t=2.4e6)  # K = 1371
    scene = corridor(params=params, density=7.0, length=12.0, width=4.0, seed=0)
    with pytest.raises(SimulationUnstable) as failure:
        Simulator(scene, dt=1e-3).run(0.1)
    assert failure.value.suggested_dt < 1e-3
    sim = Simulator(scene, dt=1e-3, integrator=integrator)
    sim.run(0.2)
    assert np.isfinite(sim.velocities).all() and np.abs(sim.velocities).max() < 10.0  # start overlaps relax at a few m/s


def _stiff_corridor_vx(dt, integrator):
    """Mean v_x [m/s] over 0.4-0.5 s of the 12 x 4 m corridor, rho = 7, k_t = 2.4e6 (held by the wall friction)."""
    scene = corridor(params=SFMParams(k_t=2.4e6), density=7.0, length=12.0, width=4.0, seed=0)
    sim = Simulator(scene, dt=dt, integrator=integrator)
    sim.run(0.4)
    samples = []
    for _ in range(5):
        sim.run(0.02)
        samples.append(sim.velocities[:, 0].mean())
    return float(np.mean(samples))


def test_split_implicit_keeps_stiff_sliding_speed():
    """At gamma dt/m >> 1 split's drift carries an undamped half kick (measured: +81 % at 2 ms);
    split_implicit's backward-Euler friction after the kick keeps it (+1.4 % measured)."""
    reference = _stiff_corridor_vx(5e-5, "velocity_verlet")  # 0.0422 m/s
    assert _stiff_corridor_vx(2e-3, "split_implicit") == pytest.approx(reference, rel=0.05)
    assert _stiff_corridor_vx(2e-3, "split") > 1.5 * reference


# ---------------------------------------------------------------- the capped Verlet (LAMMPS fix nve/limit)
def test_capped_verlet_equals_verlet_when_the_cap_never_bites():
    """Below the cap velocity_verlet_limited is velocity Verlet bit for bit (LAMMPS: "on steps where
    no velocity resets occur, this integrator is exactly like fix nve"), and it counts nothing."""
    scene = corridor(params=SFMParams(k_n=1.2e5), density=5.0, length=10.0, width=6.0, seed=0)
    plain, capped = Simulator(scene, dt=1e-3), Simulator(scene, dt=1e-3, integrator="velocity_verlet_limited",
                                                           displacement_limit=0.01)  # 10 m/s: never reached
    plain.run(0.5)
    capped.run(0.5)
    assert np.array_equal(plain.positions, capped.positions) and np.array_equal(plain.velocities, capped.velocities)
    assert capped.limited_velocities == 0 and plain.limited_velocities == 0


def test_capped_verlet_holds_every_speed_at_the_cap_and_counts_each_rescaling():
    """A free walker wanting 5 m/s under a 1 m/s cap (1 mm per 1 ms step): its speed never exceeds the
    cap, it moves exactly 1 mm per step once capped, and both half kicks of every capped step count."""
    scene = Scene(params=SFMParams(desired_speed=5.0), positions=[[0.0, 0.0]], targets=Direction(1.0, 0.0))
    sim = Simulator(scene, dt=1e-3, integrator="velocity_verlet_limited", displacement_limit=1e-3)
    x_before = []
    for _ in range(400):
        x_before.append(sim.positions[0, 0])
        sim.step(1)
        assert np.hypot(*sim.velocities[0]) <= 1.0 + 1e-12
    steps = np.diff(np.r_[x_before, sim.positions[0, 0]])
    assert steps.max() <= 1e-3 + 1e-15 and steps[-1] == pytest.approx(1e-3, rel=1e-12)
    # uncapped, v reaches 1 m/s at t = tau ln(5/4) = 0.112 s; from then on both half kicks exceed the cap
    first_capped = int(np.argmax(steps > 1e-3 - 1e-12))
    assert 100 <= first_capped <= 115
    assert sim.limited_velocities == pytest.approx(2 * (400 - first_capped), abs=2)


def test_capped_verlet_hides_what_plain_verlet_reports():
    """The reason it is never a default: a step far beyond the friction limit, which velocity Verlet
    reports as unstable, runs to the end under the cap - and only the count tells."""
    params = SFMParams(k_n=1.2e5, k_t=2.4e7)
    scene = Scene(params=params, positions=[[0.0, 0.0], [0.44, 0.0]], velocities=[[0.0, 0.5], [0.0, -0.5]],
                  targets=None, max_initial_overlap=0.05)
    with pytest.raises(SimulationUnstable):
        Simulator(scene, dt=1e-3).run(0.2)
    capped = Simulator(scene, dt=1e-3, integrator="velocity_verlet_limited")
    capped.run(0.2)
    assert np.isfinite(capped.velocities).all() and capped.limited_velocities > 0


@pytest.mark.parametrize("kwargs, word", [({"dt": "auto"}, "fixed dt"), ({"parallel": True}, "serially"),
                                          ({"displacement_limit": 0.0}, "displacement_limit"),
                                          ({"displacement_limit": float("nan")}, "displacement_limit")])
def test_capped_verlet_refuses_what_it_cannot_do(kwargs, word):
    from sfm_env import InvalidParameter

    scene = corridor(params=SFMParams(), density=1.0, length=10.0, width=6.0, seed=0)
    with pytest.raises(InvalidParameter, match=word):
        Simulator(scene, **{"dt": 1e-3, **kwargs}, integrator="velocity_verlet_limited")


def test_batched_simulator_refuses_the_capped_integrator():
    from sfm_env import InvalidParameter
    from sfm_env.vector import BatchedSimulator

    scene = corridor(params=SFMParams(), density=1.0, length=10.0, width=6.0, seed=0)
    with pytest.raises(InvalidParameter, match="velocity_verlet_limited"):
        BatchedSimulator([scene], dt=1e-3, integrator="velocity_verlet_limited")
