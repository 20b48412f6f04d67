"""The shared PettingZoo parallel environment: every pedestrian of a scene is an agent.

Subclasses only say which scene to build (:meth:`SFMParallelEnv.make_scene`); physics, actions,
observations, rewards and episode bookkeeping live here.
"""
from __future__ import annotations

import dataclasses
import inspect
import math

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..analysis.contacts import minimum_image_x
from ..errors import (InvalidParameter, InvalidType, require_at_most, require_choice, require_integer,
                      require_positive, require_seed)
from ..params import MAX_DESIRED_SPEED, SFMParams
from ..scene import Scene
from ..simulator import INTEGRATORS, Simulator
from . import observations as obs_layout

ACTION_MODES = ("relative", "velocity")
REWARDS = ("time", "shared", "progress")
PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(SFMParams))

DOCSTRING_TEMPLATE = """
    ## Description
    {description}

    ## Action space
    ``action_mode="relative"`` (default): ``Box(float32, [speed, heading_offset])`` with the desired
    speed in [0, v_max] m/s and the angle in [-pi, pi] rad between the desired direction and the
    direction to the pedestrian's current target, re-evaluated at every physics sub-step:
    ``(v_d, 0)`` is the plain SFM exactly. ``action_mode="velocity"``: the desired velocity
    ``(v_x, v_y)`` in [-v_max, v_max]^2 m/s (direction fixed over a control interval).
    Out-of-range actions are clipped; NaN/inf raise :class:`~sfm_env.InvalidParameter` naming
    the agent. An alive agent missing from the action dict follows the plain SFM.
    A new desire acts from the first force evaluation of the interval (half a physics step late
    with velocity Verlet).

    ## Observation space
    ``Box(float32)`` of size ``9 + 5 K`` (one object shared by every agent); layout in
    :mod:`sfm_env.envs.observations`:

    ===============  =====================================================  ======  ==============
    index            quantity                                               unit    bound
    ===============  =====================================================  ======  ==============
    0:2              own velocity                                           m/s     +-v_lim
    2                own preferred speed v_d                                m/s     [0, v_max]
    3:5              vector to the nearest point of the current target      m       +-L
    5                distance to it (0 for a direction target)              m       [0, L]
    6+5k:8+5k        k-th nearest neighbour, x_j - x_i                      m       +-r_s
    8+5k:10+5k       k-th nearest neighbour, v_j - v_i                      m/s     +-2 v_lim
    10+5k            k-th neighbour present (1) / padding (0)               -       [0, 1]
    6+5K:8+5K        nearest wall point minus own position                  m       +-L
    8+5K             local density (others within 1 m) / (pi m^2)           p/m^2   [0, 50]
    ===============  =====================================================  ======  ==============

    ``K = n_neighbors`` (default 6), ``r_s = sensing_radius`` (default 3 m), ``L`` the walls'
    bounding-box diagonal, ``v_lim`` the simulator's instability speed. ``state()`` is the global
    state: (x, y, v_x, v_y, present) of every pedestrian, flattened, float32.

    ## Rewards (``reward=``)
    ``"time"``: minus the time [s] spent inside during the step (-control_interval, or less in the
    exit step; 0 after exit), so an agent's return is minus its exit time. ``"shared"``: every
    agent gets minus the crowd's total time inside during the step (about -n_inside x
    control_interval). ``"progress"``: the displacement [m] along the direction to the target
    during the step.

    ## Episode
    An agent whose centre crosses an exit is ``terminated`` in that step (``infos[agent]["exit_time"]``)
    and removed from ``env.agents``. After ``max_cycles`` steps every remaining agent is
    ``truncated``. Without exits (corridor) an episode only truncates.

    ## Arguments
    Any :class:`~sfm_env.SFMParams` field (``desired_speed=2.0``, ``k_n=0``...), the scene's own
    options ({scene_options}), and ``control_interval`` (s of physics per step, default 0.1),
    ``dt`` (physics step, default 1e-4), ``integrator``, ``max_cycles`` (default {max_cycles}),
    ``render_mode`` (``"rgb_array"``, ``"human"``), ``action_mode``, ``reward`` (default
    ``"{reward}"``), ``n_neighbors``, ``sensing_radius``, ``max_desired_speed`` (v_max, default
    2 x the largest v_d), ``color_by`` (``"speed"`` or ``"contacts"``), ``seed`` (first reset).
"""


