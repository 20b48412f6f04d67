"""Paper Figs. network_bottleneck and the corridor network figure: contact-network snapshots coloured by degree.

Claim (bottleneck, v_d = 10): "it can hardly be found pedestrians with degree 6 when k_n = 1.2E6, while a
lot of them are present for k_n = 0"; stiffer pedestrians widen the occupied region. Corridor: stiff
pedestrians (k_n = 1.2e5) form "an almost completely ordered lattice", soft ones (k_n = 0) "a somewhat
disordered network" (rho = 6).

Snapshots are the last recorded frame of the shared re-injection bottleneck sweep (v_d = 10) and of
the corridor sweep (rho = 6), so this script reuses fig_blocking / fig_corridor_vx runs.

    python baselines/fig_contact_networks.py --quick
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import (corridor_sweep, kn_label, new_figure, parse_mode, save_figure, stationary_bottleneck_sweep,  # noqa: E402
                     sweep_dir)

from sfm_env import SFMParams  # noqa: E402
from sfm_env.analysis import contact_graph, contact_statistics  # noqa: E402
from sfm_env.analysis.plotting import plot_contact_network  # noqa: E402
from sfm_env.scenarios.bottleneck import bottleneck_walls  # noqa: E402
from sfm_env.trajectories import read_trajectories  # noqa: E402

K_N = [0.0, 1.2e6]  # bottleneck panels (paper: v_d = 10)
CORRIDOR_K_N = [0.0, 1.2e5]  # corridor panels (paper: rho = 6, t = 50 s)


def last_frame(args, sweep_name: str, row) -> np.ndarray:
    rows, _ = read_trajectories(sweep_dir(args, sweep_name) / "trajectories" / f"{row['run_id']}.txt")
    return rows[rows[:, 1] == rows[:, 1].max()][:, 2:]


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    vd = 4.0 if args.mode == "smoke" else 10.0
    radius = SFMParams().radius
    fig, axes = new_figure(ncols=4, width=4.6)
    bottleneck_rows = stationary_bottleneck_sweep(args, {"desired_speed": [vd], "k_n": K_N})
    corridor_rows = corridor_sweep(args, {"density": [6.0], "k_n": CORRIDOR_K_N})
    panels = [("stationary_bottleneck", r, f"bottleneck $v_d$ = {vd:g}") for r in bottleneck_rows if r["seed"] == 0] + \
             [("corridor", r, r"corridor $\rho$ = 6") for r in corridor_rows if r["seed"] == 0]
    for ax, (name, row, title) in zip(axes, panels):
        positions = last_frame(args, name, row)
        periodic = row.get("length") if name == "corridor" else None
        graph = contact_graph(positions=positions, radii=radius, periodic_x=periodic)
        degrees = np.array([d for _, d in graph.degree()])
        stats = contact_statistics(graph=graph)
        print(f"  {title}, k_n = {row['k_n']:g}: mean degree {stats['mean_degree']:.2f}, degree-6 fraction "
              f"{np.mean(degrees >= 6):.3f}, max degree {degrees.max()}")
        if name == "corridor":
            walls = [((0.0, 0.0), (row["length"], 0.0)), ((0.0, row["width"]), (row["length"], row["width"]))]
        else:
            walls = [w for w in bottleneck_walls() if max(w[0][0], w[1][0]) <= 20.0]
            positions = positions[positions[:, 0] <= 20.0]
            graph = contact_graph(positions=positions, radii=radius)
        plot_contact_network(positions=positions, radii=radius, graph=graph, walls=walls, ax=ax)
        if name != "corridor":
            ax.set_xlim(10.0, 20.5)
            ax.set_ylim(4.0, 16.0)
        ax.set_title(f"{title}, {kn_label(row['k_n'])}")
    save_figure(args, fig, "contact_networks")


if __name__ == "__main__":
    main()
