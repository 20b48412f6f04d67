"""What each term of the validated set buys, on the test runs and the bottleneck (docs/validation.md, "Ablation").

    python baselines/ablation_validated.py [--seeds 0 1] [--workers 2] [--out docs/validation/ablation.json]

Each variant is ``SFMParams.validated()`` with one term switched back to the paper's model:
``lambda = 1`` (isotropic social force), ``desired_speed_sd = 0`` (identical desired speeds),
``radius = 0.23 m`` (the paper's body), and the paper's interaction numbers (A, B, tau, k_n, k_t of
the paper at the validated v_d) with the new terms kept, and, where the set has a wall interaction
of its own, the walls acting as the pedestrians do (``wall_A_factor = wall_B_factor = 1``), where the set
has a speed-dependent social range, the plain range (``range_time = 0``), where it has a fluctuation force,
none (``fluctuation = 0``), and, where the set has jambs, the corridor's openings as gaps in thin walls (``opening_depth = 0``). Every variant keeps
the set's scene options otherwise. Simulated at the validated step on
:data:`RUNS`: the corridor test runs (never fitted) and the Wuppertal bottleneck (a fit run of the
validated set: its row says so); errors against the measured values as ``sfm-env validate``.
"""
from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from sfm_env import SFMParams, SimulationUnstable
from sfm_env.validation import validate
from sfm_env.validation.cli import json_safe
from sfm_env.validation.parameters import VALIDATED, VALIDATED_DT, fit_runs, scene_options

RUNS = ("uo-100-180-180", "uo-180-180-120", "040_c_56_h-")


def variants() -> dict:
    """{label: (params, opening_depth or None)}: None keeps the validated set's own jambs (its scene options)."""
    v = SFMParams.validated()
    paper = SFMParams()
    jambs = "opening_depth" in VALIDATED
    return {"validated": (v, None), "lambda = 1": (v.replace(anisotropy=1.0), None),
            "v_d spread 0": (v.replace(desired_speed_sd=0.0), None), "R = 0.23 m": (v.replace(radius=0.23), None),
            "paper A, B, tau, k_n, k_t": (v.replace(A=paper.A, B=paper.B, tau=paper.tau, k_n=paper.k_n, k_t=paper.k_t), None),
            **({"walls as people (factors 1)": (v.replace(wall_A_factor=1.0, wall_B_factor=1.0), None)}
               if (v.wall_A_factor, v.wall_B_factor) != (1.0, 1.0) else {}),
            **({"no speed-dependent range (T_r = 0)": (v.replace(range_time=0.0), None)} if v.range_time > 0.0 else {}),
            **({"no fluctuation force (sigma = 0)": (v.replace(fluctuation=0.0), None)} if v.fluctuation > 0.0 else {}),
            **({"thin-walled openings (no jambs)": (v, 0.0)} if jambs else {})}


def ablation_row(job) -> dict:
    """One variant on one run: its errors against the measured values (``sfm-env validate``'s)."""
    label, params, depth, name, seeds = job
    options = scene_options("validated", name)
    if depth is not None and options:
        options = {**options, "opening_depth": depth}
    base = {"variant": label, "name": name, "role": "fit" if name in fit_runs("validated") else "test"}
    try:
        r = validate(name, params, seeds=seeds, dt=VALIDATED_DT, scene_options=options)
    except SimulationUnstable as error:  # a variant the validated step does not hold: a row that says so
        return json_safe({**base, "unstable": str(error), "error": None, "clogged": None, "flow_rate": None,
                          "measured_flow_rate": None, "density": None, "speed": None, "flow": None})
    return json_safe({"variant": label, "name": name, "role": "fit" if name in fit_runs("validated") else "test",
                      "error": r.get("error"), "clogged": r["clogged"],
                      "flow_rate": r["flow_rate"], "measured_flow_rate": r["measured"]["flow_rate"],
                      **{k: r[k] for k in ("density", "speed", "flow")}})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--workers", type=int, default=1, help="processes (one variant on one run each)")
    parser.add_argument("--out", type=Path, default=Path("docs/validation/ablation.json"))
    args = parser.parse_args(argv)
    jobs = [(label, params, depth, name, tuple(args.seeds)) for label, (params, depth) in variants().items()
            for name in RUNS]
    rows = []
    with ProcessPoolExecutor(max(1, args.workers)) as pool:  # rows in the order of the jobs, whatever the workers
        for row in pool.map(ablation_row, jobs):
            rows.append(row)
            print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"seeds": args.seeds, "dt": VALIDATED_DT, "rows": rows}, indent=1))
    lines = ["| variant | run | role | density err | speed err | flow err | door flow [1/s] | clogged |",
             "|---|---|---|---|---|---|---|---|"]
    for row in rows:
        if row.get("unstable"):
            lines.append(f"| {row['variant']} | {row['name']} | {row['role']} | unstable at {VALIDATED_DT:g} s: "
                         f"{row['unstable'].split(' Hint')[0]} | | | | |")
            continue
        e = row["error"] or {}
        pct = lambda x: "-" if x is None else f"{100 * x:+.0f} %"
        door = f"{row['flow_rate']:.2f} / {row['measured_flow_rate']:.2f}" if row["name"] == "040_c_56_h-" else ""
        lines.append(f"| {row['variant']} | {row['name']} | {row['role']} | {pct(e.get('density'))} | {pct(e.get('speed'))} | "
                     f"{pct(e.get('flow'))} | {door} | {row['clogged']} of {len(args.seeds)} |")
    args.out.with_suffix(".md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
