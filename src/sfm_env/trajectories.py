"""Record trajectories during a run and write them in PedPy's text format.

PedPy (``pedpy.load_trajectory(trajectory_file=..., default_frame_rate=..., default_unit=...)``)
reads whitespace-separated text with one row per pedestrian and frame::

    # framerate: 10.0
    # id frame x/m y/m z/m
    0 0 0.6667 0.6667 0.0
    1 0 2.0000 0.6667 0.0
    ...

i.e. the columns are id, frame, x [m], y [m] (and a dummy z = 0); the ``framerate`` comment
gives the frames per second and ``x/m`` the unit. :func:`read_trajectories` reads the file back
without PedPy. Only active pedestrians (not removed beyond the exit) are written; in a periodic
corridor x is wrapped into [0, period).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import numpy as np

from .errors import InvalidParameter, require_positive

FRAME: Final = "frame"
PEDESTRIAN_ID: Final = "id"
X: Final = "x"
Y: Final = "y"


class TrajectoryRecorder:
    """Collects (frame, id, x, y) rows from a :class:`~sfm_env.Simulator` every ``frame_interval`` [s].

    Call :meth:`record` once per frame (the caller advances the simulator by ``frame_interval``
    between calls, e.g. with :func:`run_recorded`), then :meth:`write`.
    """

    def __init__(self, *, frame_interval: float = 0.1):
        self.frame_interval = require_positive("frame_interval", frame_interval, "s")
        self._chunks: list[np.ndarray] = []
        self.n_frames = 0

    @property
    def frame_rate(self) -> float:
        """Frames per second [1/s]."""
        return 1.0 / self.frame_interval

    def record(self, sim) -> None:
        """Append the current positions of the active pedestrians as the next frame."""
        active = np.flatnonzero(sim.active)
        positions = sim.positions[active]
        rows = np.empty((active.size, 4))
        rows[:, 0] = active
        rows[:, 1] = self.n_frames
        rows[:, 2:] = positions
        self._chunks.append(rows)
        self.n_frames += 1

    def rows(self) -> np.ndarray:
        """(M, 4) array of id, frame, x [m], y [m]."""
        return np.concatenate(self._chunks) if self._chunks else np.empty((0, 4))

    def write(self, path: str | os.PathLike) -> Path:
        """Write the PedPy text file atomically (temporary file + rename); returns the path."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        rows = self.rows()
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "w") as handle:
            handle.write(f"# framerate: {self.frame_rate:.6g}\n")
            handle.write("# sfm_env trajectories (PedPy text format)\n")
            handle.write("# id frame x/m y/m z/m\n")
            for pid, frame, x, y in rows:
                handle.write(f"{int(pid)} {int(frame)} {x:.5f} {y:.5f} 0.0\n")
        os.replace(tmp, path)
        return path


def run_recorded(sim, *, duration: float, recorder: TrajectoryRecorder | None) -> None:
    """Advance ``sim`` by ``duration`` [s], recording a frame every ``recorder.frame_interval``.

    With ``recorder=None`` this is just ``sim.run(duration)``. The first frame is the state at
    the call (recorded only when the recorder is still empty).
    """
    if recorder is None:
        sim.run(duration)
        return
    if recorder.n_frames == 0:
        recorder.record(sim)
    n_frames = int(round(duration / recorder.frame_interval))
    for _ in range(n_frames):
        sim.run(recorder.frame_interval)
        recorder.record(sim)


def read_trajectories(path: str | os.PathLike) -> tuple[np.ndarray, float]:
    """Read a file written by :meth:`TrajectoryRecorder.write`: ((M, 4) id, frame, x, y; frame rate [1/s])."""
    path = Path(path)
    frame_rate = None
    with open(path) as handle:
        for line in handle:
            if not line.startswith("#"):
                break
            if "framerate" in line:
                frame_rate = float(line.split(":", 1)[1])
    if frame_rate is None:
        raise InvalidParameter(f"{path} has no '# framerate: ...' header line; is it an sfm_env trajectory file?")
    data = np.loadtxt(path, comments="#", ndmin=2)
    return (data[:, :4] if data.size else np.empty((0, 4))), frame_rate
