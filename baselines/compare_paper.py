"""Our evacuation times against the authors' published ones (paper Fig. vd_vs_te), point by point.

    python baselines/compare_paper.py                                     # docs/sweeps/evacuation-full
    python baselines/compare_paper.py docs/sweeps/evacuation-full --markdown docs/sweeps/evacuation-full/vs_paper.md \
        --figure docs/figures/evacuation_time_vs_paper.png
    python baselines/compare_paper.py runs/evacuation --where removal_distance=0   # only the runs with a setting
    python baselines/compare_paper.py --paper-statistics --markdown docs/sweeps/evacuation-paper-statistics.md \
        --figure docs/figures/evacuation_time_vs_paper.png          # the merged 10-seed tables (PAPER_STATISTICS)

The published numbers (mean, standard deviation and number of runs per k_n and v_d) are
``data/paper/evacuation_time.csv`` (its source line at the top). For every (k_n, v_d) that both
have: ours (mean, sample std, n over the sweep's finished runs), the paper's, the relative
difference ``(ours - paper) / paper`` and ``z = (ours - paper) / sqrt(s_o^2 / n_o + s_p^2 / n_p)``
(difference in units of the two means' combined standard error). Summary: the median |relative
difference|, how many points are within 10 %, how many have |z| < 2, and chi^2 = sum z^2 per point.

Several sweep folders are merged point by point: a later folder's runs *replace* an earlier one's at
every (k_n, v_d) it holds (runs of different set-ups are never pooled). ``--paper-statistics`` merges
PAPER_STATISTICS, the sweeps that give every point the paper's 10 seeds.
"""
from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

import numpy as np

from _common import key_value

REPO = Path(__file__).resolve().parents[1]
PAPER_CSV = REPO / "data" / "paper" / "evacuation_time.csv"
SWEEPS = REPO / "docs" / "sweeps"
DEFAULT_SWEEP = SWEEPS / "evacuation-full"
# The paper's full statistics, 10 seeds at every k_n and v_d (docs/reproduction.md §1), in merge order:
# the full pass (stiff crowds k_n >= 1.2e5 at 1 ms, 10 seeds; its 5-seed soft points are all replaced),
# then the soft crowds (k_n <= 6e4) at the paper's 1e-4, 10 seeds: v_d 0.5-2, 3-5, 6-7 (authors' door
# wall), 7-10 for k_n = 0 and 8-10 for the others (authors' door wall; at k_n = 0, v_d = 7 the same runs
# as in vd6-7).
PAPER_STATISTICS = ["evacuation-full", "evacuation-soft-low-speed", "evacuation-soft-mid-speed",
                    "evacuation-soft-exit-wall-vd6-7", "evacuation-soft-exit-wall", "evacuation-soft-exit-wall-kn"]


def load_paper(path: Path = PAPER_CSV) -> dict:
    """``{(k_n, v_d): (mean [s], sd [s], n)}`` of the published evacuation times."""
    with open(path, newline="") as f:
        rows = csv.DictReader(line for line in f if line.strip() and not line.startswith("#"))
        return {(float(r["k_n"]), float(r["desired_speed"])): (float(r["evacuation_time_mean"]),
                                                              float(r["evacuation_time_sd"]), int(r["n_runs"]))
                for r in rows}


def _matches(row: dict, where: dict) -> bool:
    for key, value in where.items():
        have = row.get(key, "")
        try:
            if not math.isclose(float(have), float(value)):
                return False
        except ValueError:
            if str(have) != str(value):
                return False
    return True


def _load_points(folder: Path, where: dict | None = None) -> dict:
    """``{(k_n, v_d): (list of finished evacuation times [s], runs left out)}`` of a sweep's ``results.csv``."""
    times, left_out = {}, {}
    with open(Path(folder) / "results.csv", newline="") as f:
        for row in csv.DictReader(f):
            if where and not _matches(row, where):
                continue
            key = (float(row["k_n"]), float(row["desired_speed"]))
            times.setdefault(key, [])
            left_out.setdefault(key, 0)
            t_e = float(row["evacuation_time"]) if row["evacuation_time"] not in ("", None) else math.inf
            if row.get("error") or not math.isfinite(t_e):
                left_out[key] += 1
            else:
                times[key].append(t_e)
    return {key: (times[key], left_out[key]) for key in times}


