"""How close neighbours walk, people and the model (docs/validation.md, "The fluctuation force").

    python baselines/neighbour_distances.py [--runs uo-180-180-180 uo-180-180-070] [--sets validated]
        [--seeds 0 1] [--parameters NAME=VALUE ...] [--out docs/validation/neighbours.md]

For each run: every pair of pedestrians within 0.8 m of each other inside the corridor (x in [0, 1.8] m,
y in [-3, 3] m), every 5th frame, sorted by the direction between them against the walking direction
(-y): **ahead/behind** within 30 degrees of it, **beside** within 30 degrees of the normal, the rest
diagonal; the 1, 5 and 25 % quantiles of the distance in each class. Measured: tracked heads; the
model: body centres. A crowd that keeps its neighbours at one distance (a crystal) has high low
quantiles; a fluid, where neighbours come close and leave gaps, low ones. ``--parameters`` adds a row
of the first set with fields changed (e.g. ``fluctuation=0``). Default runs: two fit runs.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sfm_env.validation.analysis import load_measured
from sfm_env.validation.experiments import experiment
from sfm_env.validation.predict import resolve_set, simulate

from _common import print_table

QUANTILES = (0.01, 0.05, 0.25)
REACH = 0.8  # [m]
CLASS_ANGLE = 30.0  # [deg]
REGION = ((0.0, 1.8), (-3.0, 3.0))  # the corridor [m]
FRAME_STRIDE = 5
CLASSES = ("ahead/behind", "beside", "diagonal")


def neighbour_distances(traj) -> dict:
    """{class: distances [m]} of the pairs within :data:`REACH` in :data:`REGION`, every
    :data:`FRAME_STRIDE`-th frame (module docstring)."""
    from scipy.spatial import cKDTree

    (x0, x1), (y0, y1) = REGION
    d = traj.data
    d = d[(d.x > x0) & (d.x < x1) & (d.y > y0) & (d.y < y1)]
    d = d[d.frame % FRAME_STRIDE == 0]
    out = {c: [] for c in CLASSES}
    along, across = np.cos(np.radians(CLASS_ANGLE)), np.sin(np.radians(CLASS_ANGLE))
    for _, group in d.groupby("frame"):
        p = group[["x", "y"]].to_numpy()
        if len(p) < 2:
            continue
        pairs = cKDTree(p).query_pairs(REACH, output_type="ndarray")
        if not len(pairs):
            continue
        delta = p[pairs[:, 1]] - p[pairs[:, 0]]
        r = np.hypot(delta[:, 0], delta[:, 1])
        c = np.abs(delta[:, 1]) / r
        out["ahead/behind"].append(r[c > along])
        out["beside"].append(r[c < across])
        out["diagonal"].append(r[(c <= along) & (c >= across)])
    return {k: np.concatenate(v) if v else np.empty(0) for k, v in out.items()}


def row(label: str, distances: dict) -> str:
    cells = []
    for c in CLASSES:
        q = np.quantile(distances[c], QUANTILES) if distances[c].size else [np.nan] * len(QUANTILES)
        cells.append(" / ".join(f"{v:.2f}" for v in q))
    return f"| {label} | " + " | ".join(cells) + f" | {sum(v.size for v in distances.values())} |"


def parse_changes(items) -> dict:
    changes = {}
    for item in items:
        name, _, value = item.partition("=")
        changes[name] = float(value)
    return changes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", default=["uo-180-180-180", "uo-180-180-070"])
    parser.add_argument("--sets", nargs="+", default=["validated"])
    parser.add_argument("--parameters", nargs="*", default=[], metavar="NAME=VALUE")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    q = " / ".join(f"{100 * v:g} %" for v in QUANTILES)
    lines = [f"| run, who | ahead/behind {q} [m] | beside | diagonal | pairs |", "|---|---|---|---|---|"]
    changes = parse_changes(args.parameters)
    for name in args.runs:
        exp = experiment(name)
        lines.append(row(f"{name}, people (heads)", neighbour_distances(load_measured(exp))))
        variants = [(s, {}) for s in args.sets] + ([(args.sets[0], changes)] if changes else [])
        for set_name, change in variants:
            params, dt, options = resolve_set(name, set_name, None, None)
            params = params.replace(**change) if change else params
            found = [neighbour_distances(simulate(exp, params, seed=s, dt=dt, scene_options=options).trajectory)
                     for s in args.seeds]
            merged = {c: np.concatenate([f[c] for f in found]) for c in CLASSES}
            label = set_name + "".join(f", {k} = {v:g}" for k, v in change.items())
            lines.append(row(f"{name}, {label} (centres)", merged))
            print(lines[-1], flush=True)
    print_table(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
