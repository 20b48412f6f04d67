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

A second table: how close they walk to the **walls**, the distance from a position in the same region and
frames to the nearer corridor wall (x = 0 or 1.8 m), its 1 / 5 / 10 / 25 / 50 % quantiles and the fraction
of positions within 0.25 m (the walls' own force, ``wall_A_factor`` / ``wall_B_factor``, sets it; so does
the width the crowd uses of the corridor). ``--walls-out`` writes it.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sfm_env.validation.analysis import load_measured
from sfm_env.validation.experiments import experiment
from sfm_env.validation.predict import simulate

from _common import print_table
from _compare import comparison_parser, model_variants

QUANTILES = (0.01, 0.05, 0.25)
WALL_QUANTILES = (0.01, 0.05, 0.10, 0.25, 0.50)
NEAR_WALL = 0.25  # [m]
REACH = 0.8  # [m]
CLASS_ANGLE = 30.0  # [deg]
REGION = ((0.0, 1.8), (-3.0, 3.0))  # the corridor [m]
FRAME_STRIDE = 5
CLASSES = ("ahead/behind", "beside", "diagonal")


def neighbour_distances(traj) -> dict:
    """{class: distances [m]} of the pairs within :data:`REACH` in :data:`REGION`, every
    :data:`FRAME_STRIDE`-th frame (module docstring)."""
    from scipy.spatial import cKDTree

    d = in_region(traj)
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


def in_region(traj):
    """The positions of ``traj`` inside :data:`REGION`, every :data:`FRAME_STRIDE`-th frame (a DataFrame)."""
    (x0, x1), (y0, y1) = REGION
    d = traj.data
    d = d[(d.x > x0) & (d.x < x1) & (d.y > y0) & (d.y < y1)]
    return d[d.frame % FRAME_STRIDE == 0]


def wall_distances(traj) -> np.ndarray:
    """Distances [m] from the positions of :func:`in_region` to the nearer corridor wall (x = 0 or x = 1.8 m)."""
    (x0, x1), _ = REGION
    x = in_region(traj).x.to_numpy()
    return np.minimum(x - x0, x1 - x)


def wall_row(label: str, distances: np.ndarray) -> str:
    q = np.quantile(distances, WALL_QUANTILES) if distances.size else [np.nan] * len(WALL_QUANTILES)
    near = float(np.mean(distances < NEAR_WALL)) if distances.size else np.nan
    return f"| {label} | " + " / ".join(f"{v:.2f}" for v in q) + f" | {100 * near:.1f} % | {distances.size} |"


def row(label: str, distances: dict) -> str:
    cells = []
    for c in CLASSES:
        q = np.quantile(distances[c], QUANTILES) if distances[c].size else [np.nan] * len(QUANTILES)
        cells.append(" / ".join(f"{v:.2f}" for v in q))
    return f"| {label} | " + " | ".join(cells) + f" | {sum(v.size for v in distances.values())} |"


def main(argv=None) -> int:
    parser = comparison_parser(__doc__)
    parser.add_argument("--walls-out", type=Path, default=None, help="where to write the walls' table")
    args = parser.parse_args(argv)
    q = " / ".join(f"{100 * v:g} %" for v in QUANTILES)
    lines = [f"| run, who | ahead/behind {q} [m] | beside | diagonal | pairs |", "|---|---|---|---|---|"]
    wq = " / ".join(f"{100 * v:g} %" for v in WALL_QUANTILES)
    walls = [f"| run, who | distance to the nearer wall, {wq} [m] | within {NEAR_WALL:g} m | positions |",
             "|---|---|---|---|"]
    for name in args.runs:
        exp = experiment(name)
        people = load_measured(exp)
        lines.append(row(f"{name}, people (heads)", neighbour_distances(people)))
        walls.append(wall_row(f"{name}, people (heads)", wall_distances(people)))
        for label, params, dt, options in model_variants(name, args):
            runs = [simulate(exp, params, seed=s, dt=dt, scene_options=options).trajectory for s in args.seeds]
            found = [neighbour_distances(traj) for traj in runs]
            merged = {c: np.concatenate([f[c] for f in found]) for c in CLASSES}
            lines.append(row(f"{name}, {label} (centres)", merged))
            walls.append(wall_row(f"{name}, {label} (centres)", np.concatenate([wall_distances(t) for t in runs])))
            print(lines[-1], flush=True)
    print_table(lines, args.out)
    print_table(walls, args.walls_out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
