"""How the corridor relaxes from each start (``corridor(start=...)``): flow and <v_x> vs time.

Reads a corridor sweep run with ``time_series_from=0`` (columns ``flow_t<t>``: the 1 m circle's flow per
snapshot, ``mean_vx_t<t>``: everyone's mean v_x) and prints, per start and density, the circle's flow
averaged over t = 10-30, 30-40, 40-50 and 30-50 s (the last is the sweep's ``flow``), everyone's mean
v_x at 10, 20, 30, 40, 50 s, and the relaxation time t_relax: the first snapshot from which the 5 s
running mean of everyone's <v_x> stays within ``--tolerance`` (default 5 %) of its 30-50 s mean, and the
trend of everyone's <v_x> over 30-50 s (least-squares slope x 10 s / mean, in %: a stationary window has
|trend| of the order of the fluctuations, a few %).
Draws everyone's flow rho <v_x> (solid) and the circle's flow (thin, 5 s running mean) vs t.

    python baselines/corridor_start_relaxation.py                      # docs/sweeps/fd-start-relaxation-K1371
    python baselines/corridor_start_relaxation.py docs/sweeps/OTHER --figure docs/figures/OTHER.png
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from _common import REPO, ensure_importable

ensure_importable()

from sfm_env.sweep import read_table  # noqa: E402

DEFAULT_SWEEP = REPO / "docs" / "sweeps" / "fd-start-relaxation-K1371"
DEFAULT_FIGURE = REPO / "docs" / "figures" / "corridor_start_relaxation-K1371.png"
RUNNING_MEAN = 5  # snapshots (5 s at the sweep's 1 s sampling)


def series(row: dict, prefix: str) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], values) of a run's ``<prefix><t>`` columns, in time order."""
    pairs = sorted((float(key[len(prefix):]), value) for key, value in row.items()
                   if key.startswith(prefix) and isinstance(value, (int, float)) and math.isfinite(value))
    return np.array([t for t, _ in pairs]), np.array([v for _, v in pairs])


def running_mean(values: np.ndarray, width: int = RUNNING_MEAN) -> np.ndarray:
    """Trailing mean over ``width`` samples (fewer at the start)."""
    sums = np.cumsum(np.concatenate([[0.0], values]))
    ends = np.arange(1, len(values) + 1)
    starts = np.maximum(ends - width, 0)
    return (sums[ends] - sums[starts]) / (ends - starts)


def relaxation_time(t: np.ndarray, mean_vx: np.ndarray, *, tolerance: float, t_stationary: float = 30.0) -> float:
    """First t [s] from which the running mean of <v_x> stays within ``tolerance`` (relative) of its mean
    over t >= t_stationary; NaN if never."""
    target = mean_vx[t >= t_stationary].mean()
    inside = np.abs(running_mean(mean_vx) - target) <= tolerance * abs(target)
    outside = np.flatnonzero(~inside)
    first = 0 if outside.size == 0 else outside[-1] + 1
    return float(t[first]) if first < len(t) else math.nan


def trend(t: np.ndarray, values: np.ndarray, *, low: float, high: float) -> float:
    """Least-squares slope of ``values`` over low <= t <= high, times 10 s, relative to their mean [%]."""
    inside = (t >= low - 1e-9) & (t <= high + 1e-9)
    slope = np.polyfit(t[inside], values[inside], 1)[0]
    return float(100.0 * 10.0 * slope / values[inside].mean())


def window_mean(t: np.ndarray, values: np.ndarray, low: float, high: float) -> float:
    """Mean of the samples with low <= t <= high (the sweep's 30-50 s window includes both ends)."""
    return float(values[(t >= low - 1e-9) & (t <= high + 1e-9)].mean())


