"""The corridor's exit capacity against its width, model and people (docs/validation.md, "What still misses", 1).

    python baselines/exit_capacity.py [--widths 0.7 0.95 1.2 1.5 1.8] [--n-pedestrians 260] [--sets validated]
        [--seeds 0 1] [--out docs/validation/exit_capacity.md]

Each width runs ``uo-180-180-<exit>`` (entrance 1.8 m) with ``--n-pedestrians`` (more than any run of the
series holds, so the exit, not the supply, sets the flow where it can) and reports the flow rate J [1/s]
at the corridor's measurement line, its density and speed (:func:`sfm_env.validation.predict.predict`, the set's
own step); the packaged runs' measured values are printed beside (people: 148-220 pedestrians).
"""
from __future__ import annotations

import argparse
from pathlib import Path

from sfm_env.validation.predict import measured, predict, resolve_set

from _common import print_table

PACKAGED = {0.7: "uo-180-180-070", 1.2: "uo-180-180-120", 1.8: "uo-180-180-180"}


def run_name(width: float) -> str:
    """The corridor run with a 1.8 m entrance and an exit ``width`` [m] wide: ``uo-180-180-<cm>``."""
    return f"uo-180-180-{round(100 * width):03d}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--widths", nargs="+", type=float, default=[0.7, 0.95, 1.2, 1.5, 1.8])
    parser.add_argument("--n-pedestrians", type=int, default=260)
    parser.add_argument("--sets", nargs="+", default=["validated"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    lines = ["| exit [m] | who | J [1/s] | J / exit width [1/(m s)] | density [1/m²] | speed [m/s] |",
             "|---|---|---|---|---|---|"]
    for width in args.widths:
        name = run_name(width)
        if width in PACKAGED:
            m = measured(PACKAGED[width])
            lines.append(f"| {width:g} | people ({PACKAGED[width]}) | {m['flow_rate']:.2f} | {m['flow_rate'] / width:.2f} | "
                         f"{m['density']:.2f} | {m['speed']:.2f} |")
        for set_name in args.sets:
            params, dt, options = resolve_set(name, set_name, None, None)
            r = predict(name, params, seeds=args.seeds, dt=dt, scene_options={**options, "n_pedestrians": args.n_pedestrians})
            lines.append(f"| {width:g} | {set_name}, {args.n_pedestrians} pedestrians | {r['flow_rate']:.2f} | "
                         f"{r['flow_rate'] / width:.2f} | {r['density']:.2f} | {r['speed']:.2f} |")
            print(lines[-1], flush=True)
    print_table(lines, args.out)
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
