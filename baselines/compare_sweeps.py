"""Compare two sweep tables point by point: mean +- std/sqrt(n) of a metric and the difference in sigmas.

Used for the time-step checks of docs/reproduction.md, e.g. the full mode's dt = 1 ms against the
medium mode's dt = 1e-4 (same scenes, different seeds):

    python baselines/compare_sweeps.py docs/sweeps/evacuation-medium docs/sweeps/evacuation-dt1ms-check \\
        --metric evacuation_time --by desired_speed k_n

Rows with an error are skipped; only points present in both tables are listed.
``z = (mean_b - mean_a) / sqrt(sem_a^2 + sem_b^2)``; the chi-square of the z (points with n >= 2 on
both sides) is printed for each value of the first ``--by`` column and in all.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from _common import ensure_importable

ensure_importable()

from sfm_env.sweep import RESULTS_FILE, read_table  # noqa: E402


def point_statistics(rows, *, metric: str, by: list[str], where: dict) -> dict:
    """{(values of ``by``): (mean, std/sqrt(n), n)} of the finite ``metric`` values."""
    groups: dict = {}
    for row in rows:
        if row["error"] or any(row.get(k) != v for k, v in where.items()):
            continue
        value = row[metric]
        if isinstance(value, (int, float)) and math.isfinite(value):
            groups.setdefault(tuple(row[k] for k in by), []).append(float(value))
    out = {}
    for key, values in groups.items():
        n = len(values)
        mean = sum(values) / n
        std = math.sqrt(sum((v - mean) ** 2 for v in values) / n)
        out[key] = (mean, std / math.sqrt(n), n)
    return out


def main(argv=None) -> list[tuple]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", type=Path, help="sweep folder (or results.csv) A")
    parser.add_argument("b", type=Path, help="sweep folder (or results.csv) B")
    parser.add_argument("--metric", required=True)
    parser.add_argument("--by", nargs="+", required=True, help="columns that identify a point")
    parser.add_argument("--where-a", nargs="*", default=[], metavar="COL=VALUE", help="filter rows of A (numbers)")
    parser.add_argument("--where-b", nargs="*", default=[], metavar="COL=VALUE", help="filter rows of B (numbers)")
    args = parser.parse_args(argv)

    def table(path: Path):
        return read_table(path / RESULTS_FILE if path.is_dir() else path)

    def filters(items):
        return {k: float(v) for k, v in (item.split("=", 1) for item in items)}

    a = point_statistics(table(args.a), metric=args.metric, by=args.by, where=filters(args.where_a))
    b = point_statistics(table(args.b), metric=args.metric, by=args.by, where=filters(args.where_b))
    print(f"{' '.join(args.by)} | A: {args.a.name} | B: {args.b.name} | z = (B - A)/sigma")
    lines, chi2 = [], {}
    for key in sorted(set(a) & set(b)):
        ma, ea, na = a[key]
        mb, eb, nb = b[key]
        z = (mb - ma) / math.hypot(ea, eb) if na > 1 and nb > 1 and math.hypot(ea, eb) > 0 else math.nan
        if math.isfinite(z):
            chi2.setdefault(key[0], []).append(z * z)
        lines.append((key, ma, ea, na, mb, eb, nb, z))
        print(f"{' '.join(f'{k:g}' for k in key)} | {ma:.4g} +- {ea:.2g} ({na}) | {mb:.4g} +- {eb:.2g} ({nb}) | {z:+.1f}")
    for first, terms in sorted(chi2.items()):
        print(f"chi-square at {args.by[0]} = {first:g}: {sum(terms):.1f} over {len(terms)} points")
    total = [t for terms in chi2.values() for t in terms]
    print(f"chi-square {sum(total):.1f} over {len(total)} points (expect ~{len(total)} +- "
          f"{math.sqrt(2 * len(total)):.0f} if A and B agree); {len(set(a) ^ set(b))} points in only one table")
    return lines


if __name__ == "__main__":
    main()
