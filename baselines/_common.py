"""Shared plumbing of the figure scripts: command line, sweep output folders, figure saving, cost estimate.

Every ``fig_*.py`` script has three modes:

- full (no flag): the paper's statistics (long: see the estimate each script prints);
- ``--medium``: real error bars on the headline points (>= 5 seeds, the paper's time step), tens of
  minutes on one core;
- ``--quick``: fewer seeds, points and seconds, minutes on 2 cores;
- ``--quick --smoke``: tiny scenes, seconds (the CI smoke test), figures not meaningful.

Sweeps go to ``<out>/sweeps/<name>-<mode>/`` and are resumable: scripts that share a sweep
folder (the bottleneck and corridor groups) reuse each other's runs.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs"

# Measured single-thread cost on the 2-core dev machine (docs/performance.md):
BOTTLENECK_NS_PER_PED_STEP = 75.0  # 225 pedestrians, re-injection medium runs (120 s in ~21 s wall, measurements included)
CORRIDOR_NS_PER_PED_STEP = 136.0  # rho = 7, 4312 pedestrians


def parse_mode(description: str, argv=None, add_arguments=None) -> argparse.Namespace:
    """The scripts' command line (modes, output, backend, --dt/--duration); ``add_arguments(parser)``
    adds a script's own options."""
    parser = argparse.ArgumentParser(description=description)
    if add_arguments is not None:
        add_arguments(parser)
    parser.add_argument("--quick", action="store_true", help="reduced statistics (minutes)")
    parser.add_argument("--medium", action="store_true", help=">= 5 seeds on the headline points (tens of minutes)")
    parser.add_argument("--smoke", action="store_true", help="with --quick: tiny scenes (seconds, CI)")
    parser.add_argument("--out", default=str(DEFAULT_OUT), help="output root: figures/ and sweeps/ go below it")
    parser.add_argument("--workers", type=int, default=1, help="parallel runs (default 1: shared machine)")
    parser.add_argument("--backend", default="process", choices=("process", "dask"))
    parser.add_argument("--scheduler", default=None, help="dask scheduler tcp://host:port")
    parser.add_argument("--no-progress", action="store_true")
    parser.add_argument("--dt", type=float, default=None,
                        help="time step [s] for every run (default: the mode's; full mode 1e-3 with skin 'auto' "
                             "where validated against the paper's 1e-4, see FULL_STEP; --dt 1e-4 is the paper's)")
    parser.add_argument("--seeds", type=int, default=None, help="seeds per point (default: the mode's)")
    parser.add_argument("--soft-seeds", type=int, default=None,
                        help="full mode: seeds of the soft bottleneck crowds (k_n < STIFF_K_N), which run at the "
                             "paper's 1e-4, ~10x the cost of the stiff ones (default: the mode's seeds)")
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated seconds of the re-injection / corridor runs (default: the mode's; "
                             "full mode: the paper's 1000 s / 50 s)")
    args = parser.parse_args(argv)
    args.mode = "smoke" if args.smoke else ("quick" if args.quick else ("medium" if args.medium else "full"))
    args.tag = args.mode + (f"-{args.duration:g}s" if args.duration else "") + (f"-dt{args.dt:g}" if args.dt else "")
    return args


def key_value(text: str):
    """``KEY=VALUE`` of a command line (``--set``, ``--where``) -> ``(key, value)``, VALUE read as JSON
    (numbers, true/false, null) or else kept as the string; an argparse ``type=``."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def step_label(args) -> str:
    """The bottleneck runs' time step, for figure titles."""
    if args.dt is not None:
        return f"dt = {args.dt:g} s"
    if args.mode == "full":
        return f"dt = 1e-4 s ($k_n$ < {STIFF_K_N:g}), {FULL_STEP['dt']:g} s (stiffer)"
    return "dt = 1e-4 s"


def with_overrides(args, fixed: dict) -> dict:
    """The sweep's fixed arguments with the command line's ``--dt`` / ``--duration`` applied."""
    fixed = dict(fixed)
    if args.dt is not None:
        fixed["dt"] = args.dt
    if args.duration is not None and "duration" in fixed:
        fixed["duration"] = args.duration
    return fixed


def sweep_dir(args, name: str) -> Path:
    return Path(args.out) / "sweeps" / f"{name}-{args.mode}"


