"""The force pass of a time step, serial or on several cores: the one place that chooses.

``partial`` is None for the serial kernel (:func:`.forces.total_forces`) or the ``(blocks, N, 2)``
scratch of the parallel one (:func:`.parallel.total_forces_parallel`, equal to round-off). Both
import the same row kernels; neither imports the other.
"""
from __future__ import annotations

from numba import njit

from .forces import total_forces
from .parallel import total_forces_parallel


@njit(cache=True)
def compute_forces(bodies, desire, routes, boundary, model, guards, lists, partial, dissipative, crossing_dt):
    """F into ``bodies.f`` [N]: every term (``dissipative`` True) or the conservative ones only (the
    split integrators). ``crossing_dt`` > 0 [s]: check the drift that led here for wall crossings.
    Returns ``(code, pedestrian, wall)`` of the guards."""
    if partial is not None:
        return total_forces_parallel(bodies, desire, routes, boundary, model, guards, lists, partial, dissipative,
                                     crossing_dt)
    return total_forces(bodies, desire, routes, boundary, model, guards, lists, dissipative, crossing_dt)
