"""Paper Fig. kn_vs_vx_bottleneck: mean crowd velocity <v_x> vs body stiffness k_n, re-injection bottleneck.

Claim: "In all cases, the velocity increases with the stiffness. The most significative increment of
velocity is in the interval k_n > 1e4." (three desired speeds; averaged every 5 s from t = 20 s to 1000 s)

    python baselines/fig_bottleneck_vx.py --quick    # v_d {2, 6, 10} x k_n {0, 1.2e5, 1.2e6}, 40 s runs
"""
from _common import ensure_importable

ensure_importable()

from _common import (label_axes, KN_PAPER, STATIONARY_KN, STATIONARY_VD, new_figure, parse_mode, plot_series,  # noqa: E402
                     save_figure, stationary_bottleneck_sweep, stationary_estimate)


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    k_n = STATIONARY_KN[args.mode]
    vd = [2.0, 6.0, 10.0] if args.mode != "smoke" else STATIONARY_VD["smoke"]
    stationary_estimate("bottleneck <v_x> vs k_n", runs=len(KN_PAPER) * 3 * 10)
    rows = stationary_bottleneck_sweep(args, {"desired_speed": vd, "k_n": k_n})
    fig, (ax,) = new_figure()
    plot_series(ax, rows, by="desired_speed", x="k_n", y="mean_vx", label=lambda v: f"$v_d$ = {v:g} m/s",
                logx_zero=3e3)
    label_axes(ax, xlabel="$k_n$ (kg/s$^2$)  [k_n = 0 drawn at 3e3]", ylabel=r"$\langle v_x \rangle$ (m/s)",
               title=f"bottleneck with re-injection [{args.tag}]")
    save_figure(args, fig, "bottleneck_vx_vs_kn")
    return rows


if __name__ == "__main__":
    main()
