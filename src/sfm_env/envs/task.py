"""The RL task, defined once for the PettingZoo env (:mod:`.base`) and the batched vector env
(:mod:`sfm_env.vector`): spaces, actions -> desire, observations, rewards, exits and episode end.

Everything works on B scenes of N agents at once, as ``(B, N, ...)`` arrays (the PettingZoo env is
the case B = 1), so the two environments are the same environment: with B = 1 the vector env
equals the PettingZoo env bit for bit over a full episode (``tests/envs/test_vector_env.py``).

Actions (``action_mode``), per agent, one *agent decision* per control step:

* ``"relative"`` (default): ``[speed v (m/s) in [0, v_max], heading offset (rad) in [-pi, pi]]``
  from the direction to the current target, re-evaluated at every physics step: ``(v_d, 0)`` is
  the plain SFM.
* ``"velocity"``: the desired velocity ``(v_x, v_y)`` in ``[-v_max, v_max]^2`` m/s (its direction fixed
  over the control interval).
* ``"residual"``: ``[a_speed, a_heading]`` in ``[-1, 1]^2``, the plain SFM plus a bounded correction:
  speed ``v_d (1 + a_speed)`` (in [0, 2 v_d]) and heading offset ``(pi/2) a_heading``; **zero is the
  plain SFM exactly**, so a policy that starts near zero starts from the SFM.

Exits (``exit_mode``): ``"remove"`` (PettingZoo style: an agent that crosses the exit is
terminated in that step and leaves ``env.agents``) or ``"absorb"`` (for trainers that need a fixed
agent set: it stays, with a zero reward, its observation frozen at the exit step and
``infos[agent]["alive"] = False``; everyone terminates together when the last agent is out).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces
from numba import njit, prange

from ..errors import InvalidParameter, require_at_most, require_choice, require_integer, require_non_negative, \
    require_positive
from ..geometry import dot2, minimum_image_x
from ..kernels.geometry import minimum_image
from ..kernels.ieee_math import norm_of
from ..params import MAX_DESIRED_SPEED
from . import observations as layout

ACTION_MODES = ("relative", "velocity", "residual")
REWARDS = ("time", "shared", "crowd", "team", "local", "progress")
#: rewards paid to every agent until the episode ends, out or not: they need ``exit_mode="absorb"``
WHOLE_EPISODE_REWARDS = ("crowd",)
#: the rewards that need the agents' positions at the step start
POSITION_REWARDS = ("local", "progress")
EXIT_MODES = ("remove", "absorb")
#: the residual action's heading range: a_heading = 1 turns the desire by this much [rad]
RESIDUAL_HEADING = 0.5 * math.pi
#: most neighbours an observation lists (``n_neighbors``): each is 5 floats per agent and a sort per
#: step; the default 3 m sensing circle holds ~250 pedestrians at 9 p/m^2, the densest crowd the scenes reach
MAX_NEIGHBORS = 256
#: numpy dtype kinds an action may have: integers and floats (no booleans, strings, complex, objects)
REAL_KINDS = "iuf"


def real_array(values) -> np.ndarray | None:
    """``values`` as a float array if they are real numbers (integers or floats of any precision, or
    an object array of such Python numbers), else None (strings, booleans, complex, ragged lists)."""
    try:
        array = np.asarray(values)
    except (TypeError, ValueError):  # a ragged sequence
        return None
    if array.dtype.kind == "O" and all(isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))
                                       for x in array.flat):
        return array.astype(float)
    if array.dtype.kind not in REAL_KINDS:
        return None
    return array.astype(float, copy=False)


def describe_value(values) -> str:
    """A short description of what was given instead of an action array: its shape and dtype."""
    try:
        array = np.asarray(values)
    except (TypeError, ValueError):
        return f"a ragged {type(values).__name__} of {len(values)} items" if hasattr(values, "__len__") else \
            repr(values)[:80]
    if array.dtype.kind == "O" and array.ndim == 0:
        return f"{type(values).__name__} {repr(values)[:80]}"
    return f"shape {array.shape} of {array.dtype}" + (f" ({repr(values)[:60]})" if array.size <= 4 else "")


@njit(cache=True)
def _observe_scene(b, crowd, routes, surroundings, sensing, out):
    """Every agent's observation in scene b (layout: :mod:`.observations`) into ``out[b]``; the
    arguments as for :func:`observe_scenes`."""
    x, v, active, default_speed = crowd
    route_ptr, route_kind, route_a, route_b, stage = routes
    k, sensing_radius, _, _ = sensing
    period = surroundings[2]
    n = x.shape[1]
    kk = max(k, 1)
    nb_index = np.empty((n, kk), np.int64)
    nb_dist = np.empty((n, kk))
    count = np.empty(n, np.int64)
    layout.nearest_neighbours(x[b], active[b], kk, sensing_radius, period, layout.DENSITY_RADIUS, nb_index, nb_dist,
                              count)
    idx = np.arange(n)
    kind = np.empty(n, np.int64)
    a = np.empty((n, 2))
    bb = np.empty((n, 2))
    for i in range(n):
        t = route_ptr[b, i] + stage[b, i]
        kind[i] = route_kind[b, t]
        a[i, 0] = route_a[b, t, 0]
        a[i, 1] = route_a[b, t, 1]
        bb[i, 0] = route_b[b, t, 0]
        bb[i, 1] = route_b[b, t, 1]
    layout.fill_observations(idx, (x[b], v[b], default_speed[b]), (kind, a, bb), (nb_index, count), surroundings,
                             sensing, out[b])


@njit(cache=True)
def observe_scenes(crowd, routes, surroundings, sensing, out):
    """:func:`_observe_scene` for every scene, one after the other: ``crowd`` ``(x, v, active,
    default_speed)`` (B, N, ...) [m, m/s, -, m/s], ``routes`` ``(ptr, kind, a, b, stage)`` (B, ...),
    ``surroundings`` ``(walls, thickness, period)`` (shared, [m]), ``sensing`` ``(k, sensing_radius
    [m], low, high)``, ``out`` (B, N, size) float32."""
    for b in range(crowd[0].shape[0]):
        _observe_scene(b, crowd, routes, surroundings, sensing, out)


@njit(cache=True, parallel=True)
def observe_scenes_parallel(crowd, routes, surroundings, sensing, out):
    """:func:`observe_scenes` with the scenes spread over the cores (scenes are independent)."""
    for b in prange(crowd[0].shape[0]):
        _observe_scene(np.int64(b), crowd, routes, surroundings, sensing, out)


@njit(cache=True)
def neighbourhood_sums(values, positions, alive, radius, period):
    """``out[b, i] = sum_j values[b, j]`` over the alive agents j within ``radius`` [m] of alive agent i
    (i itself included; |x_j - x_i| <= radius, x separations by minimum image when ``period`` > 0),
    0 for agents not alive: the local shared reward's neighbourhood sum, O(N^2) per scene (B, N)."""
    n_scenes, n = values.shape
    out = np.zeros((n_scenes, n))
    r2 = radius * radius
    for b in range(n_scenes):
        for i in range(n):
            if not alive[b, i]:
                continue
            total = 0.0
            for j in range(n):
                if not alive[b, j]:
                    continue
                dx = minimum_image(positions[b, j, 0] - positions[b, i, 0], period)
                dy = positions[b, j, 1] - positions[b, i, 1]
                if dx * dx + dy * dy <= r2:
                    total += values[b, j]
            out[b, i] = total
    return out


