"""The PettingZoo parallel environment: every pedestrian of a scene is an agent.

A subclass says which scene to build (:meth:`SFMParallelEnv.make_scene`; one generic class per
registered scene, :mod:`.scene_env`); the task - actions, observations, rewards, exits - is
:mod:`.task`, shared with the batched vector env; this module is the PettingZoo adapter (dicts of
agents, the episode's bookkeeping).
"""
from __future__ import annotations

import dataclasses
import inspect
from typing import TYPE_CHECKING

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..errors import (InvalidParameter, InvalidType, UnknownOption, require_at_most,
                      require_choice, require_integer, require_positive, require_seed)
from ..params import SFMParams
from ..scene import Scene
from ..simulator import DEFAULT_SKIN, INTEGRATORS, Simulator
from ..stability import PAPER_DT, validated_dt
from .control import ControlStep, OneScene
from .crowd import LEARNER_NAME, ControlledSpec, background_task_for, check_background
from .task import ACTION_MODES, EXIT_MODES, REWARDS, Task, describe_value, real_array, resolve_max_desired_speed

if TYPE_CHECKING:
    from ..policies import Policy

PARAM_FIELDS = tuple(f.name for f in dataclasses.fields(SFMParams))
ON_UNSTABLE = ("raise", "truncate")
#: longest control interval [s]: one decision per simulated minute (an episode is ``max_cycles`` of them;
#: longer intervals are no control, and overflow the step count of a compiled call)
MAX_CONTROL_INTERVAL = 60.0

DOCSTRING_TEMPLATE = """
    ## Description
    {description}

    ## Action space
    One *agent decision* per agent per control step (``control_interval`` s of physics).
    ``action_mode="relative"`` (default): ``Box(float32, [speed, heading_offset])`` with the desired
    speed in [0, v_max] m/s and the angle in [-pi, pi] rad between the desired direction and the
    direction to the pedestrian's current target, re-evaluated at every physics sub-step:
    ``(v_d, 0)`` is the plain SFM exactly. ``action_mode="residual"``: ``[a_speed, a_heading]`` in
    [-1, 1]^2, speed ``v_d (1 + a_speed)`` and offset ``(pi/2) a_heading``: **zero is the plain SFM**
    (the mode to learn in). ``action_mode="velocity"``: the desired velocity ``(v_x, v_y)`` in
    [-v_max, v_max]^2 m/s (direction fixed over a control interval).
    Out-of-range actions are clipped; NaN/inf raise :class:`~sfm_env.InvalidParameter` naming
    the agent, as does an action that is not 2 real numbers (strings, complex, booleans, another
    length). An alive agent missing from the action dict follows the plain SFM.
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
    control_interval; nothing once it is out, so its return counts the crowd until its own exit).
    ``"crowd"`` (needs ``exit_mode="absorb"``): the same paid to every agent, in or out, until the
    episode ends, so every agent's return is minus the crowd's total time inside. ``"team"`` (team
    spirit): ``(1 - tau)`` x one's own ``"time"`` reward plus ``tau`` x the ``"shared"`` reward divided by
    the pedestrian count, ``tau = team_spirit`` (default 0.5). ``"local"`` (the local shared reward):
    every agent gets minus the total time inside of the agents within its sensing circle
    (``sensing_radius``) at the step start, itself included. ``"progress"``: the displacement [m]
    along the direction to the target during the step.

    ## Episode
    ``exit_mode="remove"`` (default): an agent whose centre crosses an exit is ``terminated`` in that
    step (``infos[agent]["exit_time"]``) and removed from ``env.agents``. ``exit_mode="absorb"``: it
    stays in ``env.agents`` with ``infos[agent]["alive"] = False``, a zero reward and its observation
    frozen, and every agent terminates when the last one is out (fixed-size trainers). After
    ``max_cycles`` steps every remaining agent is ``truncated``. Without exits (corridor) an episode
    only truncates. A step that blows up raises :class:`~sfm_env.SimulationUnstable`
    (``on_unstable="raise"``), or truncates everyone with ``infos[agent]["unstable"]`` (``"truncate"``).

    ## Arguments
    Any :class:`~sfm_env.SFMParams` field (``desired_speed=2.0``, ``k_n=0``...), the scene's own
    options ({scene_options}), and ``control_interval`` (s of physics per step, default 0.1, at most
    ``MAX_CONTROL_INTERVAL`` = 60 s),
    ``dt`` (physics step; default None: the largest step validated inside the accuracy noise for the
    scene, its parameters and the integrator, :func:`sfm_env.stability.validated_dt`; ``"paper"``: 1e-4; ``"local"``:
    local time stepping, each pedestrian in a step class of its own, every control interval run
    exactly - :class:`~sfm_env.Simulator`'s ``dt="local"``),
    ``integrator``, ``skin`` (neighbour-list skin; default: ``"auto"`` above dt = 1e-4 s, as the
    validated steps were run, else 0.06 m), ``parallel`` (the two-core kernel), ``max_cycles`` (default {max_cycles}),
    ``controlled`` (None: every pedestrian is an agent; an int k, a fraction in (0, 1] or explicit
    pedestrian indices: only those are agents, ``learner_0``..., chosen from the reset seed;
    :mod:`sfm_env.envs.crowd`), ``background`` (what drives the other pedestrians: None, the plain
    SFM; or a policy object), ``background_action_mode`` (how the background's actions are read;
    default the policy's ``action_mode`` attribute if it has one, else the env's ``action_mode``),
    ``render_mode`` (``"rgb_array"``, ``"human"``), ``action_mode``, ``exit_mode``, ``reward``
    (default ``"{reward}"``), ``n_neighbors`` (at most ``sfm_env.envs.task.MAX_NEIGHBORS`` = 256),
    ``sensing_radius``, ``team_spirit`` (the ``"team"`` reward's weight in [0, 1]),
    ``max_desired_speed`` (v_max, default 2 x the largest v_d), ``on_unstable``,
    ``color_by`` (``"speed"`` or ``"contacts"``), ``seed`` (first reset).
"""


