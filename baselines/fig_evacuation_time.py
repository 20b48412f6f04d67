"""Paper Fig. vd_vs_te: mean evacuation time (80 % of 225 out) vs desired speed v_d, one curve per k_n.

Paper: 10 runs per point, v_d from 0.5 to 10 m/s, k_n in {0, 1.2e4, 2.62e4, 6e4, 1.2e5, 6e5, 1.2e6}.
The published points (``data/paper/evacuation_time.csv``) are drawn on ours as open squares
(``baselines/compare_paper.py`` gives the per-point table). Claim: at fixed v_d, t_e decreases with k_n; soft crowds (k_n <= 1.2e5) show faster-is-slower
then faster-is-faster (FIS+FIF); k_n = 1.2e6 shows no FIS at all.

    python baselines/fig_evacuation_time.py --quick     # v_d 2..10, k_n {0, 1.2e5, 1.2e6}, 2 seeds
    python baselines/fig_evacuation_time.py --medium    # v_d 1..10 x k_n {0, 2.62e4, 1.2e5, 1.2e6}, 5 seeds
    python baselines/fig_evacuation_time.py             # the paper's grid, 10 seeds
    python baselines/fig_evacuation_time.py --from-tables   # the paper's grid from the committed 10-seed
                                                            # tables (compare_paper.PAPER_STATISTICS): runs nothing

--from-tables merges the sweeps of ``compare_paper.PAPER_STATISTICS`` point by point (a later table
replaces an earlier one at each (k_n, v_d) it holds): the stiff crowds at 1 ms, the soft ones at the
paper's 1e-4 with the authors' door wall from v_d = 6 (docs/reproduction.md §1).
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import (label_axes, BOTTLENECK_NS_PER_PED_STEP, bottleneck_steps, estimate_cpu_hours,  # noqa: E402
                     kn_label, new_figure, parse_mode, part_seeds, step_label, plot_series, print_estimate,
                     run_sweep, save_figure)
from compare_paper import PAPER_STATISTICS, SWEEPS, load_merged, load_paper, overlay_paper  # noqa: E402

FULL_KN = [0.0, 1.2e4, 2.62e4, 6e4, 1.2e5, 6e5, 1.2e6]
FULL_VD = [0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0]
MEDIUM_VD = [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0]
MEDIUM_KN = [0.0, 2.62e4, 1.2e5, 1.2e6]
MEDIUM_SEEDS = 5


def settings(mode: str):
    if mode == "smoke":
        return dict(grid={"desired_speed": [2.0, 6.0], "k_n": [0.0, 1.2e6]}, seeds=1,
                    fixed={"n_pedestrians": 25, "t_max": 60.0})
    if mode == "quick":
        return dict(grid={"desired_speed": [2.0, 4.0, 6.0, 10.0], "k_n": [0.0, 1.2e5, 1.2e6]}, seeds=2,
                    fixed={"t_max": 300.0})
    if mode == "medium":
        return dict(grid={"desired_speed": MEDIUM_VD, "k_n": MEDIUM_KN}, seeds=MEDIUM_SEEDS, fixed={"t_max": 300.0})
    # t_max as in medium (t_e <= 120 s everywhere) so that the medium runs at dt = 1e-4 are reused
    return dict(grid={"desired_speed": FULL_VD, "k_n": FULL_KN}, seeds=10, fixed={"t_max": 300.0})


def table_rows() -> list[dict]:
    """The runs of the merged 10-seed tables as rows (k_n, desired_speed, evacuation_time, error)."""
    ours, _, _ = load_merged([SWEEPS / name for name in PAPER_STATISTICS])
    return [{"k_n": k_n, "desired_speed": v_d, "evacuation_time": float(t), "error": ""}
            for (k_n, v_d), times in sorted(ours.items()) for t in times]


def main(argv=None):
    def add_arguments(parser):
        parser.add_argument("--from-tables", action="store_true",
                            help="full mode: draw the committed 10-seed tables (compare_paper.PAPER_STATISTICS), "
                                 "run nothing")

    args = parse_mode(__doc__.split("\n")[0], argv, add_arguments=add_arguments)
    if args.from_tables:
        if args.mode != "full" or args.dt or args.seeds or args.soft_seeds:
            raise SystemExit("--from-tables draws the full-mode tables: no --quick/--medium/--smoke/--dt/--seeds")
        return draw(args, table_rows(), title="bottleneck, 225 peds, 10 seeds per point (merged tables)\ndt = 1 ms for "
                                               "$k_n \\geq$ 1.2e5, 1e-4 below; door wall 'exit' for the soft crowds "
                                               "from $v_d$ = 6\nbars std/$\\sqrt{n}$; open squares: the paper's points")
    s = settings(args.mode)
    n_runs = len(s["grid"]["desired_speed"]) * len(s["grid"]["k_n"]) * s["seeds"]
    print_estimate("evacuation time", estimate_cpu_hours(runs=len(FULL_VD) * len(FULL_KN) * 10, simulated_seconds=60,
                                                         pedestrians=200, ns_per_ped_step=BOTTLENECK_NS_PER_PED_STEP))
    print(f"this mode: {n_runs} runs")
    rows = []
    parts = bottleneck_steps(args.mode, s["grid"])
    for grid, step in parts:
        rows += run_sweep(args, name="evacuation", experiment="evacuation", grid=grid,
                          seeds=part_seeds(args, step, s["seeds"]), fixed={**s["fixed"], **step})
    seeds = ", ".join(f"{part_seeds(args, step, s['seeds'])} seeds" + (f" ($k_n$ {min(g['k_n']):g}-{max(g['k_n']):g})"
                                                                         if len(parts) > 1 else "")
                      for g, step in parts)
    draw(args, rows, title=f"bottleneck, 225 peds, {step_label(args)}\n{seeds}, bars std/$\\sqrt{{n}}$ [{args.tag}]")
    if args.mode == "medium":
        compare_wall_models(args, rows)
    return rows


def draw(args, rows, *, title: str):
    """The figure: ours per k_n (mean, bars std/sqrt(n)), the paper's published points on it (not in smoke mode)."""
    fig, (ax,) = new_figure(height=4.8)
    data = plot_series(ax, rows, by="k_n", x="desired_speed", y="evacuation_time", label=kn_label)
    if args.mode != "smoke":  # the paper's scene: its published points (open squares, bars sd/sqrt(n)) on ours
        paper = load_paper()
        for i, k_n in enumerate(data):
            overlay_paper(ax, paper, k_n, color=f"C{i}", ms=4, alpha=0.7, label="paper" if i == 0 else None)
    label_axes(ax, xlabel="desired speed $v_d$ (m/s)", ylabel="evacuation time (s), 80 % out", title=title, legend=False)
    ax.title.set_fontsize(8)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=4)
    save_figure(args, fig, "evacuation_time_vs_vd")
    return rows


def compare_wall_models(args, rows) -> None:
    """The wall-model check (docs/model.md, "Walls"): t_e at v_d = 2, k_n = 0 with the projection wall rule (the main sweep's runs)
    against wall_model="segment" (corner-aware walls), same seeds."""
    seeds = sorted({r["seed"] for r in rows})
    segment = run_sweep(args, name="evacuation-segment-walls", experiment="evacuation",
                        grid={"desired_speed": [2.0], "k_n": [0.0]}, seeds=seeds,
                        fixed={"t_max": 300.0, "wall_model": "segment"})
    projection = [r for r in rows if r["desired_speed"] == 2.0 and r["k_n"] == 0.0]
    for name, chosen in (("projection", projection), ("segment", segment)):
        t_e = np.array([r["evacuation_time"] for r in chosen if not r["error"]], dtype=float)
        print(f"  v_d = 2, k_n = 0, wall_model = {name}: t_e = {t_e.mean():.1f} +- "
              f"{t_e.std() / np.sqrt(t_e.size):.1f} s (std/sqrt(n), n = {t_e.size}; runs {np.round(t_e, 1).tolist()})")


if __name__ == "__main__":
    main()
