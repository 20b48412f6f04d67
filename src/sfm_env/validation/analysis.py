"""One PedPy analysis for measured and simulated trajectories alike, so that any difference is the model's.

For a run (a :class:`pedpy.TrajectoryData`, in metres) and its :class:`~.experiments.Experiment`:

1. **Camera view**: only positions inside the walkable area are kept (the experiment's camera saw
   nothing else; the model's waiting area lies outside it).
2. **Steady state**: the experiment's published frame range where there is one, otherwise (and
   always for the model) :func:`steady_frames`: from the frame the first ``STEADY_FRACTIONS[0]``
   of the crossings of the measurement line have happened to the frame of ``STEADY_FRACTIONS[1]``.
3. Inside it, with PedPy (the settings of its fundamental-diagram notebook):

   * ``density`` [1/m^2]: mean Voronoi density in the measurement area
     (``compute_individual_voronoi_polygons`` with ``Cutoff(radius=0.8, quad_segments=3)``,
     ``compute_voronoi_density``); ``classic_density``: mean of N(t)/|area| (``compute_classic_density``);
   * ``speed`` [m/s]: mean over the **occupied** frames (someone inside the area) of the mean speed
     of the pedestrians in the area (``compute_individual_speed`` with ``frame_step=5``,
     ``SpeedCalculation.BORDER_SINGLE_SIDED``; ``compute_mean_speed_per_frame``). PedPy fills every
     frame with nobody inside with a speed of 0, so its plain frame mean, ``speed_all_frames``,
     mixes speed with occupancy: 1.09 against 1.34 m/s in the thin stream of uo-050-180-180 (19 % of
     its frames empty; the same value in every run from 1 p/m^2 up, where no frame is empty);
     ``occupied_fraction``: the fraction of frames with someone inside; ``voronoi_speed``: PedPy's Voronoi speed with the same cells
     (it divides by the whole area, so it reads low where the cut-off cells do not cover it: 0.83
     against a frame mean of 1.09 m/s in uo-050-180-180);
   * ``flow`` [1/(m s)]: the specific flow, J / width, J the mean of ``compute_flow`` over 10 s
     windows at the measurement line (individual speeds with ``frame_step=10``; where no whole window
     follows the first crossing, :func:`crossing_rate`); also ``flow_rate``
     J [1/s] and ``crossings`` (pedestrians crossing the line in the steady state);
   * bottleneck only: ``time_gaps`` [s], the intervals between successive crossings of the line
     (their mean, median and 10/90 % quantiles, and every gap under ``gaps``).

PedPy is the ``[analysis]`` extra (``pip install 'sfm_env[analysis]'``), imported when first needed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidParameter, require_integer
from .experiments import Experiment

STEADY_FRACTIONS = (0.2, 0.8)
VORONOI_CUTOFF = 0.8  # [m]
VORONOI_SPEED_FRAME_STEP = 5
FLOW_SPEED_FRAME_STEP = 10
FLOW_WINDOW = 10.0  # [s]
MIN_CROSSINGS = 10  # fewer crossings than this: no flowing phase to measure (``analyse(last_window=...)``)


def pedpy():
    """The pedpy module (a clear message if the ``[analysis]`` extra is missing)."""
    try:
        import pedpy as module
    except ImportError as error:
        raise ImportError("sfm_env.validation needs PedPy: pip install 'sfm_env[analysis]'") from error
    return module


def geometry(exp: Experiment):
    """(walkable area, measurement area, measurement line) as PedPy objects."""
    pp = pedpy()
    walkable = pp.WalkableArea(list(exp.walkable_area), obstacles=[list(h) for h in exp.holes] or None)
    return walkable, pp.MeasurementArea(list(exp.measurement_area)), pp.MeasurementLine(list(exp.measurement_line))


def in_view(traj, walkable):
    """The trajectory restricted to the positions inside the walkable area (a PedPy ``WalkableArea``)."""
    pp = pedpy()
    import shapely

    data = traj.data
    inside = shapely.contains_xy(walkable.polygon, data["x"].to_numpy(), data["y"].to_numpy())
    return pp.TrajectoryData(data=data[inside].reset_index(drop=True), frame_rate=traj.frame_rate)


def line_crossings(traj, line) -> np.ndarray:
    """Sorted frames at which a pedestrian crosses the measurement ``line`` (PedPy's ``compute_n_t``)."""
    _, crossing = pedpy().compute_n_t(traj_data=traj, measurement_line=line)
    return np.sort(crossing["frame"].to_numpy())


def steady_frames(crossings: np.ndarray, fractions: tuple = STEADY_FRACTIONS) -> tuple[int, int]:
    """(first, last) frame of the steady state: the frames of the crossings number
    ceil(f0 n) and ceil(f1 n) of the n crossings of the measurement line."""
    n = len(crossings)
    if n < 5:
        raise InvalidParameter(f"only {n} pedestrians crossed the measurement line: no steady state to measure "
                               f"(a clogged or too short run)")
    lo, hi = (int(np.ceil(f * n)) - 1 for f in fractions)
    return int(crossings[max(lo, 0)]), int(crossings[min(hi, n - 1)])


def _between(traj, frames):
    pp = pedpy()
    data = traj.data
    return pp.TrajectoryData(data=data[data["frame"].between(*frames)].reset_index(drop=True),
                             frame_rate=traj.frame_rate)


def _finite_mean(series) -> float:
    values = np.asarray(series, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.mean()) if values.size else float("nan")


def analyse(traj, exp: Experiment, *, steady: tuple | None = None, last_window: float | None = None,
            frame_stride: int = 1) -> dict:
    """The measurements of one run (see the module docstring); ``steady``: a frame range, or None
    for :func:`steady_frames`; ``last_window`` [s]: with fewer than ``MIN_CROSSINGS`` crossings (a
    clogged run), measure over the run's last ``last_window`` seconds instead. ``frame_stride`` > 1:
    the frame means (densities, speeds) over every ``frame_stride``-th frame of the steady state only
    (the calibration's cheaper objective; individual speeds still from the neighbouring frames, the
    flow and the crossings from every frame). ``traj`` must be in metres."""
    frame_stride = require_integer("frame_stride", frame_stride, minimum=1)
    pp = pedpy()
    walkable, area, line = geometry(exp)
    last = int(traj.data["frame"].max())  # the run's last frame, in view or not
    traj = in_view(traj, walkable)
    crossings = line_crossings(traj, line)
    if steady is None and last_window is not None and len(crossings) < MIN_CROSSINGS:
        steady = (max(last - int(last_window * traj.frame_rate), 0), last)
    frames = tuple(int(f) for f in steady) if steady is not None else steady_frames(crossings)
    window = _between(traj, frames)
    if window.data.empty:  # no one in view (a run clogged upstream of it)
        return {"density": 0.0, "classic_density": 0.0, "speed": float("nan"), "speed_all_frames": float("nan"),
                "occupied_fraction": 0.0, "voronoi_speed": float("nan"),
                "flow": 0.0, "flow_rate": 0.0, "crossings": 0, "steady_frames": list(frames),
                "steady_duration": (frames[1] - frames[0]) / traj.frame_rate,
                **({"time_gaps": time_gap_summary([]), "gaps": []} if exp.kind == "bottleneck" else {})}
    sampled = window if frame_stride == 1 else _every(window, frame_stride)
    polygons = pp.compute_individual_voronoi_polygons(traj_data=sampled, walkable_area=walkable,
                                                      cut_off=pp.Cutoff(radius=VORONOI_CUTOFF, quad_segments=3))
    density, intersecting = pp.compute_voronoi_density(individual_voronoi_data=polygons, measurement_area=area)
    speed_5 = pp.compute_individual_speed(traj_data=window, frame_step=VORONOI_SPEED_FRAME_STEP,
                                          speed_calculation=pp.SpeedCalculation.BORDER_SINGLE_SIDED)
    if frame_stride > 1:
        speed_5 = speed_5[speed_5["frame"].isin(sampled.data["frame"].unique())].reset_index(drop=True)
    voronoi_speed = pp.compute_voronoi_speed(traj_data=sampled, individual_speed=speed_5,
                                             individual_voronoi_intersection=intersecting, measurement_area=area)
    speed = pp.compute_mean_speed_per_frame(traj_data=sampled, individual_speed=speed_5, measurement_area=area)
    classic = pp.compute_classic_density(traj_data=sampled, measurement_area=area)
    speed_10 = pp.compute_individual_speed(traj_data=window, frame_step=FLOW_SPEED_FRAME_STEP,
                                           speed_calculation=pp.SpeedCalculation.BORDER_SINGLE_SIDED)
    nt, crossing = pp.compute_n_t(traj_data=window, measurement_line=line)
    delta_frame = int(FLOW_WINDOW * traj.frame_rate)
    window_crossings = np.sort(crossing["frame"].to_numpy())
    flow_rate = float("nan")
    if len(crossing) >= 2 and frames[1] - frames[0] >= delta_frame:
        flow = pp.compute_flow(nt=nt, crossing_frames=crossing, individual_speed=speed_10,
                               delta_frame=delta_frame, frame_rate=traj.frame_rate)
        flow_rate = _finite_mean(flow["flow"]) if len(flow) else float("nan")
    if not np.isfinite(flow_rate):  # no whole 10 s window after the first crossing (a short or clogged run)
        flow_rate = crossing_rate(window_crossings, frames, traj.frame_rate)
    if frame_stride > 1:  # PedPy fills the frames between the sampled ones with zeros: keep the sampled
        frames_kept = sampled.data["frame"].unique()
        density, classic, speed, voronoi_speed = (table[table["frame"].isin(frames_kept)]
                                                  for table in (density, classic, speed, voronoi_speed))
    occupied = classic["frame"][classic["density"].to_numpy() > 0.0]
    result = {"density": _finite_mean(density["density"]), "classic_density": _finite_mean(classic["density"]),
              "speed": occupied_speed(speed, occupied), "speed_all_frames": _finite_mean(speed["speed"]),
              "occupied_fraction": len(occupied) / max(len(classic), 1),
              "voronoi_speed": _finite_mean(voronoi_speed["speed"]), "flow": flow_rate / exp.width, "flow_rate": flow_rate,
              "crossings": int(len(window_crossings)), "steady_frames": list(frames),
              "steady_duration": (frames[1] - frames[0]) / traj.frame_rate}
    if exp.kind == "bottleneck":
        gaps = np.diff(window_crossings) / traj.frame_rate
        result["time_gaps"] = time_gap_summary(gaps)
        result["gaps"] = [round(float(g), 4) for g in gaps]
    return result


def occupied_speed(speed, occupied) -> float:
    """Mean [m/s] of PedPy's per-frame mean speed (``compute_mean_speed_per_frame``: a table with
    ``frame`` and ``speed``) over the frames in ``occupied`` only (those with someone inside the
    measurement area; PedPy writes 0 for the others); NaN when no frame is occupied."""
    return _finite_mean(speed["speed"][speed["frame"].isin(np.asarray(occupied))])


def _every(traj, stride: int):
    """The frames ``first, first + stride, ...`` of ``traj`` (a PedPy trajectory)."""
    pp = pedpy()
    data = traj.data
    first = int(data["frame"].min())
    keep = (data["frame"] - first) % stride == 0
    return pp.TrajectoryData(data=data[keep].reset_index(drop=True), frame_rate=traj.frame_rate)


def crossing_rate(crossing_frames: np.ndarray, frames: tuple, frame_rate: float) -> float:
    """Crossings per second [1/s]: (n - 1) over the time from the first to the last crossing, or,
    with fewer than two, n over the window ``frames``."""
    n = len(crossing_frames)
    if n >= 2 and crossing_frames[-1] > crossing_frames[0]:
        return (n - 1) * frame_rate / float(crossing_frames[-1] - crossing_frames[0])
    return n * frame_rate / max(frames[1] - frames[0], 1)


def time_gap_summary(gaps) -> dict:
    """Mean, median and 10 / 90 % quantiles [s] of the time gaps between successive passages."""
    gaps = np.asarray(gaps, dtype=float)
    if not gaps.size:
        return {"mean": None, "median": None, "q10": None, "q90": None, "n": 0}
    q10, median, q90 = np.quantile(gaps, [0.1, 0.5, 0.9])
    return {"mean": float(gaps.mean()), "median": float(median), "q10": float(q10), "q90": float(q90),
            "n": int(gaps.size)}


def load_measured(exp: Experiment):
    """The experiment's trajectories as PedPy data in metres, or None when the package has no file."""
    path = exp.data_file
    if path is None:
        return None
    import gzip
    import os
    import tempfile

    pp = pedpy()
    with tempfile.TemporaryDirectory() as folder:
        text = os.path.join(folder, f"{exp.name}.txt")
        with gzip.open(path, "rb") as source, open(text, "wb") as target:
            target.write(source.read())
        unit = pp.TrajectoryUnit.CENTIMETER if exp.unit == "cm" else pp.TrajectoryUnit.METER
        return pp.load_trajectory(trajectory_file=Path(text),
                                  default_frame_rate=exp.frame_rate, default_unit=unit)


def opening_clearances(traj, y: float, edges: tuple) -> np.ndarray:
    """Each pedestrian's clearance [m] at an opening of the line ``y`` walked in -y (the corridor's):
    the distance from its position where it first crosses the line (linear between the two frames
    around the crossing) to the nearer edge of the opening ``edges = (x_left, x_right)``; negative for a
    crossing outside the opening. For measured runs the position is the tracked head, for the model the
    body's centre: a body of radius R overlaps the door frame where the clearance is below R."""
    data = traj.data.sort_values(["id", "frame"])
    ids, x, ys = data["id"].to_numpy(), data["x"].to_numpy(), data["y"].to_numpy()
    step = (ids[1:] == ids[:-1]) & (ys[:-1] > y) & (ys[1:] <= y)
    first = np.nonzero(step)[0]
    first = first[np.r_[True, ids[first][1:] != ids[first][:-1]]] if first.size else first
    w = (ys[first] - y) / (ys[first] - ys[first + 1])
    at = x[first] + w * (x[first + 1] - x[first])
    left, right = edges
    return np.minimum(at - left, right - at)
