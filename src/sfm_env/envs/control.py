"""One control step for B scenes: the sequence both RL faces run, written once.

A control step takes the agents' actions and advances ``control_interval`` seconds of physics::

    actions (B, N, 2) + given (B, N)         the learners' rows; NaN / False elsewhere
      -> desire        learners' actions and the background policy's, read by the task
                       (:meth:`.task.Task.desire`; :func:`.crowd.merged_desire`)
      -> physics       ``substeps`` steps of dt (local stepping: ``control_interval`` exactly)
      -> exits         who crossed an exit in the step, when
      -> rewards       :meth:`.task.Task.outcome` (B, N)
      -> observations  :meth:`.task.Task.observe` (B, N, obs size) float32, frozen for those out
      -> bookkeeping   alive, cycles, instability, max_cycles

:class:`ControlStep` owns that sequence and the episode state it needs (who is alive and a
learner, the cycle count, the last observations), for B scenes at once - the VMAS pattern: one
world stepped for B scenes. Its *world* is any batch of B scenes with the
:class:`BatchedSimulator`-style interface (``times``, ``positions``, ``arrays``, ``boundary``,
``set_desire``, ``target_directions``, ``advance``):

* the gymnasium vector env (:class:`sfm_env.vector.SFMVectorEnv`) gives it a
  :class:`~sfm_env.vector.BatchedSimulator` (one compiled call for the B scenes);
* the PettingZoo env (:class:`.base.SFMParallelEnv`) gives it :class:`OneScene`, a single
  :class:`~sfm_env.Simulator` seen as a batch of one - so the dict env keeps what only one
  simulator runs (local time stepping, the capped integrator, the two-core kernel) and is a thin
  dict adapter: actions dict -> arrays, this step, arrays -> dicts.

With B = 1 the two faces run the same code on the same state: their equality is structural (a
test still compares them).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationUnstable
from .crowd import background_actions, merged_desire


class OneScene:
    """A :class:`~sfm_env.Simulator` as a batch of B = 1 scenes for :class:`ControlStep`.

    Arrays are the simulator's own, with a leading axis of 1 (views, no copies); ``advance`` runs
    ``substeps`` steps, or with ``dt="local"`` the control ``interval`` [s] exactly
    (:meth:`Simulator.run`).
    """

    n_scenes = 1

    def __init__(self, sim):
        self.sim = sim
        self.sims = [sim]

    @property
    def times(self) -> np.ndarray:
        """(1,) simulated time [s]."""
        return np.array([self.sim.time])

    @property
    def positions(self) -> np.ndarray:
        """(1, N, 2) positions [m] (x wrapped when periodic)."""
        return self.sim.positions[None]

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        """The simulator's per-pedestrian arrays by ``"record.field"`` name, each (1, ...) (views)."""
        return {name: array[None] for name, array in self.sim.per_pedestrian_arrays().items()}

    @property
    def boundary(self):
        return self.sim.boundary

    @property
    def desired_speeds(self) -> np.ndarray:
        """(1, N) the scene's own desired speeds v_d [m/s] (what the plain SFM walks at)."""
        return self.sim.scene.desired_speeds[None]

    def target_directions(self) -> np.ndarray:
        """(1, N, 2) unit vectors to the current targets."""
        return self.sim.target_directions()[None]

    def set_desire(self, *, speed: np.ndarray, heading: np.ndarray, mode: str) -> None:
        self.sim.set_desire(speed=speed[0], heading=heading[0], mode=mode)

    def advance(self, *, substeps: int | None, interval: float, raise_unstable: bool) -> list:
        """One control interval: ``substeps`` steps (None: ``run(interval)``, local stepping).
        Returns ``[message]``: the :class:`SimulationUnstable` text, or None when stable; with
        ``raise_unstable`` the error is raised instead."""
        try:
            if substeps is None:
                self.sim.run(interval)
            else:
                self.sim.step(substeps)
        except SimulationUnstable as error:
            if raise_unstable:
                raise
            return [str(error)]
        return [None]


@dataclass(frozen=True)
class ControlOutcome:
    """What one control step produced for B scenes x N pedestrians.

    ``observations`` (B, N, obs size) float32 (a pedestrian already out keeps its last one);
    ``rewards`` (B, N) (zero for those out at the step's start); ``exited`` (B, N): crossed an exit
    in this step; ``unstable`` (B,): the :class:`SimulationUnstable` message of a scene that blew
    up (``on_unstable="truncate"``), else None; ``truncated`` (B,): the scene reached
    ``max_cycles`` or blew up; ``learners_out`` (B,): none of its learners is alive any more.
    """

    observations: np.ndarray
    rewards: np.ndarray
    exited: np.ndarray
    unstable: list
    truncated: np.ndarray
    learners_out: np.ndarray


