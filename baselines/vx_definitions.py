"""Which averaging gives the paper's bottleneck <v_x> (paper Fig. kn_vs_vx_bottleneck)? Candidates side by side.

Our ``mean_vx`` (``sfm_env.measure.stationary_bottleneck_run``) is <(1/N) sum_i v_x,i> over all N = 225
pedestrians of the re-injection room, sampled every 5 s from t = 20 s; it is ~2.7x the paper's at every
(k_n, v_d) while the ratio between k_n = 0 and 1.2e6 matches (docs/reproduction.md §2). From the same
snapshots this script computes the candidate averagings a reader could take for "the mean velocity of the
whole crowd", each over the same snapshots:

* ``room``        all pedestrians (ours);
* ``median``      the median of v_x instead of the mean;
* ``in_contact``  only pedestrians touching someone (degree >= 1 of the contact network);
* ``giant``       only the largest contact cluster;
* ``bulk_<r>``    only pedestrians within r m of the door centre (r = 3, 5, 7 m), i.e. the crowd in front
                  of the door, without the re-injected walkers crossing the empty rear of the room;
* ``not_fresh``   all but the pedestrians re-injected less than 5 s ago;
* ``wrapped_5s``  the displacement over the 5 s sampling interval divided by 5 s, from stored (wrapped)
                  positions, so that a re-injection counts as a jump of ~-18 m (a post-processing of
                  positions recorded without unwrapping);

and ``outflow`` (door crossings per second) for the continuity check N_set <v_x>_set = J L_set.

    python baselines/vx_definitions.py                  # k_n {0, 1.2e5, 1.2e6} x v_d {2, 6, 10}, 1 seed, 200 s
    python baselines/vx_definitions.py --seeds 2 --duration 200   # what docs/reproduction.md §2 reports (~15 min)
    python baselines/vx_definitions.py --seeds 2 --report          # the table of the runs in results.csv

``bulk_7`` is what ``stationary_bottleneck_run(near_door_radius=7.0)`` returns as ``mean_vx_near_door``.

Time steps as the full-mode re-injection sweep (docs/reproduction.md, "Time steps of the full mode"):
dt = 1e-4 for k_n < 1.2e5, 1 ms with skin "auto" above; the authors' door wall (``door_wall="exit"``: a
pedestrian the crowd pushes through it is counted out and re-injected, as at v_d = 10 for k_n = 0). Results: ``docs/sweeps/vx-definitions/results.csv``
(one row per run; a rerun skips the runs already there).
"""
from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

from _common import ensure_importable

ensure_importable()

import networkx as nx  # noqa: E402
import numpy as np  # noqa: E402

from _common import STIFF_K_N  # noqa: E402
from sfm_env.analysis import contact_graph, mean_velocity_x, within_radius  # noqa: E402
from sfm_env.measure import _sample_times, model_parameters  # noqa: E402
from sfm_env.scenarios.registry import build_scene  # noqa: E402
from sfm_env.simulator import Simulator  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "docs" / "sweeps" / "vx-definitions" / "results.csv"
BULK_RADII = (3.0, 5.0, 7.0)  # [m] half-discs around the door centre
DEFINITIONS = ["room", "median", "in_contact", "giant", *[f"bulk_{r:g}" for r in BULK_RADII], "not_fresh",
               "wrapped_5s"]


def snapshot_averages(*, positions, velocities, radii, door_centre, fresh, previous_x, interval) -> dict:
    """Each candidate <v_x> [m/s] of one snapshot, and the number of pedestrians it averages (``n_<name>``)."""
    vx = velocities[:, 0]
    graph = contact_graph(positions=positions, radii=radii)
    degree = np.array([graph.degree(k) for k in range(len(vx))])
    giant = max(nx.connected_components(graph), key=len)
    sets = {"room": np.ones(len(vx), bool), "in_contact": degree > 0,
            "giant": np.isin(np.arange(len(vx)), list(giant)) if len(giant) > 1 else np.zeros(len(vx), bool),
            **{f"bulk_{r:g}": within_radius(positions=positions, centre=door_centre, radius=r) for r in BULK_RADII},
            "not_fresh": ~fresh}
    out = {name: mean_velocity_x(velocities=velocities, mask=chosen) for name, chosen in sets.items()}
    out.update({f"n_{name}": int(chosen.sum()) for name, chosen in sets.items()})
    out["median"] = float(np.median(vx))
    out["wrapped_5s"] = float(((positions[:, 0] - previous_x) / interval).mean()) if previous_x is not None else float("nan")
    return out


