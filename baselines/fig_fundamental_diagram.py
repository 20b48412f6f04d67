"""Paper Fig. flow_density: flow J = rho_local <v_x> in a 1 m circle at the corridor centre vs global density,
for K in {137, 685, 1371} (k_t x1, x5, x10) and K_c in {0, 68} (k_n = 0, ~1.2e5), v_d = 1.

Claims: with K = 137 and K_c = 0 no slowing down at high density; with K_c = 68 a "U" shape above
5 p/m^2; K = 685 slows the flux above 5 p/m^2 regardless of the body force; K = 1371 gives a
plateau (rho > 5) before vanishing at very high densities. Compare with the Jamarat shape (peak
~1.8 p/(m s) near 4 p/m^2, ~0.5 at 7-9 p/m^2).

    python baselines/fig_fundamental_diagram.py --quick   # rho {1, 3, 5, 7, 9}, 10 m x 8 m, 20 s
    python baselines/fig_fundamental_diagram.py --medium  # K = 137 only, 28 m x 22 m at dt = 1 ms (K = 685, 1371
                                                          # need dt <= 1e-4 with Verlet: ~10x the cost)
"""
from _common import ensure_importable

ensure_importable()

from _common import CORRIDOR_FIXED, corridor_estimate, corridor_sweep, new_figure, parse_mode, save_figure  # noqa: E402

from sfm_env import SFMParams  # noqa: E402
from sfm_env.analysis.plotting import plot_fundamental_diagram  # noqa: E402
from _common import grouped  # noqa: E402

K_VALUES = [137.0, 685.0, 1371.0]
FINE_DT = 2.5e-5  # [s] retry step for runs SimulationUnstable at the paper's 1e-4 (no displacement cap here)
STIFF_FRICTION_DT = 1e-4  # [s] 𝒦 = 685, 1371 in full mode: the paper's step (1 ms is beyond Verlet's limit there)
K_C_VALUES = [0.0, 68.0]
DENSITIES = {"full": [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], "medium": [1.0, 3.0, 5.0, 7.0, 9.0], "quick": [1.0, 3.0, 5.0, 7.0, 9.0],
             "smoke": [2.0]}


def raw_parameters(K: float, K_c: float) -> tuple[float, float]:
    """(k_n, k_t) for the paper's reduced numbers at v_d = 1: K = 137, 685, 1371 are k_t x1, x5, x10 of
    2.4e5 and K_c = 68 is k_n = 1.2e5 (K = k_t B tau / m, K_c = k_n B tau / (m v_d); the exact values
    are 137.1 x factor and 68.6). Using the raw values lets the K = 137 curves reuse the corridor runs."""
    default = SFMParams()
    k_t_factor = round(K / default.reduced()["K"])
    return (0.0 if K_c == 0 else default.k_n), k_t_factor * default.k_t


def main(argv=None):
    def add_arguments(parser):
        parser.add_argument("--k", type=float, nargs="+", default=None, choices=K_VALUES,
                            help="only these friction numbers K (default: all three; medium/smoke: 137)")
        parser.add_argument("--rho", type=float, nargs="+", default=None,
                            help="only these global densities [p/m^2] (default: the mode's)")

    args = parse_mode(__doc__.split("\n")[0], argv, add_arguments=add_arguments)
    densities = args.rho or DENSITIES[args.mode]
    corridor_estimate("fundamental diagrams", densities=DENSITIES["full"], runs_per_density=6 * 3)
    fig, axes = new_figure(ncols=2)
    all_rows = []
    for ax, K_c in zip(axes, K_C_VALUES if args.mode != "smoke" else K_C_VALUES[:1]):
        k_values = args.k or (K_VALUES if args.mode not in ("smoke", "medium") else K_VALUES[:1])
        for K in k_values:
            k_n, k_t = raw_parameters(K, K_c)
            extra = {"k_n": k_n} if k_t == SFMParams().k_t else {"k_n": k_n, "k_t": k_t}  # same ids as other corridor runs
            if k_t > SFMParams().k_t and CORRIDOR_FIXED[args.mode].get("dt", 1e-4) > STIFF_FRICTION_DT:
                extra["dt"] = STIFF_FRICTION_DT  # Verlet's friction limit at k_t x5, x10 (docs/accuracy.md)
            rows = corridor_sweep(args, {"density": densities}, fixed_extra=extra)
            unstable = [r["density"] for r in rows if r["error"]]
            if unstable:  # dt = 1e-4 blows up for the stiffest friction at the highest densities: retry finer
                print(f"  K={K:g} K_c={K_c:g}: unstable at dt = 1e-4 for rho = {unstable}; rerun with dt = {FINE_DT}")
                rows = [r for r in rows if not r["error"]] + corridor_sweep(
                    args, {"density": unstable}, fixed_extra={**extra, "dt": FINE_DT})
            all_rows += rows
            (density, flow, _, _), = grouped(rows, by="experiment", x="density", y="flow").values()
            print(f"  K={K:g} K_c={K_c:g}: J(rho) = " + ", ".join(f"{d:g}: {j:.3g}" for d, j in zip(density, flow)))
            plot_fundamental_diagram(density=density, flow=flow, ax=ax, label=f"$\\mathcal{{K}}$ = {K:g}",
                                     reference=K == k_values[-1])
        ax.set_title(f"$\\mathcal{{K}}_c$ = {K_c:g} [{args.tag}]")
        ax.legend(fontsize=7, loc="upper left")
        ax.set_xlabel(r"global density (p/m$^2$)")
    if args.k:  # a subset of the friction numbers or densities: say so in the file name
        args.tag += "-K" + "-".join(f"{k:g}" for k in args.k)
    if args.rho:
        args.tag += "-rho" + "-".join(f"{r:g}" for r in args.rho)
    save_figure(args, fig, "fundamental_diagram")
    return all_rows


if __name__ == "__main__":
    main()
