"""Exceptions raised by sfm_env.

Every error the package raises derives from :class:`SFMError`. Bad input raises
:class:`InvalidParameter` (also a :class:`ValueError`), whose message names the field,
the offending value and the valid range. A step that blows up raises
:class:`SimulationUnstable` with the time, the pedestrian and a hint.
"""
from __future__ import annotations

import math


class SFMError(Exception):
    """Base class of every error raised by sfm_env."""


class InvalidParameter(SFMError, ValueError):
    """A parameter, array or scene option is invalid (names the field, value and valid range)."""


class UnknownOption(InvalidParameter, TypeError):
    """A scene/environment constructor got an option it does not know."""


class SimulationUnstable(SFMError, RuntimeError):
    """A time step produced NaN/inf, or a speed or overlap no stable step can produce.

    Attributes
    ----------
    time : float
        Simulated time [s] at the end of the offending step.
    pedestrian : int
        Index (in the scene's order) of the first pedestrian found offending.
    reason : str
        What was detected ("non-finite velocity", "speed 123 m/s > limit 40 m/s", ...).
    dt : float
        The step [s] that failed.
    suggested_dt : float
        A step [s] that should be stable (from the stiffness estimate when available).
    """

    def __init__(self, *, time: float, pedestrian: int, reason: str, dt: float,
                 suggested_dt: float | None = None):
        self.time = float(time)
        self.pedestrian = int(pedestrian)
        self.reason = reason
        self.dt = float(dt)
        self.suggested_dt = float(suggested_dt) if suggested_dt is not None else dt / 4.0
        hint = (f"use a smaller time step (dt <= {self.suggested_dt:.3g} s), dt='auto', "
                f"or an integrator for stiff contacts")
        super().__init__(
            f"simulation unstable at t = {self.time:.6g} s: pedestrian {self.pedestrian}: "
            f"{reason} (dt = {self.dt:.3g} s). Hint: {hint}."
        )


def require_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InvalidParameter` if it is not a finite number."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidParameter(f"{name} must be a real number, got {value!r}") from None
    if not math.isfinite(x):
        raise InvalidParameter(f"{name} must be finite, got {value!r}")
    return x


def require_positive(name: str, value: float, unit: str = "") -> float:
    """Finite and > 0, else :class:`InvalidParameter` naming the field, value and range."""
    x = require_finite(name, value)
    if not x > 0.0:
        raise InvalidParameter(f"{name} must be > 0{' ' + unit if unit else ''}, got {value!r} "
                               f"(valid range: (0, inf))")
    return x


def require_non_negative(name: str, value: float, unit: str = "") -> float:
    """Finite and >= 0, else :class:`InvalidParameter` naming the field, value and range."""
    x = require_finite(name, value)
    if x < 0.0:
        raise InvalidParameter(f"{name} must be >= 0{' ' + unit if unit else ''}, got {value!r} "
                               f"(valid range: [0, inf))")
    return x
