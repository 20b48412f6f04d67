"""How many leave through the door wall, and what they do to the evacuation time (docs/reproduction.md §1).

With the authors' door wall (``bottleneck(door_wall="exit")``) a pedestrian the crowd pushes through the door
wall is counted out where it crosses x = 20 m, as the authors' code (which counted by x) did. This script
runs the soft crowds at the paper's step and books every exit by where it crossed: *through the gap* (centre
within R of the 0.92 m gap) or *through the wall*. Printed per run and as mean ± std/sqrt(n):

* ``t_e``: the evacuation time (180 of 225 out, either way; the reproduction's number);
* ``through wall``: how many of the first 180 left through the wall, and the first such time;
* ``t_gap``: the time the 180th pedestrian passed *through the gap* (a bound on what t_e would be if the
  door wall held and everything else were unchanged: the pushed-through ones still relieve the crowd).

    python baselines/push_throughs.py                        # k_n = 0, v_d = 10, seeds 0-9, dt = 1e-4, ~6 min
    python baselines/push_throughs.py --desired-speed 7 8 9 10 --seeds 3
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np

from _common import ensure_importable

ensure_importable()

from sfm_env import SFMParams, Simulator  # noqa: E402
from sfm_env.analysis.evacuation import evacuated_needed  # noqa: E402
from sfm_env.scenarios import bottleneck  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "sweeps" / "push-throughs" / "results.csv"
NEEDED = evacuated_needed(n_pedestrians=225, fraction=0.8)  # 180: the evacuation time's count
BOOKING_INTERVAL = 0.01  # [s] exits are booked by the centre's y at the end of each such interval


def exits_by_route(*, desired_speed: float, k_n: float, seed: int, dt: float = 1e-4, t_max: float = 300.0):
    """(exit times [s], through the gap? bool) of the first exits of one evacuation, in order of exit."""
    params = SFMParams(desired_speed=desired_speed, k_n=k_n)
    sim = Simulator(bottleneck(params=params, seed=seed, door_wall="exit"), dt=dt)
    door = sim.scene.features["door"]
    booked = np.zeros(sim.n_pedestrians, bool)
    times, through_gap = [], []
    half_gap = door.width / 2.0 + params.radius
    while sim.n_evacuated < sim.n_pedestrians and sim.time < t_max and through_gap.count(True) < NEEDED:
        sim.run(BOOKING_INTERVAL)
        new = np.flatnonzero(np.isfinite(sim.exit_times) & ~booked)
        for i in new[np.argsort(sim.exit_times[new])]:
            times.append(float(sim.exit_times[i]))
            through_gap.append(bool(abs(sim.positions[i, 1] - door.centre[1]) <= half_gap))  # the door wall is x = 20
        booked[new] = True
    return np.asarray(times), np.asarray(through_gap)


def summarise(times: np.ndarray, through_gap: np.ndarray) -> dict:
    wall = ~through_gap[:NEEDED]
    gap_times = times[through_gap]
    return {"t_e": float(times[NEEDED - 1]) if times.size >= NEEDED else math.inf,
            "through_wall": int(wall.sum()),
            "first_through_wall": float(times[:NEEDED][wall][0]) if wall.any() else math.nan,
            "t_gap": float(gap_times[NEEDED - 1]) if gap_times.size >= NEEDED else math.inf}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--desired-speed", type=float, nargs="+", default=[10.0])
    ap.add_argument("--k-n", type=float, default=0.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--dt", type=float, default=1e-4)
    ap.add_argument("--out", type=Path, default=OUT, help="the per-run table (rows of other settings are kept)")
    args = ap.parse_args(argv)
    results = {}
    for v_d in args.desired_speed:
        rows = []
        for seed in range(args.seeds):
            r = summarise(*exits_by_route(desired_speed=v_d, k_n=args.k_n, seed=seed, dt=args.dt))
            rows.append(r)
            _save(args.out, {"k_n": args.k_n, "desired_speed": v_d, "seed": seed, "dt": args.dt, **r})
            print(f"k_n {args.k_n:g} v_d {v_d:g} seed {seed}: t_e {r['t_e']:.2f} s, {r['through_wall']} of the first "
                  f"{NEEDED} through the wall (first at {r['first_through_wall']:.2f} s), t_gap {r['t_gap']:.2f} s",
                  flush=True)

        def stat(key):
            v = np.asarray([r[key] for r in rows], float)
            v = v[np.isfinite(v)]
            return f"{v.mean():.1f} ± {v.std(ddof=1) / math.sqrt(v.size):.1f}" if v.size > 1 else f"{v.mean():.1f}"

        print(f"| {args.k_n:g} | {v_d:g} | {len(rows)} | {stat('t_e')} | {stat('through_wall')} | {stat('t_gap')} |")
        results[v_d] = rows
    return results


def _save(path: Path, row: dict) -> None:
    """Add (or replace: same k_n, v_d, seed, dt) one run's row in the table at ``path``."""
    key = ("k_n", "desired_speed", "seed", "dt")
    rows = []
    if path.exists():
        with open(path, newline="") as f:
            rows = [r for r in csv.DictReader(f) if tuple(float(r[k]) for k in key) != tuple(float(row[k]) for k in key)]
    rows.append(row)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(row))
        writer.writeheader()
        writer.writerows(rows)


if __name__ == "__main__":
    main()
