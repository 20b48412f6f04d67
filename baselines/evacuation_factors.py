"""One factor at a time: what sets the bottleneck's evacuation time at low desired speed (docs/reproduction.md, §1).

    python baselines/evacuation_factors.py                          # v_d = 0.5, k_n = 1.2e5, seeds 0-9, ~4 min
    python baselines/evacuation_factors.py --desired-speed 1 --variants "as run" "removed at the door"

Each variant changes one thing of the paper's bottleneck (velocity Verlet, dt = 1 ms with skin
"auto", the validated step for k_n >= 1.2e5) and runs the same seeds. Printed per variant:
t_e (180 of 225 out) mean ± std/sqrt(n), the time 158 were out, the first exit, and the door
flow between the 20th and the 180th exit [p/s]; runs that did not reach 180 out by ``--t-max``
are counted, not averaged.
"""
from __future__ import annotations

import argparse
import math
import time

import numpy as np

from sfm_env import SFMParams, Simulator
from sfm_env.scenarios import bottleneck

VARIANTS = {
    "as run": {},
    "pair cut-off 1.34 m": {"params": {"cutoff": 1.34}},
    "pair cut-off 0.70 m": {"params": {"cutoff": 0.70}},
    "removed 1.0 m beyond the door": {"scene": {"removal_distance": 1.0}},
    "removed 0.5 m beyond the door": {"scene": {"removal_distance": 0.5}},
    "removed at the door": {"scene": {"removal_distance": 0.0}},
    "kept to x = 40": {"scene": {"removal_distance": None}},
    "random start": {"scene": {"start": "random"}},
}


def exit_times(*, seed: int, desired_speed: float, k_n: float, t_max: float, params=None, scene=None) -> np.ndarray:
    """Sorted exit times [s] of one evacuation (``inf`` for those still inside at the end)."""
    p = SFMParams(desired_speed=desired_speed, k_n=k_n, **(params or {}))
    sim = Simulator(bottleneck(params=p, seed=seed, **(scene or {})), dt=1e-3, skin="auto")
    sim.run_until_evacuated(fraction=0.8, t_max=t_max)
    return np.sort(sim.exit_times)


def measure(variant: dict, *, seeds, desired_speed: float, k_n: float, t_max: float) -> dict:
    times = [exit_times(seed=s, desired_speed=desired_speed, k_n=k_n, t_max=t_max, **variant) for s in seeds]
    done = [t for t in times if math.isfinite(t[179])]

    def stat(values):
        values = np.asarray(values, float)
        return float(values.mean()), float(values.std(ddof=1) / math.sqrt(len(values))) if len(values) > 1 else 0.0

    return {"t_e": stat([t[179] for t in done]) if done else (math.inf, 0.0),
            "t_158": stat([t[157] for t in times if math.isfinite(t[157])]),
            "first": stat([t[0] for t in times]),
            "flow": stat([160.0 / (t[179] - t[19]) for t in done]) if done else (0.0, 0.0),
            "not_reached": len(times) - len(done)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--desired-speed", type=float, default=0.5)
    ap.add_argument("--k-n", type=float, default=1.2e5)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--t-max", type=float, default=300.0)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    args = ap.parse_args(argv)
    print(f"bottleneck, v_d = {args.desired_speed:g} m/s, k_n = {args.k_n:g}, seeds 0-{args.seeds - 1}, dt 1 ms")
    print("| variant | t_e (s) | 158 out (s) | first out (s) | flow 20th-180th (p/s) | runs short of 180 | wall (s) |")
    print("|---|---|---|---|---|---|---|")
    results = {}
    for name in args.variants:
        t0 = time.perf_counter()
        r = measure(VARIANTS[name], seeds=range(args.seeds), desired_speed=args.desired_speed, k_n=args.k_n,
                    t_max=args.t_max)
        results[name] = r
        print(f"| {name} | {r['t_e'][0]:.1f} ± {r['t_e'][1]:.1f} | {r['t_158'][0]:.1f} | {r['first'][0]:.2f} | "
              f"{r['flow'][0]:.3f} | {r['not_reached']} | {time.perf_counter() - t0:.0f} |", flush=True)
    return results


if __name__ == "__main__":
    main()
