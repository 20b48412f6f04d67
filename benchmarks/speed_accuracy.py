"""Speed vs accuracy: wall seconds per simulated second against the error of the observables,
per integrator and dt, relative to a reference (velocity Verlet at the smallest dt run).

Scenes (``--scene``):

* ``corridor``: 28 x 8 m, rho = 7 (1568 pedestrians), defaults (k_t = 2.4e5): mean v_x [m/s]
  and mean contact degree [-], sampled 10 times over the second half of ``--duration``.
* ``corridor_stiff``: the same at k_t = 2.4e6 (K = 1371), where explicit methods need < 125 us.
* ``bottleneck``: 225 pedestrians, v_d = 4 m/s, k_n = 1.2e5: time to evacuate 80 % [s].
* ``bottleneck_k0_v10``, ``bottleneck_k2.62e4_v4``, ``bottleneck_k1.2e6_v6``: the same at
  (k_n, v_d) = (0, 10) (with ``door_wall="exit"``: that crowd pushes someone through the door wall
  at any step), (2.62e4, 4) and (1.2e6, 6) - the local-time-stepping cases (docs/accuracy.md).

``--integrator local``: local time stepping (``dt="local"``), ``--dts`` then lists its
``LocalSteps.safety`` values (the table's dt column says "safety").

One run = one (scene, integrator, dt, seed); runs are appended as JSON lines to ``--runs``
and skipped when already there, so the benchmark can be run in slices (``--integrator``,
``--dts``, ``--seeds``) and resumed. Wall time counts only the simulation calls (not the
measurements) and is single-threaded (``parallel=False``).

``--report`` reads the runs and writes the table (stdout) and the chart
``docs/figures/speed_accuracy_<scene>.png``: per observable, |mean - reference mean| against
wall s per simulated s, one curve per integrator, the noise floor = std/sqrt(n_seeds) of the
reference runs drawn as a band. A point is "inside the noise" when
|mean - reference mean| <= 2 x noise floor; unstable points are marked.

    nice -n 10 python benchmarks/speed_accuracy.py --scene bottleneck --integrator velocity_verlet --dts 2.5e-5 --seeds 0-9
    nice -n 10 python benchmarks/speed_accuracy.py --scene bottleneck --report
"""
from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from sfm_env import SFMParams, SimulationUnstable, Simulator
from sfm_env.stability import LocalSteps
from sfm_env.analysis.contacts import contact_pairs
from sfm_env.scenarios import bottleneck, corridor

RUNS = "docs/figures/speed_accuracy_runs.jsonl"
SCENES = {
    "corridor": dict(params=SFMParams(), duration=1.0),
    "corridor_stiff": dict(params=SFMParams(k_t=2.4e6), duration=1.0),
    "bottleneck": dict(params=SFMParams(desired_speed=4.0, k_n=1.2e5), duration=None),
    # the other bottleneck cases of the local-time-stepping targets (docs/accuracy.md)
    # soft crowds at v_d = 10 push someone through the door wall at any step: counted out, as the authors did
    "bottleneck_k0_v10": dict(params=SFMParams(desired_speed=10.0, k_n=0.0), duration=None,
                              scene_options={"door_wall": "exit"}),
    "bottleneck_k2.62e4_v4": dict(params=SFMParams(desired_speed=4.0, k_n=2.62e4), duration=None),
    "bottleneck_k1.2e6_v6": dict(params=SFMParams(desired_speed=6.0, k_n=1.2e6), duration=None),
}
PAPER = ("velocity_verlet", 1e-4)  # the setup the speed-up is measured against


def _skin(text: str):
    return text if text == "auto" else float(text)


def observe_corridor(sim: Simulator, duration: float):
    """(observables, wall [s], simulated [s]) of a corridor run: mean v_x [m/s] and mean degree
    [-] averaged over 10 snapshots in the second half of ``duration`` [s]."""
    t0 = time.perf_counter()
    sim.run(duration / 2)
    wall = time.perf_counter() - t0
    vx, degree = [], []
    for _ in range(10):
        t0 = time.perf_counter()
        sim.run(duration / 20)
        wall += time.perf_counter() - t0
        vx.append(sim.velocities[:, 0].mean())
        i, _, _ = contact_pairs(positions=sim.positions, radii=sim.radii, periodic_x=sim.scene.periodic_x)
        degree.append(2.0 * len(i) / sim.n_pedestrians)
    return {"mean_vx": float(np.mean(vx)), "mean_degree": float(np.mean(degree))}, wall, sim.time


def observe_bottleneck(sim: Simulator, duration: float):
    """(observables, wall [s], simulated [s]) of an evacuation: the 80 % evacuation time [s]."""
    t0 = time.perf_counter()
    t_e = sim.run_until_evacuated(0.8, t_max=300.0)
    return {"evacuation_time": float(t_e)}, time.perf_counter() - t0, sim.time


