"""Paper Fig. pbc_vs_vd_multi_kn: blocking-cluster probability vs v_d per k_n, re-injection bottleneck.

Claims: "The blocking clusters become more probable for high desired velocity"; "increasing the body
stiffness reduces the blocking cluster probability for any fixed value of v_d".

    python baselines/fig_blocking.py --quick   # v_d {2, 6, 10} x k_n {0, 1.2e5, 1.2e6}, sampled every 1 s
"""
from _common import ensure_importable

ensure_importable()

from _common import (KN_PAPER, KN_QUICK, STATIONARY_VD, grouped, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure, stationary_bottleneck_sweep, stationary_estimate)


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
    ax.set_xlabel("desired speed $v_d$ (m/s)")
    ax.set_ylabel("blocking probability")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"bottleneck with re-injection [{args.mode}]")
    ax.legend()
    save_figure(args, fig, "blocking_probability_vs_vd")
    return rows


if __name__ == "__main__":
    main()
