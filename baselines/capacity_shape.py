"""Which coordinate of the validated set bends the exit capacity's growth with the width (docs/validation.md,
"What still misses", 1).

    python baselines/capacity_shape.py [--step 0.15] [--widths 0.7 1.2 1.8] [--n-pedestrians 260]
        [--seeds 0 1] [--workers 2] [--out docs/validation/capacity_shape.json]
        [--extra NAME=VALUE ...] [--no-steps]

One coordinate at a time: each coordinate of the validated set's search space (the fluctuation search's,
:data:`sfm_env.validation.calibration.SPACES`) moved by ``--step`` down and up in the search's unit cube
(0.15 = the search's sigma0; clipped to the box), everything else the published set's. Each variant runs
``uo-180-180-<exit>`` (entrance 1.8 m) at every ``--widths`` exit with ``--n-pedestrians`` (more than any
run holds, as ``baselines/exit_capacity.py``), and reports the flow rates J(b) [1/s] at the measurement line
and the **shape** of the growth between the narrowest and the widest exit,

    c = (J(b_mid) - J(b_min)) / (J(b_max) - J(b_min))     [-]

(0: the middle exit passes no more than the narrowest; 1: as much as the widest). With the widest exit the
corridor's own width, J(b_max) is the 1.8 m entrance's supply, and a corridor before the middle exit jams
only where J(b_mid) falls short of it: ``J(b_mid) / J(b_max)``. People (the packaged runs uo-180-180-070,
-120 and -180, 148-220 pedestrians): c = 0.64, J(1.2)/J(1.8) = 0.85. Per seed c and its spread over the seeds
are reported (the runs are noisy: a variant's shift is real where it exceeds the spreads). ``--extra
NAME=VALUE`` adds a variant with one coordinate set to VALUE (any distance from the set), ``--no-steps``
leaves the one-at-a-time moves out.
"""
from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from sfm_env.validation.calibration import SPACES, candidate_params, from_unit, to_unit
from sfm_env.validation.cli import json_safe
from sfm_env.validation.parameters import VALIDATED, VALIDATED_DT, scene_options
from sfm_env.validation.predict import measured, predict

from _common import print_table
from exit_capacity import PACKAGED, run_name

SPACE = SPACES["fluctuation"]
NAMES = tuple(name for name, *_ in SPACE)


def published() -> dict:
    """The published set's point of :data:`SPACE` ({coordinate: value})."""
    return {name: VALIDATED[name] for name in NAMES}


def variants(step: float) -> dict:
    """{label: candidate}: the published set, and each coordinate moved by -step and +step in the unit cube."""
    base = published()
    u0 = to_unit(base, SPACE)
    out = {"validated": base}
    for k, name in enumerate(NAMES):
        for sign in (-1, 1):
            u = u0.copy()
            u[k] = u[k] + sign * step
            if not 0.0 <= u[k] <= 1.0:  # at the box's edge: moved to the edge (no variant if already on it)
                u[k] = min(max(u[k], 0.0), 1.0)
                if u[k] == u0[k]:
                    continue
            moved = from_unit(u, SPACE)[name]
            out[f"{name} {base[name]:.4g} -> {moved:.4g}"] = {**base, name: moved}
    return out


def extra_variants(items) -> dict:
    """{label: candidate} of ``NAME=VALUE`` items: the published set with that coordinate set to VALUE."""
    base = published()
    out = {}
    for item in items:
        name, _, value = item.partition("=")
        if name not in NAMES:
            raise SystemExit(f"--extra {item!r}: {name!r} is not a coordinate of the search space ({', '.join(NAMES)})")
        out[f"{name} {base[name]:.4g} -> {float(value):.4g}"] = {**base, name: float(value)}
    return out


