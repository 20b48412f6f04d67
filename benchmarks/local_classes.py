"""Where local time stepping spends its work: the share of pedestrians in each step class over time,
and the share of the steps they take, for the bottleneck cases and the corridor of
``benchmarks/speed_accuracy.py``.

Class c steps ``H / 2^c`` (H, the coarse step, varies with the state); a pedestrian of class c
takes ``2^c`` steps per coarse step, so its share of the work is ``n_c 2^c / sum_c n_c 2^c``.
One seed per case (seed 0), ``dt="local"`` with the default ``LocalSteps``. Writes
``docs/figures/local_classes.png`` and prints a per-case summary (mean pedestrian share per class,
mean work share per class, mean coarse step).

    python benchmarks/local_classes.py [--safety 1.0] [--out docs/figures/local_classes.png]
"""
from __future__ import annotations

import argparse

import numpy as np

from sfm_env import SFMParams, SimulationUnstable, Simulator
from sfm_env.scenarios import bottleneck, corridor
from sfm_env.stability import LocalSteps

CASES = (
    ("bottleneck k_n = 1.2e5, v_d = 4", lambda: bottleneck(params=SFMParams(desired_speed=4.0, k_n=1.2e5), seed=0),
     40.0),
    ("bottleneck k_n = 2.62e4, v_d = 4", lambda: bottleneck(params=SFMParams(desired_speed=4.0, k_n=2.62e4), seed=0),
     60.0),
    ("bottleneck k_n = 1.2e6, v_d = 6", lambda: bottleneck(params=SFMParams(desired_speed=6.0, k_n=1.2e6), seed=0),
     20.0),
    ("bottleneck k_n = 0, v_d = 10", lambda: bottleneck(params=SFMParams(desired_speed=10.0, k_n=0.0), seed=0,
                                                        door_wall="exit"), 20.0),
    ("corridor rho = 7, 28 x 8 m", lambda: corridor(params=SFMParams(), density=7.0, length=28.0, width=8.0, seed=0),
     1.0),
)


def classes_of(make, duration: float, safety: float):
    """``(start [s], coarse step [s], counts)`` per coarse step of one run (up to a failure)."""
    sim = Simulator(make(), dt="local", local_steps=LocalSteps(safety=safety))
    failure = None
    try:
        sim.run(duration)
    except SimulationUnstable as error:
        failure = f"stopped at t = {error.time:.2f} s: {error.reason[:90]}"
    return (*sim.step_classes, failure)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--safety", type=float, default=LocalSteps().safety)
    parser.add_argument("--out", default="docs/figures/local_classes.png")
    args = parser.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(CASES), figsize=(4.2 * len(CASES), 6.4), squeeze=False)
    print("| case | mean coarse step [ms] | pedestrians per class (%) | steps per class (%) |")
    print("|---|---|---|---|")
    for column, (name, make, duration) in enumerate(CASES):
        times, steps, counts, failure = classes_of(make, duration, args.safety)
        top = int(np.flatnonzero(counts.sum(axis=0))[-1]) if counts.size else 0
        counts = counts[:, :top + 1].astype(float)
        people = counts / counts.sum(axis=1, keepdims=True)
        work = counts * 2.0 ** np.arange(top + 1)
        work /= work.sum(axis=1, keepdims=True)
        for row, share, label in ((0, people, "share of pedestrians"), (1, work, "share of the steps taken")):
            ax = axes[row, column]
            ax.stackplot(times, share.T, labels=[f"class {c} (H/{2 ** c})" for c in range(top + 1)])
            ax.set_ylim(0, 1)
            ax.set_xlabel("t [s]")
            ax.set_ylabel(label)
            if row == 0:
                ax.set_title(name + ("\n" + failure if failure else ""), fontsize=8)
                twin = ax.twinx()
                twin.plot(times, steps * 1e3, color="k", lw=0.6)
                twin.set_ylabel("coarse step H [ms]", fontsize=7)
        axes[0, column].legend(fontsize=6, loc="lower left")
        weights = steps  # each coarse step weighted by its duration
        mean_people = (people * weights[:, None]).sum(axis=0) / weights.sum()
        mean_work = (work * weights[:, None]).sum(axis=0) / weights.sum()
        print(f"| {name} | {1e3 * steps.sum() / len(steps):.2f} | "
              + " / ".join(f"{100 * p:.0f}" for p in mean_people) + " | "
              + " / ".join(f"{100 * w:.0f}" for w in mean_work) + " |" + (f" {failure}" if failure else ""))
    fig.suptitle(f"local time stepping: where the work goes (safety {args.safety:g}, seed 0)", fontsize=10)
    fig.tight_layout()
    fig.savefig(args.out, dpi=110)
    print(f"\nfigure: {args.out}")


if __name__ == "__main__":
    main()
