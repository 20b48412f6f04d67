"""Paper Figs. degree_vd and overlap_vd: mean contact degree and mean overlap vs v_d, re-injection bottleneck.

Claims: "the mean degree increases as v_d increases"; "for a given v_d, the mean degree reduces as the
k_n value increases", with a noticeable drop at k_n = 1.2e6; "except for very low desired velocities
(v_d < 2 m/s) ... the mean overlap is an increasing function of v_d".

    python baselines/fig_bottleneck_contacts.py --quick   # v_d {2, 6, 10} x k_n {0, 1.2e5, 1.2e6}
"""
from _common import ensure_importable

ensure_importable()

from _common import (label_axes, KN_PAPER, STATIONARY_KN, STATIONARY_VD, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure, stationary_bottleneck_sweep, stationary_estimate)


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    k_n = STATIONARY_KN[args.mode]
    stationary_estimate("bottleneck degree/overlap vs v_d",
                        runs=len(KN_PAPER) * len(STATIONARY_VD["full"]) * 10)
    rows = stationary_bottleneck_sweep(args, {"desired_speed": STATIONARY_VD[args.mode], "k_n": k_n})
    fig, (left, right) = new_figure(ncols=2)
    plot_series(left, rows, by="k_n", x="desired_speed", y="mean_degree", label=kn_label)
    plot_series(right, rows, by="k_n", x="desired_speed", y="mean_overlap", label=kn_label)
    label_axes(left, xlabel="desired speed $v_d$ (m/s)", ylabel="mean degree",
               title=f"bottleneck with re-injection [{args.tag}]")
    label_axes(right, xlabel="desired speed $v_d$ (m/s)", ylabel="mean overlap $R_{ij} - r_{ij}$ (m)")
    save_figure(args, fig, "bottleneck_degree_overlap_vs_vd")
    return rows


if __name__ == "__main__":
    main()
