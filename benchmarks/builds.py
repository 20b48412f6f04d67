"""Two builds of the package side by side in one run: the same benchmarks, alternately, on each.

    nice -n 10 python benchmarks/builds.py --baseline ../old/src --repeats 3

``--baseline`` is the ``src`` folder of another checkout (e.g. ``git worktree add ../old <commit>``);
the current one is this file's. Each round runs, for each build in turn (a fresh interpreter with
that build first on ``sys.path``, its own kernel cache): ``benchmarks/kernel.py`` (the paper's
corridor at rho = 1 and 7 p/m^2, serial and on two cores, with the yardstick
``../shared/bench/reference_kernel.py``) and the README's bottleneck (225 pedestrians, v_d = 4 m/s,
seed 0, the first 5 s at 1e-4 s: free walking, then the jam at the door; wall seconds per
simulated second). The fastest of ``--repeats`` rounds is kept per build and number (the machine is
shared: the minimum is the least disturbed run). Prints a table and a JSON line.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
CURRENT = HERE.parent / "src"
BOTTLENECK = """
import json, time, sfm_env
sim = sfm_env.Simulator(sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=4.0), seed=0), dt=1e-4)
sim.step(2)
start = time.perf_counter()
sim.run({duration})
print(json.dumps({{"bottleneck_wall_per_simulated_s": (time.perf_counter() - start) / {duration}}}))
"""


def run_build(src: Path, args, cache: Path) -> dict:
    """One round of every benchmark on the build whose package is in ``src``; numbers by name."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    kernel = subprocess.run([sys.executable, str(HERE / "kernel.py"), "--densities", *map(str, args.densities),
                             "--duration", str(args.duration), "--repeats", "1", "--parallel"],
                            capture_output=True, text=True, check=True, env=env).stdout
    numbers = {}
    for row in json.loads(kernel.strip().splitlines()[-1])["results"]:
        for kind in ("reference", "serial", "parallel"):
            numbers[f"rho{row['density']:g}_{kind}_ns_per_ped_step"] = row[f"{kind}_ns_per_ped_step"]
    bottleneck = subprocess.run([sys.executable, "-c", BOTTLENECK.format(duration=args.bottleneck_duration)],
                                capture_output=True, text=True, check=True, env=env).stdout
    numbers.update(json.loads(bottleneck.strip().splitlines()[-1]))
    return numbers


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, required=True, help="the src folder of the build to compare with")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--densities", type=float, nargs="+", default=[1.0, 7.0])
    ap.add_argument("--duration", type=float, default=0.1, help="simulated seconds per corridor timing")
    ap.add_argument("--bottleneck-duration", type=float, default=5.0, help="simulated seconds of the bottleneck")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/sfm_env_builds"), help="kernel caches, one per build")
    args = ap.parse_args(argv)
    builds = {"baseline": args.baseline.resolve(), "current": CURRENT}
    best: dict[str, dict[str, float]] = {name: {} for name in builds}
    for round_ in range(args.repeats):
        for name, src in builds.items():
            numbers = run_build(src, args, args.cache / name)
            for key, value in numbers.items():
                best[name][key] = min(best[name].get(key, float("inf")), value)
            print(f"round {round_ + 1} {name}: " + ", ".join(f"{k} {v:.4g}" for k, v in numbers.items()), flush=True)
    print(f"{'number (best of ' + str(args.repeats) + ')':48s} {'baseline':>10s} {'current':>10s} {'ratio':>7s}")
    for key in best["current"]:
        old, new = best["baseline"][key], best["current"][key]
        print(f"{key:48s} {old:10.4g} {new:10.4g} {new / old:7.3f}")
    print(json.dumps({"benchmark": "builds", "baseline": str(builds["baseline"]), "repeats": args.repeats,
                      "best": best}))
    return best


if __name__ == "__main__":
    main()
