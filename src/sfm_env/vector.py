"""Batched scenes for RL: B independent scenes of the same geometry stepped in one compiled call.

:class:`BatchedSimulator` stacks the state of B :class:`~sfm_env.Simulator` objects into
``(B, N, ...)`` arrays (each simulator is attached to views of its slice, so ``sims[b].positions``
etc. still work) and advances all of them with one call of :func:`advance_batch`, which runs the
engine's own time loop (:func:`sfm_env.kernels.time_loop.advance`) scene after scene: the
physics is the engine's, and each scene evolves exactly as the same scene stepped alone.

:class:`SFMVectorEnv` (``sfm_env.make_vec``) is the RL environment on top of it: the PettingZoo
env's task (:mod:`sfm_env.envs.task`) over B scenes x N agents flattened into a
:class:`gymnasium.vector.VectorEnv`.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange
from numba.typed import List

import gymnasium
from gymnasium.vector.utils import batch_space

from .envs.task import describe_value, real_array
from .errors import (InvalidParameter, InvalidType, SimulationUnstable, require_integer, require_positive,
                     require_seed)
from .kernels.integrators import VELOCITY_VERLET
from .kernels.state import EngineState, Outcome, scene_of, stacked_state
from .kernels.time_loop import EVENT_UNSTABLE, advance
from .geometry import wrap_x
from .scene import Scene
from .simulator import Simulator, acting_random_term, write_desire

OBSERVATION_SIZE = 5  # x, y, vx, vy, active


@njit(cache=True)
def _advance_scene(b, n_steps, dt, integrator, scene, lists, outcomes):
    """Scene b of the batch: the engine's own time loop on its state ``scene`` (views of the
    stacked state, :func:`~sfm_env.kernels.state.scene_of`), its outcome into row b of ``outcomes``."""
    outcome, lists[b] = advance(n_steps, dt, outcomes.t[b], integrator, False, scene, lists[b])
    outcomes.steps[b] = outcome.steps
    outcomes.t[b] = outcome.t
    outcomes.event[b] = outcome.event
    outcomes.culprit[b] = outcome.culprit
    outcomes.code[b] = outcome.code
    outcomes.wall[b] = outcome.wall
    outcomes.rebuilds[b] = outcome.rebuilds


@njit(cache=True)
def advance_batch(n_steps, dt, integrator, stacked, lists, outcomes):
    """``n_steps`` steps of ``dt`` [s] of every scene b. ``stacked``: the batch's
    :class:`~sfm_env.kernels.state.EngineState`, every per-scene field stacked ``(B, ...)``
    (:func:`~sfm_env.kernels.state.stacked_state`); ``lists`` a typed list of the scenes' neighbour
    lists, replaced in place; ``outcomes`` an :class:`~sfm_env.kernels.state.Outcome` of (B,) arrays:
    ``t`` holds each scene's time [s] on entry, and every field receives what
    :func:`~sfm_env.kernels.time_loop.advance` returned for the scene. A scene stops early only if it
    became unstable."""
    for b in range(stacked.bodies.x.shape[0]):
        _advance_scene(b, n_steps, dt, integrator, scene_of(stacked, b), lists, outcomes)


#: a batched call's settings, then the scenes' :class:`~sfm_env.kernels.state.Outcome` arrays, as one flat
#: record: what the parallel region takes besides the state (numba's parallel regions take records of
#: arrays and scalars, not records of records)
BATCH_SETTINGS = ("n_steps", "dt", "integrator")
BatchCall = namedtuple("BatchCall", BATCH_SETTINGS + Outcome._fields)
_N_SETTINGS = len(BATCH_SETTINGS)


def advance_batch_parallel(n_steps, dt, integrator, stacked, lists, outcomes):
    """:func:`advance_batch` (same arguments) with the scenes spread over the cores: scenes are
    independent, so each evolves bit-for-bit as in the serial batch, whatever the thread count. The
    state goes to the parallel region as its eight records (:data:`~sfm_env.kernels.state.EngineState`'s
    fields) and the rest as one :class:`BatchCall` (built here, in Python: one record of arrays and
    scalars); a typed list of per-scene records, the earlier hand-off, cost 5 % of the two-core
    throughput (docs/performance.md)."""
    _advance_scenes_parallel(BatchCall(n_steps, dt, integrator, *outcomes), *stacked, lists)


@njit(cache=True, parallel=True)
def _advance_scenes_parallel(call, bodies, desire, routes, boundary, exits, model, guards, upkeep, lists):
    """:func:`_advance_scene` of every scene over the cores (``prange``); the records after ``call`` are
    :class:`~sfm_env.kernels.state.EngineState`'s, in its order (a test checks the names)."""
    for b in prange(bodies.x.shape[0]):
        stacked = EngineState(bodies, desire, routes, boundary, exits, model, guards, upkeep)
        _advance_scene(np.int64(b), call.n_steps, call.dt, call.integrator, scene_of(stacked, b), lists,
                       Outcome(*call[_N_SETTINGS:]))


