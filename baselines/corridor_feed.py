"""How the crowd reaches the corridor: a free stream (people) or a queue at its mouth (docs/validation.md,
"What still misses", 1).

    python baselines/corridor_feed.py [--runs uo-180-180-180 uo-180-180-070] [--sets validated] [--seeds 0 1]
        [--parameters NAME=VALUE ...] [--out docs/validation/corridor_feed.md]

For each run, in the steady state (the experiment's frames for people, the analysis's rule for the model:
:func:`sfm_env.validation.analysis.steady_frames` on the measurement line), the mean density N / area
[1/m^2] and the mean walking speed along the corridor, -dy/dt over :data:`SPEED_FRAMES` frames [m/s], in
:data:`REGIONS`: the buffer between the entrance (y = 8 m) and the corridor's mouth (y = 4 m) in the
corridor's band x in [0, 1.8] m and beside it, and the corridor's head. A corridor fed by a free stream
has about the corridor's own density and speed in the buffer's band and nobody beside it; one fed by a
queue at its mouth has a dense, slow buffer filled to its sides (then the flow into the corridor is the
mouth's capacity, not the arrivals). Default runs: two fit runs. ``--parameters`` adds a row of the first
set with fields changed.
"""
from __future__ import annotations

import numpy as np

from sfm_env.validation.analysis import geometry, line_crossings, load_measured, steady_frames
from sfm_env.validation.experiments import experiment
from sfm_env.validation.predict import simulate

from _common import print_table
from _compare import comparison_parser, model_variants

#: (label, (x0, x1), (y0, y1)) [m]
REGIONS = (("buffer, the corridor's band", (0.0, 1.8), (4.0, 8.0)),
           ("buffer, beside the band", ((-1.0, 0.0), (1.8, 2.8)), (4.0, 8.0)),
           ("corridor's head", (0.0, 1.8), (2.0, 4.0)))
SPEED_FRAMES = 5


def _inside(d, xs, ys):
    spans = xs if isinstance(xs[0], tuple) else (xs,)
    x_in = np.zeros(len(d), dtype=bool)
    for x0, x1 in spans:
        x_in |= (d.x > x0).to_numpy() & (d.x < x1).to_numpy()
    return x_in & (d.y > ys[0]).to_numpy() & (d.y < ys[1]).to_numpy()


def _area(xs, ys) -> float:
    spans = xs if isinstance(xs[0], tuple) else (xs,)
    return sum(x1 - x0 for x0, x1 in spans) * (ys[1] - ys[0])


def feed(traj, frames: tuple) -> dict:
    """{region label: (density [1/m^2], speed along -y [m/s])} over the frames ``frames`` (first, last)."""
    d = traj.data.sort_values(["id", "frame"]).reset_index(drop=True)
    dy = d.groupby("id").y.diff(SPEED_FRAMES)
    dframe = d.groupby("id").frame.diff(SPEED_FRAMES)
    d = d.assign(speed=-dy / dframe * traj.frame_rate)
    d = d[d.frame.between(*frames)]
    n_frames = frames[1] - frames[0] + 1
    out = {}
    for label, xs, ys in REGIONS:
        inside = d[_inside(d, xs, ys)]
        out[label] = (len(inside) / n_frames / _area(xs, ys), float(np.nanmean(inside.speed)) if len(inside) else np.nan)
    return out


def row(label: str, values: dict) -> str:
    return f"| {label} | " + " | ".join(f"{rho:.2f} / {v:.2f}" for rho, v in values.values()) + " |"


def main(argv=None) -> int:
    args = comparison_parser(__doc__).parse_args(argv)
    lines = ["| run, who | " + " | ".join(f"{label}: density [1/m²] / speed [m/s]" for label, *_ in REGIONS) + " |",
             "|---|" + "---|" * len(REGIONS)]
    for name in args.runs:
        exp = experiment(name)
        people = load_measured(exp)
        line = geometry(exp)[2]  # the measurement line
        frames = exp.steady_frames or steady_frames(line_crossings(people, line))
        lines.append(row(f"{name}, people", feed(people, frames)))
        for label, params, dt, options in model_variants(name, args):
            found = []
            for seed in args.seeds:
                traj = simulate(exp, params, seed=seed, dt=dt, scene_options=options).trajectory
                found.append(feed(traj, steady_frames(line_crossings(traj, line))))
            mean = {k: tuple(float(np.mean([f[k][i] for f in found])) for i in range(2)) for k in found[0]}
            lines.append(row(f"{name}, {label} (seeds {', '.join(map(str, args.seeds))})", mean))
            print(lines[-1], flush=True)
    print_table(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