def make_simulator(scene_name: str, seed: int, dt, integrator: str, skin) -> Simulator:
    """The run's simulator; ``integrator="local"``: local time stepping (``dt="local"``, velocity
    Verlet) with ``dt`` read as its ``LocalSteps.safety``."""
    spec = SCENES[scene_name]
    if scene_name.startswith("bottleneck"):
        scene = bottleneck(params=spec["params"], seed=seed, **spec.get("scene_options", {}))
    else:
        scene = corridor(params=spec["params"], density=7.0, length=28.0, width=8.0, seed=seed)
    if integrator == "local":
        return Simulator(scene, dt="local", skin=skin, local_steps=LocalSteps(safety=dt))
    return Simulator(scene, dt=dt, integrator=integrator, skin=skin, parallel=False)


def run_one(scene_name: str, integrator: str, dt, seed: int, skin) -> dict:
    sim = make_simulator(scene_name, seed, dt, integrator, skin)
    observe = observe_bottleneck if scene_name.startswith("bottleneck") else observe_corridor
    row = dict(scene=scene_name, integrator=integrator, dt=dt, seed=seed, skin=skin)
    try:
        values, wall, simulated = observe(sim, SCENES[scene_name]["duration"])
    except SimulationUnstable as failure:
        return {**row, "unstable": True, "time": failure.time}
    physics_steps = sim.physics_steps if sim.local_dt else None
    return {**row, "unstable": False, "values": values, "wall": wall, "simulated": simulated,
            "steps": sim.steps, "rebuilds": sim.rebuilds, "physics_steps": physics_steps}


def read_runs(path: str) -> list[dict]:
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        return [json.loads(line) for line in fh if line.strip()]