def load_ours(folder: Path, where: dict | None = None) -> tuple[dict, int]:
    """``({(k_n, v_d): array of evacuation times [s]}, runs left out)`` from a sweep's ``results.csv``
    (finished runs only: an error or an infinite time is left out and counted)."""
    ours, _, left_out = load_merged([folder], where)
    return ours, left_out


def load_merged(folders, where: dict | None = None) -> tuple[dict, dict, int]:
    """``(ours, source, left_out)`` over several sweeps: ``ours`` as :func:`load_ours`, ``source[(k_n, v_d)]``
    the folder whose runs it holds. A later folder replaces an earlier one at every point it has runs
    for (finished or not); ``left_out`` counts the left-out runs of the points kept."""
    points, source = {}, {}
    for folder in folders:
        for key, value in _load_points(folder, where).items():
            points[key], source[key] = value, Path(folder)
    ours = {key: np.asarray(times) for key, (times, _) in points.items() if times}
    return ours, {key: source[key] for key in ours}, sum(n for _, n in points.values())


def compare(ours: dict, paper: dict) -> list[dict]:
    """One row per point both have, sorted by (k_n, v_d)."""
    rows = []
    for key in sorted(set(ours) & set(paper)):
        t = ours[key]
        p_mean, p_sd, p_n = paper[key]
        mean = float(t.mean())
        sd = float(t.std(ddof=1)) if t.size > 1 else float("nan")
        se2 = (sd ** 2 / t.size if t.size > 1 else 0.0) + p_sd ** 2 / p_n
        rows.append({"k_n": key[0], "desired_speed": key[1], "ours_mean": mean, "ours_sd": sd, "ours_n": int(t.size),
                     "paper_mean": p_mean, "paper_sd": p_sd, "paper_n": p_n, "relative": (mean - p_mean) / p_mean,
                     "z": (mean - p_mean) / math.sqrt(se2) if se2 > 0 else float("nan")})
    return rows


def summary(rows: list[dict]) -> dict:
    rel = np.abs([r["relative"] for r in rows])
    z = np.asarray([r["z"] for r in rows])
    z = z[np.isfinite(z)]
    return {"points": len(rows), "median_abs_relative": float(np.median(rel)) if len(rows) else float("nan"),
            "within_10_percent": int((rel <= 0.10).sum()), "abs_z_below_2": int((np.abs(z) < 2).sum()),
            "chi2_per_point": float((z ** 2).mean()) if z.size else float("nan")}


def markdown(rows: list[dict], stats: dict, *, source: str, sources: dict | None = None) -> str:
    """The per-point table; ``sources`` (``{(k_n, v_d): folder name}``, merged sweeps) adds a column."""
    lines = [f"Ours: `{source}`; paper: `data/paper/evacuation_time.csv`. Relative difference (ours - paper) / paper; "
             "z = difference / sqrt(s_o^2/n_o + s_p^2/n_p).", "",
             f"**{stats['points']} points: median |relative difference| {100 * stats['median_abs_relative']:.1f} %, "
             f"{stats['within_10_percent']} within 10 %, {stats['abs_z_below_2']} with |z| < 2, "
             f"chi^2 per point {stats['chi2_per_point']:.2f}.**", "",
             "| k_n | v_d | ours (s), mean ± sd (n) | paper (s), mean ± sd (n) | relative | z |"
             + (" sweep |" if sources else ""), "|---|---|---|---|---|---|" + ("---|" if sources else "")]
    for r in rows:
        flag = "**" if abs(r["relative"]) > 0.10 else ""
        lines.append(f"| {r['k_n']:g} | {r['desired_speed']:g} | {r['ours_mean']:.1f} ± {r['ours_sd']:.1f} ({r['ours_n']}) "
                     f"| {r['paper_mean']:.1f} ± {r['paper_sd']:.1f} ({r['paper_n']}) | {flag}{100 * r['relative']:+.1f} %{flag} "
                     f"| {r['z']:+.1f} |" + (f" {sources[(r['k_n'], r['desired_speed'])]} |" if sources else ""))
    return "\n".join(lines) + "\n"


