"""Paper Figs. degree_dens, triangles and overlap_dens: corridor contact network vs global density per k_n.

Claims: the mean degree rises with density; it increases for "stiff" pedestrians (k_n >= 1e4)
with a sharp increase at 5 p/m^2, while for "soft" ones it grows smoothly; the mean overlap grows
with density and is much smaller for stiff pedestrians.

    python baselines/fig_corridor_contacts.py --quick   # rho {1, 3, 5, 7, 9} x k_n {0, 1.2e5, 1.2e6}
"""
from _common import ensure_importable

ensure_importable()

from _common import (label_axes, corridor_estimate, corridor_sweep, kn_label, new_figure, parse_mode,  # noqa: E402
                     plot_series, save_figure)

KN = [0.0, 1.2e4, 1.2e5, 1.2e6]
FULL_DENSITIES = [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 5.5, 6.0, 7.0, 8.0, 9.0]
SETTINGS = {"full": (FULL_DENSITIES, KN), "medium": ([1.0, 3.0, 5.0, 7.0, 9.0], [0.0, 1.2e5, 1.2e6]), "quick": ([1.0, 3.0, 5.0, 7.0, 9.0], [0.0, 1.2e5, 1.2e6]),
            "smoke": ([3.0, 7.0], [0.0])}


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    densities, k_n = SETTINGS[args.mode]
    corridor_estimate("corridor contacts vs density", densities=FULL_DENSITIES, runs_per_density=len(KN) * 3)
    rows = corridor_sweep(args, {"density": densities, "k_n": k_n})
    fig, axes = new_figure(ncols=3, width=4.5)
    for ax, metric, label in zip(axes, ("mean_degree", "triangles_per_node", "mean_overlap"),
                                 ("mean degree", "triangles per node", "mean overlap (m)")):
        plot_series(ax, rows, by="k_n", x="density", y=metric, label=kn_label)
        label_axes(ax, xlabel=r"global density (p/m$^2$)", ylabel=label)
    axes[0].set_title(f"corridor [{args.tag}]")
    save_figure(args, fig, "corridor_contacts_vs_density")
    return rows


if __name__ == "__main__":
    main()
