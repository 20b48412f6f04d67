"""Simulate an experiment and measure it as the experiment is measured.

:func:`simulate` runs the experiment's scene (:mod:`sfm_env.scenarios.experiments`) recorded at the
experiment's frame rate, writes the trajectory in PedPy's text format (:mod:`sfm_env.trajectories`)
and loads it back with ``pedpy.load_trajectory``, so the model goes through exactly the path a
user's exported run would. :func:`predict` does that for a few seeds and runs
:func:`~.analysis.analyse` on each; :func:`validate` adds the measured values when the package
holds the experiment's trajectories.
"""
from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InvalidParameter, require_positive
from ..params import SFMParams
from ..scenarios.registry import build_scene
from ..simulator import Simulator
from ..trajectories import TrajectoryRecorder
from . import analysis
from .experiments import Experiment, experiment

#: the time step: ``"auto"``, the engine's stable step from the state (docs/accuracy.md): a fixed
#: 6.25e-4 s (100 steps a frame) blew up at the corridor's mouth with the calibrated set, whose
#: B = 0.028 m makes the social force far stiffer than the paper's
DT = "auto"
MAX_DURATION = 300.0  # [s] of simulated time at most
CLOG_TIME = 30.0  # [s] without anyone leaving while pedestrians remain: the run is clogged
CLOG_WINDOW = 20.0  # [s]: a clogged run is measured over its last CLOG_WINDOW seconds
KEYS = ("density", "speed", "flow")


@dataclass
class SimulatedRun:
    """A simulated experiment: its PedPy trajectory (metres), whether it clogged, its wall time [s]."""

    trajectory: object
    clogged: bool
    remaining: int
    duration: float
    wall_time: float


def simulate(exp: Experiment, params: SFMParams, *, seed: int = 0, max_duration: float = MAX_DURATION,
             dt: float | str | None = None, scene_options: dict | None = None) -> SimulatedRun:
    """Run ``exp``'s scene with ``params`` until everyone is out, it clogs, or ``max_duration`` [s];
    ``dt``: the physics step [s] (None: :data:`DT`); ``scene_options``: options of the scene's builder
    added to the experiment's own (e.g. a set's ``opening_depth``, :func:`.parameters.scene_options`)."""
    max_duration = require_positive("max_duration", max_duration, "s")
    scene = build_scene(exp.scene, params=params, seed=seed, **{**exp.scene_options, **(scene_options or {})})
    sim = Simulator(scene, dt=DT if dt is None else dt)
    recorder = TrajectoryRecorder(frame_interval=1.0 / exp.frame_rate)
    recorder.record(sim)
    started = time.perf_counter()
    last_exit_time, evacuated = 0.0, 0
    clogged = False
    while sim.active.any() and sim.time < max_duration:
        sim.run(recorder.frame_interval)
        recorder.record(sim)
        if sim.n_evacuated > evacuated:
            evacuated, last_exit_time = sim.n_evacuated, sim.time
        elif sim.time - last_exit_time > CLOG_TIME:
            clogged = True
            break
    wall = time.perf_counter() - started
    pp = analysis.pedpy()
    with tempfile.TemporaryDirectory() as folder:
        path = recorder.write(Path(folder) / f"{exp.name}-seed{seed}.txt")
        trajectory = pp.load_trajectory(trajectory_file=path, default_unit=pp.TrajectoryUnit.METER)
    remaining = int(np.count_nonzero(sim.active & ~sim.evacuated))
    return SimulatedRun(trajectory=trajectory, clogged=clogged, remaining=remaining, duration=sim.time, wall_time=wall)


def measure(run: SimulatedRun, exp: Experiment, *, frame_stride: int = 1) -> dict:
    """:func:`~.analysis.analyse` of a simulated run: a clogged one over the steady state of its
    flowing phase, or, if fewer than ``analysis.MIN_CROSSINGS`` crossed the line, over its last ``CLOG_WINDOW`` s
    (``frame_stride``: see :func:`~.analysis.analyse`)."""
    result = analysis.analyse(run.trajectory, exp, last_window=CLOG_WINDOW if run.clogged else None,
                              frame_stride=frame_stride)
    result.update(clogged=run.clogged, remaining=run.remaining, simulated_time=round(run.duration, 3),
                  wall_time=round(run.wall_time, 3))
    return result


