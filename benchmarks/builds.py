"""Two builds of the package side by side in one run: the same benchmarks on each, alternated.

    nice -n 10 python benchmarks/builds.py --baseline ../old/src --rounds 5 [--parallel]
    nice -n 10 python benchmarks/builds.py --baseline ../old/src --kernel-py --rounds 3
    nice -n 10 python benchmarks/builds.py --baseline ../old/src --instructions [--only rho]

``--baseline`` is the ``src`` folder of another checkout (``git worktree add ../old <commit>``); the
current build is this file's. Each measurement is a fresh interpreter with one build first on
``sys.path`` (its own kernel cache) timing one case: the force pass alone (a compiled loop of
passes, no Python in between; the best of 30 rounds) and whole velocity-Verlet steps (the best of
12 rounds) of the paper's corridor at rho = 1 and 7 p/m^2 (``--parallel``: also on two cores) and
of the README's bottleneck after 4 s (the jam at the door). The builds alternate, case by case,
``--rounds`` times; the table gives the minimum and the median over the rounds, per pedestrian and
step. (This machine is a shared VM whose speed drifts by up to 30 % between minutes; two builds in
one process were tried and rejected: the second scene built, and the second build's parallel
kernels, ran up to 30 % slower whichever build it was.)

``--kernel-py``: instead, each round runs ``benchmarks/kernel.py`` (the corridor at rho = 1 and 7,
serial and on two cores, beside the yardstick ``../shared/bench/reference_kernel.py``) on each build.

``--instructions``: instead of time, the instructions executed (valgrind's cachegrind, ``--cache-sim=no``),
which do not drift with the VM's load: each serial case above and the batched env of the ``stiff`` task
(16 scenes x 225, the plain SFM's actions) is run three times per build, with nothing measured, with
the force passes and with the steps (or control steps), after a first run that compiles what the
case needs, and the difference of the totals gives the instructions per pedestrian-step (per agent decision for the env). Over the 5e7 pedestrian-steps
measured the setup's own variation (~1e7 instructions between identical runs) is <= 0.1 %. Under
valgrind LLVM compiles for the CPU valgrind reports (``haswell`` here: no AVX-512), so the counts are
those of that build of the kernels, not of the host's; they count work, not cache misses or the
cores' contention, and the two-core cases are left out (the workers' spinning is counted too).
Slow: ~50x native, ~15 min per build the first time (numba compiles again for valgrind's CPU), ~5 min
per build per case after that; the two builds run side by side, one core each.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

HERE = Path(__file__).resolve().parent
CURRENT = HERE.parent / "src"

#: what every measured script starts with: the force pass in a compiled loop, for either build
#: (``force_passes(sim, n)``: n passes of the simulator's current state, no Python in between)
PRELUDE = """
import inspect, json, sys, time
import numpy as np
import sfm_env
from numba import njit
from sfm_env.kernels.force_pass import compute_forces

@njit
def passes(n, bodies, desire, routes, boundary, model, guards, lists):
    for _ in range(n):
        compute_forces(bodies, desire, routes, boundary, model, guards, lists, None, True, 0.0)

@njit
def state_passes(n, state, lists):  # the builds whose force pass takes the EngineState
    for _ in range(n):
        compute_forces(state, lists, None, True, 0.0)

TAKES_STATE = "state" in inspect.signature(compute_forces.py_func).parameters

def force_passes(sim, n):
    if TAKES_STATE:
        state_passes(n, sim.state, sim.neighbor_lists)
    else:
        passes(n, sim.bodies, sim.desire, sim.routes, sim.boundary, sim.model, sim.guards, sim.neighbor_lists)

def case_simulator(case, parallel):
    if case == "bottleneck jam":
        scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=4.0), seed=0)
    else:
        scene = sfm_env.scenarios.corridor(density=float(case.split()[-1]), seed=0)
    sim = sfm_env.Simulator(scene, dt=1e-4, parallel=parallel)
    sim.step(40000 if case == "bottleneck jam" else 200)
    return sim