def run(*, k_n: float, desired_speed: float, seed: int, duration: float, t_stationary: float = 20.0,
        sample_interval: float = 5.0) -> dict:
    dt, skin = (1e-4, None) if k_n < STIFF_K_N else (1e-3, "auto")  # as the full-mode re-injection sweep
    scene = build_scene("bottleneck", params=model_parameters(desired_speed=desired_speed, k_n=k_n, k_t=2.4e5),
                        seed=seed, reinject=True, door_wall="exit")
    door_centre = scene.features["door"].centre
    sim = Simulator(scene, dt=dt, skin=skin)
    times = _sample_times(t_stationary=t_stationary, duration=duration, sample_interval=sample_interval)
    samples, previous_x, crossings_at_start = [], None, None
    for t in times:
        sim.run(max(t - sim.time, 0.0))
        if crossings_at_start is None:
            crossings_at_start = sim.n_evacuated
        positions, velocities = sim.positions.copy(), sim.velocities.copy()
        last_crossing = sim.exit_times  # [s] each pedestrian's latest door crossing (= its re-injection)
        fresh = np.isfinite(last_crossing) & (sim.time - last_crossing < sample_interval)
        samples.append(snapshot_averages(positions=positions, velocities=velocities, radii=sim.radii,
                                         door_centre=door_centre, fresh=fresh, previous_x=previous_x,
                                         interval=sample_interval))
        previous_x = positions[:, 0].copy()
    row = {"k_n": k_n, "desired_speed": desired_speed, "seed": seed, "duration": duration, "dt": dt,
           "outflow": (sim.n_evacuated - crossings_at_start) / (times[-1] - times[0])}
    for key in samples[0]:
        row[key] = float(np.nanmean([s[key] for s in samples]))
    return row


def read_rows(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def report(rows: list[dict]) -> None:
    print("ratio room / candidate (the paper's figure is ~1/2.7 of ours at every point):")
    print("| k_n | v_d | seeds | room <v_x> | J (p/s) | N <v_x>/J | " + " | ".join(DEFINITIONS[1:]) + " |")
    keys = sorted({(r["k_n"], r["desired_speed"]) for r in rows})
    for key in keys:
        runs = [r for r in rows if (r["k_n"], r["desired_speed"]) == key]
        mean = {d: np.mean([r[d] for r in runs]) for d in DEFINITIONS}
        J = np.mean([r["outflow"] for r in runs])
        ratios = " | ".join(f"{mean['room'] / mean[d]:.2f}" if mean[d] else "-" for d in DEFINITIONS[1:])
        print(f"| {key[0]:g} | {key[1]:g} | {len(runs)} | {mean['room']:.3f} | {J:.2f} | "
              f"{225 * mean['room'] / J:.1f} m | {ratios} |")
    print("mean pedestrians per set: " + ", ".join(
        f"{d}: {np.mean([r['n_' + d] for r in rows]):.0f}" for d in DEFINITIONS if "n_" + d in rows[0]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k-n", type=float, nargs="+", default=[0.0, 1.2e5, 1.2e6])
    ap.add_argument("--vd", type=float, nargs="+", default=[2.0, 6.0, 10.0])
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--report", action="store_true", help="only print the table of the runs already done")
    args = ap.parse_args(argv)
    rows = read_rows(args.out)
    if not args.report:
        done = {(r["k_n"], r["desired_speed"], r["seed"], r["duration"]) for r in rows}
        for k_n in args.k_n:
            for v_d in args.vd:
                for seed in range(args.seeds):
                    if (k_n, v_d, seed, args.duration) in done:
                        continue
                    row = run(k_n=k_n, desired_speed=v_d, seed=seed, duration=args.duration)
                    print(f"k_n {k_n:g} v_d {v_d:g} seed {seed}: " + ", ".join(
                        f"{d} {row[d]:.3f}" for d in DEFINITIONS), flush=True)
                    rows.append(row)
                    args.out.parent.mkdir(parents=True, exist_ok=True)
                    with open(args.out, "w", newline="") as f:
                        w = csv.DictWriter(f, fieldnames=list(rows[0]))
                        w.writeheader()
                        w.writerows(rows)
    report([r for r in rows if r["duration"] == args.duration])


if __name__ == "__main__":
    main()
