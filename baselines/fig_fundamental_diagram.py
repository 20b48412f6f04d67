"""Paper Fig. flow_density: flow J = rho_local <v_x> in a 1 m circle at the corridor centre vs global density,
for K in {137, 685, 1371} (k_t x1, x5, x10) and K_c in {0, 68} (k_n = 0, ~1.2e5), v_d = 1.

Claims: with K = 137 and K_c = 0 no slowing down at high density; with K_c = 68 a "U" shape above
5 p/m^2; K = 685 slows the flux above 5 p/m^2 regardless of the body force; K = 1371 gives a
plateau (rho > 5) before vanishing at very high densities. Compare with the Jamarat shape (peak
~1.8 p/(m s) near 4 p/m^2, ~0.5 at 7-9 p/m^2).

    python baselines/fig_fundamental_diagram.py --quick   # rho {1, 3, 5, 7, 9}, 10 m x 8 m, 20 s
    python baselines/fig_fundamental_diagram.py --medium  # K = 137 only, 28 m x 22 m at dt = 1 ms (K = 685, 1371
                                                          # need dt <= 1e-4 with Verlet: ~10x the cost)
    python baselines/fig_fundamental_diagram.py --from-tables --seeds 1 --k 685 1371  # full size, from the
                                                          # committed results.csv tables (TABLE_FOLDERS): runs nothing
    python baselines/fig_fundamental_diagram.py --table   # the one FD table (FD_TABLE, start FD_TABLE_START),
                                                          # seeds pooled, a point's accurate runs where it has
                                                          # them (capped ones then grey crosses): runs nothing

--from-tables (full mode) merges the corridor runs of TABLE_FOLDERS: per point the authors' capped method
(velocity_verlet_limited at 1e-4), and the accurate run (uncapped Verlet, 1e-4 or 2.5e-5) where the cap
rescaled any velocity or no capped run exists (docs/reproduction.md §9); accurate points get open squares,
capped runs the cap bit (not on the curve) grey crosses.
"""
from pathlib import Path

from _common import ensure_importable

ensure_importable()

from _common import (CORRIDOR_FIXED, corridor_estimate, corridor_sweep, new_figure,  # noqa: E402
                     parse_mode, save_figure)

from sfm_env import SFMParams  # noqa: E402
from sfm_env.analysis import jamarat_reference  # noqa: E402
from sfm_env.analysis.plotting import plot_fundamental_diagram  # noqa: E402
from sfm_env.sweep import read_table  # noqa: E402
from _common import grouped  # noqa: E402

K_VALUES = [137.0, 685.0, 1371.0]
FINE_DT = 2.5e-5  # [s] retry step for runs SimulationUnstable at the paper's 1e-4 (no displacement cap here)
STIFF_FRICTION_DT = 1e-4  # [s] 𝒦 = 685, 1371 in full mode: the paper's step (1 ms is beyond Verlet's limit there)
K_C_VALUES = [0.0, 68.0]
DENSITIES = {"full": [0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0], "medium": [1.0, 3.0, 5.0, 7.0, 9.0], "quick": [1.0, 3.0, 5.0, 7.0, 9.0],
             "smoke": [2.0]}
# Full-size corridor tables (docs/sweeps/<folder>/results.csv) that --from-tables merges: the script's own
# sweep (K = 137 at 1 ms; K = 685, 1371 at rho 5, 7, 9, uncapped Verlet 1e-4 / 2.5e-5) and the sweeps of
# docs/accuracy.md with the authors' capped method (1e-4) and the accurate rho = 8 at 2.5e-5 (reproduction.md §9)
TABLE_FOLDERS = ["corridor-full", "fd-capped-rho0.5", "fd-capped-K685-rho1-4", "fd-capped-K685-rho6-8",
                 "fd-capped-K1371-rho1-4", "fd-capped-K1371", "fd-capped-K1371-rho6-8", "fd-accurate-K1371"]
CAPPED = "velocity_verlet_limited"  # the authors' method: LAMMPS fix nve/limit (1 mm per step)
# The one fundamental-diagram table (docs/sweeps/fundamental-diagram/results.csv, docs/reproduction.md §9): the six
# curves x the paper's densities x 3 seeds from the corridor start FD_TABLE_START; --table draws it
FD_TABLE = "fundamental-diagram"
FD_TABLE_START = "random"


def raw_parameters(K: float, K_c: float) -> tuple[float, float]:
    """(k_n, k_t) for the paper's reduced numbers at v_d = 1: K = 137, 685, 1371 are k_t x1, x5, x10 of
    2.4e5 and K_c = 68 is k_n = 1.2e5 (K = k_t B tau / m, K_c = k_n B tau / (m v_d); the exact values
    are 137.1 x factor and 68.6). Using the raw values lets the K = 137 curves reuse the corridor runs."""
    default = SFMParams()
    k_t_factor = round(K / default.reduced()["K"])
    return (0.0 if K_c == 0 else default.k_n), k_t_factor * default.k_t