"""

#: one measurement: the build on sys.path, one case; prints a JSON line of ns per pedestrian-step
CASE = PRELUDE + """
case, parallel = {case!r}, {parallel!r}
sim = case_simulator(case, parallel)
n = sim.n_pedestrians
out = {{}}
if not parallel:
    reps = max(1, int(200000 / n))
    best = float("inf")
    for _ in range(30):
        start = time.perf_counter()
        force_passes(sim, reps)
        best = min(best, (time.perf_counter() - start) / reps / n * 1e9)
    out["force pass"] = best
steps = max(5, int(300000 / n))
best = float("inf")
for _ in range(12):
    start = time.perf_counter()
    sim.step(steps)
    best = min(best, (time.perf_counter() - start) / steps / n * 1e9)
out["step"] = best
print(json.dumps(out))
"""
CASES = ("corridor rho 1", "corridor rho 7", "bottleneck jam")

#: ``--instructions``: one run of one case with ``passes`` force passes and ``steps`` steps (control
#: steps for the env case); what differs between the runs of a case is only what is measured
COUNTED = PRELUDE + """
case, n_passes, n_steps = {case!r}, {passes!r}, {steps!r}
if case == "stiff env":
    vec = sfm_env.make_vec(num_envs=16, task="stiff", parallel=False, max_cycles=100_000)
    obs, _ = vec.reset(seed=0)
    actions = np.c_[obs[:, 2], np.zeros(len(obs))].astype(np.float32)
    vec.step(actions)
    for _ in range(n_steps):
        vec.step(actions)
    print(len(obs))  # agent slots: the counts are per agent decision
    sys.exit(0)
sim = case_simulator(case, False)
force_passes(sim, n_passes)
if n_steps:
    sim.step(n_steps)
print(sim.n_pedestrians)  # the counts are per pedestrian
"""
#: pedestrian-steps measured per case
MEASURED = 5e7
#: control steps measured in the env case
ENV_STEPS = 40


def measure(src: Path, case: str, parallel: bool, cache: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", CASE.format(case=case, parallel=parallel)], capture_output=True,
                         text=True, check=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def alternated(args, builds) -> dict:
    cases = [(case, False) for case in CASES] + ([("corridor rho 7", True)] if args.parallel else [])
    if args.only:
        cases = [c for c in cases if any(word in f"{c[0]}{' two cores' if c[1] else ''}" for word in args.only)]
    samples: dict[str, dict[str, list[float]]] = {}
    for round_ in range(args.rounds):
        for case, parallel in cases:
            for name, src in builds.items():
                for what, value in measure(src, case, parallel, args.cache / name).items():
                    key = f"{case}{' two cores' if parallel else ''}: {what}"
                    samples.setdefault(key, {b: [] for b in builds})[name].append(value)
        print(f"round {round_ + 1} of {args.rounds} done", flush=True)
    results = {}
    print(f"{'ns per pedestrian-step':40s} {'baseline min / median':>24s} {'current min / median':>24s}  ratio")
    for key, by_build in samples.items():
        stats = {name: {"min": min(v), "median": statistics.median(v), "all": v} for name, v in by_build.items()}
        old, new = stats["baseline"], stats["current"]
        ratio = {stat: new[stat] / old[stat] for stat in ("min", "median")}
        results[key] = {**stats, "ratio": ratio}
        print(f"{key:40s} {old['min']:11.2f} / {old['median']:8.2f} {new['min']:11.2f} / {new['median']:8.2f}  "
              f"{ratio['min']:.3f} / {ratio['median']:.3f}")
    return results


def kernel_py(args, builds) -> dict:
    best: dict[str, dict[str, float]] = {name: {} for name in builds}
    for round_ in range(args.rounds):
        for name, src in builds.items():
            env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(args.cache / name))
            out = subprocess.run([sys.executable, str(HERE / "kernel.py"), "--densities", "1", "7", "--duration",
                                  "0.1", "--repeats", "1", "--parallel"], capture_output=True, text=True, check=True,
                                 env=env).stdout
            for row in json.loads(out.strip().splitlines()[-1])["results"]:
                for kind in ("reference", "serial", "parallel"):
                    key = f"rho {row['density']:g} {kind}"
                    best[name][key] = min(best[name].get(key, float("inf")), row[f"{kind}_ns_per_ped_step"])
        print(f"round {round_ + 1} of {args.rounds} done", flush=True)
    print(f"{'kernel.py, best of ' + str(args.rounds) + ' (ns/ped-step)':40s} {'baseline':>10s} {'current':>10s}  ratio")
    for key in best["current"]:
        old, new = best["baseline"][key], best["current"][key]
        print(f"{key:40s} {old:10.1f} {new:10.1f}  {new / old:.3f}")
    return best


def instructions_of(src: Path, case: str, passes: int, steps: int, cache: Path) -> tuple[int, int]:
    """``(instructions, pedestrians)`` of one run of :data:`COUNTED` on the build ``src``: what valgrind
    counts, and the case's pedestrians (agent slots for the env) as the run prints them."""
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(cache), PYTHONHASHSEED="0")
    done = subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", "--smc-check=all-non-file",
                           "--cachegrind-out-file=/dev/null", sys.executable, "-c",
                           COUNTED.format(case=case, passes=passes, steps=steps)],
                          capture_output=True, text=True, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"valgrind run of {case!r} on {src} failed:\n{done.stderr[-3000:]}")
    refs = re.findall(r"I\s+refs:\s+([\d,]+)", done.stderr)
    return int(refs[-1].replace(",", "")), int(done.stdout.split()[-1])


