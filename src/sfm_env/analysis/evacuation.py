"""Evacuation time from exit times."""
from __future__ import annotations

import math

import numpy as np

from ..errors import InvalidParameter, require_finite


def evacuated_needed(*, n_pedestrians: int, fraction: float) -> int:
    """Number of pedestrians that must be out: ``ceil(fraction * N)`` (180 of 225 at 80 %)."""
    fraction = require_finite("fraction", fraction)
    if not (0.0 < fraction <= 1.0):
        raise InvalidParameter(f"fraction must be in (0, 1], got {fraction!r}")
    return max(1, math.ceil(fraction * n_pedestrians - 1e-9))


def evacuation_time(*, exit_times, n_pedestrians: int, fraction: float = 0.8) -> float:
    """Time [s] at which ``ceil(fraction * n_pedestrians)`` pedestrians have crossed the exit.

    ``exit_times`` holds one time per pedestrian, ``inf`` for those still inside. Returns
    ``inf`` when fewer than the needed number are out (the run was too short). The paper's
    evacuation time is fraction = 0.8 (180 of 225), not the 158 of one caption.
    """
    needed = evacuated_needed(n_pedestrians=n_pedestrians, fraction=fraction)
    times = np.sort(np.asarray(exit_times, dtype=float))
    if np.isnan(times).any():
        raise InvalidParameter("exit_times must not contain NaN (use inf for 'not out')")
    if len(times) < needed or not np.isfinite(times[needed - 1]):
        return math.inf
    return float(times[needed - 1])