@dataclass(frozen=True)
class StepStart:
    """What the rewards need from the start of a control step: time [s] of each scene (B,), the
    agents alive (B, N), for the local and progress rewards their wrapped positions (B, N, 2) [m], for
    the progress reward their target directions (B, N, 2)."""

    time: np.ndarray
    alive: np.ndarray
    positions: np.ndarray | None
    directions: np.ndarray | None


def resolve_max_desired_speed(default_speed, max_desired_speed: float | None) -> float:
    """The agents' top desired speed v_max [m/s]: ``max_desired_speed``, or 2 x the largest of the
    scene's desired speeds ``default_speed`` [m/s] (at least 1 m/s) when None; at most
    :data:`~sfm_env.params.MAX_DESIRED_SPEED`."""
    default_speed = np.asarray(default_speed, float)
    return require_at_most("max_desired_speed", require_positive(
        "max_desired_speed",
        2.0 * max(float(default_speed.max(initial=0.0)), 0.5) if max_desired_speed is None
        else max_desired_speed, "m/s"), MAX_DESIRED_SPEED, "m/s", "sfm_env.params.MAX_DESIRED_SPEED")


class Task:
    """The task of one kind of scene (agents, spaces and the step's arithmetic).

    ``scene``: one scene of the kind (its walls, exits and pedestrian count fix the spaces);
    ``speed_limit``: the simulator's instability speed [m/s] (bounds of the velocity features).
    """

    def __init__(self, scene, *, speed_limit: float, action_mode: str = "relative", reward: str = "time",
                 exit_mode: str = "remove", n_neighbors: int = 6, sensing_radius: float = 3.0,
                 max_desired_speed: float | None = None, team_spirit: float = 0.5):
        self.action_mode = require_choice("action_mode", action_mode, ACTION_MODES)
        self.reward = require_choice("reward", reward, REWARDS)
        self.exit_mode = require_choice("exit_mode", exit_mode, EXIT_MODES)
        if self.reward in WHOLE_EPISODE_REWARDS and self.exit_mode != "absorb":
            raise InvalidParameter(f"reward={self.reward!r} pays every agent until the episode ends, including those "
                                   f"out: it needs exit_mode='absorb' (got {self.exit_mode!r}; with 'remove' an agent "
                                   f"that left receives nothing, which is reward='shared')")
        self.team_spirit = require_at_most("team_spirit", require_non_negative("team_spirit", team_spirit), 1.0,
                                           "", "a weight in [0, 1]: 0 the own time, 1 the crowd's")
        self.n_neighbors = require_integer("n_neighbors", n_neighbors, minimum=0)
        require_at_most("n_neighbors", self.n_neighbors, MAX_NEIGHBORS, "", "sfm_env.envs.task.MAX_NEIGHBORS: "
                        "each neighbour is 5 floats per agent; more than the sensing circle holds")
        self.sensing_radius = require_positive("sensing_radius", sensing_radius, "m")
        if self.sensing_radius < layout.DENSITY_RADIUS:
            raise InvalidParameter(f"sensing_radius must be >= {layout.DENSITY_RADIUS} m (the density circle), got "
                                   f"{sensing_radius!r}")
        self.n_agents = scene.n_pedestrians
        self.has_exits = len(scene.exits) > 0
        self.default_speed = scene.desired_speeds.copy()
        self.max_desired_speed = resolve_max_desired_speed(self.default_speed, max_desired_speed)
        self.speed_limit = float(speed_limit)
        self.extent = layout.scene_extent(scene.boundary_segments)
        self.obs_low, self.obs_high = layout.observation_bounds(
            n_neighbors=self.n_neighbors, speed_limit=self.speed_limit, max_desired_speed=self.max_desired_speed,
            extent=self.extent, sensing_radius=self.sensing_radius)
        self.observation_space = spaces.Box(self.obs_low, self.obs_high, dtype=np.float32)
        if self.action_mode == "relative":
            self.action_space = spaces.Box(np.array([0.0, -np.pi], np.float32),
                                           np.array([self.max_desired_speed, np.pi], np.float32), dtype=np.float32)
        elif self.action_mode == "velocity":
            v = self.max_desired_speed
            self.action_space = spaces.Box(-v, v, shape=(2,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._low = self.action_space.low.astype(float)
        self._high = self.action_space.high.astype(float)

    # ------------------------------------------------------------------ actions
    def check_actions(self, values: np.ndarray, given: np.ndarray, name_of=None) -> np.ndarray:
        """``values`` (B, N, 2) [float] with NaN where not ``given``; NaN/inf given raises naming the
        agent (``name_of(b, i)``); returns them clipped into the action space."""
        bad = given & ~np.isfinite(values).all(axis=-1)
        if bad.any():
            b, i = map(int, np.argwhere(bad)[0])
            who = name_of(b, i) if name_of else f"scene {b} agent {i}"
            raise InvalidParameter(f"action of agent {who!r} is not finite: {values[b, i].tolist()}")
        return np.clip(values, self._low, self._high)

    def desire(self, values: np.ndarray, given: np.ndarray, default_speed: np.ndarray, target_directions):
        """The desire of (B, N) agents from their clipped actions ``values`` (B, N, 2): ``(speed (B, N),
        heading, mode)`` for :meth:`Simulator.set_desire` (heading angles (B, N), or for "velocity" the
        unit directions (B, N, 2) with mode "direction": no trigonometry, the same bits on every CPU);
        agents without an action (``given`` False) follow the plain SFM. ``target_directions()`` ->
        (B, N, 2), called for "velocity" only."""
        if self.action_mode == "relative":
            return (np.where(given, values[..., 0], default_speed), np.where(given, values[..., 1], 0.0),
                    "relative")
        if self.action_mode == "residual":
            speed = np.where(given, default_speed * (1.0 + values[..., 0]), default_speed)
            return speed, np.where(given, RESIDUAL_HEADING * values[..., 1], 0.0), "relative"
        e = target_directions()
        magnitude = norm_of(values[..., 0], values[..., 1])
        moving = given & (magnitude > 0.0)
        direction = np.where(moving[..., None], values / np.where(moving, magnitude, 1.0)[..., None], e)
        return np.where(given, magnitude, default_speed), direction, "direction"

    # ------------------------------------------------------------------ observations
    def observe(self, *, positions, velocities, active, default_speed, routes, stage, walls, thickness, period,
                parallel: bool = False) -> np.ndarray:
        """(B, N, obs size) float32 observations of every agent (layout: :mod:`.observations`):
        ``positions`` wrapped (B, N, 2) [m], ``velocities`` (B, N, 2) [m/s], ``active`` (B, N),
        ``default_speed`` (B, N) [m/s], ``routes`` the (B, ...) route arrays (ptr, kind, a, b),
        ``stage`` (B, N); the scene's walls/obstacles and their thickness; the period [m]."""
        out = np.empty(positions.shape[:2] + (self.observation_space.shape[0],), np.float32)
        (observe_scenes_parallel if parallel else observe_scenes)(
            (positions, velocities, active, default_speed), (*routes, stage), (walls, thickness, float(period)),
            (self.n_neighbors, self.sensing_radius, self.obs_low, self.obs_high), out)
        return out

    # ------------------------------------------------------------------ rewards and exits
    @property
    def needs_start_positions(self) -> bool:
        """Whether the reward reads the positions at the step start (the local and progress rewards)."""
        return self.reward in POSITION_REWARDS

    @property
    def needs_start_directions(self) -> bool:
        """Whether the reward reads the target directions at the step start (the progress reward)."""
        return self.reward == "progress"

    def step_start(self, *, time, alive, positions, directions) -> StepStart:
        """The :class:`StepStart` of a control step; ``positions`` and ``directions`` are given (else
        None) as :attr:`needs_start_positions` / :attr:`needs_start_directions` say."""
        return StepStart(time=np.asarray(time, float), alive=alive.copy(), positions=positions, directions=directions)

    def outcome(self, start: StepStart, *, time, exit_time, evacuated, positions=None, period=None):
        """Rewards (B, N) and the agents that exited in the step (B, N), from the state after it.

        ``time`` (B,) [s] and ``exit_time`` (B, N) [s], ``evacuated`` (B, N); agents not alive at the
        step start get a zero reward. ``"time"``: minus the time inside during the step (so an agent's
        return is minus its exit time); ``"shared"``: every alive agent gets minus the scene's total
        time inside (so its return counts the crowd only until its own exit: leaving early pays);
        ``"crowd"`` (with ``exit_mode="absorb"``): every agent, in or out, gets minus the scene's total
        time inside, so every agent's return is minus the crowd's total time inside (minus the sum of
        the exit times), the evacuation objective itself; ``"team"`` (team spirit, Durugkar, Liebman
        & Stone 2020): ``(1 - tau) r_time + tau r_shared / N`` with ``tau = team_spirit`` and N the
        scene's pedestrians (tau = 0: "time"; tau = 1: "shared" / N); ``"local"`` (the local shared
        reward): every alive agent gets minus the time inside of the alive agents within its sensing
        circle (``sensing_radius``) at the step start, itself included; ``"progress"``: the
        displacement [m] along the target direction."""
        alive = start.alive
        exited = alive & evacuated & (exit_time > start.time[:, None])
        end = np.asarray(time, float)[:, None]
        inside = np.where(alive, np.minimum(np.where(exited, exit_time, end), end) - start.time[:, None], 0.0)
        crowd = inside.sum(axis=1, keepdims=True)  # the scene's total time inside during the step (B, 1)
        if self.reward == "time":
            rewards = -inside
        elif self.reward == "shared":
            rewards = np.where(alive, -crowd, 0.0)
        elif self.reward == "crowd":
            rewards = np.broadcast_to(-crowd, inside.shape).copy()
        elif self.reward == "team":
            tau = self.team_spirit
            rewards = np.where(alive, -((1.0 - tau) * inside + tau * crowd / inside.shape[1]), 0.0)
        elif self.reward == "local":
            rewards = -neighbourhood_sums(inside, start.positions, alive, self.sensing_radius,
                                          float(period) if period and np.isfinite(period) else 0.0)
        else:
            moved = positions - start.positions
            moved[..., 0] = minimum_image_x(moved[..., 0], period=period)
            rewards = np.where(alive, dot2(moved, (start.directions[..., 0], start.directions[..., 1])), 0.0)
        return rewards, exited
