"""Stability map: the largest stable dt per integrator vs (k_n, k_t), next to the estimate.

A dt is "stable" if the run of ``duration`` ends without SimulationUnstable. The ladder of dt
is walked from the largest down; the first stable one is reported (with the estimate of
sfm_env.stability for the initial state, no safety factor). Quick mode (default): corridor
28 x 8 m at rho = 7 for 0.5 s and the bottleneck (225, v_d = 6) for 2 s, k_n in {0, 1.2e5, 1.2e6},
k_t in {2.4e5, 2.4e6}. ``--full``: the issue's grid, 1 s / 4 s.

    nice -n 10 python benchmarks/stability_map.py [--full] [--out docs/figures/stability_map.json]
    python benchmarks/stability_map.py --plot     # docs/figures/stability_map.png from the JSON

The chart puts next to the measurements the a-priori limit of
``stability.theoretical_dt_limit`` for a pedestrian with ``THEORY_CONTACTS`` contacts of depth
``THEORY_OVERLAP`` (a dense jam) and, for the corridor, the estimate of the initial state.
"""
from __future__ import annotations

import argparse
import itertools
import json
import time

from sfm_env import SFMParams, SimulationUnstable, Simulator, stability
from sfm_env.scenarios import bottleneck, corridor

INTEGRATORS = ("velocity_verlet", "semi_implicit_euler", "split")
LADDER = [1.6e-2 / 2 ** k for k in range(10)]  # 16 ms ... 31 us
THEORY_CONTACTS = 6
THEORY_OVERLAP = 0.03  # [m]


def make_scene(name: str, params: SFMParams):
    if name == "corridor":
        return corridor(params=params, density=7.0, length=28.0, width=8.0, seed=0)
    return bottleneck(params=params.replace(desired_speed=6.0), seed=0)


def largest_stable_dt(scene, integrator: str, duration: float) -> float:
    for dt in LADDER:
        try:
            Simulator(scene, dt=dt, integrator=integrator).run(duration)
            return dt
        except SimulationUnstable:
            continue
    return 0.0


def plot(rows: list[dict], path: str) -> None:
    """Largest stable dt vs k_t (left) and vs k_n (right) per integrator, with the theory."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scenes = sorted({r["scene"] for r in rows})
    fig, axes = plt.subplots(len(scenes), 2, figsize=(11, 4.0 * len(scenes)), squeeze=False)
    styles = {2.4e5: "-", 1.2e6: "-.", 2.4e6: "--"}
    for row_axes, scene in zip(axes, scenes):
        mine = [r for r in rows if r["scene"] == scene]
        k_ns = sorted({r["k_n"] for r in mine})
        k_ts = sorted({r["k_t"] for r in mine})
        for c, integrator in enumerate(INTEGRATORS):
            colour = f"C{c}"
            for k_n, marker in zip(k_ns, "osD^"):
                pts = sorted((r for r in mine if r["integrator"] == integrator and r["k_n"] == k_n),
                             key=lambda r: r["k_t"])
                row_axes[0].loglog([r["k_t"] for r in pts], [max(r["measured"], 1e-5) for r in pts], marker=marker,
                                   color=colour, ls="-", label=f"{integrator}, k_n={k_n:g}")
            for k_t in k_ts:
                pts = sorted((r for r in mine if r["integrator"] == integrator and r["k_t"] == k_t),
                             key=lambda r: r["k_n"])
                x = [max(r["k_n"], 1e3) for r in pts]
                row_axes[1].loglog(x, [max(r["measured"], 1e-5) for r in pts], "o", color=colour, ls=styles.get(k_t, ":"),
                                   label=f"{integrator}, k_t={k_t:g}")
                theory = [stability.theoretical_dt_limit(params=SFMParams(k_n=r["k_n"], k_t=k_t), integrator=integrator,
                                                         overlap=THEORY_OVERLAP, contacts=THEORY_CONTACTS) for r in pts]
                row_axes[1].loglog(x, theory, color=colour, ls=styles.get(k_t, ":"), lw=0.8, alpha=0.5)
            theory = [stability.theoretical_dt_limit(params=SFMParams(k_n=1.2e5, k_t=k_t), integrator=integrator,
                                                     overlap=THEORY_OVERLAP, contacts=THEORY_CONTACTS) for k_t in k_ts]
            row_axes[0].loglog(k_ts, theory, color=colour, ls=":", lw=1.5, label=f"{integrator}: theory (k_n=1.2e5)")
        row_axes[0].axhline(LADDER[0], color="0.6", lw=0.6)
        row_axes[1].axhline(LADDER[0], color="0.6", lw=0.6)
        row_axes[0].set_xlabel("k_t [kg/(m s)]")
        row_axes[1].set_xlabel("k_n [kg/s^2] (0 drawn at 1e3); thin lines: theory")
        for ax in row_axes:
            ax.set_ylabel("largest stable dt [s] (grey: ladder top)")
            ax.set_title(f"{scene} ({mine[0]['duration']:g} s)", fontsize=9)
            ax.legend(fontsize=6, ncol=2)
    fig.text(0.01, 0.005, f"theory: stability.theoretical_dt_limit, {THEORY_CONTACTS} contacts of "
             f"{THEORY_OVERLAP} m overlap", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"chart: {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true")
    parser.add_argument("--out", default="docs/figures/stability_map.json")
    parser.add_argument("--plot", action="store_true", help="only draw the chart from --out")
    args = parser.parse_args()
    if args.plot:
        with open(args.out) as fh:
            plot(json.load(fh), args.out.replace(".json", ".png"))
        return
    k_ns = (0.0, 1.2e4, 1.2e5, 1.2e6) if args.full else (0.0, 1.2e5, 1.2e6)
    k_ts = (2.4e5, 1.2e6, 2.4e6) if args.full else (2.4e5, 2.4e6)
    durations = {"corridor": 1.0, "bottleneck": 4.0} if args.full else {"corridor": 0.5, "bottleneck": 2.0}
    rows = []
    print("| scene | k_n | k_t | integrator | largest stable dt [s] | estimate [s] | wall [s] |")
    print("|---|---|---|---|---|---|---|")
    for name, k_n, k_t in itertools.product(durations, k_ns, k_ts):
        scene = make_scene(name, SFMParams(k_n=k_n, k_t=k_t))
        for integrator in INTEGRATORS:
            t0 = time.perf_counter()
            measured = largest_stable_dt(scene, integrator, durations[name])
            estimate = stability.state_dt_limit(Simulator(scene, dt=1e-4, integrator=integrator))
            wall = time.perf_counter() - t0
            rows.append(dict(scene=name, k_n=k_n, k_t=k_t, integrator=integrator, measured=measured,
                             estimate=estimate, duration=durations[name]))
            print(f"| {name} | {k_n:.2g} | {k_t:.2g} | {integrator} | {measured:.3g} | {estimate:.3g} | {wall:.1f} |",
                  flush=True)
    with open(args.out, "w") as fh:
        json.dump(rows, fh, indent=1)
    plot(rows, args.out.replace(".json", ".png"))


if __name__ == "__main__":
    main()
