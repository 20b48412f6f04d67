"""The engine's named state: what the compiled kernels share, as numba-compatible named tuples
(struct of arrays; the arrays are the live state, so kernels update them in place).

==============  ==============================================================================
record          fields (units)
==============  ==============================================================================
Bodies          x (N, 2) [m], v (N, 2) [m/s], f (N, 2) [N], radius (N,) [m], mass (N,) [kg],
                active (N,) bool
Desire          speed (N,) v_d [m/s], mode (heading mode, int), cos/sin (N,) of the heading angle
Routes          ptr (N+1,), kind (M,), a/b (M, 2) [m]: per-pedestrian target stages (CSR);
                stage (N,) current stage, stage_side (N,) side of the current stage's line
Boundary        walls (W, 2, 2) [m], props (W, 5) (side, a free, b free, thickness [m], exit wall),
                projection (bool), period (x period [m], 0: none)
Exits           segments (E, 2, 2) [m], removal_distance [m] (<0: never), evacuated (N,) bool,
                exit_time (N,) [s], exit_id (N,), exit_side (N,)
Model           the scalar model parameters (every :class:`~sfm_env.SFMParams` field that is not
                per pedestrian): tau [s], A [N], B [m], k_n [kg/s^2], k_t [kg/(m s)], cutoff [m],
                k_n2 [kg/(m s^2)], anisotropy lambda [-] (the last field)
Guards          max_speed [m/s], min_distance_fraction [-], max_step [m] (the displacement cap of
                "velocity_verlet_limited"; 0: none), limited (1,) int64: how many velocities it rescaled
Upkeep          x_ref (N, 2) [m] positions at the last neighbour-list build, skin [m]
NeighborLists   ptr, index, shift [m]: the half pair list (CSR, rows in increasing partner);
                wall_ptr, wall_index: walls per pedestrian; for the parallel pass in_ptr,
                in_pair (the inverted pair list) and its buffers pair_force (P, 2), wall_force
                (listed walls, 2), row_sum (N, 2) [N], boundary (N,) bool (empty for a
                serial build)
==============  ==============================================================================

:func:`model_record` builds the model from an :class:`~sfm_env.SFMParams`: a new scalar field of
the parameters reaches every kernel without touching this module.
"""
from __future__ import annotations

import dataclasses
from collections import namedtuple

from ..params import SFMParams

#: SFMParams fields that are per-pedestrian defaults or their spreads (they live in Bodies / Desire, not in the model)
PER_PEDESTRIAN_FIELDS = ("mass", "radius", "desired_speed", "desired_speed_sd", "radius_sd")
MODEL_FIELDS = tuple(f.name for f in dataclasses.fields(SFMParams) if f.name not in PER_PEDESTRIAN_FIELDS)

Bodies = namedtuple("Bodies", ("x", "v", "f", "radius", "mass", "active"))
Desire = namedtuple("Desire", ("speed", "mode", "cos", "sin"))
Routes = namedtuple("Routes", ("ptr", "kind", "a", "b", "stage", "stage_side"))
Boundary = namedtuple("Boundary", ("walls", "props", "projection", "period"))
Exits = namedtuple("Exits", ("segments", "removal_distance", "evacuated", "exit_time", "exit_id", "exit_side"))
Model = namedtuple("Model", MODEL_FIELDS)
Guards = namedtuple("Guards", ("max_speed", "min_distance_fraction", "max_step", "limited"))
Upkeep = namedtuple("Upkeep", ("x_ref", "skin"))
NeighborLists = namedtuple("NeighborLists", ("ptr", "index", "shift", "wall_ptr", "wall_index", "in_ptr", "in_pair",
                                             "pair_force", "wall_force", "row_sum", "boundary"))


def model_record(params: SFMParams) -> Model:
    """The :class:`Model` of ``params`` (floats)."""
    return Model(*(float(getattr(params, name)) for name in MODEL_FIELDS))
