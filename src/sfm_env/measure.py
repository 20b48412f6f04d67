"""The paper's experiments: each runs one scene and returns that run's metrics as a flat dict.

These are the units a sweep (:mod:`sfm_env.sweep`) maps over a parameter grid x seeds. Every
function is keyword-only, takes the physical parameters it varies (``desired_speed`` v_d [m/s],
``k_n`` [kg/s^2], ``k_t`` [kg/(m s)]), a ``seed``, and the durations, so quick modes can be
short; it returns only JSON-friendly scalars (a velocity profile becomes one column per bin).
The measurements themselves are those of :mod:`sfm_env.analysis`.

- :func:`evacuation_run`: bottleneck evacuation, t_e = time until ``fraction`` N are out.
- :func:`stationary_bottleneck_run`: bottleneck with re-injection, sampled every
  ``sample_interval`` after ``t_stationary``: mean v_x, contact network, blocking probability.
- :func:`corridor_run`: periodic corridor, same sampling: mean v_x, contact network, velocity
  profile, strain rate, local density and flow at the centre.
"""
from __future__ import annotations

import math
import os

import numpy as np

from .scenarios.registry import build_scene
from .analysis import (
    FLOW,
    LOCAL_DENSITY,
    blocking_cluster,
    contact_graph,
    contact_statistics,
    evacuation_time,
    local_density_and_flow,
    mean_velocity_x,
    strain_rate,
    velocity_profile,
    within_radius,
)
from .analysis.contacts import GIANT_COMPONENT_FRACTION, MEAN_DEGREE, MEAN_OVERLAP, TRIANGLES_PER_NODE
from .analysis.evacuation import evacuated_needed
from .errors import InvalidParameter, require_non_negative, require_positive
from .params import SFMParams
from .simulator import Simulator
from .trajectories import TrajectoryRecorder, run_recorded

NETWORK_METRICS = (MEAN_DEGREE, TRIANGLES_PER_NODE, GIANT_COMPONENT_FRACTION, MEAN_OVERLAP)


def model_parameters(*, desired_speed: float, k_n: float, k_t: float) -> SFMParams:
    """Paper-default :class:`SFMParams` with v_d, k_n, k_t replaced."""
    return SFMParams(desired_speed=desired_speed, k_n=k_n, k_t=k_t)


def _sample_times(*, t_stationary: float, duration: float, sample_interval: float) -> np.ndarray:
    """Sampling instants t_stationary, t_stationary + dt_s, ... <= duration [s]."""
    require_positive("sample_interval", sample_interval, "s")
    if not 0.0 <= t_stationary <= duration:
        raise InvalidParameter(f"need 0 <= t_stationary <= duration; got t_stationary={t_stationary!r}, "
                               f"duration={duration!r}")
    n = int(math.floor((duration - t_stationary) / sample_interval + 1e-9)) + 1
    return t_stationary + sample_interval * np.arange(n)


def _sampled_snapshots(sim: Simulator, *, times: np.ndarray, recorder: TrajectoryRecorder | None):
    """Advance ``sim`` to each of ``times`` and yield (positions, velocities) of the active pedestrians."""
    for t in times:
        run_recorded(sim, duration=max(t - sim.time, 0.0), recorder=recorder)
        active = sim.active
        yield sim.positions[active], sim.velocities[active]


def _network_means(graphs_stats: list[dict]) -> dict[str, float]:
    """Time average (mean over snapshots) of each contact-network read-out."""
    return {key: float(np.mean([s[key] for s in graphs_stats])) for key in NETWORK_METRICS}


def _limited(sim: Simulator, integrator: str) -> dict:
    """``{"limited_velocities": n}`` for the capped integrator (how often its cap bit), else ``{}``."""
    return {"limited_velocities": sim.limited_velocities} if integrator == "velocity_verlet_limited" else {}


def _recorder(trajectory_path, frame_interval: float) -> TrajectoryRecorder | None:
    return None if trajectory_path is None else TrajectoryRecorder(frame_interval=frame_interval)


def _finish_recording(recorder: TrajectoryRecorder | None, trajectory_path) -> None:
    if recorder is not None:
        recorder.write(os.fspath(trajectory_path))