def run_sweep(args, *, name: str, experiment: str, grid: dict, seeds, fixed: dict,
              trajectories: bool = False) -> list[dict]:
    """The scripts' call into :func:`sfm_env.sweep.sweep` (timed, printed)."""
    from sfm_env.sweep import sweep

    fixed = with_overrides(args, fixed)
    start = time.perf_counter()
    rows = sweep(experiment=experiment, grid=grid, seeds=seeds, fixed=fixed, out_dir=sweep_dir(args, name),
                 backend=args.backend, scheduler=args.scheduler, workers=args.workers,
                 progress=not args.no_progress, trajectories=trajectories)
    failed = [r for r in rows if r["error"]]
    print(f"{name} [{args.tag}]: {len(rows)} runs ({len(failed)} failed) in {time.perf_counter() - start:.0f} s wall "
          f"(sum of run wall times {sum(r['wall_time_s'] for r in rows):.0f} s) -> {sweep_dir(args, name)}")
    for row in failed:
        print("  failed:", {k: row[k] for k in grid}, row["seed"], row["error"], file=sys.stderr)
    write_folder_table(sweep_dir(args, name))
    if fixed.get("dt", 1e-4) <= FINE_DT:
        return rows
    unstable = [r for r in rows if r["error"].startswith("SimulationUnstable")]
    for row in unstable:  # rerun each run that blew up at the large step with the fine one (same seed)
        point = {key: [row[key]] for key in grid}
        print(f"  unstable at dt = {fixed['dt']:g}: {point} seed {row['seed']}; rerun at dt = {FINE_DT:g}")
        rows += sweep(experiment=experiment, grid=point, seeds=[row["seed"]], fixed={**fixed, "dt": FINE_DT},
                      out_dir=sweep_dir(args, name), backend=args.backend, scheduler=args.scheduler, workers=1,
                      progress=False, trajectories=trajectories)
    if unstable:
        write_folder_table(sweep_dir(args, name))
    return [r for r in rows if r not in unstable]


def write_folder_table(folder: Path) -> None:
    """Rewrite ``folder/results.csv`` with every run in the folder, not only this call's grid: scripts
    that share a sweep folder would otherwise leave the table of whichever ran last. Rows sorted by
    experiment, arguments (sorted by name, numbers compared as numbers) and seed: deterministic."""
    from sfm_env.sweep import RESULTS_FILE, RUNS_DIR, load_row, write_table

    def order(path: Path):
        with open(path) as handle:
            record = json.load(handle)
        arguments = sorted((k, (0, v, "") if isinstance(v, (int, float)) else (1, 0.0, str(v)))
                           for k, v in record["arguments"].items())
        return record["experiment"], arguments, record["seed"]

    paths = sorted((folder / RUNS_DIR).glob("*.json"), key=order)
    write_table(folder / RESULTS_FILE, [load_row(path) for path in paths])


def print_table(lines, out: Path | None = None) -> str:
    """Print the markdown table ``lines`` and write it to ``out`` (when given); returns its text."""
    text = "\n".join(lines) + "\n"
    print(text)
    if out:
        Path(out).write_text(text)
    return text


def estimate_cpu_hours(*, runs: int, simulated_seconds: float, pedestrians: float, ns_per_ped_step: float,
                       dt: float = 1e-4) -> float:
    """CPU hours = runs x (simulated_seconds / dt) steps x pedestrians x ns per pedestrian-step."""
    return runs * simulated_seconds / dt * pedestrians * ns_per_ped_step * 1e-9 / 3600.0


def print_estimate(label: str, hours: float) -> None:
    print(f"full-mode estimate for {label}: {hours:.1f} CPU hours single thread "
          f"({hours / 2:.1f} h on 2 cores, {hours / 64:.2f} h on 64 Dask workers)")


def grouped(rows, *, by: str, x: str, y: str, where=None):
    """{value of ``by``: (sorted xs, mean y, std y, count)} over finite y, seeds pooled."""
    out = {}
    for row in rows:
        if row["error"] or (where and not where(row)):
            continue
        out.setdefault(row[by], {}).setdefault(row[x], []).append(row[y])
    result = {}
    for key, series in sorted(out.items()):
        xs = sorted(series)
        vals = [np.asarray([v for v in series[k] if isinstance(v, (int, float)) and math.isfinite(v)]) for k in xs]
        result[key] = (np.asarray(xs, float), np.array([v.mean() if v.size else np.nan for v in vals]),
                       np.array([v.std() if v.size else np.nan for v in vals]), np.array([v.size for v in vals]))
    return result


def new_figure(ncols: int = 1, width: float = 5.5, height: float = 4.2):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height))
    axes = [fig.add_subplot(1, ncols, k + 1) for k in range(ncols)]
    return fig, axes


