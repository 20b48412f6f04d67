"""Batched scenes for RL: B independent scenes of the same geometry stepped in one compiled call.

:class:`BatchedSimulator` stacks the state of B :class:`~sfm_env.Simulator` objects into
``(B, N, ...)`` arrays (each simulator keeps views of its slice, so ``sims[b].positions`` etc.
still work) and advances all of them with one call of :func:`advance_batch`, which runs the
engine's own time loop (:func:`sfm_env.kernels.time_loop.advance`) scene after scene: the
physics is the engine's, and each scene evolves exactly as the same scene stepped alone.

:class:`VectorEnv` is the array-in/array-out environment on top of it (auto-reset, no Python
loop over agents):

* action ``(B, N, 2)``: desired speed [m/s] (clipped to ``[0, max_speed]``) and heading [rad]
  relative to the direction of the pedestrian's target (``set_desire(mode="relative")``).
* observation ``(B, N, 5)``: x, y [m], vx, vy [m/s], active (1.0 / 0.0).
* reward ``(B, N)``: velocity along the direction of the target ``v . e`` [m/s] after the
  action's steps (0 for inactive pedestrians).
* ``terminated (B,)``: every pedestrian evacuated or removed; ``truncated (B,)``: the episode
  reached ``max_episode_steps`` actions or the scene became unstable (``infos["unstable"]``).
  An ended scene is replaced at once by a fresh one (next seed from the env's generator);
  the returned observation is the new scene's and ``infos["final_observation"]`` the old one's.
"""
from __future__ import annotations

from typing import Callable

import numpy as np
from numba import njit, prange
from numba.typed import List

from .errors import InvalidParameter, require_positive
from .kernels.integrators import VELOCITY_VERLET
from .kernels.parallel import int_zeros
from .kernels.state import Bodies, Desire, Exits, Guards, Routes, Upkeep
from .kernels.time_loop import EVENT_UNSTABLE, advance
from .scene import Scene
from .simulator import HEADING_MODES, Simulator

OBSERVATION_SIZE = 5  # x, y, vx, vy, active


@njit(cache=True)
def _advance_scene(b, n_steps, dt, times, integrator, bodies, desire, modes, routes, boundary, exits, removal, models,
                   max_speed, min_distance_fraction, upkeep, lists, steps_done, events, culprits, codes,
                   culprit_walls, rebuilds):
    """Scene b of the batch: the engine's own time loop on its slices of the stacked records."""
    done, t, event, culprit, code, wall, new_lists, r = advance(
        n_steps, dt, times[b], integrator, False,
        Bodies(bodies.x[b], bodies.v[b], bodies.f[b], bodies.radius[b], bodies.mass[b], bodies.active[b]),
        Desire(desire.speed[b], modes[b], desire.cos[b], desire.sin[b]),
        Routes(routes.ptr[b], routes.kind[b], routes.a[b], routes.b[b], routes.stage[b], routes.stage_side[b]),
        boundary,
        Exits(exits.segments, removal[b], exits.evacuated[b], exits.exit_time[b], exits.exit_id[b],
              exits.exit_side[b]),
        models[b], Guards(max_speed[b], min_distance_fraction), Upkeep(upkeep.x_ref[b], upkeep.skin), lists[b])
    lists[b] = new_lists
    times[b] = t
    steps_done[b] = done
    events[b] = event
    culprits[b] = culprit
    codes[b] = code
    culprit_walls[b] = wall
    rebuilds[b] = r


@njit(cache=True)
def advance_batch(n_steps, dt, times, integrator, bodies, desire, modes, routes, boundary, exits, removal, models,
                  max_speed, min_distance_fraction, upkeep, lists, steps_done, events, culprits, codes, culprit_walls):
    """``n_steps`` steps of every scene b. ``bodies``, ``desire``, ``routes``, ``exits``, ``upkeep`` are
    the state records with every per-pedestrian array stacked ``(B, ...)``; per scene: ``modes``
    (heading modes), ``removal`` (removal distances), ``models`` (a typed list of Model records),
    ``max_speed``, ``times``; ``boundary`` is shared; ``lists`` a typed list of the scenes'
    neighbour lists, replaced in place. A scene stops early only if it became unstable;
    ``steps_done``, ``events``, ``culprits``, ``codes``, ``culprit_walls`` receive what
    :func:`~sfm_env.kernels.time_loop.advance` returned. Returns the rebuilds per scene ``(B,)``."""
    rebuilds = np.zeros(bodies.x.shape[0], np.int64)
    for b in range(bodies.x.shape[0]):
        _advance_scene(b, n_steps, dt, times, integrator, bodies, desire, modes, routes, boundary, exits, removal,
                       models, max_speed, min_distance_fraction, upkeep, lists, steps_done, events, culprits, codes,
                       culprit_walls, rebuilds)
    return rebuilds