def evacuation_run(*, desired_speed: float = 2.0, k_n: float = 1.2e5, k_t: float = 2.4e5, seed: int = 0,
                   n_pedestrians: int = 225, fraction: float = 0.8, t_max: float = 600.0, dt: float = 1e-4,
                   skin: float | str | None = None, wall_model: str = "projection", trajectory_path=None,
                   frame_interval: float = 0.1, integrator: str = "velocity_verlet", scene: str = "bottleneck",
                   **scene_options) -> dict:
    """Evacuation (paper Fig. vd_vs_te): by default the paper's bottleneck, 225 pedestrians, 0.92 m door;
    ``scene`` any registered scene with exits (e.g. ``"bottleneck_column"``) and ``scene_options`` its options.

    Returns ``evacuation_time`` [s] (time until ceil(fraction N) have crossed the exit; ``inf``
    when not reached by ``t_max``), ``n_evacuated`` and ``simulated_time`` [s]. With
    ``trajectory_path`` the run is recorded every ``frame_interval`` [s] (PedPy text format).
    ``skin`` is the neighbour-list skin of :class:`~sfm_env.Simulator` (None: its default; "auto" for
    large dt). ``dt`` may be ``"local"`` (local time stepping). ``integrator`` is the
    :class:`~sfm_env.Simulator`'s; with ``"velocity_verlet_limited"`` (the authors' capped method, LAMMPS
    ``fix nve/limit``) the result also holds ``limited_velocities`` (how many velocities the cap rescaled).
    """
    scene = build_scene(scene, params=model_parameters(desired_speed=desired_speed, k_n=k_n, k_t=k_t),
                        seed=seed, n_pedestrians=n_pedestrians, wall_model=wall_model, **scene_options)
    sim = Simulator(scene, dt=dt, skin=skin, integrator=integrator)
    recorder = _recorder(trajectory_path, frame_interval)
    if recorder is None:
        t_e = sim.run_until_evacuated(fraction=fraction, t_max=t_max)
    else:
        needed = evacuated_needed(n_pedestrians=sim.n_pedestrians, fraction=fraction)
        while sim.n_evacuated < needed and sim.time < t_max:
            run_recorded(sim, duration=frame_interval, recorder=recorder)
        t_e = evacuation_time(exit_times=sim.exit_times, n_pedestrians=sim.n_pedestrians, fraction=fraction)
        _finish_recording(recorder, trajectory_path)
    return {"evacuation_time": t_e, "n_evacuated": sim.n_evacuated, "simulated_time": sim.time,
            **_limited(sim, integrator)}