def predict(name: str, params: SFMParams | str, *, seeds=(0, 1, 2), dt: float | str | None = None,
            scene_options: dict | None = None) -> dict:
    """The model's measurements of experiment ``name``: the mean over ``seeds`` of each key, the
    seed-to-seed standard deviation under ``sd``, and every seed's result under ``runs``
    (``dt``, ``scene_options``: see :func:`simulate`).

    ``params``: an :class:`SFMParams`, the name of a set (:data:`.parameters.PARAMETER_SETS`) or the path of a search's record,
    which also brings the set's physics step and scene options (the ``validated`` set's jambs) where
    ``dt`` / ``scene_options`` are None -- what ``sfm-env validate --parameters NAME`` runs."""
    params, dt, scene_options = resolve_set(name, params, dt, scene_options)
    exp = experiment(name)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise InvalidParameter("predict needs at least one seed")
    runs = [measure(simulate(exp, params, seed=s, dt=dt, scene_options=scene_options), exp) for s in seeds]
    summary = {"name": name}
    for key in ("density", "classic_density", "speed", "voronoi_speed", "flow", "flow_rate"):
        values = np.array([r[key] for r in runs], dtype=float)
        summary[key] = float(np.mean(values))
        summary.setdefault("sd", {})[key] = float(np.std(values, ddof=1)) if len(values) > 1 else None
    if exp.kind == "bottleneck":
        gaps = np.concatenate([np.asarray(r["gaps"], dtype=float) for r in runs])
        summary["time_gaps"] = analysis.time_gap_summary(gaps)
        summary["gaps"] = [round(float(g), 4) for g in gaps]
    summary["clogged"] = sum(r["clogged"] for r in runs)
    summary["seeds"] = seeds
    summary["runs"] = [{k: v for k, v in r.items() if k != "gaps"} for r in runs]
    return summary


def resolve_set(name: str, params: SFMParams | str, dt, scene_options) -> tuple:
    """``(params, dt, scene_options)`` for experiment ``name``: a set's name (a str) becomes its
    parameters, and its physics step and scene options where ``dt`` / ``scene_options`` are None; an
    :class:`SFMParams` is kept as given; a search record's path may be a :class:`os.PathLike`."""
    if isinstance(params, os.PathLike):
        params = os.fspath(params)
    if not isinstance(params, str):
        return params, dt, scene_options
    from .parameters import parameter_set, physics_step
    from .parameters import scene_options as set_scene_options

    return (parameter_set(params), physics_step(params) if dt is None else dt,
            set_scene_options(params, name) if scene_options is None else scene_options)


def measured(name: str) -> dict | None:
    """The experiment's own measurements (same keys as :func:`predict`), or None without a file."""
    exp = experiment(name)
    trajectory = analysis.load_measured(exp)
    if trajectory is None:
        return None
    result = {"name": name, **analysis.analyse(trajectory, exp, steady=exp.steady_frames)}
    result.pop("gaps", None)
    return result


def validate(name: str, params: SFMParams | str, *, seeds=(0, 1, 2), dt: float | str | None = None,
             scene_options: dict | None = None) -> dict:
    """:func:`predict` (``params`` an :class:`SFMParams` or a set's name) with ``measured`` (None when the
    package has no trajectories of ``name``) and each key's relative error ``(model - measured) /
    measured`` under ``error``."""
    result = predict(name, params, seeds=seeds, dt=dt, scene_options=scene_options)
    result["measured"] = measured(name)
    if result["measured"] is not None:
        result["error"] = {k: (result[k] - result["measured"][k]) / result["measured"][k] for k in KEYS}
    return result
