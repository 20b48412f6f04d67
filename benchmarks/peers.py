"""Side by side with the peers: LAMMPS (corridor) and JuPedSim's SocialForceModel (bottleneck).

    LD_LIBRARY_PATH=$VENV/lib nice -n 10 $VENV/bin/python benchmarks/peers.py --duration 0.1

Optional benchmark dependencies, never runtime ones: PyPI ``lammps[mpi]`` (its wheel needs
mpich's ``libmpi.so.12``, which the ``mpich`` wheel puts in the venv's ``lib/``: hence the
``LD_LIBRARY_PATH``) and ``jupedsim``. A missing peer is reported and skipped.

Physics as equal as each allows:

* **LAMMPS, corridor** (28 x 22 m, periodic in x, rho = 1 and 7, velocity Verlet ``fix nve``,
  dt = 1e-4 s, same start as ours): social term ``A exp((2R - r)/B)`` by ``pair_style table``
  (linear, 20,000 points up to the 0.88 m cut-off); body force and sliding friction *exactly* by
  ``pair_style dpd/ext`` at T = 0: conservative ``a0 (1 - r/r_c)`` with ``r_c = 2R``,
  ``a0 = k_n 2R`` gives ``k_n g(2R - r)``; perpendicular dissipation
  ``gamma_perp (1 - r/r_c)^(2 s_perp)`` with ``s_perp = 1/2``, ``gamma_perp = k_t 2R`` gives
  ``k_t g(2R - r) (dv . t) t``. Desire ``m (v_d e_x - v)/tau`` = ``fix viscous m/tau`` +
  ``fix addforce m v_d/tau``. Walls y = 0, 22 by ``fix wall/table`` (social + body force;
  *no wall friction*: LAMMPS has no such wall). Differences: the table's interpolation, no
  wall friction, and LAMMPS's own neighbour list (bin, skin 0.06 m, checked every step).
* **JuPedSim, bottleneck** (its SocialForceModel has no periodic boundary): our 225-pedestrian
  bottleneck start, A = 2000 N, B = 0.08 m, k_n = 1.2e5, tau = 0.5 s, m = 70 kg, R = 0.23 m,
  v_d = 1 m/s, dt = 1e-4 s, **at k_t = 0** in both (JuPedSim's wall friction pushes instead of
  braking and the run blows up at 2.4e5). Differences: JuPedSim routes agents around corners
  with its navigation mesh (our e_i points to the door segment), walls 0.1 m thick around a
  door passage, its Euler-type integrator, no cut-off radius documented for the social term.

ns per pedestrian-step = wall time of the timed steps / (steps N); the first ``--warmup`` steps
are not timed; the fastest of ``--repeats`` runs of each is kept. Prints a table and a JSON line
with the ratio ours/theirs (< 1: we are faster).
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

import sfm_env

SOCIAL_TABLE_POINTS = 20000


def our_cost(scene, *, steps: int, repeats: int) -> float:
    sim = sfm_env.Simulator(scene, parallel=False)
    sim.step(2)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        sim.step(steps)
        best = min(best, (time.perf_counter() - start) / steps / scene.n_pedestrians * 1e9)
    return best


def write_table(path: Path, keyword: str, r, force, energy, *, with_range: bool = True) -> None:
    """A LAMMPS table file section (pair tables state their r range, wall tables do not)."""
    with open(path, "a") as out:
        out.write(f"\n{keyword}\nN {len(r)}" + (f" R {r[0]:.10g} {r[-1]:.10g}" if with_range else "") + "\n\n")
        for k, (ri, ei, fi) in enumerate(zip(r, energy, force), start=1):
            out.write(f"{k} {ri:.10g} {ei:.12g} {fi:.12g}\n")


def lammps_corridor_cost(scene, *, steps: int, repeats: int) -> float:
    """ns per pedestrian-step of LAMMPS on the corridor scene (see the module doc)."""
    from lammps import lammps

    p = scene.params
    contact = 2.0 * p.radius
    length = float(scene.periodic_x)
    width = float(scene.walls[:, :, 1].max())
    tmp = Path(tempfile.mkdtemp(prefix="sfm_lammps_"))
    r = np.linspace(0.05, p.cutoff, SOCIAL_TABLE_POINTS)
    write_table(tmp / "social.table", "SOCIAL", r, p.A * np.exp((contact - r) / p.B),
                p.A * p.B * np.exp((contact - r) / p.B))
    d = np.linspace(0.01, p.cutoff, SOCIAL_TABLE_POINTS)
    overlap = np.maximum(p.radius - d, 0.0)
    write_table(tmp / "wall.table", "WALL", d, p.A * np.exp((p.radius - d) / p.B) + p.k_n * overlap,
                p.A * p.B * np.exp((p.radius - d) / p.B) + 0.5 * p.k_n * overlap ** 2, with_range=False)
    x, v = scene.positions, scene.velocities
    with open(tmp / "atoms.data", "w") as out:
        out.write(f"corridor\n\n{len(x)} atoms\n1 atom types\n\n0 {length} xlo xhi\n0 {width} ylo yhi\n"
                  f"-0.5 0.5 zlo zhi\n\nMasses\n\n1 {p.mass}\n\nAtoms # atomic\n\n")
        out.writelines(f"{i + 1} 1 {xi[0]:.12g} {xi[1]:.12g} 0\n" for i, xi in enumerate(x))
        out.write("\nVelocities\n\n")
        out.writelines(f"{i + 1} {vi[0]:.12g} {vi[1]:.12g} 0\n" for i, vi in enumerate(v))
    lmp = lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
    gamma = p.mass / p.tau
    for command in [
        "units si", "dimension 2", "atom_style atomic", "boundary p f p", "comm_modify vel yes",
        f"read_data {tmp / 'atoms.data'}",
        f"pair_style hybrid/overlay table linear {SOCIAL_TABLE_POINTS} dpd/ext 0.0 {p.cutoff} 1",
        f"pair_coeff * * table {tmp / 'social.table'} SOCIAL {p.cutoff}",
        f"pair_coeff * * dpd/ext {p.k_n * contact} 0.0 {p.k_t * contact} 1.0 0.5 {contact}",
        "neighbor 0.06 bin", "neigh_modify every 1 delay 0 check yes",
        "fix integrate all nve", f"fix relax all viscous {gamma}",
        f"fix push all addforce {gamma * p.desired_speed} 0.0 0.0",
        f"fix walls all wall/table linear {SOCIAL_TABLE_POINTS} ylo EDGE {tmp / 'wall.table'} WALL {p.cutoff} "
        f"yhi EDGE {tmp / 'wall.table'} WALL {p.cutoff}",
        "fix flat all enforce2d", "timestep 1e-4", "thermo 0", "run 2",
    ]:
        lmp.command(command)
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        lmp.command(f"run {steps} pre no post no")
        best = min(best, (time.perf_counter() - start) / steps / len(x) * 1e9)
    lmp.close()
    return best


def jupedsim_bottleneck_cost(scene, *, steps: int, repeats: int) -> float:
    """ns per pedestrian-step of JuPedSim's SocialForceModel on the bottleneck start."""
    import jupedsim as jps
    from shapely.geometry import box
    from shapely.ops import unary_union

    p = scene.params
    half = 0.05  # half thickness of the door wall [m]
    room = 20.0  # the bottleneck room side [m] (sfm_env.scenarios.bottleneck)
    lo, hi = 10.0 - 0.46, 10.0 + 0.46
    area = unary_union([box(0, 0, room - half, room), box(room - half - 0.01, lo, room + half + 0.01, hi),
                        box(room + half, 0, 2 * room, room)])
    best = float("inf")
    for _ in range(repeats):
        sim = jps.Simulation(model=jps.SocialForceModel(body_force=p.k_n, friction=0.0), geometry=area, dt=1e-4)
        exit_id = sim.add_exit_stage([(2 * room - 1, 0), (2 * room - 0.5, 0), (2 * room - 0.5, room),
                                      (2 * room - 1, room)])
        journey = sim.add_journey(jps.JourneyDescription([exit_id]))
        for (px, py), (vx, vy) in zip(scene.positions, scene.velocities):
            sim.add_agent(jps.SocialForceModelAgentParameters(
                position=(px, py), orientation=(1.0, 0.0), journey_id=journey, stage_id=exit_id,
                velocity=(vx, vy), mass=p.mass, desired_speed=p.desired_speed, reaction_time=p.tau,
                agent_scale=p.A, obstacle_scale=p.A, force_distance=p.B, radius=p.radius))
        sim.iterate(2)
        start = time.perf_counter()
        sim.iterate(steps)
        best = min(best, (time.perf_counter() - start) / steps / scene.n_pedestrians * 1e9)
    return best


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.1, help="simulated seconds per timed run")
    ap.add_argument("--densities", type=float, nargs="+", default=[1.0, 7.0])
    ap.add_argument("--repeats", type=int, default=2)
    args = ap.parse_args(argv)
    steps = int(round(args.duration / 1e-4))
    rows = []
    for density in args.densities:
        scene = sfm_env.scenarios.corridor(density=density, seed=0)
        rows.append({"peer": "lammps", "scene": f"corridor rho={density:g}", "n": scene.n_pedestrians,
                     "ours": our_cost(scene, steps=steps, repeats=args.repeats), "physics": "k_t=2.4e5"})
        try:
            rows[-1]["theirs"] = lammps_corridor_cost(scene, steps=steps, repeats=args.repeats)
        except Exception as error:  # noqa: BLE001 - an optional peer that fails is reported, not fatal
            rows[-1]["error"] = f"{type(error).__name__}: {error}"
    scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(k_t=0.0), seed=0)
    rows.append({"peer": "jupedsim", "scene": "bottleneck 225", "n": scene.n_pedestrians,
                 "ours": our_cost(scene, steps=steps, repeats=args.repeats), "physics": "k_t=0 (kappa=0)"})
    try:
        rows[-1]["theirs"] = jupedsim_bottleneck_cost(scene, steps=steps, repeats=args.repeats)
    except Exception as error:  # noqa: BLE001
        rows[-1]["error"] = f"{type(error).__name__}: {error}"
    for row in rows:
        if "theirs" in row:
            row["ours_over_theirs"] = round(row["ours"] / row["theirs"], 3)
        row["ours"] = round(row["ours"], 1)
        row["theirs"] = round(row.get("theirs", float("nan")), 1)
        print(f"{row['peer']:9s} {row['scene']:18s} N={row['n']:5d} ours {row['ours']:8.1f} ns/ped-step, "
              f"theirs {row['theirs']:8.1f}, ratio {row.get('ours_over_theirs', float('nan')):.3f} "
              f"{row.get('error', '')}", flush=True)
    print(json.dumps({"benchmark": "peers", "steps": steps, "results": rows}))
    return {"results": rows}


if __name__ == "__main__":
    main()
