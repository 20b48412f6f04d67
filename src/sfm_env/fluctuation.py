"""The fluctuation force's random draws (opt-in; ``SFMParams.fluctuation``, docs/model.md).

Pedestrian i feels ``m_i xi_i(t)`` [N] besides the desire, with ``xi_i`` [m/s^2] constant over each
interval ``k Delta <= t < (k + 1) Delta`` of ``Delta = SFMParams.fluctuation_interval`` and drawn
anew at its start (Helbing, Farkas & Vicsek 2000's fluctuation term, as a piecewise-constant force).
Each component is ``sigma / sqrt(Delta) g`` with ``g`` of mean 0 and variance 1, so the velocity
increments of successive intervals are independent with variance ``sigma^2 Delta``: the velocity
diffuses with ``sigma^2`` per unit time (``sigma = SFMParams.fluctuation`` [m s^-3/2]). For a free
walker ``u = v - v_d e`` obeys ``du/dt = -u/tau + xi``; sampled at the intervals' ends it is the
exact AR(1) ``u_{k+1} = a u_k + tau (1 - a) xi_k`` with ``a = exp(-Delta/tau)``, of stationary
variance ``(sigma^2/Delta) tau^2 (1 - a)/(1 + a)`` per component (``sigma^2 tau/2`` for
``Delta << tau``; :func:`stationary_variance`).

Reproducible everywhere: ``g`` is ``sqrt(3) (u_1 + u_2 + u_3 + u_4 - 2)``, a centred sum of four
uniforms on [0, 1) (Irwin-Hall; ``|g| <= 2 sqrt(3)``), the uniforms numpy's ``random()`` of the
stream ``default_rng([seed, FLUCTUATION_STREAM, k])``: integer arithmetic, one exact conversion,
additions and one product by a constant - no library function whose last bit depends on the CPU.
A draw is a function of (seed, interval k, pedestrian) alone, so a run gives the same forces
however it is chunked, serially or on several cores. Every pedestrian of the scene is drawn each
interval (the inactive too: the stream does not depend on who has left).
"""
from __future__ import annotations

import math

import numpy as np

#: the random stream of the fluctuation draws (apart from every scene's other streams)
FLUCTUATION_STREAM = 0xF1C
#: uniforms summed per component (Irwin-Hall: variance n/12, rescaled to 1)
UNIFORMS_PER_DRAW = 4


def fluctuation_draws(seed: int, interval_index: int, n_pedestrians: int, sigma: float,
                      interval: float) -> np.ndarray:
    """``xi`` (n, 2) [m/s^2] of the interval ``interval_index`` for ``n_pedestrians`` pedestrians:
    each component ``sigma / sqrt(interval) g``, ``g`` the rescaled sum of :data:`UNIFORMS_PER_DRAW`
    uniforms (module docstring); ``sigma`` [m s^-3/2], ``interval`` [s]."""
    rng = np.random.default_rng([int(seed), FLUCTUATION_STREAM, int(interval_index)])
    u = rng.random((UNIFORMS_PER_DRAW, n_pedestrians, 2))
    g = ((u[0] + u[1]) + (u[2] + u[3])) - 0.5 * UNIFORMS_PER_DRAW
    return (sigma / math.sqrt(interval) * math.sqrt(12.0 / UNIFORMS_PER_DRAW)) * g


def stationary_variance(sigma: float, interval: float, tau: float) -> float:
    """The stationary variance [m^2/s^2] of one component of a free walker's velocity deviation
    ``v - v_d e`` at the intervals' ends: ``(sigma^2/Delta) tau^2 (1 - a)/(1 + a)``, ``a = exp(-Delta/tau)``."""
    a = math.exp(-interval / tau)
    return sigma * sigma / interval * tau * tau * (1.0 - a) / (1.0 + a)


def interval_steps(interval: float, dt: float) -> int:
    """The fluctuation interval as a whole number of physics steps of ``dt`` [s] (the nearest, at least 1)."""
    return max(1, int(round(interval / dt)))
