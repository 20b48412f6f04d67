"""What the fundamental diagram's measuring circle reads from a start configuration alone.

The corridor's flow J = rho_local <v_x> is measured in a circle of radius R (1 m) at the corridor's
centre (``sfm_env.measure.corridor_run``). In free flow (rho <= 1 p/m^2) everyone walks at v_d in +x,
so the crowd translates almost rigidly and the circle scans one strip |y - W/2| <= R of the start
configuration; its time-averaged density is then the start's, read through the circle:

    rho_scan = mean over x0 of (number of centres within R of (x0, W/2)) / (pi R^2)    [p/m^2]

(x0 over the period, minimum image). For a disordered start its expectation is the nominal rho and
its seed-to-seed spread that of counting ~ 2 R L rho centres; for a lattice it depends on where the
lattice rows sit against the circle (a row at distance dy weighs its chord 2 sqrt(R^2 - dy^2)), an
aliasing of the crystal, not a flow. Prints, per start and seed, the strip's count against its
expectation and rho_scan.

    python baselines/fd_measuring_circle.py                 # rho = 1, starts lattice and random, seeds 0-9
    python baselines/fd_measuring_circle.py --density 0.5 --seeds 20
"""
from __future__ import annotations

import argparse

import numpy as np

from _common import ensure_importable

ensure_importable()

import sfm_env  # noqa: E402
from sfm_env.analysis.flow import LOCAL_DENSITY, local_density_and_flow  # noqa: E402
from sfm_env.scenarios.corridor import LENGTH, WIDTH  # noqa: E402


def circle_scan_density(positions: np.ndarray, *, length: float, centre_y: float, radius: float = 1.0,
                        samples: int = 560) -> float:
    """rho_scan [p/m^2]: the measurement's own circle (:func:`sfm_env.analysis.flow.local_density_and_flow`)
    over ``samples`` copies of ``positions`` shifted along the period ``length`` [m], i.e. the mean count
    within ``radius`` [m] of (x0, centre_y) over x0, over the circle's area."""
    shifts = np.arange(samples) * (length / samples)
    snapshots = [positions - np.array([x0, 0.0]) for x0 in shifts]
    local = local_density_and_flow(positions=snapshots, velocities=[np.zeros_like(positions)] * samples,
                                   centre=(0.0, centre_y), radius=radius, periodic_x=length)
    return float(local[LOCAL_DENSITY])


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--density", type=float, default=1.0)
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--radius", type=float, default=1.0, help="the measuring circle [m]")
    args = ap.parse_args(argv)
    rows = []
    for start in ("lattice", "random"):
        scans = []
        for seed in range(args.seeds):
            scene = sfm_env.scenarios.corridor(density=args.density, start=start, seed=seed)
            length, width = LENGTH, WIDTH
            x = scene.positions
            strip = int((np.abs(x[:, 1] - width / 2) <= args.radius).sum())
            scan = circle_scan_density(x, length=length, centre_y=width / 2, radius=args.radius)
            scans.append(scan)
            rows.append({"start": start, "seed": seed, "strip": strip, "scan": scan})
            print(f"{start:8s} seed {seed}: strip count {strip} (expected {2 * args.radius * length * args.density:.0f}), "
                  f"rho_scan {scan:.3f} p/m^2")
        print(f"{start:8s} rho_scan mean {np.mean(scans):.3f} +- {np.std(scans, ddof=1):.3f} (sd over "
              f"{args.seeds} seeds), nominal {args.density:g}")
    return rows


if __name__ == "__main__":
    main()