def _seeds(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def summarise(runs: list[dict], scene_name: str, reference_dt: float | None = None) -> tuple[dict, list[dict]]:
    """(reference, rows): per (integrator, dt, skin) the seed means, wall s per simulated s and
    the error against the reference = velocity Verlet at ``reference_dt`` (default: its smallest
    dt run; noise floor: the SEM of the reference runs)."""
    runs = [r for r in runs if r["scene"] == scene_name]
    groups: dict[tuple, list[dict]] = {}
    for r in runs:
        groups.setdefault((r["integrator"], r["dt"], str(r.get("skin", 0.06))), []).append(r)
    ref_dt = reference_dt or min(dt for (integ, dt, _) in groups if integ == "velocity_verlet")
    ref_runs = next(g for (integ, dt, _), g in groups.items() if integ == "velocity_verlet" and dt == ref_dt)
    keys = list(ref_runs[0]["values"])
    seeds = sorted(r["seed"] for r in ref_runs)

    def stats(group):
        good = [r for r in group if not r["unstable"]]
        if len(good) < len(group):
            return {"unstable": True, "n": len(group)}
        out = {"unstable": False, "n": len(good),
               "wall_per_sim_s": sum(r["wall"] for r in good) / sum(r["simulated"] for r in good),
               "steps_per_rebuild": sum(r["steps"] for r in good) / max(1, sum(r["rebuilds"] for r in good))}
        for k in keys:
            vals = np.array([r["values"][k] for r in good])
            out[k] = float(vals.mean())
            out[k + "_sem"] = float(vals.std(ddof=1) / np.sqrt(len(vals))) if len(vals) > 1 else float("nan")
        return out

    reference = {"dt": ref_dt, "seeds": seeds, **stats(ref_runs)}
    rows = []
    for (integ, dt, skin), group in sorted(groups.items()):
        if sorted(r["seed"] for r in group) != seeds and not any(r["unstable"] for r in group):
            continue  # compare only over the reference's seeds (a run stops at its first unstable seed)
        s = stats(group)
        if not s["unstable"]:
            for k in keys:
                s[k + "_error"] = s[k] - reference[k]
            s["inside_noise"] = all(abs(s[k + "_error"]) <= 2.0 * reference[k + "_sem"] for k in keys)
        rows.append({"integrator": integ, "dt": dt, "skin": skin, **s})
    return reference, rows


def report(runs: list[dict], scene_name: str, figure_dir: str, reference_dt: float | None = None) -> None:
    reference, rows = summarise(runs, scene_name, reference_dt)
    keys = [k for k in reference if k + "_sem" in reference]
    paper = next((r for r in rows if (r["integrator"], r["dt"]) == PAPER and r["skin"] == "0.06"), None)
    print(f"### {scene_name}: reference velocity Verlet dt = {reference['dt']:g} s, seeds {reference['seeds']}")
    print(", ".join(f"{k} = {reference[k]:.4f} (noise floor {reference[k + '_sem']:.4f})" for k in keys))
    print()
    print("| integrator | dt [s] | skin [m] | wall s / sim s | speed-up vs VV 1e-4 | steps/rebuild | "
          + " | ".join(f"error {k}" for k in keys) + " | inside noise | z vs VV 1e-4 |")
    print("|---" * (6 + len(keys) + 2) + "|")
    for r in rows:
        if r["unstable"]:
            print(f"| {r['integrator']} | {r['dt']:g} | {r['skin']} | unstable |" + " |" * (len(keys) + 3))
            continue
        speedup = paper["wall_per_sim_s"] / r["wall_per_sim_s"] if paper else float("nan")
        step = f"safety {r['dt']:g}" if r["integrator"] == "local" else f"{r['dt']:g}"
        print(f"| {r['integrator']} | {step} | {r['skin']} | {r['wall_per_sim_s']:.3g} | {speedup:.1f}x | "
              f"{r['steps_per_rebuild']:.1f} | " + " | ".join(f"{r[k + '_error']:+.4f}" for k in keys)
              + f" | {'yes' if r['inside_noise'] else 'no'} | {_z_text(r, paper, keys)} |")
    plot(reference, rows, keys, scene_name, figure_dir)


def _z_text(row: dict, paper: dict | None, keys) -> str:
    """(row mean - VV 1e-4 mean) / the SE of that difference, per observable: the paper's method as
    a second yardstick where the reference's own noise (or a dt effect below 1e-4) dominates."""
    if paper is None or paper.get("unstable") or row is paper:
        return "-"
    parts = []
    for k in keys:
        se = np.hypot(row[k + "_sem"], paper[k + "_sem"])
        parts.append(f"{(row[k] - paper[k]) / se:+.1f}" if se > 0 else "-")
    return " / ".join(parts)


def plot(reference, rows, keys, scene_name, figure_dir):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(keys), figsize=(5.5 * len(keys), 4.2), squeeze=False)
    rows = [r for r in rows if not (r["integrator"] == "velocity_verlet" and r["dt"] == reference["dt"]
                                    and r["skin"] == "0.06")]  # the reference itself
    curves = sorted({(r["integrator"], r["skin"]) for r in rows})
    for ax, k in zip(axes[0], keys):
        floor = reference[k + "_sem"]
        for c, (integ, skin) in enumerate(curves):
            pts = sorted((r for r in rows if (r["integrator"], r["skin"]) == (integ, skin)), key=lambda r: r["dt"])
            ok = [r for r in pts if not r["unstable"]]
            label = integ + ("" if skin == "0.06" else f" (skin {skin})")
            if ok:
                x = [r["wall_per_sim_s"] for r in ok]
                y = [max(abs(r[k + "_error"]), 1e-3 * floor) for r in ok]
                line, = ax.loglog(x, y, "o-", label=label, color=f"C{c}")
                for r, xi, yi in zip(ok, x, y):
                    ax.annotate(f"s={r['dt']:g}" if integ == "local" else f"{r['dt'] * 1e3:g}", (xi, yi), textcoords="offset points", xytext=(3, 3), fontsize=7)
            for r in pts:
                if r["unstable"]:
                    ax.plot([], [], "x", color=f"C{c}", label=f"{label} unstable at {r['dt'] * 1e3:g} ms")
        ax.axhspan(1e-6 * floor, 2.0 * floor, color="0.85", zorder=0, label="inside noise (2 x std/sqrt(n))")
        errors = [abs(r[k + "_error"]) for r in rows if not r["unstable"]]
        ax.set_ylim(bottom=max(min(errors, default=floor) / 3.0, 1e-3 * floor))
        ax.axhline(floor, color="0.4", ls="--", lw=0.8, label=f"noise floor {floor:.3g}")
        ax.set_xlabel("wall s per simulated s (1 thread)")
        ax.set_ylabel(f"|error| of mean {k}")
        ax.set_title(f"{scene_name}: {k} (ref VV {reference['dt']:g} s, {len(reference['seeds'])} seeds)", fontsize=9)
        ax.legend(fontsize=7)
    fig.text(0.01, 0.01, "labels: dt [ms]; local: its safety factor s", fontsize=7)
    fig.tight_layout()
    path = os.path.join(figure_dir, f"speed_accuracy_{scene_name}.png")
    fig.savefig(path, dpi=110)
    print(f"\nchart: {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=sorted(SCENES), required=True)
    parser.add_argument("--integrator", default="velocity_verlet")
    parser.add_argument("--dts", default="1e-4", help="comma-separated steps [s]")
    parser.add_argument("--seeds", default="0-9", help="e.g. 0-9 or 0,1,2")
    parser.add_argument("--skin", default="0.06", type=_skin, help="neighbour-list skin [m] or 'auto'")
    parser.add_argument("--runs", default=RUNS)
    parser.add_argument("--report", action="store_true")
    parser.add_argument("--reference-dt", type=float, default=None, help="report: velocity Verlet dt of the reference")
    parser.add_argument("--figures", default="docs/figures")
    args = parser.parse_args()
    if args.report:
        report(read_runs(args.runs), args.scene, args.figures, args.reference_dt)
        return
    done = {(r["scene"], r["integrator"], r["dt"], r["seed"], str(r.get("skin"))) for r in read_runs(args.runs)}
    for dt in (float(d) for d in args.dts.split(",")):
        for seed in _seeds(args.seeds):
            if (args.scene, args.integrator, dt, seed, str(args.skin)) in done:
                continue
            row = run_one(args.scene, args.integrator, dt, seed, args.skin)
            with open(args.runs, "a") as fh:
                fh.write(json.dumps(row) + "\n")
            print(json.dumps(row), flush=True)
            if row["unstable"]:
                break  # one unstable seed makes the point unstable


if __name__ == "__main__":
    main()
