"""An independent audit of a simulation against its walls (numpy, outside the kernels).

The run is advanced in short chunks; between two samples every pedestrian's straight path is
checked against every wall segment. The audit keeps, in its own code, the side of every two-sided
wall each pedestrian belongs to (it may change only outside the wall's extent or within the
pedestrian's radius of a free end, as docs/model.md "Walls" states) and records

* ``max_depth``: the deepest a centre ever was beyond a wall's line on the side it does not
  belong to [m] (the kernels push such a centre back; more than a radius raises
  SimulationUnstable);
* ``longest_beyond``: the longest time [s] one pedestrian stayed beyond such a line;
* ``out_of_bounds``: samples with an active centre outside ``scene.bounds`` grown by a radius;
* ``exit_points``: where each exit crossing happened (interpolated between samples).

A pedestrian that crossed a wall for good would show up as ``longest_beyond`` growing with the run.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sfm_env.geometry import free_wall_ends


@dataclass
class WallAudit:
    max_depth: float = 0.0
    longest_beyond: float = 0.0
    out_of_bounds: list = field(default_factory=list)
    exit_points: list = field(default_factory=list)
    samples: int = 0


def _wall_geometry(scene):
    walls = scene.walls
    a = walls[:, 0, :]
    ab = walls[:, 1, :] - a
    length = np.hypot(ab[:, 0], ab[:, 1])
    return a, ab, length, free_wall_ends(walls, scene.periodic_x)


def _positions(sim):
    return sim.positions  # wrapped into [0, period) when periodic


def audit(sim, *, advance, until, every: float):
    """Advance ``sim`` by calling ``advance(sim, every)`` until ``until(sim)`` is true; returns a :class:`WallAudit`."""
    scene = sim.scene
    report = WallAudit()
    if not len(scene.walls):
        return report
    a, ab, length, free = _wall_geometry(scene)
    sides = scene.wall_sides
    radius = scene.radii

    def geometry(x):
        rel = x[:, None, :] - a[None, :, :]
        t = (rel * ab[None]).sum(-1) / (length ** 2)[None]
        cross = ab[None, :, 0] * rel[..., 1] - ab[None, :, 1] * rel[..., 0]
        return t, cross / length[None]

    x = _positions(sim)
    t, signed = geometry(x)
    belongs = np.where(sides[None, :] != 0, sides[None, :], np.sign(signed))
    beyond_since = np.full(belongs.shape, np.nan)
    previous = x
    previous_evacuated = sim.evacuated
    while not until(sim):
        advance(sim, every)
        report.samples += 1
        x = _positions(sim)
        active = sim.active
        t, signed = geometry(x)
        near_free_end = ((free[None, :, 0] & (t * length[None] <= radius[:, None]))
                         | (free[None, :, 1] & ((1 - t) * length[None] <= radius[:, None])))
        may_change = (t < 0) | (t > 1) | near_free_end
        two_sided = sides[None, :] == 0
        now = np.sign(signed)
        update = two_sided & may_change & (now != 0)
        belongs = np.where(update, now, belongs)
        beyond = active[:, None] & (belongs * signed < 0) & ~((t < 0) | (t > 1))
        if beyond.any():
            report.max_depth = max(report.max_depth, float((-belongs * signed)[beyond].max()))
        beyond_since = np.where(beyond, np.where(np.isnan(beyond_since), sim.time, beyond_since), np.nan)
        if beyond.any():
            report.longest_beyond = max(report.longest_beyond, float(np.nanmax(sim.time - beyond_since)))
        if scene.bounds is not None:
            (x0, x1), (y0, y1) = scene.bounds
            outside = active & (((x[:, 1] < y0 - radius) | (x[:, 1] > y1 + radius))
                                | ((scene.periodic_x is None) & ((x[:, 0] < x0 - radius) | (x[:, 0] > x1 + radius))))
            if outside.any():
                report.out_of_bounds.append((sim.time, np.flatnonzero(outside).tolist()))
        evacuated = sim.evacuated
        for i in np.flatnonzero(evacuated & ~previous_evacuated):
            report.exit_points.append(_exit_point(previous[i], x[i], scene.exits))
        previous, previous_evacuated = x, evacuated
    return report


def _exit_point(before, after, exits):
    """Where the segment before -> after crosses the first exit line it crosses (or ``after``)."""
    for e in exits:
        a, b = e
        ab = b - a
        s0 = ab[0] * (before[1] - a[1]) - ab[1] * (before[0] - a[0])
        s1 = ab[0] * (after[1] - a[1]) - ab[1] * (after[0] - a[0])
        if s0 != s1 and s0 * s1 <= 0:
            lam = s0 / (s0 - s1)
            return tuple(before + lam * (after - before))
    return tuple(after)


def run_for(duration: float):
    """``until`` for a run of ``duration`` [s]."""
    return lambda sim: sim.time >= duration - 1e-9


def run_until_out(fraction: float, t_max: float):
    """``until`` for an evacuation: ``ceil(fraction N)`` out or ``t_max`` [s]."""
    return lambda sim: sim.n_evacuated >= math.ceil(fraction * sim.n_pedestrians) or sim.time >= t_max


def advance_by(sim, duration):
    sim.run(duration)