@njit(cache=True)
def _typed_list_of(first):
    """A typed list holding ``first``. The batch's list of the scenes' neighbour lists is built,
    read and written through these compiled (disk-cached) helpers: a typed list's own methods,
    called from Python, compile on first use in every process (~0.5 s each, not cacheable), and
    that would land in whichever control step first needs them."""
    items = List()
    items.append(first)
    return items


@njit(cache=True)
def _list_append(items, item):
    items.append(item)


@njit(cache=True)
def _list_item(items, b):
    return items[b]


@njit(cache=True)
def _list_set(items, b, item):
    items[b] = item


def _refuse_random(params) -> None:
    """A batch steps its scenes in one time loop and keeps no draw schedule: refuse a term of random
    draws (the fluctuation force), naming it (:func:`sfm_env.simulator.acting_random_term`)."""
    acting = acting_random_term(params)
    if acting is not None:
        raise InvalidParameter(f"a batch does not draw the force term {acting}: run such scenes as Simulators "
                               f"or PettingZoo envs, or switch the term off")


def _refuse_capped(integrator: str) -> None:
    """The batch runs no displacement cap (its guards carry none): refuse the capped integrator."""
    if integrator == "velocity_verlet_limited":
        raise InvalidParameter("integrator='velocity_verlet_limited' is not batched (the capped integrator is for "
                               "reproducing the authors' corridor runs, one Simulator or PettingZoo env at a time); "
                               "use another integrator, or the PettingZoo env")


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
        _refuse_capped(integrator)
        self._adopt([Simulator(scene, dt=self.dt, integrator=integrator, skin=skin, parallel=False)
                     for scene in scenes])

    @classmethod
    def from_simulators(cls, sims, *, parallel: bool = False) -> "BatchedSimulator":
        """A batch of existing simulators (same geometry, dt, integrator and skin; serial kernels),
        which it then owns: they are attached to views of its stacked state."""
        sims = list(sims)
        if not sims:
            raise InvalidParameter("BatchedSimulator needs at least one simulator, got none")
        batch = cls.__new__(cls)
        if parallel not in (True, False):
            raise InvalidParameter(f"parallel must be True or False, got {parallel!r}")
        batch.parallel = parallel
        batch.dt = sims[0].dt
        batch._adopt(sims)
        return batch

    def _adopt(self, sims) -> None:
        first = sims[0]
        _refuse_capped(first.integrator)
        for sim in sims:
            if (sim.auto_dt or sim.local_dt or sim.dt != first.dt or sim.integrator != first.integrator
                    or sim.skin != first.skin):
                raise InvalidParameter("a batch's simulators must share one fixed dt, integrator and skin (dt='auto' "
                                       "and dt='local' choose their steps per scene: use the PettingZoo env)")
            _refuse_random(sim.scene.params)
            if sim.force_scratch is not None:
                raise InvalidParameter("a batch steps every scene with the serial kernel (parallel=False "
                                       "simulators); spread the scenes instead with BatchedSimulator(parallel=True)")
        self.sims = sims
        self._check_same_geometry([sim.scene for sim in sims])
        self.arrays = {name: np.stack([sim.per_pedestrian_arrays()[name] for sim in self.sims])
                       for name in first.per_pedestrian_arrays()}
        self._lists = _typed_list_of(self.sims[0].neighbor_lists)
        for sim in self.sims[1:]:
            _list_append(self._lists, sim.neighbor_lists)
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
        x = self.arrays["bodies.x"].copy()
        x[..., 0] = wrap_x(x[..., 0], period=self.sims[0].boundary.period)  # as Simulator.positions, in one pass
        return x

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

    @property
    def boundary(self):
        """The scenes' shared boundary record (walls, exits' geometry, period)."""
        return self.sims[0].boundary

    @property
    def desired_speeds(self) -> np.ndarray:
        """(B, N) each scene's own desired speeds v_d [m/s] (what the plain SFM walks at)."""
        return np.stack([sim.scene.desired_speeds for sim in self.sims])

    def target_directions(self) -> np.ndarray:
        """(B, N, 2) unit vectors toward each pedestrian's current target (:meth:`Simulator.target_directions`)."""
        return np.stack([sim.target_directions() for sim in self.sims])

    def advance(self, *, substeps: int, interval: float | None = None, raise_unstable: bool = True) -> list:
        """One control interval of every scene: ``substeps`` steps (``interval`` is implied by them: a
        batch has one fixed dt). Returns, per scene, the :class:`SimulationUnstable` message of a
        scene that blew up (it stopped at that step), else None; with ``raise_unstable`` the first
        one raises instead, after every scene was advanced and booked
        (:class:`sfm_env.envs.control.ControlStep`'s world interface)."""
        unstable = self.step(substeps, raise_unstable=raise_unstable)
        messages = [None] * self.n_scenes
        for b in np.flatnonzero(unstable):
            messages[b] = self.instability_message(int(b))
        return messages

    def instability_message(self, b: int) -> str:
        """The diagnosis of scene ``b``'s last blow-up (:meth:`Simulator.report_instability`'s text)."""
        try:
            self.sims[b].report_instability(*self._culprits[b])
        except SimulationUnstable as error:
            return str(error)
        raise InvalidParameter(f"scene {b} did not blow up")

    def replace(self, b: int, scene: Scene | Simulator) -> None:
        """Start scene slot ``b`` afresh with ``scene`` (or a new simulator of one; same geometry; used
        by auto-reset)."""
        first = self.sims[0]
        if isinstance(scene, Simulator):
            sim = scene
            self._check_same_geometry([sim.scene])
            if sim.dt != first.dt or sim.integrator != first.integrator or sim.force_scratch is not None:
                raise InvalidParameter("the replacing simulator must share the batch's dt and integrator (serial)")
        else:
            self._check_same_geometry([scene])
            sim = Simulator(scene, dt=self.dt, integrator=first.integrator, skin=first.skin, parallel=False)
        sim.attach_arrays({name: stacked[b] for name, stacked in self.arrays.items()})
        _list_set(self._lists, b, sim.neighbor_lists)
        self.sims[b] = sim

    def set_desire(self, *, speed: np.ndarray, heading: np.ndarray, mode: str = "relative") -> None:
        """Set every scene's desire at once: ``speed`` and ``heading`` ``(B, N)`` as for
        :meth:`Simulator.set_desire` (checked as there; one pass over the stacked arrays). As there,
        the new desire acts from the next force evaluation: the integration is that of the scenes
        stepped one by one."""
        a = self.arrays
        codes = write_desire(a["desire.speed"], a["desire.cos"], a["desire.sin"], speed=speed, heading=heading,
                             mode=mode)
        for sim, code in zip(self.sims, codes.tolist()):
            if code != sim.desire.mode:
                sim.desire = sim.desire._replace(mode=code)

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
        outcomes = Outcome(*(start.copy() if name == "t" else np.zeros(n_scenes, np.int64) for name in Outcome._fields))
        stacked = stacked_state([sim.state for sim in self.sims], self.arrays)
        (advance_batch_parallel if self.parallel else advance_batch)(int(n), self.dt, self.sims[0].integrator_code,
                                                                     stacked, self._lists, outcomes)
        steps_done, times, events, culprits, codes, culprit_walls, rebuilds = outcomes
        unstable = events == EVENT_UNSTABLE
        # a scene's lists are new only if it rebuilt them, its exit events only if someone crossed
        # (a typed list's item costs a boxing, an exit search a pass: skip them when nothing changed)
        exited = (self.arrays["exits.evacuated"] & (self.arrays["exits.exit_time"] > start[:, None])).any(axis=1)
        for b, sim in enumerate(self.sims):
            sim.note_time_loop(time=times[b], steps=steps_done[b], rebuilds=rebuilds[b],
                               lists=_list_item(self._lists, b) if rebuilds[b] else None, forces_valid=verlet,
                               exits_since=start[b] if exited[b] else None)
        self._culprits = {int(b): (int(culprits[b]), int(codes[b]), int(culprit_walls[b]))
                          for b in np.flatnonzero(unstable)}
        if raise_unstable and unstable.any():
            b = int(np.argmax(unstable))
            self.sims[b].report_instability(*self._culprits[b])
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