def label_axes(ax, *, xlabel: str, ylabel: str, title: str | None = None, legend: bool = True) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    if legend:
        ax.legend()


def save_figure(args, fig, name: str) -> Path:
    folder = Path(args.out) / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}{'' if args.tag == 'full' else '-' + args.tag}.png"
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print("figure:", path)
    return path


def kn_label(k_n: float) -> str:
    return "$k_n$ = 0" if k_n == 0 else f"$k_n$ = {k_n:.3g}"


def ensure_importable() -> None:
    """Make ``import sfm_env`` work when the package is not installed (run from a checkout)."""
    src = REPO / "src"
    if src.is_dir() and str(src) not in sys.path:
        sys.path.insert(0, str(src))
    os.environ.setdefault("MPLBACKEND", "Agg")


# ---------------------------------------------------------------------------- shared sweeps
KN_PAPER = [0.0, 1.2e4, 2.62e4, 6e4, 1.2e5, 6e5, 1.2e6]
KN_QUICK = [0.0, 1.2e5, 1.2e6]

# Full mode: the paper's grids and seeds. Time step: velocity Verlet dt = 1 ms with skin "auto" (the
# paper: 1e-4) where it was validated against 1e-4 run for run - the corridor (docs/accuracy.md) and
# bottleneck crowds with k_n >= STIFF_K_N (docs/reproduction.md: 14 points within 1.7 sigma);
# softer bottleneck crowds keep the paper's 1e-4 (at 1 ms they evacuate up to 20 % faster at
# v_d >= 4: 4.6 sigma at k_n = 0, v_d = 10). A run that raises SimulationUnstable is rerun at
# FINE_DT (run_sweep); --dt overrides the step everywhere.
FULL_STEP = {"dt": 1e-3, "skin": "auto"}
STIFF_K_N = 1.2e5  # [kg/s^2] bottleneck crowds at least this stiff run at FULL_STEP in full mode
FINE_DT = 2.5e-4  # [s] retry step after SimulationUnstable at a larger step


def bottleneck_steps(mode: str, grid: dict) -> list[tuple[dict, dict]]:
    """``[(sub-grid, step arguments), ...]``: in full mode the bottleneck grid's k_n values split
    into soft ones (the paper's dt = 1e-4: no step arguments, so their run ids equal those of the
    medium runs, which are reused) and stiff ones (FULL_STEP); other modes: the grid unchanged."""
    if mode != "full":
        return [(grid, {})]
    parts = []
    for stiff in (False, True):
        k_n = [k for k in grid["k_n"] if (k >= STIFF_K_N) == stiff]
        if k_n:
            parts.append(({**grid, "k_n": k_n}, FULL_STEP if stiff else {}))
    return parts


def part_seeds(args, step: dict, seeds: int) -> int:
    """Seeds of one :func:`bottleneck_steps` part: ``--soft-seeds`` for the soft (dt = 1e-4) part,
    else ``--seeds``, else the mode's ``seeds``."""
    if args.soft_seeds is not None and not step:
        return args.soft_seeds
    return args.seeds if args.seeds is not None else seeds

STATIONARY_FIXED = {  # bottleneck with re-injection (paper: sampled every 5 s from t = 20 s to 1000 s)
    "full": {"duration": 1000.0, "t_stationary": 20.0, "sample_interval": 5.0},  # + bottleneck_steps
    "quick": {"duration": 40.0, "t_stationary": 20.0, "sample_interval": 1.0},
    "smoke": {"duration": 4.0, "t_stationary": 2.0, "sample_interval": 1.0, "n_pedestrians": 36},
}
STATIONARY_FIXED["medium"] = {"duration": 120.0, "t_stationary": 20.0, "sample_interval": 2.0}
STATIONARY_SEEDS = {"full": 10, "medium": 2, "quick": 2, "smoke": 1}
STATIONARY_VD = {"full": [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0], "medium": [2.0, 4.0, 6.0, 8.0, 10.0],
                 "quick": [2.0, 6.0, 10.0], "smoke": [4.0]}
STATIONARY_KN = {"full": KN_PAPER, "medium": KN_QUICK, "quick": KN_QUICK, "smoke": [0.0, 1.2e6]}

