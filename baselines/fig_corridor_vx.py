"""Paper Fig. kn_vs_vx_corridor: mean <v_x> vs k_n in the periodic corridor (v_d = 1), per global density.

Claim: "a flat pattern for k_n < 1e4 and a slowing down above this threshold" (densities >= 5.5),
opposite to the bottleneck.

    python baselines/fig_corridor_vx.py --quick   # rho = 7, k_n {0, 1.2e4, 1.2e5, 1.2e6}, 10 m x 8 m, 20 s
    python baselines/fig_corridor_vx.py --medium  # rho {5.5, 7, 9}, 28 m x 22 m, 40 s at dt = 1 ms (VV)
"""
from _common import ensure_importable

ensure_importable()

from _common import (label_axes, corridor_estimate, corridor_sweep, new_figure, parse_mode, plot_series,  # noqa: E402
                     save_figure)

KN = [0.0, 1.2e3, 1.2e4, 1.2e5, 6e5, 1.2e6]
SETTINGS = {"full": ([5.5, 7.0, 9.0], KN), "medium": ([5.5, 7.0, 9.0], [0.0, 1.2e4, 1.2e5, 1.2e6]), "quick": ([7.0], [0.0, 1.2e4, 1.2e5, 1.2e6]), "smoke": ([7.0], [0.0, 1.2e6])}


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    densities, k_n = SETTINGS[args.mode]
    corridor_estimate("corridor <v_x> vs k_n", densities=SETTINGS["full"][0], runs_per_density=len(KN) * 3)
    rows = corridor_sweep(args, {"density": densities, "k_n": k_n})
    fig, (ax,) = new_figure()
    plot_series(ax, rows, by="density", x="k_n", y="mean_vx", label=lambda r: f"$\\rho$ = {r:g} p/m$^2$",
                logx_zero=3e2)
    label_axes(ax, xlabel="$k_n$ (kg/s$^2$)  [k_n = 0 drawn at 3e2]", ylabel=r"$\langle v_x \rangle$ (m/s)",
               title=f"periodic corridor, $v_d$ = 1 m/s [{args.tag}]")
    save_figure(args, fig, "corridor_vx_vs_kn")
    return rows


if __name__ == "__main__":
    main()