def stationary_bottleneck_run(*, desired_speed: float = 2.0, k_n: float = 1.2e5, k_t: float = 2.4e5,
                              seed: int = 0, duration: float = 1000.0, t_stationary: float = 20.0,
                              sample_interval: float = 5.0, n_pedestrians: int = 225, dt: float = 1e-4,
                              skin: float | str | None = None, wall_model: str = "projection", trajectory_path=None,
                              frame_interval: float = 0.1, near_door_radius: float | None = None,
                              scene: str = "bottleneck", **scene_options) -> dict:
    """Bottleneck (or another registered scene with a door feature, ``scene``) in re-injection mode (paper Figs. kn_vs_vx_bottleneck, degree_vd, overlap_vd, pbc_vs_vd).

    Snapshots at t = t_stationary, t_stationary + sample_interval, ... <= duration (paper: 20 s,
    every 5 s, to 1000 s). Returns, averaged over snapshots:

    - ``mean_vx`` = <(1/N) sum_i v_x,i> [m/s] of the whole crowd;
    - with ``near_door_radius`` r [m]: ``mean_vx_near_door`` = <(1/N_r) sum_(i near) v_x,i> [m/s] over the
      pedestrians within r of the door's centre (the crowd gathered at the door, without the re-injected
      walkers crossing the empty rear of the room) and ``n_near_door`` = <N_r>; r = 7 m gives ~1/2.7 of
      ``mean_vx`` at every (k_n, v_d), the factor between ours and the paper's figure (docs/reproduction.md
      §2: a reading consistent with the paper's numbers, not a definition the paper states);
    - the contact-network read-outs of :func:`~sfm_env.analysis.contact_statistics`
      (mean degree, triangles per node, giant-component fraction, mean overlap [m]);
    - ``blocking_probability`` = fraction of snapshots holding a blocking cluster
      (:func:`~sfm_env.analysis.blocking_cluster`, default near-door jambs of 0.92 m), and
      ``blocking_probability_whole_wall`` with any contact with the door wall counting;
    - ``outflow`` = door crossings after t_stationary / (duration - t_stationary) [p/s];
    - ``n_samples``.

    ``skin`` as in :func:`evacuation_run`.
    """
    times = _sample_times(t_stationary=t_stationary, duration=duration, sample_interval=sample_interval)
    scene = build_scene(scene, params=model_parameters(desired_speed=desired_speed, k_n=k_n, k_t=k_t),
                        seed=seed, n_pedestrians=n_pedestrians, reinject=True, wall_model=wall_model,
                        **scene_options)
    door = scene.features.get("door")
    if door is None:
        raise InvalidParameter(f"scene {scene.name!r} declares no door feature (scene.features['door']): the "
                               f"blocking measurements need one")
    if near_door_radius is not None:
        require_positive("near_door_radius", near_door_radius, "m")
    sim = Simulator(scene, dt=dt, skin=skin)
    recorder = _recorder(trajectory_path, frame_interval)
    vx, stats, blocked, blocked_whole_wall, crossings_at_start = [], [], [], [], None
    vx_near, n_near = [], []
    for positions, velocities in _sampled_snapshots(sim, times=times, recorder=recorder):
        if crossings_at_start is None:
            crossings_at_start = sim.n_evacuated
        radii = sim.radii[sim.active]
        graph = contact_graph(positions=positions, radii=radii)
        vx.append(mean_velocity_x(velocities=velocities))
        if near_door_radius is not None:
            near = within_radius(positions=positions, centre=door.centre, radius=near_door_radius)
            vx_near.append(mean_velocity_x(velocities=velocities, mask=near))
            n_near.append(int(near.sum()))
        stats.append(contact_statistics(graph=graph))
        blocked.append(blocking_cluster(positions=positions, radii=radii, graph=graph, door=door.gap,
                                        room_normal=door.into_room) is not None)
        blocked_whole_wall.append(blocking_cluster(positions=positions, radii=radii, graph=graph, door=door.gap,
                                                   room_normal=door.into_room,
                                                   jamb_length=door.wall_length) is not None)
    _finish_recording(recorder, trajectory_path)
    span = times[-1] - times[0]
    return {
        "mean_vx": float(np.mean(vx)),
        **({"mean_vx_near_door": float(np.nanmean(vx_near)), "n_near_door": float(np.mean(n_near))}
           if near_door_radius is not None else {}),
        **_network_means(stats),
        "blocking_probability": float(np.mean(blocked)),
        "blocking_probability_whole_wall": float(np.mean(blocked_whole_wall)),
        "outflow": float((sim.n_evacuated - crossings_at_start) / span) if span > 0 else float("nan"),
        "n_samples": len(times),
    }


