"""Paper Fig. pbc_vs_vd_multi_kn: blocking-cluster probability vs v_d per k_n, re-injection bottleneck.

Solid: the default definition (`blocking_cluster`: an arch whose end members touch the jambs within
0.92 m = two body diameters of the door edges). Dashed (same colours): any contact with the door wall
counts (whole 9.54 m wall on each side). The run's recorded trajectories also give the blocking
probability for 0.46 m and 1.84 m jambs (one and four body diameters: printed, the sensitivity check).

Claims: "The blocking clusters become more probable for high desired velocity"; "increasing the body
stiffness reduces the blocking cluster probability for any fixed value of v_d".

    python baselines/fig_blocking.py --quick    # v_d {2, 6, 10} x k_n {0, 1.2e5, 1.2e6}, 40 s, sampled every 1 s
    python baselines/fig_blocking.py --medium   # v_d {2, 4, 6, 8, 10}, 2 seeds, 120 s, sampled every 2 s from 20 s
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import (label_axes, KN_PAPER, STATIONARY_KN, STATIONARY_VD, grouped, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure, stationary_bottleneck_sweep, stationary_estimate, sweep_dir)

from sfm_env import SFMParams  # noqa: E402
from sfm_env.analysis import blocking_cluster  # noqa: E402
from sfm_env.scenarios import bottleneck  # noqa: E402
from sfm_env.trajectories import read_trajectories  # noqa: E402


SENSITIVITY_JAMBS = (0.46, 1.84)  # [m]: one and four body diameters
DOOR = bottleneck(n_pedestrians=1).features["door"]  # the door the scene declares


def blocking_with_jambs(args, row, *, jamb_length: float) -> float:
    """Blocking probability recomputed from the run's recorded trajectory, at the run's sampling
    instants, with jambs ``jamb_length`` [m] long."""
    frames, frame_rate = read_trajectories(sweep_dir(args, "stationary_bottleneck") / "trajectories"
                                           / f"{row['run_id']}.txt")
    times = np.arange(row["t_stationary"], row["duration"] + 1e-9, row["sample_interval"])
    blocked = []
    for t in times:
        x = frames[frames[:, 1] == round(t * frame_rate)][:, 2:]
        blocked.append(blocking_cluster(positions=x, radii=SFMParams().radius, door=DOOR.gap, room_normal=DOOR.into_room,
                                        jamb_length=jamb_length) is not None)
    return float(np.mean(blocked))


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    k_n = STATIONARY_KN[args.mode]
    stationary_estimate("blocking probability", runs=len(KN_PAPER) * len(STATIONARY_VD["full"]) * 10)
    rows = stationary_bottleneck_sweep(args, {"desired_speed": STATIONARY_VD[args.mode], "k_n": k_n})
    fig, (ax,) = new_figure()
    plot_series(ax, rows, by="k_n", x="desired_speed", y="blocking_probability", label=kn_label)
    grouped_outflow = grouped(rows, by="k_n", x="desired_speed", y="outflow")
    for k_n_value, (vd, mean, _, _) in grouped_outflow.items():
        print(f"  outflow (p/s) vs v_d at k_n = {k_n_value:g}: " + ", ".join(f"{a:g}: {m:.3g}" for a, m in zip(vd, mean)))
    for index, (k_n_value, (vd, mean, _, _)) in enumerate(
            grouped(rows, by="k_n", x="desired_speed", y="blocking_probability_whole_wall").items()):
        print(f"  blocking probability (whole wall) vs v_d at k_n = {k_n_value:g}: "
              + ", ".join(f"{a:g}: {b:.3g}" for a, b in zip(vd, mean)))
        ax.plot(vd, mean, linestyle="--", marker="x", color=f"C{index}")  # same colour as the solid curve
    for jamb_length in SENSITIVITY_JAMBS:
        recomputed = {}
        for row in rows:
            if not row["error"]:
                recomputed.setdefault(row["k_n"], {}).setdefault(row["desired_speed"], []).append(
                    blocking_with_jambs(args, row, jamb_length=jamb_length))
        for k_n_value, series in sorted(recomputed.items()):
            print(f"  blocking probability (jambs {jamb_length} m) vs v_d at k_n = {k_n_value:g}: "
                  + ", ".join(f"{v:g}: {np.mean(series[v]):.3g}" for v in sorted(series)))
    ax.set_ylim(-0.02, 1.02)
    label_axes(ax, xlabel="desired speed $v_d$ (m/s)", ylabel="blocking probability",
               title=f"0.92 m jambs (solid), whole wall (dashed) [{args.tag}]")
    save_figure(args, fig, "blocking_probability_vs_vd")
    return rows


if __name__ == "__main__":
    main()