CORRIDOR_FIXED = {  # periodic corridor, v_d = 1 (paper: 28 m x 22 m, sampled to t = 30-50 s)
    "full": {"length": 28.0, "width": 22.0, "duration": 50.0, "t_stationary": 30.0, "sample_interval": 1.0,
             **FULL_STEP},
    "quick": {"length": 10.0, "width": 8.0, "duration": 20.0, "t_stationary": 10.0, "sample_interval": 1.0},
    "smoke": {"length": 4.0, "width": 4.0, "duration": 1.0, "t_stationary": 0.5, "sample_interval": 0.5},
}
# medium: the paper's 28 m x 22 m at velocity Verlet dt = 1 ms with skin "auto", inside the seed
# noise for the default k_t (docs/accuracy.md); unstable runs fall back to FINE_DT (see run_sweep).
CORRIDOR_FIXED["medium"] = {"length": 28.0, "width": 22.0, "duration": 40.0, "t_stationary": 20.0,
                            "sample_interval": 1.0, "dt": 1e-3, "skin": "auto"}
CORRIDOR_SEEDS = {"full": 3, "medium": 1, "quick": 1, "smoke": 1}


def stationary_bottleneck_sweep(args, grid: dict) -> list[dict]:
    """The re-injection bottleneck sweep shared by fig_bottleneck_vx / _contacts / fig_blocking /
    fig_contact_networks (same folder, so common points run once); trajectories are recorded."""
    rows = []
    for part, step in bottleneck_steps(args.mode, grid):
        fixed = with_overrides(args, {**STATIONARY_FIXED[args.mode], **step})
        seeds = part_seeds(args, step, STATIONARY_SEEDS[args.mode])
        runs = int(np.prod([len(v) for v in part.values()])) * seeds
        print(f"this mode: {runs} runs of {fixed['duration']} s (k_n {part['k_n']}, dt = {fixed.get('dt', 1e-4):g} s)")
        rows += run_sweep(args, name="stationary_bottleneck", experiment="stationary_bottleneck", grid=part,
                          seeds=seeds, fixed=fixed, trajectories=True)
    return rows


def corridor_sweep(args, grid: dict, *, fixed_extra: dict | None = None) -> list[dict]:
    """The corridor sweep shared by the corridor figure scripts (same folder; trajectories recorded)."""
    fixed = with_overrides(args, {**CORRIDOR_FIXED[args.mode], **(fixed_extra or {})})
    seeds = args.seeds if args.seeds is not None else CORRIDOR_SEEDS[args.mode]
    runs = int(np.prod([len(v) for v in grid.values()])) * seeds
    print(f"this mode: {runs} runs of {fixed['duration']} s in a {fixed['length']} m x {fixed['width']} m corridor"
          f" (dt = {fixed.get('dt', 1e-4):g} s)")
    return run_sweep(args, name="corridor", experiment="corridor", grid=grid, seeds=seeds, fixed=fixed,
                     trajectories=True)


def stationary_estimate(label: str, runs: int) -> None:
    print_estimate(label, estimate_cpu_hours(runs=runs, simulated_seconds=1000.0, pedestrians=225,
                                             ns_per_ped_step=BOTTLENECK_NS_PER_PED_STEP))


def corridor_estimate(label: str, *, densities, runs_per_density: int) -> None:
    hours = sum(estimate_cpu_hours(runs=runs_per_density, simulated_seconds=50.0, pedestrians=rho * 28 * 22,
                                   ns_per_ped_step=CORRIDOR_NS_PER_PED_STEP) for rho in densities)
    print_estimate(label, hours)


def plot_series(ax, rows, *, by: str, x: str, y: str, label, where=None, logx_zero: float | None = None):
    """Mean over seeds of ``y`` vs ``x`` with error bars std / sqrt(n) (standard error of the mean,
    population std), one curve per value of ``by``; returns the grouped data (with the std).

    ``logx_zero``: draw x = 0 at this value (for a log k_n axis)."""
    data = grouped(rows, by=by, x=x, y=y, where=where)
    for key, (xs, mean, std, count) in data.items():
        sem = std / np.sqrt(np.maximum(count, 1))
        shown = f"{key:g}" if isinstance(key, (int, float)) else key
        print(f"  {y} vs {x} at {by} = {shown} (mean +- std/sqrt(n), n): " + ", ".join(
            f"{a:g}: {m:.4g}" + (f" +- {e:.2g} ({n})" if n > 1 else "") for a, m, e, n in zip(xs, mean, sem, count)))
        if logx_zero is not None:
            xs = np.where(xs == 0, logx_zero, xs)
        ax.errorbar(xs, mean, yerr=sem, marker="o", capsize=3, label=label(key))
    if logx_zero is not None:
        ax.set_xscale("log")
    return data
