"""Speed vs accuracy: wall seconds per simulated second against the error of the observables,
per integrator and dt, relative to a reference (velocity Verlet at a small dt).

Corridor (28 x 8 m, rho = 7): mean v_x and mean contact degree averaged over the second half
of the run. Bottleneck (``--bottleneck``, v_d = 2): time to evacuate 80 %. Each observable is
averaged over the seeds; the noise floor is the seed-to-seed standard error of the reference
mean (std/sqrt(seeds)); a point is "accurate" when |mean - reference mean| <= 2 x noise floor
(the difference of two seed means with the same seeds would be smaller still: the floor is generous
only when trajectories decorrelate). Unstable points are recorded as such.

Quick (default, < 5 min on 2 cores): corridor only, 2 seeds, 0.5 s, reference dt 2.5e-5.
``--full``: 10 seeds, 2 s, reference dt 1e-5, with ``--bottleneck`` (225 pedestrians).

    nice -n 10 python benchmarks/speed_accuracy.py [--full] [--bottleneck] [--out FILE.json]
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sfm_env import SFMParams, SimulationUnstable, Simulator
from sfm_env.analysis.contacts import contact_pairs
from sfm_env.scenarios import bottleneck, corridor

CANDIDATES = {
    "velocity_verlet": (1e-4, 2e-4, 5e-4, 1e-3),
    "semi_implicit_euler": (1e-4, 5e-4, 1e-3),
    "split": (2e-4, 5e-4, 1e-3, 2e-3, 4e-3),
}


def corridor_observables(dt, integrator, seed, duration):
    """(mean v_x [m/s], mean degree [-]) over the second half of ``duration`` [s]; wall seconds."""
    scene = corridor(params=SFMParams(), density=7.0, length=28.0, width=8.0, seed=seed)
    sim = Simulator(scene, dt=dt, integrator=integrator)
    t0 = time.perf_counter()
    sim.run(duration / 2)
    vx, degree = [], []
    for _ in range(10):
        sim.run(duration / 20)
        vx.append(sim.velocities[:, 0].mean())
        i, _, _ = contact_pairs(positions=sim.positions, radii=sim.radii, periodic_x=scene.periodic_x)
        degree.append(2.0 * len(i) / sim.n_pedestrians)
    return {"mean_vx": float(np.mean(vx)), "mean_degree": float(np.mean(degree))}, time.perf_counter() - t0


def bottleneck_observables(dt, integrator, seed, duration):
    sim = Simulator(bottleneck(params=SFMParams(desired_speed=2.0), seed=seed), dt=dt, integrator=integrator)
    t0 = time.perf_counter()
    t_e = sim.run_until_evacuated(0.8, t_max=120.0)
    return {"evacuation_time": float(t_e)}, time.perf_counter() - t0


def measure(observe, dt, integrator, seeds, duration):
    values, wall = [], 0.0
    for seed in seeds:
        try:
            v, w = observe(dt, integrator, seed, duration)
        except SimulationUnstable:
            return None
        values.append(v)
        wall += w
    sim_seconds = duration * len(seeds) if observe is corridor_observables else \
        sum(v["evacuation_time"] for v in values)
    keys = values[0]
    return {"wall_per_sim_s": wall / sim_seconds,
            **{k: float(np.mean([v[k] for v in values])) for k in keys},
            **{k + "_sem": float(np.std([v[k] for v in values], ddof=1) / np.sqrt(len(values))) for k in keys}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true")
    parser.add_argument("--bottleneck", action="store_true")
    parser.add_argument("--out", default="docs/figures/speed_accuracy.json")
    args = parser.parse_args()
    seeds = range(10) if args.full else range(2)
    duration = 2.0 if args.full else 0.5
    ref_dt = 1e-5 if args.full else 2.5e-5
    scenes = {"corridor": corridor_observables}
    if args.bottleneck:
        scenes["bottleneck"] = bottleneck_observables
    results = {}
    for name, observe in scenes.items():
        ref = measure(observe, ref_dt, "velocity_verlet", seeds, duration)
        keys = [k for k in ref if k != "wall_per_sim_s" and not k.endswith("_sem")]
        print(f"{name} reference VV dt={ref_dt:g}: " + ", ".join(f"{k}={ref[k]:.4f} ± {ref[k + '_sem']:.4f}" for k in keys),
              f"wall/sim-s {ref['wall_per_sim_s']:.2f}", flush=True)
        rows = [{"integrator": "reference", "dt": ref_dt, **ref}]
        for integrator, dts in CANDIDATES.items():
            for dt in dts:
                r = measure(observe, dt, integrator, seeds, duration)
                if r is None:
                    rows.append({"integrator": integrator, "dt": dt, "unstable": True})
                    print(f"  {integrator:20s} dt={dt:<8g} UNSTABLE", flush=True)
                    continue
                errors = {k + "_error": r[k] - ref[k] for k in keys}
                inside = all(abs(errors[k + "_error"]) <= 2.0 * ref[k + "_sem"] for k in keys)
                rows.append({"integrator": integrator, "dt": dt, **r, **errors, "inside_noise": inside})
                print(f"  {integrator:20s} dt={dt:<8g} wall/sim-s {r['wall_per_sim_s']:.3f} " +
                      " ".join(f"d{k}={errors[k + '_error']:+.4f}" for k in keys) + f" inside={inside}", flush=True)
        results[name] = rows
    with open(args.out, "w") as fh:
        json.dump(results, fh, indent=1)


if __name__ == "__main__":
    main()