def overlay_paper(ax, paper: dict, k_n: float, **style) -> None:
    """The paper's points of one k_n on ``ax``: open markers, error bars sd / sqrt(n)."""
    pts = sorted((v, m, s / math.sqrt(n)) for (k, v), (m, s, n) in paper.items() if math.isclose(k, k_n))
    if pts:
        v, m, e = np.asarray(pts).T
        ax.errorbar(v, m, yerr=e, fmt="s", mfc="none", capsize=2, **style)


def figure(ours: dict, paper: dict, path: Path, *, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k_ns = sorted({k for k, _ in ours})
    cols = 4
    rows_n = math.ceil(len(k_ns) / cols)
    fig, axes = plt.subplots(rows_n, cols, figsize=(3.2 * cols, 2.7 * rows_n), sharex=True, sharey=True, squeeze=False)
    for ax, k_n in zip(axes.flat, k_ns):
        pts = sorted((v, t.mean(), t.std(ddof=1) / math.sqrt(t.size) if t.size > 1 else 0.0)
                     for (k, v), t in ours.items() if k == k_n)
        v, m, e = np.asarray(pts).T
        ax.errorbar(v, m, yerr=e, marker="o", ms=3, capsize=2, color="C0", label="ours")
        overlay_paper(ax, paper, k_n, color="C3", ms=4, label="paper")
        ax.set_title(f"$k_n$ = {k_n:g} kg/s$^2$", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(k_ns):]:
        ax.axis("off")
    axes.flat[0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("$v_d$ (m/s)")
    for ax in axes[:, 0]:
        ax.set_ylabel("$t_e$ (s), 80 % out")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _relative(folder: Path) -> str:
    try:
        return str(Path(folder).resolve().relative_to(REPO))
    except ValueError:
        return str(folder)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="*", type=Path, metavar="sweep",
                    help="sweep folders with results.csv, merged in order (default: docs/sweeps/evacuation-full)")
    ap.add_argument("--paper-statistics", action="store_true",
                    help="merge PAPER_STATISTICS (docs/sweeps/...): 10 seeds at every point")
    ap.add_argument("--where", action="append", default=[], metavar="KEY=VALUE", type=key_value,
                    help="only the runs whose results.csv column KEY equals VALUE (repeatable)")
    ap.add_argument("--markdown", type=Path, default=None, help="write the per-point table here")
    ap.add_argument("--figure", type=Path, default=None, help="ours with the published points overlaid, per k_n")
    args = ap.parse_args(argv)
    if args.paper_statistics and args.sweeps:
        ap.error("--paper-statistics names its own sweeps: give no sweep folder with it")
    folders = [SWEEPS / name for name in PAPER_STATISTICS] if args.paper_statistics else (args.sweeps or [DEFAULT_SWEEP])
    paper = load_paper()
    ours, sources, left_out = load_merged(folders, dict(args.where))
    if not ours:
        raise SystemExit(f"no finished evacuation runs in {', '.join(str(f / 'results.csv') for f in folders)}")
    rows = compare(ours, paper)
    stats = summary(rows)
    source = " + ".join(_relative(f) for f in folders)
    text = markdown(rows, stats, source=source + "".join(f", {k}={v}" for k, v in args.where),
                    sources={key: Path(f).name for key, f in sources.items()} if len(folders) > 1 else None)
    print(text)
    if left_out:
        print(f"({left_out} runs left out: an error or no evacuation time)", file=sys.stderr)
    if args.markdown:
        args.markdown.write_text(text)
    if args.figure:
        shown = "the merged 10-seed tables" if args.paper_statistics else source
        figure(ours, paper, args.figure, title=f"evacuation time: ours ({shown}) and the paper's published points")
    return {"rows": rows, "summary": stats, "left_out": left_out, "sources": sources}


if __name__ == "__main__":
    main()