@njit(cache=True, parallel=True)
def advance_batch_parallel(n_steps, dt, times, integrator, bodies, desire, modes, routes, boundary, exits, removal,
                           models, max_speed, min_distance_fraction, upkeep, lists, steps_done, events, culprits,
                           codes, culprit_walls):
    """:func:`advance_batch` with the scenes spread over the cores (``prange``): scenes are
    independent, so each evolves bit-for-bit as in the serial batch, whatever the thread count."""
    rebuilds = int_zeros(bodies.x.shape[0])  # (np.zeros here would be a parallel region of its own)
    for b in prange(bodies.x.shape[0]):
        _advance_scene(np.int64(b), n_steps, dt, times, integrator, bodies, desire, modes, routes, boundary, exits,
                       removal, models, max_speed, min_distance_fraction, upkeep, lists, steps_done, events, culprits,
                       codes, culprit_walls, rebuilds)
    return rebuilds


class BatchedSimulator:
    """B scenes with the same geometry (walls, exits, period, N), stepped in one compiled call.

    Parameters: ``scenes`` (a sequence of :class:`Scene`), ``dt`` [s] (a number: ``"auto"`` is
    per scene and not batched), ``integrator`` and ``skin`` as for :class:`Simulator`. Scenes
    with re-injection are refused (re-injection is done in Python between compiled calls).
    ``parallel=True`` spreads the scenes over the cores (:func:`advance_batch_parallel`; results
    identical to the serial batch).

    The batch owns the state: every per-pedestrian array of the B simulators stacked ``(B, ...)``
    (:attr:`arrays`, by the names of :meth:`Simulator.per_pedestrian_arrays`); ``sims[b]`` is the
    simulator of scene b, attached to views of its slices (:meth:`Simulator.attach_arrays`): read
    its state as usual; step only the batch.
    """

    def __init__(self, scenes, dt: float = 1e-4, integrator: str = "velocity_verlet", *, skin: float = 0.06,
                 parallel: bool = False):
        scenes = list(scenes)
        if parallel not in (True, False):
            raise InvalidParameter(f"parallel must be True or False, got {parallel!r}")
        self.parallel = parallel
        if not scenes:
            raise InvalidParameter("BatchedSimulator needs at least one scene, got none")
        self.dt = require_positive("dt", dt, "s")
        self.sims = [Simulator(scene, dt=self.dt, integrator=integrator, skin=skin, parallel=False)
                     for scene in scenes]
        self._check_same_geometry(scenes)
        first = self.sims[0]
        self.arrays = {name: np.stack([sim.per_pedestrian_arrays()[name] for sim in self.sims])
                       for name in first.per_pedestrian_arrays()}
        self._lists = List([sim.neighbor_lists for sim in self.sims])
        self._models = List([sim.model for sim in self.sims])
        for b, sim in enumerate(self.sims):
            sim.attach_arrays({name: stacked[b] for name, stacked in self.arrays.items()})

    @property
    def n_scenes(self) -> int:
        return len(self.sims)

    @property
    def n_pedestrians(self) -> int:
        """Pedestrians per scene."""
        return self.sims[0].n_pedestrians

    @property
    def positions(self) -> np.ndarray:
        """(B, N, 2) positions [m] (x wrapped into [0, period) when periodic)."""
        return np.stack([sim.positions for sim in self.sims])

    @property
    def velocities(self) -> np.ndarray:
        """(B, N, 2) velocities [m/s]."""
        return self.arrays["bodies.v"].copy()

    @property
    def active(self) -> np.ndarray:
        """(B, N) bool: pedestrians still simulated."""
        return self.arrays["bodies.active"].copy()

    @property
    def evacuated(self) -> np.ndarray:
        """(B, N) bool: pedestrians that crossed an exit."""
        return self.arrays["exits.evacuated"].copy()

    @property
    def times(self) -> np.ndarray:
        """(B,) simulated time [s] of each scene."""
        return np.array([sim.time for sim in self.sims])

    def replace(self, b: int, scene: Scene) -> None:
        """Start scene slot ``b`` afresh with ``scene`` (same geometry; used by auto-reset)."""
        self._check_same_geometry([scene])
        first = self.sims[0]
        sim = Simulator(scene, dt=self.dt, integrator=first.integrator, skin=first.skin, parallel=False)
        sim.attach_arrays({name: stacked[b] for name, stacked in self.arrays.items()})
        self._lists[b] = sim.neighbor_lists
        self._models[b] = sim.model
        self.sims[b] = sim

    def set_desire(self, *, speed: np.ndarray, heading: np.ndarray, mode: str = "relative") -> None:
        """Set every scene's desire at once: ``speed`` and ``heading`` ``(B, N)`` as for
        :meth:`Simulator.set_desire` (which checks them)."""
        for b, sim in enumerate(self.sims):
            sim.set_desire(speed=speed[b], heading=heading[b], mode=mode)
            sim.invalidate_forces()

    def step(self, n: int = 1, *, raise_unstable: bool = True) -> np.ndarray:
        """Advance every scene ``n`` steps in one compiled call.

        Returns ``(B,)`` bool: the scenes that became unstable (they stopped at that step). With
        ``raise_unstable`` the first one raises :class:`SimulationUnstable` instead, after every
        other scene has been advanced and booked.
        """
        if int(n) != n or n < 0:
            raise InvalidParameter(f"n must be a non-negative integer, got {n!r}")
        n_scenes = self.n_scenes
        verlet = self.sims[0].integrator_code == VELOCITY_VERLET
        if verlet:
            for sim in self.sims:
                sim.ensure_forces()
        start = self.times
        times = start.copy()
        steps_done = np.zeros(n_scenes, np.int64)
        events = np.zeros(n_scenes, np.int64)
        culprits = np.zeros(n_scenes, np.int64)
        codes = np.zeros(n_scenes, np.int64)
        culprit_walls = np.zeros(n_scenes, np.int64)
        a = self.arrays
        first = self.sims[0]
        bodies = Bodies(a["bodies.x"], a["bodies.v"], a["bodies.f"], a["bodies.radius"], a["bodies.mass"],
                        a["bodies.active"])
        desire = Desire(a["desire.speed"], 0, a["desire.cos"], a["desire.sin"])
        routes = Routes(a["routes.ptr"], a["routes.kind"], a["routes.a"], a["routes.b"], a["routes.stage"],
                        a["routes.stage_side"])
        exits = Exits(first.exits.segments, 0.0, a["exits.evacuated"], a["exits.exit_time"], a["exits.exit_id"],
                      a["exits.exit_side"])
        upkeep = Upkeep(a["upkeep.x_ref"], first.upkeep.skin)
        rebuilds = (advance_batch_parallel if self.parallel else advance_batch)(
            int(n), self.dt, times, first.integrator_code, bodies, desire,
            np.array([sim.desire.mode for sim in self.sims], np.int64), routes, first.boundary, exits,
            np.array([sim.exits.removal_distance for sim in self.sims]), self._models,
            np.array([sim.guards.max_speed for sim in self.sims]), first.guards.min_distance_fraction, upkeep,
            self._lists, steps_done, events, culprits, codes, culprit_walls)
        unstable = events == EVENT_UNSTABLE
        for b, sim in enumerate(self.sims):
            sim.note_time_loop(time=times[b], steps=steps_done[b], rebuilds=rebuilds[b], lists=self._lists[b],
                               forces_valid=verlet, exits_since=start[b])
        if raise_unstable and unstable.any():
            b = int(np.argmax(unstable))
            self.sims[b].report_instability(int(culprits[b]), int(codes[b]), int(culprit_walls[b]))
        return unstable

    def _check_same_geometry(self, scenes) -> None:
        ref = self.sims[0].scene
        for scene in scenes:
            if scene.reinjection is not None:
                raise InvalidParameter("BatchedSimulator does not batch scenes with re-injection "
                                       "(it runs in Python between compiled calls); use reinject=False")
            same = (scene.n_pedestrians == ref.n_pedestrians and np.array_equal(scene.walls, ref.walls)
                    and np.array_equal(scene.wall_sides, ref.wall_sides)
                    and np.array_equal(scene.exits, ref.exits) and scene.periodic_x == ref.periodic_x
                    and scene.wall_model == ref.wall_model and scene.route_kind.shape == ref.route_kind.shape)
            if not same:
                raise InvalidParameter(f"scene {scene.name!r} differs in geometry from the batch's first scene "
                                       f"{ref.name!r} (N, walls, exits, period, wall model and route length "
                                       f"must be equal)")


