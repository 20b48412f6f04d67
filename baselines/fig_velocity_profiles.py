"""Paper Figs. vx_profile and strain_rate_vs_kn: corridor velocity profile <v_x>(y) at rho = 7 per k_n,
and the strain rate (<v_x>(centre) - <v_x>(0.5 m)) / |y_c - 0.5| vs k_n.

Claims: "For k_n = 0 ... a parabolic-like velocity profile" (Poiseuille-like); "as k_n increases the
velocity profile flattens until becoming (almost) uniform" at 1.2e6 with "a much lower value";
"the strain rate drops for high values of k_n".

    python baselines/fig_velocity_profiles.py --quick   # rho = 7, 10 m x 8 m corridor (centre bin y = 3.5)
    python baselines/fig_velocity_profiles.py --medium  # rho {5.5, 7, 9} (profile at 7), 28 m x 22 m, dt = 1 ms
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import (label_axes, corridor_estimate, corridor_sweep, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure)

from sfm_env.analysis.plotting import plot_velocity_profile  # noqa: E402

KN = [0.0, 1.2e4, 1.2e5, 6e5, 1.2e6]
SETTINGS = {"full": ([5.5, 7.0, 9.0], KN), "medium": ([5.5, 7.0, 9.0], [0.0, 1.2e4, 1.2e5, 1.2e6]), "quick": ([7.0], [0.0, 1.2e4, 1.2e5, 1.2e6]), "smoke": ([7.0], [0.0, 1.2e6])}


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    densities, k_n = SETTINGS[args.mode]
    corridor_estimate("velocity profiles / strain rate", densities=SETTINGS["full"][0], runs_per_density=len(KN) * 3)
    rows = corridor_sweep(args, {"density": densities, "k_n": k_n})
    fig, (left, right) = new_figure(ncols=2)
    profile_columns = [c for c in rows[0] if c.startswith("vx_profile_y")]
    centres = np.array([float(c.removeprefix("vx_profile_y")) for c in profile_columns])
    for k in k_n:
        chosen = [r for r in rows if r["k_n"] == k and r["density"] == 7.0 and not r["error"]]
        if chosen:
            profile = np.mean([[r[c] for c in profile_columns] for r in chosen], axis=0)
            print(f"  profile rho=7 k_n={k:g}: " + " ".join(f"{v:.3f}" for v in profile))
            plot_velocity_profile(bin_centres=centres, mean_vx=profile, ax=left, label=kn_label(k))
    left.set_title(f"$\\rho$ = 7 p/m$^2$ [{args.tag}]")
    plot_series(right, rows, by="density", x="k_n", y="strain_rate", label=lambda r: f"$\\rho$ = {r:g}",
                logx_zero=3e2)
    label_axes(right, xlabel="$k_n$ (kg/s$^2$)  [k_n = 0 drawn at 3e2]", ylabel=r"strain rate $\dot\gamma$ (1/s)")
    save_figure(args, fig, "corridor_velocity_profile_strain_rate")
    return rows


if __name__ == "__main__":
    main()
