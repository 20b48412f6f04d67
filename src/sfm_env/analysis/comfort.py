"""Comfort / pressure read-out from the body force (paper §"Body force" data; docs/model.md).

The paper's measurements in the Buenos Aires subway (spring 2019, preliminary) put the
levels at: "uncomfortable" for a body force of 5-20 N applied for at least ten minutes, or
10-30 N for short (< 4 min) exposures, and recorded "hits" of up to 60 N lasting very
briefly; such forces correspond to densities around 5 p/m^2. :data:`DEFAULT_THRESHOLDS`
(5, 20, 30, 60 N) are those levels. The counts here are instantaneous: whether a force is
*sustained* must be judged over a time series of snapshots.

The body force is the engine's own (:func:`sfm_env.kernels.force_law.contact_normal_magnitude`:
the contact-only terms), not a copy: what is measured is what the simulation applied.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np
from numba import njit

from ..kernels.force_law import contact_normal_magnitude
from ..kernels.state import model_record
from ..params import SFMParams
from .contacts import as_positions, as_radii, contact_pairs, pair_separations
from ..kernels.ieee_math import norm_of

DEFAULT_THRESHOLDS: Final = (5.0, 20.0, 30.0, 60.0)
"""Body-force levels [N] from the paper's Buenos Aires subway measurements."""


@njit(cache=True)
def _body_forces(overlaps, model):
    """The engine's contact force along n [N] of each contact overlap [m] (all > 0): every term
    declared contact-only and position-dependent (:func:`~sfm_env.kernels.force_law.contact_normal_magnitude`)."""
    out = np.empty(overlaps.shape[0])
    for k in range(overlaps.shape[0]):
        out[k] = contact_normal_magnitude(overlaps[k], model)
    return out


def body_force_magnitudes(
    *,
    positions: np.ndarray,
    radii: float | np.ndarray,
    k_n: float = SFMParams.k_n,
    k_n2: float = 0.0,
    periodic_x: float | None = None,
    net: bool = True,
    params: SFMParams | None = None,
) -> np.ndarray:
    """Per-pedestrian body force from pedestrian-pedestrian contacts [N], shape (N,).

    The body force on i (paper Eq. of f_g, without the sliding friction)::

        F_i = | sum_j (k_n + k_n2 g) g n_ij |,   g = g(R_ij - r_ij) = max(., 0),  n_ij = (x_i - x_j)/r_ij

    Walls are **not** included (only the contact pairs of :func:`contact_pairs`). A
    coincident pair (r_ij = 0) has no defined direction and contributes nothing.

    Args:
        positions: (N, 2) centres [m].
        radii: scalar or (N,) radii [m].
        k_n: body stiffness [kg/s^2] (paper default 1.2e5).
        k_n2: overlap-dependent stiffness [kg/(m s^2)] (default 0, the paper's linear spring; the
            Beijing-subway fit is ``k_n=96.1, k_n2=12694.1`` in winter).
        periodic_x: period length in x [m] (minimum image), or None.
        net: True (default) for the magnitude of the vector sum above; False for the sum of
            the pair magnitudes, the total compression felt even when pushes from opposite
            sides cancel.
        params: the whole parameter set instead of ``k_n`` / ``k_n2`` (every contact term of the
            force law at its values).
    """
    positions = as_positions(positions)
    radii = as_radii(radii, n_pedestrians=positions.shape[0])
    model = model_record(SFMParams(k_n=k_n, k_n2=k_n2) if params is None else params)
    i, j, overlap = contact_pairs(positions=positions, radii=radii, periodic_x=periodic_x)
    pair_force = _body_forces(np.ascontiguousarray(overlap, dtype=float), model)  # |f_ij| [N]
    n_pedestrians = positions.shape[0]
    if not net:
        return np.bincount(i, weights=pair_force, minlength=n_pedestrians) + np.bincount(
            j, weights=pair_force, minlength=n_pedestrians
        )
    separation = pair_separations(positions=positions, i=i, j=j, periodic_x=periodic_x)
    distance = norm_of(separation[:, 0], separation[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        on_i = np.where(distance[:, None] > 0.0, separation / distance[:, None], 0.0)
    on_i *= pair_force[:, None]  # force on i from j; j gets the opposite
    force = np.zeros((n_pedestrians, 2))
    for axis in range(2):
        force[:, axis] = np.bincount(i, weights=on_i[:, axis], minlength=n_pedestrians)
        force[:, axis] -= np.bincount(j, weights=on_i[:, axis], minlength=n_pedestrians)
    return norm_of(force[:, 0], force[:, 1])


def count_above_force(
    *,
    body_force_magnitudes: np.ndarray,
    thresholds: Sequence[float] = DEFAULT_THRESHOLDS,
) -> dict[float, int]:
    """Number of pedestrians whose body force exceeds each threshold (strictly) [N].

    Returns ``{threshold: count of F_i > threshold}``; defaults are the paper's subway levels
    5, 20, 30 N ("uncomfortable" ranges) and 60 N ("hits").
    """
    forces = np.asarray(body_force_magnitudes, dtype=float).ravel()
    return {float(level): int(np.count_nonzero(forces > level)) for level in thresholds}