class ControlStep:
    """The control step of B scenes (module docstring), with the episode state it keeps.

    Parameters: ``task`` (:class:`.task.Task`: spaces, actions, rewards, observations),
    ``background`` (None: the plain SFM drives the pedestrians that are not learners; else a
    policy whose actions ``background_task`` reads), ``max_cycles`` (control steps per episode),
    ``substeps`` (physics steps per control step; None: local stepping over ``interval`` [s]),
    ``raise_unstable`` (a blown-up step raises, else the scene is truncated with its message),
    ``parallel`` (the observation pass over the cores).

    State, per scene b and pedestrian i: :attr:`alive` (B, N) (not yet out), :attr:`is_learner`
    (B, N), :attr:`controlled` (B, k) the learners' pedestrian indices, :attr:`cycles` (B,),
    :attr:`unstable` (B,) bool, :attr:`last` (B, N, obs size) the latest observations.
    """

    def __init__(self, *, task, background, background_task, max_cycles: int, substeps: int | None,
                 interval: float, raise_unstable: bool, parallel: bool = False):
        self.task = task
        self.background = background
        self.background_task = background_task
        self.max_cycles = max_cycles
        self.substeps = substeps
        self.interval = interval
        self.raise_unstable = raise_unstable
        self.parallel = parallel
        self.world = None

    # ------------------------------------------------------------------ episodes
    def start(self, world, controlled: np.ndarray) -> np.ndarray:
        """Begin the episodes of ``world`` (B scenes) with learners ``controlled`` (B, k) pedestrian
        indices; returns the first observations (B, N, obs size)."""
        self.world = world
        n_scenes, n = world.n_scenes, world.arrays["bodies.active"].shape[1]
        self.controlled = np.array(controlled, dtype=np.int64).reshape(n_scenes, -1)
        self.is_learner = np.zeros((n_scenes, n), dtype=bool)
        self.is_learner[np.arange(n_scenes)[:, None], self.controlled] = True
        self.alive = np.ones((n_scenes, n), dtype=bool)
        self.cycles = np.zeros(n_scenes, np.int64)
        self.unstable = np.zeros(n_scenes, dtype=bool)
        self.default_speed = np.array(world.desired_speeds, dtype=float)
        self.last = self.observe()
        return self.last

    def restart(self, rows, controlled: np.ndarray) -> np.ndarray:
        """Begin new episodes in scenes ``rows`` (their world slots already replaced) with learners
        ``controlled`` (len(rows), k); returns every scene's current observations (B, N, obs size),
        the new episodes' for ``rows``."""
        rows = np.asarray(rows, dtype=np.int64)
        self.controlled[rows] = controlled
        self.is_learner[rows] = False
        self.is_learner[rows[:, None], self.controlled[rows]] = True
        self.alive[rows] = True
        self.cycles[rows] = 0
        self.unstable[rows] = False
        self.default_speed[rows] = np.asarray(self.world.desired_speeds)[rows]
        fresh = self.observe()
        self.last[rows] = fresh[rows]
        return self.last

    # ------------------------------------------------------------------ the step
    def step(self, values: np.ndarray, given: np.ndarray, name_of=None) -> ControlOutcome:
        """One control step: the learners' actions ``values`` (B, N, 2) where ``given`` (B, N) (only
        alive pedestrians' count; the others follow the plain SFM or the background), ``name_of(b,
        i)`` naming a pedestrian in error messages."""
        task, world = self.task, self.world
        self.set_desire(values, given & self.alive, name_of)
        start = task.step_start(time=world.times, alive=self.alive,
                                positions=world.positions if task.needs_start_positions else None,
                                directions=world.target_directions() if task.needs_start_directions else None)
        unstable = world.advance(substeps=self.substeps, interval=self.interval, raise_unstable=self.raise_unstable)
        a = world.arrays
        rewards, exited = task.outcome(start, time=world.times, exit_time=a["exits.exit_time"],
                                       evacuated=a["exits.evacuated"],
                                       positions=world.positions if task.reward == "progress" else None,
                                       period=world.boundary.period)
        observations = self.observe()
        observations[~self.alive] = self.last[~self.alive]  # frozen once out
        self.last = observations
        self.alive &= ~exited
        self.cycles += 1
        blew_up = np.array([message is not None for message in unstable])
        self.unstable |= blew_up
        learners_out = ~(self.alive & self.is_learner).any(axis=1)
        return ControlOutcome(observations=observations, rewards=rewards, exited=exited, unstable=unstable,
                              truncated=(self.cycles >= self.max_cycles) | blew_up, learners_out=learners_out)

    def set_desire(self, values: np.ndarray, given: np.ndarray, name_of=None) -> None:
        """The world's desire from the learners' actions (rows ``given``) and, for the alive
        pedestrians that are not learners, the background policy's (on their last observations)."""
        task, world = self.task, self.world
        values = np.where(given[..., None], values, np.nan)
        if self.background is None:
            values = task.check_actions(values, given, name_of)
            speed, heading, mode = task.desire(values, given, self.default_speed, world.target_directions)
        else:
            driven = self.alive & ~self.is_learner
            theirs = np.full(values.shape, np.nan)
            theirs[driven] = background_actions(self.background, self.last[driven])
            speed, heading, mode = merged_desire(
                task, self.background_task, learner_values=values, learner_given=given, background_values=theirs,
                background_given=driven, default_speed=self.default_speed,
                target_directions=world.target_directions, name_of=name_of)
        world.set_desire(speed=speed, heading=heading, mode=mode)

    # ------------------------------------------------------------------ observations
    def observe(self) -> np.ndarray:
        """(B, N, obs size) float32 observations of every pedestrian of the world now."""
        world = self.world
        a = world.arrays
        boundary = world.boundary
        return self.task.observe(positions=world.positions, velocities=a["bodies.v"], active=a["bodies.active"],
                                 default_speed=self.default_speed,
                                 routes=(a["routes.ptr"], a["routes.kind"], a["routes.a"], a["routes.b"]),
                                 stage=a["routes.stage"], walls=boundary.walls, thickness=boundary.props[:, 3],
                                 period=boundary.period, parallel=self.parallel)
