"""A column before the door (scene ``bottleneck_column``): evacuation time vs desired speed with
and without it, the paper's parameters (k_n = 1.2e5, 225 pedestrians), dt = 1e-4.

The classic result (Helbing et al. 2005, Frank & Dorso 2011): a well-placed obstacle lowers the
clogging at high desired speed. Default column: 0.8 m diameter, centred 1.5 m before the door.

    python baselines/fig_column.py --quick     # v_d {2, 4, 8}, 3 seeds
    python baselines/fig_column.py             # v_d {1, 2, 3, 4, 6, 8, 10}, 10 seeds
"""
from _common import ensure_importable

ensure_importable()

import numpy as np  # noqa: E402
from _common import label_axes, new_figure, parse_mode, plot_series, run_sweep, save_figure  # noqa: E402

FULL_VD = [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0]


def settings(mode: str):
    if mode == "smoke":
        return dict(grid={"desired_speed": [2.0, 6.0]}, seeds=1, fixed={"n_pedestrians": 25, "t_max": 60.0})
    if mode == "quick":
        return dict(grid={"desired_speed": [2.0, 4.0, 8.0]}, seeds=3, fixed={"t_max": 300.0})
    return dict(grid={"desired_speed": FULL_VD}, seeds=10, fixed={"t_max": 300.0})


def main(argv=None):
    args = parse_mode(__doc__.split("\n")[0], argv)
    s = settings(args.mode)
    grid = {**s["grid"], "scene": ["bottleneck", "bottleneck_column"]}
    rows = run_sweep(args, name="column-bottleneck", experiment="evacuation", grid=grid, seeds=args.seeds or s["seeds"],
                     fixed={**s["fixed"], "k_n": 1.2e5, "dt": 1e-4})
    fig, (ax,) = new_figure(height=4.2)
    plot_series(ax, rows, by="scene", x="desired_speed", y="evacuation_time",
                label=lambda scene: "with a 0.8 m column 1.5 m before the door" if scene == "bottleneck_column"
                else "the paper's bottleneck")
    label_axes(ax, xlabel="desired speed $v_d$ (m/s)", ylabel="evacuation time (s), 80 % out",
               title=f"column before the door, $k_n$ = 1.2e5, dt = 1e-4 s [{args.tag}]")
    for v in sorted({r["desired_speed"] for r in rows}):
        means = {scene: np.mean([r["evacuation_time"] for r in rows if r["scene"] == scene
                                 and r["desired_speed"] == v and not r["error"]])
                 for scene in ("bottleneck", "bottleneck_column")}
        print(f"  v_d = {v:g}: without {means['bottleneck']:.1f} s, with the column {means['bottleneck_column']:.1f} s "
              f"({100 * (means['bottleneck_column'] / means['bottleneck'] - 1):+.1f} %)")
    save_figure(args, fig, "evacuation_time_column")
    return rows


if __name__ == "__main__":
    main()
