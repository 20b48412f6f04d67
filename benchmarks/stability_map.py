"""Stability map: the largest stable dt per integrator vs (k_n, k_t), next to the estimate.

A dt is "stable" if the run of ``duration`` ends without SimulationUnstable. The ladder of dt
is walked from the largest down; the first stable one is reported (with the estimate of
sfm_env.stability for the initial state, no safety factor). Quick mode (default): corridor
28 x 8 m at rho = 7 for 0.5 s and the bottleneck (225, v_d = 6) for 2 s, k_n in {0, 1.2e5, 1.2e6},
k_t in {2.4e5, 2.4e6}. ``--full``: the issue's grid, 1 s / 4 s.

    nice -n 10 python benchmarks/stability_map.py [--full] [--out docs/figures/stability_map.json]
"""
from __future__ import annotations

import argparse
import itertools
import json
import time

from sfm_env import SFMParams, SimulationUnstable, Simulator, stability
from sfm_env.scenarios import bottleneck, corridor

INTEGRATORS = ("velocity_verlet", "semi_implicit_euler", "split")
LADDER = [1.6e-2 / 2 ** k for k in range(10)]  # 16 ms ... 31 us


def make_scene(name: str, params: SFMParams):
    if name == "corridor":
        return corridor(params=params, density=7.0, length=28.0, width=8.0, seed=0)
    return bottleneck(params=params.replace(desired_speed=6.0), seed=0)


def largest_stable_dt(scene, integrator: str, duration: float) -> float:
    for dt in LADDER:
        try:
            Simulator(scene, dt=dt, integrator=integrator).run(duration)
            return dt
        except SimulationUnstable:
            continue
    return 0.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true")
    parser.add_argument("--out", default="docs/figures/stability_map.json")
    args = parser.parse_args()
    k_ns = (0.0, 1.2e4, 1.2e5, 1.2e6) if args.full else (0.0, 1.2e5, 1.2e6)
    k_ts = (2.4e5, 1.2e6, 2.4e6) if args.full else (2.4e5, 2.4e6)
    durations = {"corridor": 1.0, "bottleneck": 4.0} if args.full else {"corridor": 0.5, "bottleneck": 2.0}
    rows = []
    print("| scene | k_n | k_t | integrator | largest stable dt [s] | estimate [s] | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for name, k_n, k_t in itertools.product(durations, k_ns, k_ts):
        scene = make_scene(name, SFMParams(k_n=k_n, k_t=k_t))
        for integrator in INTEGRATORS:
            t0 = time.perf_counter()
            measured = largest_stable_dt(scene, integrator, durations[name])
            estimate = stability.state_dt_limit(Simulator(scene, dt=1e-4, integrator=integrator))
            wall = time.perf_counter() - t0
            rows.append(dict(scene=name, k_n=k_n, k_t=k_t, integrator=integrator, measured=measured,
                             estimate=estimate, duration=durations[name]))
            print(f"| {name} | {k_n:.2g} | {k_t:.2g} | {integrator} | {measured:.3g} | {estimate:.3g} | {wall:.1f} |",
                  flush=True)
    with open(args.out, "w") as fh:
        json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
