"""Exceptions raised by sfm_env.

Every error the package raises derives from :class:`SFMError`. Bad input raises
:class:`InvalidParameter` (also a :class:`ValueError`), whose message names the field,
the offending value and the valid range. A step that blows up raises
:class:`SimulationUnstable` with the time, the pedestrian and a hint.
"""
from __future__ import annotations

import functools
import inspect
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
    wall : int or None
        Index (in ``scene.walls``) of the wall involved (a wall crossing or a wall overlap), else None.
    position : (float, float) or None
        Where the pedestrian is [m] at the end of the offending step (x wrapped when periodic).
    """

    def __init__(self, *, time: float, pedestrian: int, reason: str, dt: float,
                 suggested_dt: float | None = None, wall: int | None = None,
                 position: tuple[float, float] | None = None, hint: str | None = None):
        self.time = float(time)
        self.pedestrian = int(pedestrian)
        self.reason = reason
        self.dt = float(dt)
        self.suggested_dt = float(suggested_dt) if suggested_dt is not None else dt / 4.0
        self.wall = None if wall is None else int(wall)
        self.position = position
        self._keywords = dict(time=time, pedestrian=pedestrian, reason=reason, dt=dt, suggested_dt=suggested_dt,
                              wall=wall, position=position, hint=hint)
        if hint is None:
            hint = (f"use a smaller time step (dt <= {self.suggested_dt:.3g} s), dt='auto', "
                    f"or an integrator for stiff contacts")
        super().__init__(
            f"simulation unstable at t = {self.time:.6g} s: pedestrian {self.pedestrian}: "
            f"{reason} (dt = {self.dt:.3g} s). Hint: {hint}."
        )

    def __reduce__(self):
        """Pickled by its keywords (``args`` holds only the message, which a keyword-only ``__init__``
        cannot take back): a run that blew up in a worker process (a process pool, a sweep, Dask)
        arrives as this error with its attributes, not as a broken pool."""
        return _unstable_from_keywords, (type(self), self._keywords)


def _unstable_from_keywords(cls, keywords: dict) -> "SimulationUnstable":
    return cls(**keywords)


class InvalidType(InvalidParameter, TypeError):
    """A parameter has the wrong type (a string for a number, a list for a name, ...)."""


class PolicyError(SFMError, RuntimeError):
    """A policy could not be made, raised in ``act()``, or returned something that is not one action
    per agent (``sfm_env.evaluate``, ``sfm-env evaluate``); the policy's own error is the cause."""


def require_finite(name: str, value: float) -> float:
    """Return ``float(value)`` or raise :class:`InvalidParameter` if it is not a finite number
    (booleans and strings are not numbers here)."""
    if isinstance(value, (bool, str, bytes)):
        raise InvalidType(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InvalidType(f"{name} must be a real number, got {value!r}") from None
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


def require_at_most(name: str, value: float, limit: float, unit: str = "", why: str = "") -> float:
    """``value`` (already a float) if ``<= limit``, else :class:`InvalidParameter` naming the bound."""
    if value > limit:
        raise InvalidParameter(f"{name} must be <= {limit:g}{' ' + unit if unit else ''}, got {value!r}"
                               f"{' (' + why + ')' if why else ''}")
    return value


def require_at_least(name: str, value: float, limit: float, unit: str = "", why: str = "") -> float:
    """``value`` (already a float) if ``>= limit``, else :class:`InvalidParameter` naming the bound."""
    if value < limit:
        raise InvalidParameter(f"{name} must be >= {limit:g}{' ' + unit if unit else ''}, got {value!r}"
                               f"{' (' + why + ')' if why else ''}")
    return value


def require_integer(name: str, value, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """``int(value)`` for an integer (or an integral float), else :class:`InvalidParameter` with the range."""
    if isinstance(value, (bool, str, bytes)) or value is None:
        raise InvalidType(f"{name} must be an integer, got {value!r}")
    try:
        as_float = float(value)
    except (TypeError, ValueError):
        raise InvalidType(f"{name} must be an integer, got {value!r}") from None
    if not math.isfinite(as_float) or as_float != int(as_float):
        raise InvalidParameter(f"{name} must be an integer, got {value!r}")
    n = int(as_float)
    if (minimum is not None and n < minimum) or (maximum is not None and n > maximum):
        bounds = f"[{minimum if minimum is not None else '-inf'}, {maximum if maximum is not None else 'inf'}]"
        raise InvalidParameter(f"{name} must be an integer in {bounds}, got {value!r}")
    return n


def require_seed(name: str, value, *, allow_none: bool = False) -> int | None:
    """A random seed: a non-negative integer (numpy's ``default_rng`` takes no other), or None if allowed."""
    if value is None and allow_none:
        return None
    return require_integer(name, value, minimum=0)


def require_choice(name: str, value, choices) -> str:
    """``value`` if it is one of ``choices`` (strings), else :class:`InvalidParameter` listing them."""
    if not isinstance(value, str) or value not in choices:
        raise InvalidParameter(f"{name} must be one of {sorted(choices)}, got {value!r}")
    return value


def require_bool(name: str, value) -> bool:
    """``value`` if it is True or False (numpy booleans too), else :class:`InvalidParameter`."""
    if value is True or value is False or type(value).__name__ == "bool_":
        return bool(value)
    raise InvalidType(f"{name} must be True or False, got {value!r}")


def reject_unknown_options(func):
    """Turn an unexpected keyword argument (or any positional one) into :class:`UnknownOption`
    naming the valid options; keeps the real signature (``inspect.signature`` still shows it)."""
    signature = inspect.signature(func)
    valid = [name for name, p in signature.parameters.items() if p.kind is p.KEYWORD_ONLY]
    positional = [name for name, p in signature.parameters.items()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        unknown = sorted(set(kwargs) - set(valid))
        if unknown:
            raise UnknownOption(f"{func.__qualname__}() got unknown option(s) {unknown}; valid options: {valid}")
        if len(args) > len(positional):
            raise UnknownOption(f"{func.__qualname__}() takes keyword arguments only (valid options: {valid}); "
                                f"got {len(args) - len(positional)} positional")
        return func(*args, **kwargs)

    return wrapper
