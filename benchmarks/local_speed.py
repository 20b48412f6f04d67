"""Local time stepping against uniform steps, timed side by side in one run (single thread, idle cores).

For each case of ``benchmarks/speed_accuracy.py`` (the four bottlenecks and the two corridors) and
each method - velocity Verlet at the paper's 1e-4 s, the best uniform step that the 10-seed runs
put inside the noise, and ``dt="local"`` at the given safety factors - the same seeds are run
interleaved (method order rotated per seed, so that a drift of the machine's speed hits all
alike) and the wall seconds per simulated second are summed over the seeds. Accuracy is not
measured here: it comes from the 10-seed runs (``speed_accuracy.py --runs
docs/figures/local_stepping_runs.jsonl``), which this script reads to say which settings are inside
the noise (or within 2 standard errors of velocity Verlet at 1e-4). Writes
``docs/benchmark/local_speed.json`` and prints the table.

    python benchmarks/local_speed.py [--seeds 0,1] [--safety 0.5,1.0] [--cases bottleneck,corridor]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

from speed_accuracy import SCENES, read_runs, run_one, summarise

RUNS = "docs/figures/local_stepping_runs.jsonl"
OUT = "docs/benchmark/local_speed.json"
PAPER = ("velocity_verlet", 1e-4, 0.06)


def verdicts_of(runs: list[dict], scene: str) -> dict:
    """``{(integrator, dt, skin): accurate}`` of the 10-seed runs of ``scene``: inside the noise of the
    2.5e-5 reference (2 x its SEM), or within 2 standard errors of velocity Verlet at 1e-4 in every
    observable (the paper's method as the yardstick where the reference's own noise dominates)."""
    if not any(r["scene"] == scene for r in runs):
        return {}, []
    reference, rows = summarise(runs, scene, 2.5e-5)
    keys = [k for k in reference if k + "_sem" in reference]
    paper = next((r for r in rows if (r["integrator"], r["dt"], r["skin"]) == ("velocity_verlet", 1e-4, "0.06")), None)
    out = {}
    for r in rows:
        if r["unstable"]:
            out[(r["integrator"], r["dt"], r["skin"])] = False
            continue
        close = paper is not None and not paper["unstable"] and all(
            abs(r[k] - paper[k]) <= 2.0 * math.hypot(r[k + "_sem"], paper[k + "_sem"]) for k in keys)
        out[(r["integrator"], r["dt"], r["skin"])] = bool(r["inside_noise"] or close)
    return out, rows


def best_uniform(verdicts: dict, rows: list[dict]):
    """The uniform setting judged accurate (:func:`verdicts_of`) with the least wall time per
    simulated second in the 10-seed runs (None if there is none but the references)."""
    good = [r for r in rows if r["integrator"] != "local" and not r["unstable"] and r["dt"] > 2.5e-5
            and verdicts.get((r["integrator"], r["dt"], r["skin"]))]
    if not good:
        return None
    r = min(good, key=lambda r: r["wall_per_sim_s"])
    return r["integrator"], r["dt"], r["skin"] if r["skin"] == "auto" else float(r["skin"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0,1")
    parser.add_argument("--safety", default="0.5,1.0", help="LocalSteps.safety values to time")
    parser.add_argument("--cases", default=",".join(SCENES))
    parser.add_argument("--runs", default=RUNS)
    parser.add_argument("--out", default=OUT)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    runs = read_runs(args.runs)
    report = {"machine": platform.processor() or platform.machine(), "started": time.strftime("%Y-%m-%d %H:%M"),
              "seeds": seeds, "cases": {}}
    for scene in args.cases.split(","):
        verdicts, rows = verdicts_of(runs, scene)
        methods = [PAPER]
        best = best_uniform(verdicts, rows)
        if best is not None and best != PAPER:
            methods.append(best)
        methods += [("local", float(s), "auto") for s in args.safety.split(",")]
        totals = {m: [0.0, 0.0] for m in methods}
        for k, seed in enumerate(seeds):
            for m in methods[k % len(methods):] + methods[:k % len(methods)]:
                row = run_one(scene, m[0], m[1], seed, m[2])
                if row["unstable"]:
                    totals[m] = None
                    continue
                if totals[m] is not None:
                    totals[m][0] += row["wall"]
                    totals[m][1] += row["simulated"]
        case = []
        paper = totals[PAPER][0] / totals[PAPER][1]
        uniform_best = (totals[best][0] / totals[best][1]) if best in totals and totals[best] else None
        for m in methods:
            if totals[m] is None:
                case.append({"method": list(m), "unstable": True})
                continue
            wall = totals[m][0] / totals[m][1]
            key = (m[0], m[1], str(m[2]))
            case.append({"method": list(m), "wall_per_sim_s": wall, "speedup_vs_paper": paper / wall,
                         "vs_best_uniform": (uniform_best / wall) if uniform_best else None,
                         "inside_noise": verdicts.get(key)})
        report["cases"][scene] = case
        print(f"### {scene}")
        print("| method | dt / safety | skin | wall s / sim s | vs VV 1e-4 | vs best uniform | accurate (10 seeds) |")
        print("|---|---|---|---|---|---|---|")
        for c in case:
            m = c["method"]
            if c.get("unstable"):
                print(f"| {m[0]} | {m[1]:g} | {m[2]} | unstable | | | |")
                continue
            best_text = f"{c['vs_best_uniform']:.2f}x" if c["vs_best_uniform"] else "-"
            inside = {True: "yes", False: "no", None: "not run"}[c["inside_noise"]]
            print(f"| {m[0]} | {m[1]:g} | {m[2]} | {c['wall_per_sim_s']:.4g} | {c['speedup_vs_paper']:.1f}x | "
                  f"{best_text} | {inside} |", flush=True)
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as fh:
        json.dump(report, fh, indent=1)
    print(f"\nwritten: {args.out}")


if __name__ == "__main__":
    main()