def counted(args, builds) -> dict:
    cases = [*CASES, "stiff env"]
    if args.only:
        cases = [c for c in cases if any(word in c for word in args.only)]
    results = {}
    print(f"{'instructions per pedestrian-step':40s} {'baseline':>12s} {'current':>12s}  ratio", flush=True)
    for case in cases:

        def per_build(name):
            src, cache = builds[name], args.cache / f"{name}-valgrind"
            _, n = instructions_of(src, case, 1, 1, cache)  # compiles what the case needs, if not cached yet
            plans = {"env step": (0, ENV_STEPS)} if case == "stiff env" else {
                "force pass": (int(MEASURED / n), 0), "step": (0, int(MEASURED / n))}
            base, _ = instructions_of(src, case, 0, 0, cache)
            return {what: (instructions_of(src, case, passes, steps, cache)[0] - base) / ((passes + steps) * n)
                    for what, (passes, steps) in plans.items()}

        with ThreadPoolExecutor(max_workers=len(builds)) as pool:  # the builds side by side, one core each
            per = dict(zip(builds, pool.map(per_build, builds)))
        for what in per["current"]:
            old, new = per["baseline"][what], per["current"][what]
            key = f"{case}: {what}"
            results[key] = {"baseline": old, "current": new, "ratio": new / old}
            print(f"{key:40s} {old:12.1f} {new:12.1f}  {new / old:.4f}", flush=True)
    return results


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, required=True, help="the src folder of the build to compare with")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--parallel", action="store_true", help="also the corridor (rho = 7) on two cores")
    ap.add_argument("--kernel-py", action="store_true", help="benchmarks/kernel.py with the yardstick instead")
    ap.add_argument("--instructions", action="store_true",
                    help="count instructions under valgrind instead of timing (module docstring)")
    ap.add_argument("--only", nargs="+", default=None, help="cases whose name contains one of these words")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/sfm_env_builds"), help="kernel caches, one per build")
    args = ap.parse_args(argv)
    builds = {"baseline": args.baseline.resolve(), "current": CURRENT}
    mode = "instructions" if args.instructions else "kernel.py" if args.kernel_py else "alternated"
    run = {"instructions": counted, "kernel.py": kernel_py, "alternated": alternated}[mode]
    results = run(args, builds)
    print(json.dumps({"benchmark": "builds", "mode": mode,
                      "baseline": str(builds["baseline"]), "rounds": args.rounds, "results": results}))
    return results


if __name__ == "__main__":
    main()
