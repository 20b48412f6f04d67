"""The engine's named state: what the compiled kernels share, as numba-compatible named tuples
(struct of arrays; the arrays are the live state, so kernels update them in place).

==============  ==============================================================================
record          fields (units)
==============  ==============================================================================
Bodies          x (N, 2) [m], v (N, 2) [m/s], f (N, 2) [N], radius (N,) [m], mass (N,) [kg],
                active (N,) bool
Desire          speed (N,) v_d [m/s], mode (heading mode, int), cos/sin (N,) of the heading angle,
                fluctuation (N, 2) [m/s^2] the fluctuation force per unit mass of the current interval
                ((0, 2) when the term is off: :mod:`sfm_env.fluctuation`)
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
EngineState     the eight records above (all but NeighborLists, which the time loop replaces): what
                every kernel of a step receives
Outcome         what a time-loop call returns with the new lists: steps done, t [s], event,
                culprit (pedestrian or -1), instability code, wall (-1: none), rebuilds
==============  ==============================================================================

A batch of scenes (:mod:`sfm_env.vector`) stacks every field of the records below along a first
axis of scenes, except the :data:`SHARED_FIELDS` (one value for every scene of a batch of the same
geometry, dt and skin): the field lists of :data:`STACKED_RECORDS` are the only ones; the batch's
stacking and its per-scene slices (:func:`scene_of`) are derived from them.

:func:`model_record` builds the model from an :class:`~sfm_env.SFMParams`: a new scalar field of
the parameters reaches every kernel without touching this module.
"""
from __future__ import annotations

import dataclasses
from collections import namedtuple

import numpy as np
from numba import njit
from numba.extending import overload

from ..params import SFMParams

#: SFMParams fields that are per-pedestrian defaults or their spreads (they live in Bodies / Desire, not in the model)
PER_PEDESTRIAN_FIELDS = ("mass", "radius", "desired_speed", "desired_speed_sd", "radius_sd")
MODEL_FIELDS = tuple(f.name for f in dataclasses.fields(SFMParams) if f.name not in PER_PEDESTRIAN_FIELDS)

Bodies = namedtuple("Bodies", ("x", "v", "f", "radius", "mass", "active"))
Desire = namedtuple("Desire", ("speed", "mode", "cos", "sin", "fluctuation"))
Routes = namedtuple("Routes", ("ptr", "kind", "a", "b", "stage", "stage_side"))
Boundary = namedtuple("Boundary", ("walls", "props", "projection", "period"))
Exits = namedtuple("Exits", ("segments", "removal_distance", "evacuated", "exit_time", "exit_id", "exit_side"))
Model = namedtuple("Model", MODEL_FIELDS)
Guards = namedtuple("Guards", ("max_speed", "min_distance_fraction", "max_step", "limited"))
Upkeep = namedtuple("Upkeep", ("x_ref", "skin"))
NeighborLists = namedtuple("NeighborLists", ("ptr", "index", "shift", "wall_ptr", "wall_index", "in_ptr", "in_pair",
                                             "pair_force", "wall_force", "row_sum", "boundary"))


EngineState = namedtuple("EngineState", ("bodies", "desire", "routes", "boundary", "exits", "model", "guards",
                                         "upkeep"))
Outcome = namedtuple("Outcome", ("steps", "t", "event", "culprit", "code", "wall", "rebuilds"))

#: the records of :class:`EngineState` by field name
RECORDS = {"bodies": Bodies, "desire": Desire, "routes": Routes, "boundary": Boundary, "exits": Exits, "model": Model,
           "guards": Guards, "upkeep": Upkeep}
#: fields a batch of scenes shares (same geometry, dt and skin): every other field is per scene
SHARED_FIELDS = {"boundary": Boundary._fields, "exits": ("segments",), "upkeep": ("skin",),
                 "guards": ("min_distance_fraction",)}
#: the per-scene fields that are not per pedestrian: scalars (a batch stacks them into (B,) arrays)
#: and the capped integrator's counter ``guards.limited`` (1,); every other per-scene field is an
#: array per pedestrian (or per route stage)
SCENE_VALUES = {"desire": ("mode",), "exits": ("removal_distance",), "model": MODEL_FIELDS,
                "guards": ("max_speed", "max_step", "limited")}


def per_scene_fields(record: str) -> tuple[str, ...]:
    """The fields of ``record`` (an :class:`EngineState` field name) that differ between scenes."""
    return tuple(f for f in RECORDS[record]._fields if f not in SHARED_FIELDS.get(record, ()))


def per_pedestrian_fields(record: str) -> tuple[str, ...]:
    """The array fields of ``record`` that a scene holds per pedestrian (or per route stage)."""
    return tuple(f for f in per_scene_fields(record) if f not in SCENE_VALUES.get(record, ()))


#: the per-pedestrian arrays of the state records, by record (what a Simulator lends a batch)
PER_PEDESTRIAN_STATE = {record: per_pedestrian_fields(record) for record in RECORDS if per_pedestrian_fields(record)}


def stacked_state(states, arrays=None) -> EngineState:
    """One :class:`EngineState` of a batch from the scenes' ``states``: every per-scene field stacked
    along a first axis of scenes (scalars into (B,) arrays), the shared ones taken from the first.
    ``arrays``: per-pedestrian fields already stacked, by ``"record.field"`` name, taken as they are
    (the batch's own arrays, which its simulators' records are views of)."""
    first = states[0]
    arrays = arrays or {}
    records = []
    for record, cls in RECORDS.items():
        shared = SHARED_FIELDS.get(record, ())
        values = []
        for f in cls._fields:
            if f in shared:
                values.append(getattr(getattr(first, record), f))
            elif f"{record}.{f}" in arrays:
                values.append(arrays[f"{record}.{f}"])
            else:
                values.append(np.stack([np.asarray(getattr(getattr(s, record), f)) for s in states]))
        records.append(cls(*values))
    return EngineState(*records)


def scene_of(stacked, b):
    """Scene ``b`` of a :func:`stacked_state` (compiled code only): every per-scene field indexed
    by ``b`` (views of the stacked arrays), the shared ones as they are."""
    raise NotImplementedError("scene_of is called from compiled kernels only")


def _scene_of_source() -> str:
    """The source of :func:`scene_of`'s implementation, written from the field lists above."""
    parts = []
    for record, cls in RECORDS.items():
        shared = SHARED_FIELDS.get(record, ())
        fields = ", ".join(f"stacked.{record}.{f}" + ("" if f in shared else "[b]") for f in cls._fields)
        parts.append(f"{cls.__name__}({fields})")
    return "def scene_of_impl(stacked, b):\n    return EngineState(" + ", ".join(parts) + ")\n"


_namespace = {cls.__name__: cls for cls in RECORDS.values()} | {"EngineState": EngineState}
exec(_scene_of_source(), _namespace)


@overload(scene_of)
def _scene_of_overload(stacked, b):
    return _namespace["scene_of_impl"]


@njit(cache=True)
def slice_scene(stacked, b):
    """:func:`scene_of` as a kernel of its own (for tests)."""
    return scene_of(stacked, b)


def model_record(params: SFMParams) -> Model:
    """The :class:`Model` of ``params`` (floats)."""
    return Model(*(float(getattr(params, name)) for name in MODEL_FIELDS))