def capacity_run(job) -> tuple:
    """(label, width, per-seed flow rates [1/s]) of one variant at one exit width."""
    label, candidate, width, seeds, n_pedestrians = job
    name = run_name(width)
    options = {**scene_options("validated", name), "n_pedestrians": n_pedestrians}
    r = predict(name, candidate_params(candidate), seeds=seeds, dt=VALIDATED_DT, scene_options=options)
    return label, width, [run["flow_rate"] for run in r["runs"]]


def shape(rates: dict, widths: list) -> tuple:
    """(c, J(b_mid)/J(b_max)) of {width: J} for the three ``widths`` (module docstring)."""
    lo, mid, hi = (rates[w] for w in widths)
    return (mid - lo) / (hi - lo), mid / hi


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--step", type=float, default=0.15, help="the move in the search's unit cube")
    parser.add_argument("--widths", nargs=3, type=float, default=[0.7, 1.2, 1.8], help="narrowest, middle, widest exit [m]")
    parser.add_argument("--n-pedestrians", type=int, default=260)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--workers", type=int, default=1, help="processes (one variant at one width each)")
    parser.add_argument("--out", type=Path, default=Path("docs/validation/capacity_shape.json"))
    parser.add_argument("--extra", nargs="*", default=[], metavar="NAME=VALUE", help="a variant with one coordinate set")
    parser.add_argument("--no-steps", action="store_true", help="only the published set and the --extra variants")
    args = parser.parse_args(argv)
    widths = sorted(args.widths)
    cases = variants(args.step)
    if args.no_steps:
        cases = {"validated": cases["validated"]}
    cases.update(extra_variants(args.extra))
    jobs = [(label, candidate, w, tuple(args.seeds), args.n_pedestrians) for label, candidate in cases.items() for w in widths]
    found: dict = {}
    with ProcessPoolExecutor(max(1, args.workers)) as pool:
        for label, width, rates in pool.map(capacity_run, jobs):
            found.setdefault(label, {})[width] = rates
            print(f"{label}: J({width:g}) = {', '.join(f'{r:.2f}' for r in rates)}", flush=True)
    rows = []
    for label in cases:
        per_seed = [shape({w: found[label][w][s] for w in widths}, widths) for s in range(len(args.seeds))]
        mean = {w: float(np.mean(found[label][w])) for w in widths}
        c, ratio = shape(mean, widths)
        cs = [p[0] for p in per_seed]
        rows.append({"variant": label, "candidate": cases[label], "flow_rate": {f"{w:g}": found[label][w] for w in widths},
                     "c": c, "c_per_seed": cs, "ratio": ratio})
    people = None
    if all(w in PACKAGED for w in widths):
        rates = {w: measured(PACKAGED[w])["flow_rate"] for w in widths}
        c, ratio = shape(rates, widths)
        people = {"flow_rate": {f"{w:g}": rates[w] for w in widths}, "c": c, "ratio": ratio}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(json_safe({"step": args.step, "widths": widths, "n_pedestrians": args.n_pedestrians,
                                              "seeds": args.seeds, "dt": VALIDATED_DT, "people": people, "rows": rows}),
                                   indent=1))
    b = [f"{w:g}" for w in widths]
    lines = [f"| variant | J({b[0]}) | J({b[1]}) | J({b[2]}) [1/s] | c | c per seed | J({b[1]}) / J({b[2]}) |",
             "|---|---|---|---|---|---|---|"]
    if people:
        r = people["flow_rate"]
        lines.append(f"| people (packaged runs) | {r[b[0]]:.2f} | {r[b[1]]:.2f} | {r[b[2]]:.2f} | {people['c']:.2f} | | "
                     f"{people['ratio']:.2f} |")
    for row in rows:
        j = {k: float(np.mean(v)) for k, v in row["flow_rate"].items()}
        lines.append(f"| {row['variant']} | {j[b[0]]:.2f} | {j[b[1]]:.2f} | {j[b[2]]:.2f} | {row['c']:.2f} | "
                     f"{' / '.join(f'{x:.2f}' for x in row['c_per_seed'])} | {row['ratio']:.2f} |")
    print_table(lines, args.out.with_suffix(".md"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
