"""Cost of the PettingZoo dict API over the plain Simulator, same scene and simulated time.

    nice -n 10 python benchmarks/env_overhead.py --n 225 --dt 1e-4 --control-interval 0.1 --duration 10

Runs the bottleneck with the default policy (DesireForcePolicy through env.step, dicts in and
out, observations included) and the Simulator alone (sim.step in the same chunks); prints wall
times, the overhead, env steps/s and agent decisions/s (one per agent per env step).
"""
from __future__ import annotations

import argparse
import time

import sfm_env
from sfm_env.policies import DesireForcePolicy, act_on_dict


def time_env(*, n: int, dt: float, control_interval: float, cycles: int, desired_speed: float, seed: int):
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", n_pedestrians=n, dt=dt, control_interval=control_interval,
                            desired_speed=desired_speed, max_cycles=cycles)
    policy = DesireForcePolicy()
    obs, _ = env.reset(seed=seed)
    physics = [0.0]  # time spent in the simulator's own stepping, measured inside the env
    step = env.sim.step

    def timed_step(n):
        t0 = time.perf_counter()
        step(n)
        physics[0] += time.perf_counter() - t0

    env.sim.step = timed_step
    decisions = 0
    start = time.perf_counter()
    while env.agents:
        decisions += len(env.agents)
        obs, *_ = env.step(act_on_dict(policy, obs))
    return time.perf_counter() - start, env.cycles, decisions, env.sim.n_evacuated, physics[0]


def time_simulator(*, n: int, dt: float, control_interval: float, cycles: int, desired_speed: float, seed: int):
    scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=desired_speed),
                                         n_pedestrians=n, seed=seed)
    sim = sfm_env.Simulator(scene, dt=dt)
    substeps = int(round(control_interval / dt))
    start = time.perf_counter()
    for _ in range(cycles):
        sim.step(substeps)
    return time.perf_counter() - start, sim.n_evacuated


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=225)
    parser.add_argument("--dt", type=float, default=1e-4)
    parser.add_argument("--control-interval", type=float, default=0.1)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated seconds")
    parser.add_argument("--desired-speed", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    cycles = int(round(args.duration / args.control_interval))
    common = dict(n=args.n, dt=args.dt, control_interval=args.control_interval, cycles=cycles,
                  desired_speed=args.desired_speed, seed=args.seed)
    time_env(**{**common, "cycles": 2})  # compile / warm caches
    t_sim, t_env, in_env = float("inf"), float("inf"), float("inf")
    for _ in range(args.repeats):  # alternate and keep the best: the machine is shared
        t, out_sim = time_simulator(**common)
        t_sim = min(t_sim, t)
        t, steps, decisions, out_env, physics = time_env(**common)
        t_env = min(t_env, t)
        in_env = min(in_env, (t - physics) / physics)
    assert out_env == out_sim, (out_env, out_sim)
    print(f"N={args.n} dt={args.dt:g} control_interval={args.control_interval:g} simulated={args.duration:g} s "
          f"(out: {out_env})")
    print(f"simulator alone: {t_sim:.3f} s   env (dict API + obs): {t_env:.3f} s   "
          f"overhead: {100 * (t_env / t_sim - 1):.1f} %")
    print(f"in-process (immune to machine load): non-physics time of env.step + policy = "
          f"{100 * in_env:.1f} % of the physics inside it")
    print(f"env steps/s: {steps / t_env:.1f}   agent decisions/s: {decisions / t_env:.0f}")


if __name__ == "__main__":
    main()
