"""Single-thread (and 2-core) kernel cost side by side with the yardstick, in one run.

    nice -n 10 python benchmarks/kernel.py --densities 1 7 --duration 0.1 --repeats 3 [--parallel]

Scene: the paper's corridor (28 m x 22 m, periodic in x, walls at y = 0 and 22 m, everyone to
+x at 1 m/s, paper parameters, cut-off 0.88 m), velocity Verlet, dt = 1e-4 s, seed 0 - the same
as ``../shared/bench/reference_kernel.py``, which is run as a subprocess (never copied; set
``--reference`` if it lives elsewhere). The two are timed alternately ``--repeats`` times and the
fastest run of each is kept (the machine is shared: the minimum is the least disturbed run).
Prints one line per density and a JSON line with every number.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import sfm_env

REFERENCE = Path(__file__).resolve().parents[2] / "shared" / "bench" / "reference_kernel.py"


def time_reference(*, reference: Path, density: float, duration: float, dt: float) -> float:
    """ns per pedestrian-step of the yardstick (its own JSON line)."""
    out = subprocess.run([sys.executable, str(reference), "--density", str(density), "--duration", str(duration),
                          "--dt", str(dt)], capture_output=True, text=True, check=True).stdout
    return float(json.loads(out.strip().splitlines()[-1])["ns_per_ped_step"])


def time_simulator(sim: sfm_env.Simulator, *, steps: int) -> float:
    """ns per pedestrian-step of ``sim.step(steps)`` (the simulator is warmed up by the caller)."""
    start = time.perf_counter()
    sim.step(steps)
    return (time.perf_counter() - start) / steps / sim.n_pedestrians * 1e9


def corridor_simulator(*, density: float, dt: float, parallel: bool, **corridor_options) -> sfm_env.Simulator:
    sim = sfm_env.Simulator(sfm_env.scenarios.corridor(density=density, seed=0, **corridor_options), dt=dt,
                            parallel=parallel)
    sim.step(2)  # compile (or load the cached kernels)
    return sim


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--densities", type=float, nargs="+", default=[1.0, 7.0])
    ap.add_argument("--duration", type=float, default=0.1, help="simulated seconds per timed run")
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--parallel", action="store_true", help="also time the parallel kernel")
    ap.add_argument("--reference", type=Path, default=REFERENCE)
    args = ap.parse_args(argv)
    steps = int(round(args.duration / args.dt))
    results = []
    for density in args.densities:
        kinds = {"serial": corridor_simulator(density=density, dt=args.dt, parallel=False)}
        if args.parallel:
            kinds["parallel"] = corridor_simulator(density=density, dt=args.dt, parallel=True)
        best = {"reference": float("inf"), **{k: float("inf") for k in kinds}}
        for _ in range(args.repeats):
            best["reference"] = min(best["reference"], time_reference(reference=args.reference, density=density,
                                                                      duration=args.duration, dt=args.dt))
            for kind, sim in kinds.items():
                best[kind] = min(best[kind], time_simulator(sim, steps=steps))
        row = {"density": density, "n": kinds["serial"].n_pedestrians, "steps": steps,
               **{f"{k}_ns_per_ped_step": round(v, 1) for k, v in best.items()},
               "serial_over_reference": round(best["serial"] / best["reference"], 3)}
        if args.parallel:
            row["parallel_speedup"] = round(best["serial"] / best["parallel"], 2)
        results.append(row)
        print(f"rho = {density:g} p/m^2, N = {row['n']}: reference {best['reference']:.1f} ns/ped-step, "
              f"ours serial {best['serial']:.1f} ({row['serial_over_reference']:.2f}x)"
              + (f", parallel {best['parallel']:.1f} ({row['parallel_speedup']:.2f}x speed-up)"
                 if args.parallel else ""), flush=True)
    print(json.dumps({"benchmark": "kernel", "repeats": args.repeats, "results": results}))
    return {"results": results}


if __name__ == "__main__":
    main()
