"""How close people and the model pass the jambs of the corridor's openings (docs/validation.md, "The openings' jambs").

    python baselines/opening_clearance.py [--runs uo-180-180-070] [--sets validated] [--seeds 0 1]
        [--opening-depth D ...] [--out docs/validation/clearance.md]

For each run: the clearance of every crossing of the opening (:func:`sfm_env.validation.analysis.opening_clearances`:
the distance to the nearer edge where a pedestrian crosses the opening's line), its 1, 5 and 50 % quantiles,
measured (tracked heads) and simulated (body centres) with each set; ``--opening-depth`` adds rows of the
set with those jamb depths (0: thin walls). Default run: the exit of uo-180-180-070 (a fit run). An entrance
is measured 0.1 m past its line, where the camera's view starts; there the data hold too few crossings
(13 of uo-050-180-180's 61) to say much.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from sfm_env.scenarios.experiments import BUFFER_END, CORRIDOR_HALF_LENGTH, CORRIDOR_WIDTH
from sfm_env.validation.analysis import load_measured, opening_clearances
from sfm_env.validation.experiments import experiment
from sfm_env.validation.predict import resolve_set, simulate

from _common import print_table

QUANTILES = (0.01, 0.05, 0.5)
#: the entrance's crossings are taken this far past its wall line [m]: the camera's view starts at the line
#: (people are first seen at y < 7.97 m)
ENTRANCE_LINE_OFFSET = 0.1


def opening(name: str) -> tuple:
    """``(y, (x_left, x_right), label)`` of the run's narrower opening (the exit where it is narrower)."""
    options = experiment(name).scene_options
    c = 0.5 * CORRIDOR_WIDTH
    if options["exit"] < options["entrance"]:
        return -CORRIDOR_HALF_LENGTH, (c - options["exit"] / 2, c + options["exit"] / 2), f"exit {options['exit']} m"
    return (BUFFER_END - ENTRANCE_LINE_OFFSET, (c - options["entrance"] / 2, c + options["entrance"] / 2),
            f"entrance {options['entrance']} m (at {ENTRANCE_LINE_OFFSET} m past it)")


def row(label: str, clearances: np.ndarray) -> str:
    q = np.quantile(clearances, QUANTILES)
    return f"| {label} | {len(clearances)} | " + " | ".join(f"{v:.3f}" for v in q) + " |"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", default=["uo-180-180-070"])
    parser.add_argument("--sets", nargs="+", default=["validated"])
    parser.add_argument("--opening-depth", nargs="*", type=float, default=[])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    lines = ["| run, opening | who | crossings | clearance 1 % [m] | 5 % | median |", "|---|---|---|---|---|---|"]
    for name in args.runs:
        exp = experiment(name)
        y, edges, where = opening(name)
        lines.append(row(f"{name}, {where} | people (heads)", opening_clearances(load_measured(exp), y, edges)))
        variants = [(s, None) for s in args.sets] + [("validated", d) for d in args.opening_depth]
        for set_name, depth in variants:
            params, dt, options = resolve_set(name, set_name, None, None)
            if depth is not None:
                options = {**options, "opening_depth": depth}
            label = set_name + ("" if depth is None else f", opening_depth {depth:g} m")
            values = np.concatenate([opening_clearances(simulate(exp, params, seed=s, dt=dt, scene_options=options)
                                                        .trajectory, y, edges) for s in args.seeds])
            lines.append(row(f"{name}, {where} | {label} (centres, R = {params.radius:.3f} m)", values))
            print(lines[-1], flush=True)
    print_table(lines, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