def table_rows(args) -> list[dict]:
    """The successful full-size corridor runs of TABLE_FOLDERS (the mode's corridor, seeds below --seeds),
    each with its folder under ``"folder"``."""
    fixed = {key: CORRIDOR_FIXED["full"][key] for key in ("length", "width", "duration", "t_stationary")}
    seeds = args.seeds if args.seeds is not None else 3
    rows = []
    for folder in TABLE_FOLDERS:
        for row in read_table(Path(args.out) / "sweeps" / folder / "results.csv"):
            if row["experiment"] == "corridor" and not row["error"] and row["seed"] < seeds \
                    and all(row[key] == value for key, value in fixed.items()):
                rows.append({**row, "folder": folder})
    return rows


def table_point(rows, *, k_n: float, k_t: float, density: float):
    """(chosen run, capped run the cap bit or None) at one point, seeds pooled by the caller: the capped run
    where the cap rescaled no velocity (then it is uncapped Verlet 1e-4 bit for bit), else the accurate one
    (the finest step that ran); None where no run exists."""
    here = [r for r in rows if r["density"] == density and r["k_n"] == k_n and (r["k_t"] or SFMParams().k_t) == k_t]
    capped = [r for r in here if r.get("integrator") == CAPPED]
    accurate = sorted((r for r in here if r.get("integrator") != CAPPED), key=lambda r: r["dt"])
    bitten = [r for r in capped if r["limited_velocities"]]
    if capped and not bitten:
        return capped[0], None
    if accurate:
        return accurate[0], (bitten[0] if bitten else None)
    return (bitten[0], None) if bitten else (None, None)


def plot_from_tables(ax, rows, *, K: float, K_c: float, densities, reference: bool) -> list[dict]:
    """One curve of the merged tables on ``ax`` (accurate points as open squares, capped runs the cap bit as
    grey crosses); returns the chosen runs."""
    k_n, k_t = raw_parameters(K, K_c)
    seeds = sorted({r["seed"] for r in rows})
    chosen, bitten = [], []
    for density in densities:
        for seed in seeds:
            run, bit = table_point([r for r in rows if r["seed"] == seed], k_n=k_n, k_t=k_t, density=density)
            chosen += [run] if run else []
            bitten += [bit] if bit else []
    missing = sorted(set(densities) - {r["density"] for r in chosen})
    print(f"  K={K:g} K_c={K_c:g}: " + ", ".join(
        f"{r['density']:g}: {r['flow']:.3g} ({'capped' if r.get('integrator') == CAPPED else 'accurate'} "
        f"dt {r['dt']:g}, {r['folder']})" for r in chosen) + (f"; no run at rho = {missing}" if missing else ""))
    for r in bitten:
        print(f"    not used: capped rho = {r['density']:g}: {r['flow']:.3g} "
              f"({r['limited_velocities']:.3g} velocities rescaled, {r['folder']})")
    (density, flow, _, _), = grouped(chosen, by="experiment", x="density", y="flow").values()
    accurate = {r["density"] for r in chosen if r.get("integrator") != CAPPED}
    line, = ax.plot(density, flow, label=f"$\\mathcal{{K}}$ = {K:g}")
    for is_accurate, style in ((False, {"marker": "o"}), (True, {"marker": "s", "markerfacecolor": "white"})):
        shown = [k for k, d in enumerate(density) if (d in accurate) == is_accurate]
        ax.plot(density[shown], flow[shown], linestyle="none", color=line.get_color(), **style)
    ax.plot([r["density"] for r in bitten], [r["flow"] for r in bitten], "x", color="0.5", linestyle="none")
    if reference:
        ax.plot([], [], "o", color="0.3", label="capped method (1e-4, 1 mm cap)")
        ax.plot([], [], "s", color="0.3", markerfacecolor="white", label="accurate (Verlet 1e-4 / 2.5e-5)")
        ax.plot([], [], "x", color="0.5", label="capped where the cap bites (not used)")
        ax.plot(*jamarat_reference(), color="k", linestyle="--", label="Jamarat bridge (Helbing et al. 2007, approx.)")
        ax.set_ylabel("flow J (p/(m s))")
        ax.set_ylim(top=1.35 * ax.get_ylim()[1])  # room for the legend above the curves
    return chosen


def fd_table_rows(args) -> list[dict]:
    """The successful runs of the FD_TABLE sweep from the start ``args.start``."""
    path = Path(args.out) / "sweeps" / FD_TABLE / "results.csv"
    if not path.exists():
        raise SystemExit(f"--table: no table {path} (docs/reproduction.md §9 gives the commands that make it)")
    return [row for row in read_table(path)
            if row["experiment"] == "corridor" and not row["error"] and (row.get("start") or "lattice") == args.start]


