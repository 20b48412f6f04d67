"""Cost per pedestrian-step against N at fixed density, and batched-scene throughput.

    nice -n 10 python benchmarks/scaling.py --density 7 --sizes 225 1000 5000 20000 50000 [--parallel]
    nice -n 10 python benchmarks/scaling.py --batched 1 8 64      # physics steps/s (pedestrians x integration steps), 225-pedestrian bottlenecks

Scaling: corridors of fixed width (``--width``, default 5.5 m) made longer to hold N pedestrians
at ``--density``; each size runs about ``--work`` pedestrian-steps (at least 20 steps), the
fastest of ``--repeats`` runs is kept. Writes ``docs/figures/scaling.png`` (log-log cost vs N)
with ``--plot``. Batched: B bottleneck scenes (v_d = 1 m/s, different seeds) stepped together
by :class:`sfm_env.vector.BatchedSimulator` for ``--steps`` steps. Prints a JSON line.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.vector import BatchedSimulator

FIGURE = Path(__file__).resolve().parents[1] / "docs" / "figures" / "scaling.png"


def reordered(corridor: sfm_env.Scene, order: str) -> sfm_env.Scene:
    """The corridor with its pedestrians numbered ``"built"`` (as generated: lattice rows),
    ``"shuffled"`` (random order, seed 0) or ``"sorted"`` (shuffled, then
    :meth:`~sfm_env.Scene.sorted_spatially`). The physics is the same; only the memory order of
    neighbours differs."""
    if order == "built":
        return corridor
    scene = corridor.permuted(np.random.default_rng(0).permutation(corridor.n_pedestrians))
    return scene.sorted_spatially()[0] if order == "sorted" else scene


def cost_per_pedestrian_step(*, n: int, density: float, width: float, parallel: bool, work: float,
                             repeats: int, order: str = "built") -> list[dict]:
    """Fastest ns per pedestrian-step of a corridor holding ``n`` pedestrians at ``density``, for
    the serial kernel and (``parallel``) the parallel one; the two simulations are timed in
    alternation, so that a slow spell of the machine hits both. ``order``: the pedestrians'
    numbering (:func:`reordered`)."""
    scene = sfm_env.scenarios.corridor(density=density, seed=0, length=n / (density * width), width=width)
    scene = reordered(scene, order)
    sims = [sfm_env.Simulator(scene, parallel=p) for p in ((False, True) if parallel else (False,))]
    for sim in sims:
        sim.step(2)
    steps = max(20, int(work / sims[0].n_pedestrians))
    best = [float("inf")] * len(sims)
    for _ in range(repeats):
        for k, sim in enumerate(sims):
            start = time.perf_counter()
            sim.step(steps)
            best[k] = min(best[k], (time.perf_counter() - start) / steps / sim.n_pedestrians * 1e9)
    return [{"n": sim.n_pedestrians, "parallel": sim_parallel, "steps": steps, "ns_per_ped_step": round(b, 1)}
            for sim, sim_parallel, b in zip(sims, (False, True), best)]


def batched_throughput(*, n_scenes: int, steps: int, n_pedestrians: int = 225, parallel: bool = False) -> dict:
    """Physics steps (pedestrians advanced by one integration step) per second of ``n_scenes`` bottlenecks stepped in one compiled call
    (``parallel``: scenes spread over the cores)."""
    batch = BatchedSimulator([sfm_env.scenarios.bottleneck(seed=s, n_pedestrians=n_pedestrians)
                              for s in range(n_scenes)], parallel=parallel)
    batch.step(2)
    start = time.perf_counter()
    batch.step(steps)
    wall = time.perf_counter() - start
    return {"scenes": n_scenes, "pedestrians": n_pedestrians, "steps": steps, "parallel": parallel,
            "physics_steps_per_s": round(n_scenes * n_pedestrians * steps / wall)}


def plot(rows, *, density: float, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6))
    for parallel, label in ((False, "serial"), (True, "parallel (2 threads)")):
        sel = [r for r in rows if r["parallel"] == parallel]
        if sel:
            ax.loglog([r["n"] for r in sel], [r["ns_per_ped_step"] for r in sel], "o-", label=label)
    ax.set_xlabel("pedestrians N")
    ax.set_ylabel("ns per pedestrian-step")
    ax.set_title(f"corridor, rho = {density:g} p/m$^2$, velocity Verlet")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--density", type=float, default=7.0)
    ap.add_argument("--width", type=float, default=5.5)
    ap.add_argument("--sizes", type=int, nargs="*", default=[])
    ap.add_argument("--work", type=float, default=2e6, help="pedestrian-steps per timed run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--parallel", action="store_true", help="also time the parallel kernel")
    ap.add_argument("--order", choices=("built", "shuffled", "sorted"), default="built",
                    help="pedestrian numbering: as generated, random, or random then Scene.sorted_spatially")
    ap.add_argument("--batched", type=int, nargs="*", default=[], help="scene counts B to time")
    ap.add_argument("--steps", type=int, default=2000, help="steps per batched run")
    ap.add_argument("--plot", action="store_true")
    args = ap.parse_args(argv)
    rows = []
    for n in args.sizes:
        timed = cost_per_pedestrian_step(n=n, density=args.density, width=args.width, parallel=args.parallel,
                                         work=args.work, repeats=args.repeats, order=args.order)
        if args.parallel:
            timed[1]["speedup"] = round(timed[0]["ns_per_ped_step"] / timed[1]["ns_per_ped_step"], 3)
        for row in timed:
            print(row, flush=True)
        rows.extend(timed)
    batched = []
    for b in args.batched:
        for parallel in (False, True) if args.parallel else (False,):
            batched.append(batched_throughput(n_scenes=b, steps=args.steps, parallel=parallel))
            print(batched[-1], flush=True)
    if args.plot and rows:
        plot(rows, density=args.density, path=FIGURE)
    result = {"benchmark": "scaling", "density": args.density, "order": args.order, "scaling": rows,
              "batched": batched}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
