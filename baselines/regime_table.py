"""Where is the faster-is-slower regime? The plain SFM's evacuation time by crowd size, stiffness and v_d.

    python baselines/regime_table.py                      # N 50/100/225 x k_n 0/1.2e5 x v_d 1.5/2/4/6, 5 seeds, ~6 min
    python baselines/regime_table.py --sizes 50 --seeds 3

Every point is the bottleneck env (``sfm_env/Bottleneck-v0``, jittered start, the env's validated
physics step: 1 ms for k_n >= 1.2e5, the paper's 1e-4 s for softer crowds) run with the plain SFM
(:class:`~sfm_env.policies.DesireForcePolicy`) on seeds 1,000,000 + k; t_e = 80 % out. A setting
shows faster-is-slower when t_e at a high v_d exceeds the minimum over the lower v_d: the printed
"FIS" column is ``t_e(v_d = max) / min t_e`` (> 1: slower when faster). docs/environment.md quotes
the table.
"""
from __future__ import annotations

import argparse
import time

import numpy as np

import sfm_env
from sfm_env.policies import DesireForcePolicy

SEEDS0 = 1_000_000


def point(n: int, k_n: float, v_d: float, seeds: int) -> tuple[float, float, float]:
    """(mean t_e [s], std [s], wall [s]) of the plain SFM at one setting."""
    t0 = time.perf_counter()
    result = sfm_env.evaluate(DesireForcePolicy(), "sfm_env/Bottleneck-v0", seeds=[SEEDS0 + k for k in range(seeds)],
                              n_pedestrians=n, desired_speed=v_d, k_n=k_n, start="jittered", max_cycles=3000)
    t = np.asarray(result.evacuation_times, float)
    return float(t.mean()), float(t.std(ddof=1)) if t.size > 1 else 0.0, time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 225])
    ap.add_argument("--k-n", type=float, nargs="+", default=[0.0, 1.2e5])
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.5, 2.0, 4.0, 6.0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args(argv)
    header = " | ".join(f"v_d = {v:g}" for v in args.speeds)
    print(f"| N | k_n | {header} | FIS: t_e(v_d = {max(args.speeds):g}) / min | wall (s) |")
    print("|---|---|" + "---|" * len(args.speeds) + "---|---|")
    table = {}
    for n in args.sizes:
        for k_n in args.k_n:
            cells = [point(n, k_n, v, args.seeds) for v in args.speeds]
            means = [c[0] for c in cells]
            table[(n, k_n)] = cells
            fis = means[-1] / min(means)
            print(f"| {n} | {k_n:g} | " + " | ".join(f"{m:.1f} ± {s:.1f}" for m, s, _ in cells) +
                  f" | {fis:.2f} | {sum(c[2] for c in cells):.0f} |", flush=True)
    return table


if __name__ == "__main__":
    main()
