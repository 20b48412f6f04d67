"""Paper Fig. pbc_vs_vd_multi_kn: blocking-cluster probability vs v_d per k_n, re-injection bottleneck.

Dashed (same colours): the same snapshots with the jambs cut to 0.5 m beside the gap (default: the whole
door wall, 9.54 m each side), to test how much the definition matters.

Claims: "The blocking clusters become more probable for high desired velocity"; "increasing the body
stiffness reduces the blocking cluster probability for any fixed value of v_d".

    python baselines/fig_blocking.py --quick   # v_d {2, 6, 10} x k_n {0, 1.2e5, 1.2e6}, sampled every 1 s
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import (label_axes, KN_PAPER, KN_QUICK, STATIONARY_VD, grouped, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure, stationary_bottleneck_sweep, stationary_estimate, sweep_dir)

from sfm_env import SFMParams  # noqa: E402
from sfm_env.analysis import blocking_cluster  # noqa: E402
from sfm_env.trajectories import read_trajectories  # noqa: E402


NEAR_DOOR_JAMB = 0.5  # [m]


def near_door_blocking(args, row, *, jamb_length: float) -> float:
    """Blocking probability recomputed from the run's recorded trajectory, at the run's sampling
    instants, with jambs only ``jamb_length`` long (an arch must touch the wall next to the gap)."""
    frames, frame_rate = read_trajectories(sweep_dir(args, "stationary_bottleneck") / "trajectories"
                                           / f"{row['run_id']}.txt")
    times = np.arange(row["t_stationary"], row["duration"] + 1e-9, row["sample_interval"])
    blocked = []
    for t in times:
        x = frames[frames[:, 1] == round(t * frame_rate)][:, 2:]
        blocked.append(blocking_cluster(positions=x, radii=SFMParams().radius, jamb_length=jamb_length) is not None)
    return float(np.mean(blocked))


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    k_n = KN_PAPER if args.mode == "full" else (KN_QUICK if args.mode == "quick" else [0.0, 1.2e6])
    stationary_estimate("blocking probability", runs=len(KN_PAPER) * len(STATIONARY_VD["full"]) * 10)
    rows = stationary_bottleneck_sweep(args, {"desired_speed": STATIONARY_VD[args.mode], "k_n": k_n})
    fig, (ax,) = new_figure()
    plot_series(ax, rows, by="k_n", x="desired_speed", y="blocking_probability", label=kn_label)
    grouped_outflow = grouped(rows, by="k_n", x="desired_speed", y="outflow")
    for k_n_value, (vd, mean, _, _) in grouped_outflow.items():
        print(f"  outflow (p/s) vs v_d at k_n = {k_n_value:g}: " + ", ".join(f"{a:g}: {m:.3g}" for a, m in zip(vd, mean)))
    near_door = {}
    for row in rows:  # the same snapshots with contacts counted only within 0.5 m of the door edges
        if not row["error"]:
            near_door.setdefault(row["k_n"], {}).setdefault(row["desired_speed"], []).append(
                near_door_blocking(args, row, jamb_length=NEAR_DOOR_JAMB))
    for index, (k_n_value, series) in enumerate(sorted(near_door.items())):
        vd = sorted(series)
        values = [float(np.mean(series[v])) for v in vd]
        print(f"  blocking probability (jambs {NEAR_DOOR_JAMB} m) vs v_d at k_n = {k_n_value:g}: "
              + ", ".join(f"{a:g}: {b:.3g}" for a, b in zip(vd, values)))
        ax.plot(vd, values, linestyle="--", marker="x", color=f"C{index}")  # same colour as the solid curve
    ax.set_ylim(-0.02, 1.02)
    label_axes(ax, xlabel="desired speed $v_d$ (m/s)", ylabel="blocking probability",
               title=f"bottleneck with re-injection [{args.mode}]")
    save_figure(args, fig, "blocking_probability_vs_vd")
    return rows


if __name__ == "__main__":
    main()