def summarise(rows: list[dict], *, tolerance: float) -> list[dict]:
    """One summary dict per run that has a time series (see the module docstring)."""
    out = []
    for row in rows:
        if row["error"] or not any(key.startswith("flow_t") for key in row):
            continue
        t, flow = series(row, "flow_t")
        tv, vx = series(row, "mean_vx_t")
        out.append({
            "start": row.get("start") or "lattice", "density": row["density"], "k_n": row.get("k_n"),
            "k_t": row.get("k_t"),
            "seed": row["seed"], "flow": row["flow"], "flow_10_30": window_mean(t, flow, 10, 30),
            "flow_30_40": window_mean(t, flow, 30, 40), "flow_40_50": window_mean(t, flow, 40, 50),
            **{f"vx_{s}": window_mean(tv, vx, s, s) for s in (10, 20, 30, 40, 50)},
            "t_relax": relaxation_time(tv, vx, tolerance=tolerance, t_stationary=row["t_stationary"]),
            "vx_trend": trend(tv, vx, low=row["t_stationary"], high=row["duration"]),
            "limited_stationary": row.get("limited_velocities_stationary"), "t": t, "flow_series": flow,
            "vx_series": vx, "wall_time_s": row["wall_time_s"],
        })
    return sorted(out, key=lambda r: (str(r["k_n"]), str(r["k_t"]), r["density"], r["start"], r["seed"]))


def markdown(summary: list[dict]) -> str:
    lines = ["| k_n | k_t | rho | start | J 10-30 s | J 30-40 s | J 40-50 s | **J 30-50 s** "
             "| <v_x> at 10 / 20 / 30 / 40 / 50 s "
             "| t_relax (s) | <v_x> trend 30-50 s (% per 10 s) | cap rescalings after 30 s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary:
        k_t = "default" if r["k_t"] is None else f"{r['k_t']:g}"
        lines.append(f"| {r['k_n']:g} | {k_t} | {r['density']:g} | {r['start']} | {r['flow_10_30']:.2f} | "
                     f"{r['flow_30_40']:.2f} | "
                     f"{r['flow_40_50']:.2f} | **{r['flow']:.2f}** | "
                     + " / ".join(f"{r[f'vx_{s}']:.3f}" for s in (10, 20, 30, 40, 50))
                     + f" | {r['t_relax']:.0f} | {r['vx_trend']:+.1f} | {r['limited_stationary']} |")
    return "\n".join(lines)


def figure(summary: list[dict], path: Path) -> None:
    from matplotlib.figure import Figure

    densities = sorted({r["density"] for r in summary})
    fig = Figure(figsize=(4.5 * len(densities), 3.8))
    colours = {"lattice": "C0", "jittered": "C1", "random": "C2"}
    for k, density in enumerate(densities):
        ax = fig.add_subplot(1, len(densities), k + 1)
        for r in (r for r in summary if r["density"] == density):
            colour = colours.get(r["start"], "k")
            ax.plot(r["t"], density * r["vx_series"], color=colour, label=f"{r['start']}: everyone, rho <v_x>")
            ax.plot(r["t"], running_mean(r["flow_series"]), color=colour, linewidth=0.7, linestyle="--",
                    label=f"{r['start']}: 1 m circle (5 s mean)")
        ax.axvline(30.0, color="0.6", linewidth=0.7)
        ax.set_title(f"rho = {density:g} p/m$^2$")
        ax.set_xlabel("t (s)")
        if k == 0:
            ax.set_ylabel("flow (p/(m s))")
            ax.legend(fontsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print("figure:", path)


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sweep", nargs="?", default=str(DEFAULT_SWEEP), help="corridor sweep folder")
    parser.add_argument("--figure", default=str(DEFAULT_FIGURE))
    parser.add_argument("--tolerance", type=float, default=0.05, help="relative band of t_relax")
    args = parser.parse_args(argv)
    summary = summarise(read_table(Path(args.sweep) / "results.csv"), tolerance=args.tolerance)
    print(markdown(summary))
    figure(summary, Path(args.figure))
    return summary


if __name__ == "__main__":
    main()