class SFMParallelEnv(ParallelEnv):
    """Base class; see a concrete env (:class:`~sfm_env.envs.bottleneck.BottleneckEnv`) for the docs."""

    metadata = {"render_modes": ["rgb_array", "human"], "name": "sfm_env", "is_parallelizable": True,
                "render_fps": 10}
    default_max_cycles = 1000
    default_reward = "time"

    def __init__(self, *, control_interval: float = 0.1, dt: float = 1e-4, integrator: str = "velocity_verlet",
                 max_cycles: int | None = None, render_mode: str | None = None, action_mode: str = "relative",
                 reward: str | None = None, n_neighbors: int = 6, sensing_radius: float = 3.0,
                 max_desired_speed: float | None = None, color_by: str = "speed", seed: int = 0,
                 **scene_options):
        self.control_interval = require_positive("control_interval", control_interval, "s")
        self.dt = require_positive("dt", dt, "s")
        self.substeps = int(round(self.control_interval / self.dt))
        if self.substeps < 1 or abs(self.substeps * self.dt - self.control_interval) > 1e-9 * self.control_interval:
            raise InvalidParameter(f"control_interval = {control_interval} s must be a whole number of physics "
                                   f"steps dt = {dt} s")
        self.integrator = require_choice("integrator", integrator, INTEGRATORS)
        self.max_cycles = require_integer("max_cycles", self.default_max_cycles if max_cycles is None else max_cycles,
                                          minimum=1)
        if render_mode is not None and (not isinstance(render_mode, str)
                                        or render_mode not in self.metadata["render_modes"]):
            raise InvalidParameter(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                                   f"got {render_mode!r}")
        self.render_mode = render_mode
        self.action_mode = require_choice("action_mode", action_mode, ACTION_MODES)
        self.reward_kind = require_choice("reward", self.default_reward if reward is None else reward, REWARDS)
        self.n_neighbors = require_integer("n_neighbors", n_neighbors, minimum=0)
        self.sensing_radius = require_positive("sensing_radius", sensing_radius, "m")
        if self.sensing_radius < obs_layout.DENSITY_RADIUS:
            raise InvalidParameter(f"sensing_radius must be >= {obs_layout.DENSITY_RADIUS} m (the density "
                                   f"circle), got {sensing_radius!r}")
        self.color_by = require_choice("color_by", color_by, ("speed", "contacts"))
        params = {k: scene_options.pop(k) for k in PARAM_FIELDS if k in scene_options}
        self.params = SFMParams(**params)
        self.scene_options = scene_options
        self._next_seed = require_seed("seed", seed)
        scene = self._scene(self._next_seed)  # validates the options, fixes the agents and spaces
        n = scene.n_pedestrians
        self.possible_agents = [f"ped_{i}" for i in range(n)]
        self.agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        self.default_speed = scene.desired_speeds.copy()
        self.max_desired_speed = require_at_most("max_desired_speed", require_positive(
            "max_desired_speed",
            2.0 * max(float(self.default_speed.max()), 0.5) if max_desired_speed is None else max_desired_speed,
            "m/s"), MAX_DESIRED_SPEED, "m/s", "sfm_env.params.MAX_DESIRED_SPEED")
        probe = Simulator(scene, dt=self.dt, integrator=self.integrator)
        self.speed_limit = probe.max_speed
        self.extent = obs_layout.scene_extent(scene.walls)
        low, high = obs_layout.observation_bounds(
            n_neighbors=self.n_neighbors, speed_limit=self.speed_limit, max_desired_speed=self.max_desired_speed,
            extent=self.extent, sensing_radius=self.sensing_radius)
        self.obs_low, self.obs_high = low, high
        self._observation_space = spaces.Box(low, high, dtype=np.float32)
        if action_mode == "relative":
            self._action_space = spaces.Box(np.array([0.0, -np.pi], np.float32),
                                            np.array([self.max_desired_speed, np.pi], np.float32), dtype=np.float32)
        else:
            v = self.max_desired_speed
            self._action_space = spaces.Box(-v, v, shape=(2,), dtype=np.float32)
        self._state_bound = np.tile(np.array([self.extent + abs(scene.walls).max(initial=0.0), self.extent +
                                              abs(scene.walls).max(initial=0.0), self.speed_limit,
                                              self.speed_limit, 1.0], np.float32), n)
        low_state = -self._state_bound
        low_state[4::5] = 0.0
        self.state_space = spaces.Box(low_state, self._state_bound, dtype=np.float32)
        self.agents: list[str] = []
        self.sim: Simulator | None = None
        self._figure = None

    # ------------------------------------------------------------------ scene
    def make_scene(self, *, params: SFMParams, seed: int, **options) -> Scene:
        """Build the scene of one episode (subclasses)."""
        raise NotImplementedError

    def _scene(self, seed: int) -> Scene:
        return self.make_scene(params=self.params, seed=seed, **self.scene_options)

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent):
        return self._observation_space

    def action_space(self, agent):
        return self._action_space

    # ------------------------------------------------------------------ episode
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode from the scene built with ``seed`` (None: the constructor's seed, then +1 per episode)."""
        if seed is None:
            seed = self._next_seed
        self.seed_used = require_seed("seed", seed)
        self._next_seed = self.seed_used + 1
        self.sim = Simulator(self._scene(self.seed_used), dt=self.dt, integrator=self.integrator)
        self.agents = list(self.possible_agents)
        self._alive = np.ones(len(self.possible_agents), dtype=bool)
        self.cycles = 0
        observations = self._observe(np.arange(len(self.possible_agents)))
        return ({a: observations[i] for i, a in enumerate(self.agents)}, {a: {} for a in self.agents})

    def step(self, actions: dict):
        """Advance ``control_interval`` seconds of physics with the agents' desires."""
        if self.sim is None:
            raise InvalidParameter("call reset() before step()")
        if not isinstance(actions, dict):
            raise InvalidType(f"actions must be a dict {{agent: action}} (PettingZoo parallel API), got "
                              f"{type(actions).__name__}")
        if not self.agents:
            return {}, {}, {}, {}, {}
        alive = np.flatnonzero(self._alive)
        sim = self.sim
        self._apply_actions(actions, alive)
        t0 = sim.time
        before = sim.positions[alive] if self.reward_kind == "progress" else None
        heading = self._target_directions(alive) if self.reward_kind == "progress" else None
        sim.step(self.substeps)
        self.cycles += 1
        exit_times = sim.exit_times[alive]
        exited = sim.evacuated[alive]
        inside = np.minimum(np.where(exited, exit_times, sim.time), sim.time) - t0
        if self.reward_kind == "time":
            rewards = -inside
        elif self.reward_kind == "shared":
            rewards = np.full(len(alive), -float(inside.sum()))
        else:
            moved = sim.positions[alive] - before
            moved[:, 0] = minimum_image_x(moved[:, 0], periodic_x=sim.scene.periodic_x)
            rewards = np.einsum("nk,nk->n", moved, heading)
        observations = self._observe(alive)
        truncate = self.cycles >= self.max_cycles
        names = [self.possible_agents[i] for i in alive]
        obs = dict(zip(names, observations))
        rew = dict(zip(names, rewards.tolist()))
        term = dict(zip(names, exited.tolist()))
        trunc = dict(zip(names, (truncate & ~exited).tolist()))
        infos = {a: {} for a in names}
        for k in np.flatnonzero(exited):
            infos[names[k]] = {"exit_time": float(exit_times[k])}
        self._alive[alive[exited]] = False
        if truncate:
            self._alive[:] = False
        self.agents = [self.possible_agents[i] for i in np.flatnonzero(self._alive)]
        if self.render_mode == "human":
            self.render()
        return obs, rew, term, trunc, infos

    # ------------------------------------------------------------------ actions
    def _apply_actions(self, actions: dict, alive: np.ndarray) -> None:
        values = np.full((len(self.possible_agents), 2), np.nan)
        given = np.zeros(len(self.possible_agents), dtype=bool)
        if actions:
            try:
                idx = np.fromiter((self.agent_index[a] for a in actions), np.int64, len(actions))
            except KeyError as err:
                raise InvalidParameter(f"unknown agent {err.args[0]!r} in actions (agents are 'ped_0'...'ped_"
                                       f"{len(self.possible_agents) - 1}')") from None
            try:
                stacked = np.asarray(list(actions.values()), dtype=float).reshape(len(idx), 2)
            except (TypeError, ValueError):
                raise InvalidParameter(f"every action must be 2 numbers (the action space is "
                                       f"{self._action_space}); got {list(actions.values())[:3]!r}...") from None
            keep = self._alive[idx]
            values[idx[keep]] = stacked[keep]
            given[idx[keep]] = True
        bad = given & ~np.isfinite(values).all(axis=1)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InvalidParameter(f"action of agent {self.possible_agents[i]!r} is not finite: {values[i].tolist()}")
        low, high = self._action_space.low.astype(float), self._action_space.high.astype(float)
        np.clip(values, low, high, out=values)
        if self.action_mode == "relative":
            speed = np.where(given, values[:, 0], self.default_speed)
            heading = np.where(given, values[:, 1], 0.0)
            self.sim.set_desire(speed=speed, heading=heading, mode="relative")
        else:
            everyone = np.arange(len(self.possible_agents))
            e = self._target_directions(everyone)
            speed = np.where(given, np.hypot(values[:, 0], values[:, 1]), self.default_speed)
            heading = np.where(given, np.arctan2(values[:, 1], values[:, 0]), np.arctan2(e[:, 1], e[:, 0]))
            self.sim.set_desire(speed=speed, heading=heading, mode="absolute")

    # ------------------------------------------------------------------ observations
    def _current_targets(self, idx: np.ndarray):
        sim = self.sim
        scene = sim.scene
        t = scene.route_ptr[idx] + sim.route_stage[idx]  # the simulator's current route stage
        return scene.route_kind[t], scene.route_a[t], scene.route_b[t]

    def _target_directions(self, idx: np.ndarray) -> np.ndarray:
        return self.sim.target_directions()[idx]

    def _observe(self, idx: np.ndarray) -> np.ndarray:
        """(len(idx), obs size) float32 observations of the pedestrians ``idx`` (layout in observations.py)."""
        sim = self.sim
        x = sim.positions
        n, k = x.shape[0], self.n_neighbors
        nb_index = np.empty((n, max(k, 1)), np.int64)
        nb_dist = np.empty((n, max(k, 1)))
        count = np.empty(n, np.int64)
        period = float(sim.scene.periodic_x or 0.0)
        obs_layout.nearest_neighbours(x, sim.active, max(k, 1), self.sensing_radius, period,
                                      obs_layout.DENSITY_RADIUS, nb_index, nb_dist, count)
        out = np.empty((len(idx), self._observation_space.shape[0]), np.float32)
        obs_layout.fill_observations(np.asarray(idx, np.int64), x, sim.velocities, self.default_speed,
                                     *self._current_targets(idx), nb_index, count, sim.boundary.walls,
                                     sim.boundary.props[:, 3], k, period,
                                     self.obs_low, self.obs_high, out)
        return out

    def state(self) -> np.ndarray:
        """Global state: (x, y, v_x, v_y, present) of every pedestrian, flattened, float32."""
        sim = self.sim
        s = np.zeros((len(self.possible_agents), 5))
        s[:, 0:2] = sim.positions
        s[:, 2:4] = sim.velocities
        s[:, 4] = self._alive
        s[~self._alive, :4] = 0.0
        return np.clip(s.ravel(), self.state_space.low, self.state_space.high).astype(np.float32)

    # ------------------------------------------------------------------ rendering
    def render(self):
        """rgb_array: an (H, W, 3) uint8 frame; human: draws into a matplotlib window."""
        if self.render_mode is None or self.sim is None:
            return None
        from .. import rendering

        frame = rendering.render_frame(simulator=self.sim, color_by=self.color_by)
        if self.render_mode == "rgb_array":
            return frame
        self._figure = rendering.show_frame(frame=frame, figure=self._figure)
        return None

    def close(self):
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = None



#: the environment's own keyword arguments (beyond SFMParams fields and the scene's options) and
#: their annotations ("float", "int | None", ...)
ENV_OPTIONS = {name: str(p.annotation) for name, p in inspect.signature(SFMParallelEnv.__init__).parameters.items()
               if p.kind is p.KEYWORD_ONLY}