class VectorEnv:
    """B scenes as one array-in/array-out RL environment with auto-reset (see the module doc).

    Parameters
    ----------
    scene_factory : callable ``scene_factory(seed=int) -> Scene`` (e.g.
        ``functools.partial(sfm_env.scenarios.bottleneck, n_pedestrians=225)``).
    n_scenes : B.
    seed : seeds the generator of the scene seeds (same seed, same episodes).
    dt : time step [s]; ``steps_per_action`` steps are integrated per :meth:`step`.
    max_episode_steps : actions after which an episode is truncated.
    max_speed : largest desired speed an action may ask [m/s].
    parallel : step the B scenes on all cores (identical results, see :class:`BatchedSimulator`).
    """

    def __init__(self, scene_factory: Callable[..., Scene], n_scenes: int, *, seed: int = 0, dt: float = 1e-4,
                 integrator: str = "velocity_verlet", steps_per_action: int = 500, max_episode_steps: int = 1000,
                 max_speed: float = 6.0, parallel: bool = False):
        if int(n_scenes) != n_scenes or n_scenes < 1:
            raise InvalidParameter(f"n_scenes must be a positive integer, got {n_scenes!r}")
        for name, value in (("steps_per_action", steps_per_action), ("max_episode_steps", max_episode_steps)):
            if int(value) != value or value < 1:
                raise InvalidParameter(f"{name} must be a positive integer, got {value!r}")
        self.scene_factory = scene_factory
        self.n_scenes = int(n_scenes)
        self.steps_per_action = int(steps_per_action)
        self.max_episode_steps = int(max_episode_steps)
        self.max_speed = require_positive("max_speed", max_speed, "m/s")
        self._dt = dt
        self._integrator = integrator
        self._parallel = parallel
        self._rng = np.random.default_rng(seed)
        self.batch: BatchedSimulator | None = None
        self.episode_steps = np.zeros(self.n_scenes, np.int64)

    def reset(self, *, seed: int | None = None):
        """Start B fresh scenes; returns ``(observation (B, N, 5), infos)``."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        seeds = self._next_seeds(self.n_scenes)
        self.batch = BatchedSimulator([self.scene_factory(seed=s) for s in seeds], dt=self._dt,
                                      integrator=self._integrator, parallel=self._parallel)
        self.episode_steps[:] = 0
        return self.observe(), {"seeds": seeds}

    def step(self, actions):
        """Apply ``actions`` (B, N, 2), integrate ``steps_per_action`` steps of every scene.

        Returns ``(observation, reward (B, N), terminated (B,), truncated (B,), infos)``.
        """
        if self.batch is None:
            raise InvalidParameter("call reset() before step()")
        batch = self.batch
        actions = np.asarray(actions, dtype=float)
        shape = (self.n_scenes, batch.n_pedestrians, 2)
        if actions.shape != shape or not np.isfinite(actions).all():
            raise InvalidParameter(f"actions must be a finite {shape} array (speed [m/s], heading [rad]), "
                                   f"got shape {actions.shape}")
        speed = np.clip(actions[..., 0], 0.0, self.max_speed)
        batch.set_desire(speed=np.where(batch.arrays["bodies.active"], speed, 0.0), heading=actions[..., 1],
                         mode="relative")
        unstable = batch.step(self.steps_per_action, raise_unstable=False)
        self.episode_steps += 1
        observation = self.observe()
        reward = self.rewards()
        active = batch.arrays["bodies.active"]
        terminated = ~(active & ~batch.arrays["exits.evacuated"]).any(axis=1)
        truncated = (self.episode_steps >= self.max_episode_steps) | unstable
        ended = np.flatnonzero(terminated | truncated)
        infos = {"unstable": unstable, "final_observation": {int(b): observation[b].copy() for b in ended}}
        if len(ended):
            for b, s in zip(ended, self._next_seeds(len(ended))):
                batch.replace(int(b), self.scene_factory(seed=s))
                self.episode_steps[b] = 0
            observation = self.observe()
        return observation, reward, terminated, truncated & ~terminated, infos

    def observe(self) -> np.ndarray:
        """(B, N, 5) observation: x, y [m], vx, vy [m/s], active."""
        batch = self.batch
        out = np.empty((self.n_scenes, batch.n_pedestrians, OBSERVATION_SIZE))
        out[..., 0:2] = batch.positions
        out[..., 2:4] = batch.arrays["bodies.v"]
        out[..., 4] = batch.arrays["bodies.active"]
        return out

    def rewards(self) -> np.ndarray:
        """(B, N) velocity along the direction of each pedestrian's target ``v . e`` [m/s]."""
        batch = self.batch
        n = batch.n_pedestrians
        out = np.zeros((self.n_scenes, n))
        for b, sim in enumerate(batch.sims):
            out[b] = np.einsum("ij,ij->i", sim.bodies.v, sim.target_directions()) * sim.bodies.active
        return out

    def _next_seeds(self, count: int) -> list[int]:
        return [int(s) for s in self._rng.integers(0, 2**31 - 1, size=count)]