class SFMVectorEnv(gymnasium.vector.VectorEnv):
    """B scenes x N agents of one environment id, flattened into ``num_envs = B N`` slots of a
    :class:`gymnasium.vector.VectorEnv` (slot ``b N + i`` is agent ``ped_i`` of scene b), stepped
    in one compiled call per control step (:class:`BatchedSimulator`).

    The task is the PettingZoo env's (:mod:`sfm_env.envs.task`: same spaces, actions, observations,
    rewards, exits): ``single_observation_space`` / ``single_action_space`` are the env's, arrays are
    float32. With B = 1 and ``exit_mode="remove"`` an episode equals the PettingZoo env's bit for bit.

    Slots: an agent that exits is ``terminated`` in that step; its slot then stays dead until its
    scene ends - ``infos["alive"]`` False, reward 0, observation frozen (mask it). With the env's
    ``exit_mode="absorb"`` it is not terminated: every slot of a scene terminates (or truncates)
    together when the scene ends, as in the PettingZoo env, and a dead slot's reward is the task's
    for an agent that is out (0, or the crowd's for ``reward="crowd"``). A scene ends when
    nobody in it is alive, or at ``max_cycles`` (alive slots ``truncated``), or when a step blows up
    (``infos["unstable"][b]``; alive slots truncated). ``metadata["autoreset_mode"]`` is
    ``SAME_STEP``: an ended scene is reset within the step - the returned observations of its slots
    are the new episode's, the last ones are ``infos["final_obs"]`` (rows flagged in
    ``infos["_final_obs"]``). Scene seeds: ``seed, seed + 1, ...`` at the first reset, then the next
    integers, one per new episode.

    Learners inside a crowd: with the env's ``controlled=k`` (or a fraction, or indices;
    :mod:`sfm_env.envs.crowd`) only k pedestrians per scene are agents: ``num_envs = B k``, slot
    ``b k + j`` is learner j of scene b, pedestrian ``controlled_indices[b, j]`` (chosen from the scene's
    seed, as the PettingZoo env chooses them; ``infos["pedestrians"]``); the others are driven by the
    env's ``background`` (default the plain SFM), and a scene ends when none of its learners is alive.

    Parameters: ``env_id`` (an sfm_env id) and its keyword arguments; ``num_envs`` B (scenes);
    ``seed``; ``parallel`` spreads the scenes (and their observations) over the cores;
    ``on_unstable``: ``"truncate"`` (default: the scene ends, ``infos["unstable"]``) or ``"raise"``
    (:class:`~sfm_env.SimulationUnstable` from ``step``, after every scene was advanced). The env's
    ``dt="local"`` and ``integrator="velocity_verlet_limited"`` are refused (one fixed step, no cap).
    """

    metadata = {"autoreset_mode": gymnasium.vector.AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, env_id: str, *, num_envs: int, seed: int = 0, parallel: bool = False,
                 on_unstable: str = "truncate", **env_kwargs):
        from .envs import make

        self.n_scenes = require_integer("num_envs", num_envs, minimum=1)
        if parallel not in (True, False):
            raise InvalidParameter(f"parallel must be True or False, got {parallel!r}")
        self.parallel = parallel
        self.env_id = env_id
        first_seed = require_seed("seed", seed)
        self.template = make(env_id, seed=first_seed, on_unstable=on_unstable, **env_kwargs)
        self.on_unstable = self.template.on_unstable
        if self.template.local_dt:
            raise InvalidParameter("make_vec needs one fixed dt for every scene, got dt='local' (local time stepping "
                                   "chooses its steps per scene: use the PettingZoo env)")
        _refuse_capped(self.template.integrator)
        _refuse_random(self.template.params)
        self.task = self.template.task
        self.background = self.template.background
        #: the control step of the B scenes (:class:`sfm_env.envs.control.ControlStep`, the PettingZoo env's own)
        self.control = self.template.control_step(parallel=parallel)
        #: learners per scene (k; every pedestrian when the env has no ``controlled``)
        self.n_agents = len(self.template.possible_agents)
        #: pedestrians per scene (N)
        self.n_pedestrians = self.template.task.n_agents
        self.num_envs = self.n_scenes * self.n_agents
        self.single_observation_space = self.task.observation_space
        self.single_action_space = self.task.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self.closed = False
        self._next_seed = first_seed
        self.batch: BatchedSimulator | None = None

    # ------------------------------------------------------------------ episodes
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Fresh scenes (seeds ``seed + b``); returns ``(observations (B N, size) float32, infos)``."""
        if seed is not None:
            self._next_seed = require_seed("seed", seed)
        seeds = self._take_seeds(self.n_scenes)
        sims = [self.template.new_simulator(s, parallel=False) for s in seeds]
        self.batch = BatchedSimulator.from_simulators(sims, parallel=self.parallel)
        self.seeds = np.array(seeds)
        self._scene_rows = np.arange(self.n_scenes)[:, None]
        observations = self.control.start(self.batch, np.stack([self.template.controlled_for_seed(s) for s in seeds]))
        return self._slots(observations).reshape(self.num_envs, -1).copy(), self._infos(
            {"alive": self._slots(self.alive).ravel().copy(), "seeds": self.seeds.copy()})

    def step(self, actions):
        """One control step of every scene: ``actions`` exactly (B k, 2) real numbers (k = N without
        ``controlled``), row b k + j the action of agent j of scene b (``ped_j``, or ``learner_j``),
        clipped into the action space (dead slots ignored; any other
        shape or dtype is an :class:`~sfm_env.InvalidParameter` naming both). Returns ``(observations,
        rewards, terminations, truncations, infos)`` as arrays of ``num_envs`` slots (float32
        observations and rewards)."""
        if self.batch is None:
            raise InvalidParameter("call reset() before step()")
        values = real_array(actions)
        if values is None or values.shape != (self.num_envs, 2):
            error = InvalidType if values is None else InvalidParameter
            agent = "ped_i" if self.template.controlled is None else "learner_i"
            raise error(f"actions must be a ({self.num_envs}, 2) array of real numbers (row b {self.n_agents} + i: "
                        f"agent {agent} of scene b; {self.single_action_space} per row), got "
                        f"{describe_value(actions)}")
        control = self.control
        if self.template.controlled is None:
            values, given = values.reshape(self.n_scenes, self.n_pedestrians, 2), control.is_learner
        else:
            per_pedestrian = np.zeros((self.n_scenes, self.n_pedestrians, 2))
            per_pedestrian[self._scene_rows, control.controlled] = values.reshape(self.n_scenes, self.n_agents, 2)
            values, given = per_pedestrian, control.is_learner
        out = control.step(values, given, self._pedestrian_name)
        learners_alive = self._slots(self.alive)
        ended = out.truncated | out.learners_out
        unstable = np.array([message is not None for message in out.unstable])
        infos = {"alive": learners_alive.ravel().copy(),
                 "exit_time": self._slots(self.batch.arrays["exits.exit_time"]).ravel().copy(),
                 "unstable": unstable, "seeds": self.seeds.copy()}
        if self.task.exit_mode == "absorb":  # every slot of a scene ends with it
            terminations = np.repeat(out.learners_out, self.n_agents)
            truncations = np.repeat(out.truncated & ~out.learners_out, self.n_agents)
        else:
            terminations = self._slots(out.exited).ravel().copy()
            truncations = (learners_alive & out.truncated[:, None]).ravel()
        rewards = self._slots(out.rewards).ravel().astype(np.float32)
        observations = self._slots(out.observations).reshape(self.num_envs, -1).copy()
        if ended.any():
            infos["final_obs"] = observations
            infos["_final_obs"] = np.repeat(ended, self.n_agents)
            observations = self._slots(self._restart(np.flatnonzero(ended))).reshape(self.num_envs, -1).copy()
            infos["alive"] = self._slots(self.alive).ravel().copy()
            infos["seeds"] = self.seeds.copy()
        return observations, rewards, terminations, truncations, self._infos(infos)

    def _restart(self, rows: np.ndarray) -> np.ndarray:
        """New episodes (the next seeds) in the ended scenes ``rows``; every scene's observations."""
        controlled = []
        for b in rows:
            (new_seed,) = self._take_seeds(1)
            self.batch.replace(int(b), self.template.new_simulator(new_seed, parallel=False))
            self.seeds[b] = new_seed
            controlled.append(self.template.controlled_for_seed(new_seed))
        return self.control.restart(rows, np.stack(controlled))

    @property
    def alive(self) -> np.ndarray:
        """(B, N) pedestrians not yet out in each scene's episode."""
        return self.control.alive

    @property
    def cycles(self) -> np.ndarray:
        """(B,) control steps of each scene's episode so far."""
        return self.control.cycles

    @property
    def controlled_indices(self) -> np.ndarray:
        """(B, k) the pedestrian index of every learner slot (``np.arange(N)`` per scene without ``controlled``)."""
        return self.control.controlled

    def close(self, **kwargs):
        self.batch = None
        self.closed = True

    # ------------------------------------------------------------------ internals
    def _take_seeds(self, count: int) -> list[int]:
        seeds = list(range(self._next_seed, self._next_seed + count))
        self._next_seed += count
        return seeds

    def _slots(self, per_pedestrian: np.ndarray) -> np.ndarray:
        """(B, k, ...) the learners' rows of a (B, N, ...) per-pedestrian array (the array itself when
        every pedestrian is a learner)."""
        if self.template.controlled is None:
            return per_pedestrian
        return per_pedestrian[self._scene_rows, self.controlled_indices]

    def _infos(self, infos: dict) -> dict:
        """``infos`` with ``"pedestrians"`` (B, k), the learners' pedestrian indices, when ``controlled``."""
        if self.template.controlled is not None:
            infos["pedestrians"] = self.controlled_indices.copy()
        return infos

    def _pedestrian_name(self, b: int, i: int) -> str:
        """Pedestrian i of scene b as error messages name it (its learner slot, or the background)."""
        if self.template.controlled is None:
            return f"scene {b} ped_{i}"
        slot = np.flatnonzero(self.controlled_indices[b] == i)
        return f"scene {b} learner_{int(slot[0])}" if len(slot) else f"scene {b} background pedestrian {i}"


def make_vec(env_id: str | None = None, num_envs: int = 1, *, task: str | None = None, **env_kwargs) -> SFMVectorEnv:
    """``num_envs`` scenes of ``env_id`` as one :class:`gymnasium.vector.VectorEnv` of B x N agent
    slots (B x k with ``controlled=k``; :class:`SFMVectorEnv`); the keyword arguments are the env's
    (as for ``pettingzoo.make``) plus ``seed`` and ``parallel``. ``task="stiff"`` (a name of
    :mod:`sfm_env.tasks`) takes the task's env id and settings, the keyword arguments overriding them."""
    if task is not None:
        from .tasks import get_task

        env_id, env_kwargs = get_task(task).resolve(env_id, env_kwargs)
    elif env_id is None:
        raise InvalidParameter("make_vec needs an env id (e.g. 'sfm_env/Bottleneck-v0') or task= (a name of "
                               "sfm_env.tasks)")
    return SFMVectorEnv(env_id, num_envs=num_envs, **env_kwargs)
