"""Corridor flow measurements: mean velocity, velocity profile, strain rate, fundamental diagram.

Functions accept one snapshot (an (N, 2) array) or a sequence of snapshots (a list of
(N_s, 2) arrays, N_s may vary) and pool all pedestrian samples: a time average is the sum
over snapshots divided by the total count, not a mean of per-snapshot means.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import numpy as np

from ..errors import InvalidParameter
from .contacts import as_positions, check_period, minimum_image_x
from ..kernels.ieee_math import norm_of

LOCAL_DENSITY: Final = "local_density"
MEAN_VX: Final = "mean_vx"
FLOW: Final = "flow"
N_INSIDE: Final = "n_inside"
N_SNAPSHOTS: Final = "n_snapshots"

Snapshots = np.ndarray | Sequence[np.ndarray]


def _snapshot_list(values: Snapshots, *, name: str) -> list[np.ndarray]:
    """One (N, 2) array or a sequence of them -> a list of validated (N_s, 2) arrays."""
    if isinstance(values, (list, tuple)):
        single = len(values) > 0 and np.ndim(values[0]) == 1  # a list of (x, y) rows
    else:
        single = np.ndim(values) == 2
    if single:
        return [as_positions(values, name=name)]
    return [as_positions(snapshot, name=f"{name}[{k}]") for k, snapshot in enumerate(values)]


def _paired_snapshots(
    positions: Snapshots, velocities: Snapshots
) -> list[tuple[np.ndarray, np.ndarray]]:
    position_list = _snapshot_list(positions, name="positions")
    velocity_list = _snapshot_list(velocities, name="velocities")
    if len(position_list) != len(velocity_list) or any(
        p.shape != v.shape for p, v in zip(position_list, velocity_list)
    ):
        raise InvalidParameter(
            "positions and velocities must be matching (N, 2) arrays or equal-length lists of "
            f"them; got {[p.shape for p in position_list]} and {[v.shape for v in velocity_list]}"
        )
    return list(zip(position_list, velocity_list))


def mean_velocity_x(*, velocities: np.ndarray, mask: np.ndarray | None = None) -> float:
    """Mean x velocity <v_x> = (1/N) sum_i v_x,i [m/s] over the pedestrians selected by ``mask``.

    ``mask`` is an optional (N,) boolean array (e.g. ``sim.active``). Returns NaN when no
    pedestrian is selected.
    """
    velocities = as_positions(velocities, name="velocities")
    vx = velocities[:, 0] if mask is None else velocities[np.asarray(mask, dtype=bool), 0]
    return float(vx.mean()) if vx.size else float("nan")


def within_radius(*, positions: np.ndarray, centre, radius: float) -> np.ndarray:
    """(N,) mask of the pedestrians whose centre is closer than ``radius`` [m] to ``centre`` (x, y) [m]:
    |x_i - centre| < radius. E.g. the crowd gathered at a door, for :func:`mean_velocity_x`."""
    positions = as_positions(positions, name="positions")
    if not radius > 0.0:
        raise InvalidParameter(f"radius must be > 0 m; got {radius!r}")
    return norm_of(positions[:, 0] - centre[0], positions[:, 1] - centre[1]) < radius


def velocity_profile(
    *,
    positions: Snapshots,
    velocities: Snapshots,
    y_min: float = 0.0,
    y_max: float = 22.0,
    bin_width: float = 1.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Profile <v_x>(y) across the corridor in bins of ``bin_width`` [m] (paper Fig. vx_profile).

    <v_x>_b = sum of v_x over samples with y in bin b / number of such samples, pooled over
    every snapshot given. Bin b covers [y_min + b w, y_min + (b+1) w) (the last bin also
    includes y_max); samples outside [y_min, y_max] are ignored.

    Returns:
        ``(bin_centres [m], mean_vx [m/s], counts)``; ``mean_vx`` is NaN for an empty bin and
        ``counts`` (int) is the number of pedestrian samples per bin.
    """
    span = (y_max - y_min) / bin_width
    n_bins = int(round(span))
    if n_bins < 1 or not np.isclose(span, n_bins, rtol=0.0, atol=1e-9):
        raise InvalidParameter(
            f"(y_max - y_min) / bin_width must be a positive integer; got ({y_max} - {y_min}) / "
            f"{bin_width} = {span}"
        )
    edges = y_min + bin_width * np.arange(n_bins + 1)
    sums = np.zeros(n_bins)
    counts = np.zeros(n_bins, dtype=np.int64)
    for snapshot_positions, snapshot_velocities in _paired_snapshots(positions, velocities):
        y = snapshot_positions[:, 1]
        inside = (y >= y_min) & (y <= y_max)
        bins = np.minimum(((y[inside] - y_min) / bin_width).astype(np.int64), n_bins - 1)
        sums += np.bincount(bins, weights=snapshot_velocities[inside, 0], minlength=n_bins)
        counts += np.bincount(bins, minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean_vx = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    return 0.5 * (edges[:-1] + edges[1:]), mean_vx, counts


def strain_rate(
    *,
    bin_centres: np.ndarray,
    mean_vx: np.ndarray,
    centre_y: float = 10.5,
    boundary_y: float = 0.5,
) -> float:
    """Discrete strain rate across the corridor (paper Eq. of gamma-dot) [1/s]::

        gamma_dot = (<v_x>(centre) - <v_x>(boundary)) / |y_centre - y_boundary|

    evaluated on the bins whose centres are ``centre_y`` and ``boundary_y`` (the paper uses
    the bins y = 10.5 m and y = 0.5 m of a 22 m corridor). Each requested y must lie within
    half a bin spacing of a bin centre. NaN if either bin is empty (NaN).
    """
    centres = np.asarray(bin_centres, dtype=float)
    profile = np.asarray(mean_vx, dtype=float)
    if centres.ndim != 1 or centres.shape != profile.shape or centres.size < 2:
        raise InvalidParameter(
            "bin_centres and mean_vx must be 1-D arrays of equal length >= 2; got shapes "
            f"{centres.shape} and {profile.shape}"
        )
    tolerance = 0.5 * float(np.min(np.abs(np.diff(centres)))) + 1e-12
    chosen = []
    for y in (centre_y, boundary_y):
        k = int(np.argmin(np.abs(centres - y)))
        if abs(centres[k] - y) > tolerance:
            raise InvalidParameter(
                f"no bin centred near y = {y} m; bin centres are {centres.tolist()}"
            )
        chosen.append(k)
    centre, boundary = chosen
    if centre == boundary:
        raise InvalidParameter(
            f"centre_y={centre_y} and boundary_y={boundary_y} fall in the same bin"
        )
    return float((profile[centre] - profile[boundary]) / abs(centres[centre] - centres[boundary]))


def local_density_and_flow(
    *,
    positions: Snapshots,
    velocities: Snapshots,
    centre: tuple[float, float] = (14.0, 11.0),
    radius: float = 1.0,
    periodic_x: float | None = None,
) -> dict[str, float | int]:
    """Local density and flow in a measuring circle (paper's fundamental diagram).

    Pedestrians whose centre is within ``radius`` (distance <= R, minimum image in x when
    ``periodic_x`` is given) of ``centre`` are inside. Over S snapshots with N_s inside::

        rho_local = (sum_s N_s) / (S pi R^2)                [p/m^2]
        <v_x>     = sum_s sum_(i in) v_x,i / sum_s N_s      [m/s]
        J         = rho_local <v_x> = sum v_x / (S pi R^2)  [p/(m s)]

    (so J is also the time average of the per-snapshot rho_s <v_x>_s). With nobody inside in
    any snapshot: density 0, flow 0, ``MEAN_VX`` NaN.

    Returns:
        dict with ``LOCAL_DENSITY``, ``MEAN_VX``, ``FLOW``, ``N_INSIDE`` (total samples) and
        ``N_SNAPSHOTS``.
    """
    check_period(periodic_x)
    if not radius > 0.0:
        raise InvalidParameter(f"radius must be > 0 m; got {radius!r}")
    area = np.pi * radius**2
    pairs = _paired_snapshots(positions, velocities)
    n_inside, vx_sum = 0, 0.0
    for snapshot_positions, snapshot_velocities in pairs:
        dx = minimum_image_x(snapshot_positions[:, 0] - centre[0], periodic_x=periodic_x)
        dy = snapshot_positions[:, 1] - centre[1]
        inside = dx**2 + dy**2 <= radius**2
        n_inside += int(inside.sum())
        vx_sum += float(snapshot_velocities[inside, 0].sum())
    n_snapshots = len(pairs)
    if n_snapshots == 0:
        raise InvalidParameter("local_density_and_flow needs at least one snapshot; got none")
    return {
        LOCAL_DENSITY: n_inside / (n_snapshots * area),
        MEAN_VX: vx_sum / n_inside if n_inside else float("nan"),
        FLOW: vx_sum / (n_snapshots * area),
        N_INSIDE: n_inside,
        N_SNAPSHOTS: n_snapshots,
    }


# Approximate shape of the Jamarat-bridge fundamental diagram (Helbing, Johansson &
# Al-Abideen 2007, Phys. Rev. E 75, 046109), drawn by hand through the features quoted in
# docs/model.md ("Measurements"): flow rises to a peak of about 1.8 p/(m s) near 4 p/m^2 and falls to about 0.5 at
# 7-9 p/m^2. Not the measured data points.
_JAMARAT_DENSITY: Final = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0,
                           6.5, 7.0, 7.5, 8.0, 8.5, 9.0)
_JAMARAT_FLOW: Final = (0.0, 0.55, 0.98, 1.3, 1.52, 1.66, 1.75, 1.79, 1.8, 1.74, 1.6, 1.38,
                        1.1, 0.82, 0.62, 0.54, 0.5, 0.5, 0.5)


def jamarat_reference() -> tuple[np.ndarray, np.ndarray]:
    """Approximate empirical fundamental diagram of the Jamarat bridge, for visual comparison.

    An approximate, hand-digitised curve of the shape reported by Helbing, Johansson &
    Al-Abideen (2007): flow J peaks at ~1.8 p/(m s) near rho ~ 4 p/m^2 and falls to ~0.5
    p/(m s) at 7-9 p/m^2. Use it to compare *shapes*, not as data to fit.

    Returns:
        ``(density [p/m^2], flow [p/(m s)])``, 1-D arrays on 0..9 p/m^2.
    """
    return np.array(_JAMARAT_DENSITY), np.array(_JAMARAT_FLOW)