def corridor_run(*, density: float = 7.0, desired_speed: float = 1.0, k_n: float = 1.2e5, k_t: float = 2.4e5,
                 seed: int = 0, duration: float = 50.0, t_stationary: float = 30.0, sample_interval: float = 1.0,
                 length: float = 28.0, width: float = 22.0, measuring_radius: float = 1.0, dt: float = 1e-4,
                 skin: float | str | None = None, trajectory_path=None, frame_interval: float = 0.1,
                 one_sided_walls: bool = True, integrator: str = "velocity_verlet", scene: str = "corridor",
                 time_series_from: float | None = None, **scene_options) -> dict:
    """Periodic corridor (paper Figs. degree_dens, overlap_dens, kn_vs_vx_corridor, vx_profile,
    strain_rate_vs_kn, flow_density). ``one_sided_walls`` as in :func:`~sfm_env.scenarios.corridor`
    (False: the paper's two-sided walls, where a crowd that pushes someone through raises).

    Snapshots as in :func:`stationary_bottleneck_run`. Returns ``mean_vx`` [m/s] (pooled over
    pedestrians and snapshots), the time-averaged contact-network read-outs, the velocity
    profile <v_x>(y) in 1 m bins as columns ``vx_profile_y<centre>`` [m/s], the strain rate
    gamma_dot = (<v_x>(y_c) - <v_x>(0.5)) / |y_c - 0.5| [1/s] with y_c the bin centre just below
    width/2 (10.5 m for the paper's 22 m), and ``local_density`` [p/m^2] and ``flow``
    J = rho_local <v_x> [p/(m s)] in a circle of ``measuring_radius`` at the corridor centre.
    ``skin`` is the neighbour-list skin of :class:`~sfm_env.Simulator` (None: its default; "auto" for
    large dt). ``dt`` may be ``"local"`` (local time stepping).
    ``integrator`` its integrator. With ``"velocity_verlet_limited"`` (the authors' capped method)
    the result also holds ``limited_velocities``: how many velocities the cap rescaled in the run, and
    ``limited_velocities_stationary``: how many from t_stationary on (the start transient excluded).
    ``time_series_from`` [s]: also one column per snapshot every ``sample_interval`` from that time on:
    ``flow_t<t>`` (the circle's flow in the snapshot at t, p/(m s); over t >= t_stationary their mean is
    ``flow``) and ``mean_vx_t<t>`` (everyone's mean v_x, m/s) - with 0, the relaxation from the start; the
    averaged read-outs stay those of t >= t_stationary, bit for bit. ``scene_options`` go to the scene
    (the corridor's ``start``, ``jitter``, ``wall_model``, ...).
    """
    scene = build_scene(scene, params=model_parameters(desired_speed=desired_speed, k_n=k_n, k_t=k_t),
                        density=density, seed=seed, length=length, width=width, one_sided_walls=one_sided_walls,
                        **scene_options)
    sim = Simulator(scene, dt=dt, skin=skin, integrator=integrator)
    times = _sample_times(t_stationary=t_stationary, duration=duration, sample_interval=sample_interval)
    snapshot_times = times
    if time_series_from is not None:
        time_series_from = require_non_negative("time_series_from", time_series_from, "s")
        snapshot_times = np.unique(np.concatenate([times, _sample_times(
            t_stationary=time_series_from, duration=duration, sample_interval=sample_interval)]))
    averaged = set(times.tolist())
    recorder = _recorder(trajectory_path, frame_interval)
    positions, velocities, stats, series = [], [], [], {}
    limited_before_stationary = 0
    for t, (x, v) in zip(snapshot_times.tolist(), _sampled_snapshots(sim, times=snapshot_times, recorder=recorder)):
        if time_series_from is not None and t >= time_series_from:
            series.update(_corridor_snapshot_series(t=t, positions=x, velocities=v, radius=measuring_radius,
                                                    length=length, width=width))
        if t in averaged:
            limited_before_stationary = limited_before_stationary if positions else sim.limited_velocities
            positions.append(x)
            velocities.append(v)
            stats.append(contact_statistics(graph=contact_graph(positions=x, radii=sim.radii, periodic_x=length)))
    _finish_recording(recorder, trajectory_path)
    centres, profile, _ = velocity_profile(positions=positions, velocities=velocities, y_min=0.0, y_max=width,
                                           bin_width=1.0)
    centre_y = math.ceil(width / 2.0) - 0.5
    local = local_density_and_flow(positions=positions, velocities=velocities, centre=(length / 2.0, width / 2.0),
                                   radius=measuring_radius, periodic_x=length)
    return {
        "mean_vx": float(np.concatenate(velocities)[:, 0].mean()),
        **_network_means(stats),
        "strain_rate": strain_rate(bin_centres=centres, mean_vx=profile, centre_y=centre_y, boundary_y=0.5),
        "local_density": local[LOCAL_DENSITY],
        "flow": local[FLOW],
        **{f"vx_profile_y{c:g}": float(value) for c, value in zip(centres, profile)},
        **series,
        "n_samples": len(times),
        "n_pedestrians": sim.n_pedestrians,
        **_limited(sim, integrator),
        **({"limited_velocities_stationary": sim.limited_velocities - limited_before_stationary}
           if integrator == "velocity_verlet_limited" else {}),
    }


def _corridor_snapshot_series(*, t: float, positions, velocities, radius: float, length: float,
                              width: float) -> dict:
    """One snapshot's ``flow_t<t>`` [p/(m s)] in the circle at the corridor centre and ``mean_vx_t<t>``
    [m/s] of everyone."""
    local = local_density_and_flow(positions=[positions], velocities=[velocities], centre=(length / 2.0, width / 2.0),
                                   radius=radius, periodic_x=length)
    return {f"flow_t{t:g}": local[FLOW], f"mean_vx_t{t:g}": float(velocities[:, 0].mean())}


EXPERIMENTS = {
    "evacuation": evacuation_run,
    "stationary_bottleneck": stationary_bottleneck_run,
    "corridor": corridor_run,
}
"""Experiments by name (used by ``sfm-env sweep --experiment``)."""