def plot_fd_table(ax, rows, *, K: float, K_c: float, densities, reference: bool) -> list[dict]:
    """One curve of the FD table on ``ax``: per density the mean flow over its seeds, error bar std/sqrt(n);
    where a high-friction point also has accurate runs (uncapped Verlet, the fourth command of
    docs/reproduction.md §9: run only where the cap collapses the flow) the point is theirs (open square)
    and its capped runs are drawn as grey crosses, not used. Prints each point (mean, sd, n, method), the
    capped runs not used, and the densities with fewer than 3 seeds. Returns the runs."""
    import numpy as np

    k_n, k_t = raw_parameters(K, K_c)
    here = [r for r in rows if r["k_n"] == k_n and (r["k_t"] or SFMParams().k_t) == k_t and r["density"] in densities]
    capped_curve = any(r.get("integrator") == CAPPED for r in here)
    points, unused = [], []
    for density in sorted({r["density"] for r in here}):
        at = [r for r in here if r["density"] == density]
        accurate = [r for r in at if r.get("integrator") != CAPPED]
        if capped_curve and accurate:
            unused += [r for r in at if r.get("integrator") == CAPPED]
            at = accurate
        flows = np.array([r["flow"] for r in at])
        methods = sorted({f"{r['integrator'] or 'velocity_verlet'} {r['dt']:g}" for r in at})
        points.append((density, flows.mean(), flows.std() / np.sqrt(flows.size), flows.size, methods,
                       capped_curve and bool(accurate)))
    short = [d for d in densities if sum(1 for p in points if p[0] == d and p[3] >= 3) == 0]
    print(f"  K={K:g} K_c={K_c:g}: " + ", ".join(f"{d:g}: {m:.3g} ± {e:.2g} (n={n}; {', '.join(how)})"
                                               for d, m, e, n, how, _ in points)
          + (f"; fewer than 3 seeds at rho = {short}" if short else ""))
    for r in unused:
        print(f"    not used: capped rho = {r['density']:g} seed {r['seed']}: {r['flow']:.3g} "
              f"({r['limited_velocities_stationary']:.3g} velocities rescaled after t_stationary)")
    if points:
        density, flow, error, _, _, replaced = map(np.array, zip(*[(*p[:4], 0, p[5]) for p in points]))
        bar = ax.errorbar(density, flow, yerr=error, marker="o", capsize=2, label=f"$\\mathcal{{K}}$ = {K:g}")
        if replaced.any():
            ax.plot(density[replaced], flow[replaced], "s", markerfacecolor="white", linestyle="none",
                    color=bar.lines[0].get_color())
    if unused:
        ax.plot([r["density"] for r in unused], [r["flow"] for r in unused], "x", color="0.5", linestyle="none")
    if reference:
        ax.plot(*jamarat_reference(), color="k", linestyle="--", label="Jamarat bridge (Helbing et al. 2007, approx.)")
        ax.set_ylabel("flow J (p/(m s))")
    return here


def main(argv=None):
    def add_arguments(parser):
        parser.add_argument("--k", type=float, nargs="+", default=None, choices=K_VALUES,
                            help="only these friction numbers K (default: all three; medium/smoke: 137)")
        parser.add_argument("--rho", type=float, nargs="+", default=None,
                            help="only these global densities [p/m^2] (default: the mode's)")
        parser.add_argument("--from-tables", action="store_true",
                            help="full mode: draw the committed results.csv of TABLE_FOLDERS, run nothing")
        parser.add_argument("--table", action="store_true",
                            help="full mode: draw the one FD table (sweeps/fundamental-diagram), seeds pooled, "
                                 "run nothing")
        parser.add_argument("--start", default=FD_TABLE_START, choices=("lattice", "jittered", "random"),
                            help="with --table: the corridor start of the runs drawn")

    args = parse_mode(__doc__.split("\n")[0], argv, add_arguments=add_arguments)
    densities = args.rho or DENSITIES[args.mode]
    if (args.from_tables or args.table) and (args.mode != "full" or args.dt or args.duration):
        raise SystemExit("--from-tables / --table draw the full-mode tables: no --quick/--medium/--dt/--duration")
    if args.from_tables and args.table:
        raise SystemExit("--from-tables and --table draw different tables: give one")
    if not (args.from_tables or args.table):
        corridor_estimate("fundamental diagrams", densities=DENSITIES["full"], runs_per_density=6 * 3)
    tables = table_rows(args) if args.from_tables else None
    fd_table = fd_table_rows(args) if args.table else None
    if args.table:
        args.tag += f"-table-{args.start}"
    fig, axes = new_figure(ncols=2)
    all_rows = []
    for ax, K_c in zip(axes, K_C_VALUES if args.mode != "smoke" else K_C_VALUES[:1]):
        k_values = args.k or (K_VALUES if args.mode not in ("smoke", "medium") else K_VALUES[:1])
        for K in k_values:
            if fd_table is not None:
                all_rows += plot_fd_table(ax, fd_table, K=K, K_c=K_c, densities=densities, reference=K == k_values[-1])
                continue
            if tables is not None:
                all_rows += plot_from_tables(ax, tables, K=K, K_c=K_c, densities=densities,
                                             reference=K == k_values[-1])
                continue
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