def control_steps(*, control_interval: float, dt: float) -> int:
    """Physics steps per control step; the interval must be a whole number of steps."""
    steps = int(round(control_interval / dt))
    if steps < 1 or abs(steps * dt - control_interval) > 1e-9 * control_interval:
        raise InvalidParameter(f"control_interval = {control_interval} s must be a whole number of physics steps "
                               f"dt = {dt} s")
    return steps


class SFMParallelEnv(ParallelEnv):
    """Base class; see a registered scene's env (:func:`sfm_env.envs.scene_env.env_class`) for the docs."""

    metadata = {"render_modes": ["rgb_array", "human"], "name": "sfm_env", "is_parallelizable": True,
                "render_fps": 10}
    default_max_cycles = 1000
    default_reward = "time"
    #: the registered scene this env builds ("" for scene files): picks the validated dt
    scene_name = ""

    def __init__(self, *, control_interval: float = 0.1, dt: float | str | None = None,
                 integrator: str = "velocity_verlet", max_cycles: int | None = None, render_mode: str | None = None,
                 action_mode: str = "relative", reward: str | None = None, exit_mode: str = "remove",
                 n_neighbors: int = 6, sensing_radius: float = 3.0, max_desired_speed: float | None = None,
                 team_spirit: float = 0.5, color_by: str = "speed", seed: int = 0, parallel: bool | str = False,
                 on_unstable: str = "raise",
                 skin: float | str | None = None, controlled: int | float | list | None = None,
                 background: Policy | None = None, background_action_mode: str | None = None, **scene_options):
        self.control_interval = require_at_most(
            "control_interval", require_positive("control_interval", control_interval, "s"), MAX_CONTROL_INTERVAL,
            "s", "sfm_env.envs.base.MAX_CONTROL_INTERVAL: one decision per simulated minute at most")
        self.integrator = require_choice("integrator", integrator, INTEGRATORS)
        self.max_cycles = require_integer("max_cycles", self.default_max_cycles if max_cycles is None else max_cycles,
                                          minimum=1)
        if render_mode is not None and (not isinstance(render_mode, str)
                                        or render_mode not in self.metadata["render_modes"]):
            raise InvalidParameter(f"render_mode must be one of {self.metadata['render_modes']} or None, "
                                   f"got {render_mode!r}")
        self.render_mode = render_mode
        self.color_by = require_choice("color_by", color_by, ("speed", "contacts"))
        self.on_unstable = require_choice("on_unstable", on_unstable, ON_UNSTABLE)
        if parallel not in (True, False, "auto"):
            raise InvalidParameter(f"parallel must be True, False or 'auto', got {parallel!r}")
        self.parallel = parallel
        if "params" in scene_options:
            raise UnknownOption(f"params={scene_options['params']!r} is not an env option: give the SFMParams fields "
                                f"themselves as keyword arguments (desired_speed=2.0, k_n=0, ...)")
        params = {k: scene_options.pop(k) for k in PARAM_FIELDS if k in scene_options}
        self.params = SFMParams(**params)
        self.scene_options = scene_options
        self._next_seed = require_seed("seed", seed)
        scene = self._scene(self._next_seed)  # validates the options, fixes the agents and spaces
        # the step must be validated for the speeds the agents can ask for, not only the scene's
        self.dt, self.dt_source = self._physics_step(
            dt, scene, desired_speed=resolve_max_desired_speed(scene.desired_speeds, max_desired_speed))
        self.local_dt = self.dt == "local"
        # local time stepping runs each control interval to the first coarse-step boundary at or after
        # its end (sim.run: the steps of one uninterrupted run, whatever the control interval)
        self.substeps = None if self.local_dt else control_steps(control_interval=self.control_interval, dt=self.dt)
        # the validated steps above 1e-4 s were validated with the step's own skin ("auto"); the
        # paper's step with the simulator's default
        self.skin = ("auto" if self.local_dt or self.dt > PAPER_DT else DEFAULT_SKIN) if skin is None else skin
        n = scene.n_pedestrians
        #: the checked ``controlled=`` (None: every pedestrian is an agent)
        self.controlled = None if controlled is None else ControlledSpec(controlled, n)
        if self.controlled is None:
            self.possible_agents = [f"ped_{i}" for i in range(n)]
        else:
            self.possible_agents = [LEARNER_NAME.format(j) for j in range(self.controlled.count)]
        #: agent name -> its slot j (learner j is pedestrian ``controlled_indices[j]`` of the episode)
        self.agent_index = {a: i for i, a in enumerate(self.possible_agents)}
        #: (k,) pedestrian index of each agent in the current episode (every pedestrian when not ``controlled``)
        self.controlled_indices = self.controlled_for_seed(self._next_seed)
        probe = Simulator(scene, dt=self.dt, integrator=self.integrator, skin=self.skin)

        def task_with(mode):
            return Task(scene, speed_limit=probe.max_speed, action_mode=mode,
                        reward=self.default_reward if reward is None else reward, exit_mode=exit_mode,
                        n_neighbors=n_neighbors, sensing_radius=sensing_radius, max_desired_speed=max_desired_speed,
                        team_spirit=team_spirit)

        self.task = task_with(action_mode)
        #: the policy driving the pedestrians that are not agents (None: the plain SFM desire force)
        self.background = check_background(background)
        #: the task reading the background's actions (the learners' own unless ``background_action_mode``)
        if background_action_mode is None and self.background is not None:
            background_action_mode = getattr(self.background, "action_mode", None)  # a PPO policy: "residual"
        self.background_task = background_task_for(self.task, background_action_mode, task_with)
        self.default_speed = self.task.default_speed
        self.max_desired_speed = self.task.max_desired_speed
        self.speed_limit = self.task.speed_limit
        self.extent = self.task.extent
        self.obs_low, self.obs_high = self.task.obs_low, self.task.obs_high
        extent = self.extent + abs(scene.boundary_segments).max(initial=0.0)
        self._state_bound = np.tile(np.array([extent, extent, self.speed_limit, self.speed_limit, 1.0], np.float32), n)
        low_state = -self._state_bound
        low_state[4::5] = 0.0
        self.state_space = spaces.Box(low_state, self._state_bound, dtype=np.float32)
        #: the control step (:mod:`.control`), on this env's one scene
        self.control = self.control_step()
        self.agents: list[str] = []
        self.sim: Simulator | None = None
        self._figure = None

    # ------------------------------------------------------------------ settings
    @property
    def action_mode(self) -> str:
        return self.task.action_mode

    @property
    def reward_kind(self) -> str:
        return self.task.reward

    @property
    def exit_mode(self) -> str:
        return self.task.exit_mode

    @property
    def n_neighbors(self) -> int:
        return self.task.n_neighbors

    @property
    def sensing_radius(self) -> float:
        return self.task.sensing_radius

    def controlled_for_seed(self, seed: int) -> np.ndarray:
        """The agents' pedestrian indices (k,) of the episode of ``seed`` (``np.arange(N)`` without
        ``controlled``; the batched env asks it for each scene's seed)."""
        if self.controlled is None:
            return np.arange(len(self.possible_agents), dtype=np.int64)
        return self.controlled.choose(seed)

    def _physics_step(self, dt, scene, *, desired_speed: float | None = None) -> tuple[float, str]:
        """``(dt [s] or "local", why)`` of the ``dt`` argument; None: the validated step of the scene,
        its parameters, the env's integrator and the top desired speed ``desired_speed`` [m/s] the
        agents can ask for."""
        if dt is None:
            return validated_dt(scene_name=self.scene_name, params=self.params, scene=scene,
                                desired_speed=desired_speed, integrator=self.integrator)
        if isinstance(dt, str):
            if dt == "local":
                return "local", "local time stepping (each pedestrian in a step class of its own)"
            if dt != "paper":
                raise InvalidParameter(f"dt must be a step in s, None (the validated step), 'paper' (1e-4) or "
                                       f"'local' (local time stepping), got {dt!r}")
            return 1e-4, "the paper's step"
        return require_positive("dt", dt, "s"), "given"

    # ------------------------------------------------------------------ scene
    def make_scene(self, *, params: SFMParams, seed: int, **options) -> Scene:
        """Build the scene of one episode (subclasses)."""
        raise NotImplementedError

    def _scene(self, seed: int) -> Scene:
        return self.make_scene(params=self.params, seed=seed, **self.scene_options)

    def new_simulator(self, seed: int, *, parallel: bool | str | None = None) -> Simulator:
        """The simulator of one episode of this env (the scene of ``seed``; ``parallel`` overrides the env's)."""
        return Simulator(self._scene(seed), dt=self.dt, integrator=self.integrator, skin=self.skin,
                         parallel=self.parallel if parallel is None else parallel)

    # ------------------------------------------------------------------ spaces
    def observation_space(self, agent):
        return self.task.observation_space

    def action_space(self, agent):
        return self.task.action_space

    # ------------------------------------------------------------------ episode
    def control_step(self, *, parallel: bool = False) -> ControlStep:
        """A :class:`.control.ControlStep` with this env's task, background, ``max_cycles``, physics
        steps per control step and ``on_unstable`` (``parallel``: the observation pass over the
        cores); the PettingZoo env steps its one scene with it, the batched env its B."""
        return ControlStep(task=self.task, background=self.background, background_task=self.background_task,
                           max_cycles=self.max_cycles, substeps=self.substeps, interval=self.control_interval,
                           raise_unstable=self.on_unstable == "raise", parallel=parallel)

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode from the scene built with ``seed`` (None: the constructor's seed, then +1 per episode)."""
        if seed is None:
            seed = self._next_seed
        self.seed_used = require_seed("seed", seed)
        self._next_seed = self.seed_used + 1
        self.sim = self.new_simulator(self.seed_used)
        self.agents = list(self.possible_agents)
        self.controlled_indices = self.controlled_for_seed(self.seed_used)
        observations = self.control.start(OneScene(self.sim), self.controlled_indices[None])[0]
        return ({a: observations[i] for a, i in zip(self.agents, self.controlled_indices)},
                {a: {} for a in self.agents})

    def step(self, actions: dict):
        """Advance ``control_interval`` seconds of physics with the agents' desires (the dict face of
        :meth:`.control.ControlStep.step` at B = 1)."""
        if self.sim is None:
            raise InvalidParameter("call reset() before step()")
        if not isinstance(actions, dict):
            raise InvalidType(f"actions must be a dict {{agent: action}} (PettingZoo parallel API), got "
                              f"{type(actions).__name__}")
        if not self.agents:
            return {}, {}, {}, {}, {}
        listed = self.controlled_indices[[self.agent_index[a] for a in self.agents]]  # the agents' pedestrians
        values, given = self._action_arrays(actions, listed)
        out = self.control.step(values[None], given[None], self._pedestrian_name)
        result = self._agent_dicts(out, listed)
        if self.render_mode == "human":
            self.render()
        return result

    def _agent_dicts(self, out, listed: np.ndarray):
        """The five PettingZoo dicts of ``self.agents`` (pedestrians ``listed``) from a control step's
        outcome; updates ``self.agents``."""
        learners, alive = self.controlled_indices, self.control.alive[0]
        truncate, everyone_out = bool(out.truncated[0]), bool(out.learners_out[0])
        absorb = self.task.exit_mode == "absorb"
        names = self.agents
        obs = dict(zip(names, out.observations[0][listed]))
        rew = dict(zip(names, out.rewards[0][listed].tolist()))
        if absorb:
            term = dict.fromkeys(names, everyone_out)
            trunc = dict.fromkeys(names, truncate and not everyone_out)
            infos = {name: {"alive": alive} for name, alive in zip(names, alive[listed].tolist())}
        else:
            gone = out.exited[0][listed].tolist()
            term = dict(zip(names, gone))
            trunc = dict(zip(names, [truncate and not g for g in gone])) if truncate else dict.fromkeys(names, False)
            infos = {name: {} for name in names}
        for j in np.flatnonzero(out.exited[0][learners]):
            infos[self.possible_agents[j]]["exit_time"] = float(self.sim.exit_times[learners[j]])
        if out.unstable[0] is not None:
            for info in infos.values():
                info["unstable"] = out.unstable[0]
        if truncate or (absorb and everyone_out):
            self.agents = []
        elif not absorb:
            self.agents = [self.possible_agents[j] for j in np.flatnonzero(alive[learners])]
        return obs, rew, term, trunc, infos

    # ------------------------------------------------------------------ actions
    def _action_arrays(self, actions: dict, listed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 2) values and (N,) given mask of the action dict (rows: the agents' pedestrians);
        ``listed`` are the pedestrian indices of ``self.agents``, in order."""
        n = self.sim.n_pedestrians
        values = np.full((n, 2), np.nan)
        given = np.zeros(n, dtype=bool)
        if not actions:
            return values, given
        if len(actions) == len(self.agents) and list(actions) == self.agents:
            idx = listed  # the usual case: one action per listed agent, in order
        else:
            try:
                idx = self.controlled_indices[np.fromiter((self.agent_index[a] for a in actions), np.int64,
                                                          len(actions))]
            except (KeyError, TypeError) as err:
                raise InvalidParameter(f"unknown agent {err.args[0]!r} in actions (agents are "
                                       f"{self.possible_agents[0]!r}...{self.possible_agents[-1]!r})") from None
        given_actions = list(actions.values())
        stacked = real_array(given_actions)
        if stacked is None or stacked.shape != (len(idx), 2):
            faulty = next(((agent, action) for agent, action in actions.items()
                           if (one := real_array(action)) is None or one.shape != (2,)), None)
            who = (f"action of agent {faulty[0]!r} must be 2 real numbers, got {describe_value(faulty[1])}"
                   if faulty else f"actions must be 2 real numbers each, got {describe_value(given_actions)}")
            error = InvalidType if faulty and real_array(faulty[1]) is None else InvalidParameter
            raise error(f"{who} (the action space is {self.task.action_space})")
        values[idx] = stacked
        given[idx] = True
        return values, given

    def _pedestrian_name(self, b: int, i: int) -> str:
        """The agent name of pedestrian i (or ``background pedestrian i``), for error messages."""
        if not self.control.is_learner[0, i]:
            return f"background pedestrian {i}"
        return self.possible_agents[int(np.flatnonzero(self.controlled_indices == i)[0])]

    @property
    def cycles(self) -> int:
        """Control steps of the current episode so far."""
        return int(self.control.cycles[0])

    @property
    def _alive(self) -> np.ndarray:
        """(N,) pedestrians of the episode not yet out (learners and background)."""
        return self.control.alive[0]

    @property
    def _is_learner(self) -> np.ndarray:
        return self.control.is_learner[0]

    # ------------------------------------------------------------------ the crowd after the learners
    def step_crowd(self) -> bool:
        """After an episode whose agents all left (``env.agents`` empty, neither truncated nor
        unstable): one more control interval of the pedestrians still inside - the background,
        driven as in the episode. Returns False, without stepping, when there is nothing to step
        (nobody inside, ``max_cycles`` control steps spent, or the episode blew up); the scoring of
        learners inside a crowd (:func:`sfm_env.evaluate`) uses it to run the crowd to its
        evacuation time."""
        if self.sim is None:
            raise InvalidParameter("call reset() before step_crowd()")
        if self.agents:
            raise InvalidParameter(f"step_crowd() continues an episode whose agents are all out; {len(self.agents)} "
                                   f"are still in env.agents: step() them")
        control = self.control
        if control.unstable[0] or control.cycles[0] >= self.max_cycles or not control.alive.any():
            return False
        n = self.sim.n_pedestrians
        control.step(np.zeros((1, n, 2)), np.zeros((1, n), dtype=bool), self._pedestrian_name)
        return True

    # ------------------------------------------------------------------ observations
    def _observe(self) -> np.ndarray:
        """(N, obs size) float32 observations of every agent now (the task's, :mod:`.task`)."""
        return self.control.observe()[0]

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
