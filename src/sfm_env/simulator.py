"""The simulator: owns the state arrays of a scene and advances them with the compiled kernels."""
from __future__ import annotations

import math

import numpy as np

from .analysis.evacuation import evacuated_needed, evacuation_time
from .errors import (InvalidParameter, InvalidType, SimulationUnstable, require_at_most, require_bool, require_choice,
                     require_integer, require_non_negative, require_positive, require_seed)
from .geometry import TARGET_SEGMENT, wrap_x
from .params import MAX_DESIRED_SPEED
from . import stability
from .fluctuation import fluctuation_draws, interval_steps
from .stability import LocalSteps
from .kernels.bookkeeping import rebuild
from .kernels.force_pass import compute_forces
from .kernels import force_law, friction_split
from .kernels.force_law import wall_normal_magnitude
from .kernels.forces import (HEADING_ABSOLUTE, HEADING_RELATIVE, HEADING_TARGET, UNSTABLE_OVERLAP, UNSTABLE_STIFF,
                             WALL_CROSSING, desire_forces)
from .kernels.geometry import ON_LINE
from .kernels.integrators import SEMI_IMPLICIT_EULER, SPLIT, SPLIT_IMPLICIT, VELOCITY_VERLET, VELOCITY_VERLET_LIMITED
from .kernels.parallel import force_scratch
from .kernels.state import (PER_PEDESTRIAN_STATE, Bodies, Boundary, Desire, EngineState, Exits, Guards, Routes,
                            Upkeep, model_record)
from .kernels.local_steps import (EVENT_EXIT as LOCAL_EXIT, EVENT_UNSTABLE as LOCAL_UNSTABLE, LocalOptions, StepRecord,
                                  VELOCITY_TERMS as LOCAL_VELOCITY_TERMS, advance_local, MAX_LADDER_HALVINGS,
                                  new_local_state)
from .kernels.time_loop import EVENT_EXIT, EVENT_UNSTABLE, advance
from .progress import ProgressBar
from .scene import Scene
from .kernels.ieee_math import cos_sin_of, norm_of

#: the Verlet-list skin [m] of the paper-step runs (validated at dt = 1e-4 s; "auto" above)
DEFAULT_SKIN = 0.06

INTEGRATORS = {
    "velocity_verlet": VELOCITY_VERLET,
    "semi_implicit_euler": SEMI_IMPLICIT_EULER,
    "split": SPLIT,  # exact desire + friction flows around velocity Verlet (stiff friction)
    "split_implicit": SPLIT_IMPLICIT,  # exact desire, backward-Euler friction inside the kicks
    "velocity_verlet_limited": VELOCITY_VERLET_LIMITED,  # LAMMPS fix nve/limit: the authors' capped corridor runs
}
#: the displacement cap [m] per step of "velocity_verlet_limited" (the authors' corridor runs: 1 mm at 1e-4 s)
DEFAULT_DISPLACEMENT_LIMIT = 1e-3
HEADING_MODES = {"target": HEADING_TARGET, "relative": HEADING_RELATIVE, "absolute": HEADING_ABSOLUTE,
                 "direction": HEADING_ABSOLUTE}
#: longest time step accepted [s]: no step longer than a second resolves pedestrian dynamics
MAX_DT = 1.0
#: coarse steps per call of the local time-stepping kernel (its records are allocated per call; the
#: calls continue one run: :data:`~.kernels.local_steps.LocalState`)
LOCAL_CHUNK = 4096
#: steps per call of the time loop in ``run`` with ``dt="auto"`` (any size gives the same steps)
RUN_CHUNK = 5000


class StepClassRecord:
    """The class occupancy of every coarse step of ``dt="local"`` (:attr:`Simulator.step_classes`),
    stored as runs of consecutive steps with the same coarse step H and class counts - memory grows
    with the changes of the classes, not with the steps (a uniform stretch is one run)."""

    def __init__(self):
        self._runs: list[list] = []  # [start of the run [s], H [s], counts, steps]

    def add(self, starts: np.ndarray, steps: np.ndarray, counts: np.ndarray) -> None:
        """Book consecutive coarse steps: their starts [s], coarse steps H [s] and class counts."""
        if not len(steps):
            return
        change = np.flatnonzero((np.diff(steps) != 0) | (np.diff(counts, axis=0) != 0).any(axis=1)) + 1
        bounds = np.concatenate(([0], change, [len(steps)]))
        for a, b in zip(bounds[:-1], bounds[1:]):
            last = self._runs[-1] if self._runs else None
            if last is not None and last[1] == steps[a] and np.array_equal(last[2], counts[a]):
                last[3] += int(b - a)
            else:
                self._runs.append([float(starts[a]), float(steps[a]), counts[a].copy(), int(b - a)])

    def expanded(self, levels: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(start [s], H [s], counts (steps, levels))`` per coarse step; the starts within a run are
        ``start + q H`` (the engine's own are sums of the steps: equal to ~1e-16 relative)."""
        if not self._runs:
            return np.empty(0), np.empty(0), np.empty((0, levels), np.int64)
        repeats = np.array([n for *_, n in self._runs])
        starts = np.concatenate([t0 + h * np.arange(n) for t0, h, _, n in self._runs])
        steps = np.repeat([h for _, h, _, _ in self._runs], repeats)
        counts = np.repeat(np.stack([c for _, _, c, _ in self._runs]), repeats, axis=0)
        return starts, steps, counts


def _float_array(name: str, value) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidType(f"{name} must be an array of numbers, got {value!r}") from None


def check_split_flows(integrator: str, params) -> None:
    """The split integrators advance every velocity-dependent force term by its own flow
    (:data:`sfm_env.kernels.friction_split.FLOWS`), and their desire is an exact flow that a random
    force (:attr:`~sfm_env.kernels.force_law.ForceTerm.random`) would have to enter: refuse them, naming
    the term, when a term declared velocity-dependent or random (:data:`sfm_env.kernels.force_law.TERMS`)
    acts with ``params`` and has no flow."""
    if integrator not in ("split", "split_implicit"):
        return
    for term in force_law.TERMS:
        if ((term.velocity_dependent or term.random) and term.name not in friction_split.FLOWS
                and term.is_on(params)):
            raise InvalidParameter(f"integrator={integrator!r} has no exact or implicit flow for the force term "
                                   f"{term.name!r} (parameters {', '.join(term.parameters)}), which acts here; use "
                                   f"'velocity_verlet', or give the term a flow in kernels/friction_split.py (FLOWS)")


def check_local_terms(params) -> None:
    """``dt="local"`` computes the velocity-dependent terms of
    :data:`sfm_env.kernels.local_steps.VELOCITY_TERMS` only: refuse it, naming the term and its
    parameters' values, when another term declared velocity-dependent (:data:`force_law.TERMS`: the
    anisotropy, the speed-dependent range) acts with ``params``."""
    for term in force_law.TERMS:
        if term.velocity_dependent and term.name not in LOCAL_VELOCITY_TERMS and term.is_on(params):
            values = ", ".join(f"SFMParams.{name} = {getattr(params, name)!r}" for name in term.parameters)
            raise InvalidParameter(f"dt='local' does not compute the force term {term.name!r} ({values}), which "
                                   f"depends on the velocity: run it with a global step of 'velocity_verlet', "
                                   f"'semi_implicit_euler' or 'velocity_verlet_limited'")


def acting_random_term(params) -> str | None:
    """``"'name' (SFMParams.p = value, ...)"`` of the first term of random draws
    (:attr:`sfm_env.kernels.force_law.ForceTerm.random`: the fluctuation force) that acts with
    ``params``, or None: what the refusals of a run without a draw schedule name."""
    for term in force_law.TERMS:
        if term.random and term.is_on(params):
            values = ", ".join(f"SFMParams.{name} = {getattr(params, name)!r}" for name in term.parameters)
            return f"{term.name!r} ({values})"
    return None


def check_random_terms(params, dt) -> None:
    """A term of random draws is drawn on a schedule of whole fixed steps: refuse ``dt="auto"`` and
    ``dt="local"`` (steps that change), naming it (:func:`acting_random_term`; the split integrators
    refuse it in :func:`check_split_flows`, batches in :mod:`sfm_env.vector`)."""
    acting = acting_random_term(params) if isinstance(dt, str) else None
    if acting is not None:
        raise InvalidParameter(f"the force term {acting} is drawn every whole number of fixed steps: give a "
                               f"fixed dt in seconds, got dt={dt!r}")


def write_desire(speed_out: np.ndarray, cos_out: np.ndarray, sin_out: np.ndarray, *, speed, heading,
                 mode: str) -> np.ndarray:
    """Write a desire into the desire arrays of shape ``(..., N)`` (one scene ``(N,)``, a batch ``(B, N)``)
    and return the heading-mode code of each scene (shape ``(...)``), as :meth:`Simulator.set_desire`
    describes: ``speed`` [m/s] in [0, MAX_DESIRED_SPEED] (None keeps it); ``heading`` angles [rad]
    (``mode`` "relative" or "absolute", through :func:`~sfm_env.kernels.ieee_math.cos_sin`: the
    same bits on every CPU) or unit directions ``(..., N, 2)`` ("direction"); a scene whose
    "relative" headings are all zero gets the plain target direction's code (bit-identical)."""
    require_choice("mode", mode, HEADING_MODES)
    shape = speed_out.shape
    if speed is not None:
        s = _float_array("speed", speed)
        if s.shape != shape or not np.isfinite(s).all() or (s < 0).any() or (s > MAX_DESIRED_SPEED).any():
            raise InvalidParameter(f"speed must be a finite array of shape {shape} (N = {shape[-1]} pedestrians) in "
                                   f"[0, {MAX_DESIRED_SPEED:g}] m/s, got shape {s.shape}")
        speed_out[...] = s
    code = np.full(shape[:-1], HEADING_MODES[mode], np.int64)
    if mode == "direction":
        d = _float_array("heading", heading)
        if d.shape != shape + (2,) or not np.isfinite(d).all():
            raise InvalidParameter(f"heading must be a finite array of directions of shape {shape + (2,)} (N = "
                                   f"{shape[-1]} pedestrians) for mode 'direction', got shape {d.shape}")
        cos_out[...] = d[..., 0]
        sin_out[...] = d[..., 1]
    elif mode != "target":
        h = _float_array("heading", heading)
        if h.shape != shape or not np.isfinite(h).all():
            raise InvalidParameter(f"heading must be a finite array of shape {shape} (N = {shape[-1]} pedestrians) "
                                   f"for mode {mode!r}, got shape {h.shape}")
        cos_sin_of(h, cos_out, sin_out)
        if mode == "relative":  # no rotation: the plain target direction (bit-identical)
            code[~h.any(axis=-1)] = HEADING_TARGET
    return code


class Simulator:
    """Integrates a :class:`~sfm_env.Scene` in time.

    Parameters
    ----------
    scene : Scene
    dt : float, "auto" or "local"
        Time step [s] (paper: 1e-4 with velocity Verlet). ``"auto"``: ``stability.SAFETY`` x the
        stability limit of the current state for the chosen integrator (see
        :mod:`sfm_env.stability`), re-evaluated every ``stability.AUTO_INTERVAL`` steps; the
        step in use is ``sim.dt`` and ``sim.dt_history`` lists ``(time, dt)`` of every choice.
        ``"local"``: local time stepping (velocity Verlet only, serial): every pedestrian in a step
        class of its own, ``H / 2^c``, from its own stability limit, re-assigned every
        ``LocalSteps.reclassify`` seconds (:mod:`sfm_env.kernels.local_steps`; options in
        ``local_steps``; docs/accuracy.md "Local time stepping" for when it pays). A "step" is then
        one coarse step (``sim.dt`` the last one), ``sim.physics_steps`` counts the pedestrians'
        own steps (one pedestrian advanced by one drift; in a one-class stretch the pedestrians
        active at its start) and :attr:`step_classes` the class occupancy per coarse step.
    local_steps : LocalSteps or None
        Options of ``dt="local"`` (default ``LocalSteps()``): the largest coarse step, the fraction
        of each pedestrian's stability limit it may use, the number of classes, the classification
        interval.
    integrator : str
        ``"velocity_verlet"`` (LAMMPS ``fix nve``: half kick, drift, forces, half kick) or
        ``"semi_implicit_euler"``, or ``"split"`` (exact desire + friction flows around velocity
        Verlet: stable at any step in the friction; see :mod:`sfm_env.kernels.integrators`), or
        ``"split_implicit"`` (the same stability, backward-Euler friction inside the kicks:
        accurate at stiff friction, first order), or ``"velocity_verlet_limited"`` (LAMMPS ``fix
        nve/limit``: Verlet with every speed above ``displacement_limit / dt`` rescaled to it after
        each half kick - the authors' corridor method, offered to reproduce it: **a cap hides an
        unstable step**; never a default, serial and fixed-step only, and every rescaling is
        counted in :attr:`limited_velocities`).
    skin : float, "auto" or None
        Verlet-list skin [m]: pairs within cutoff + skin are listed; the list is rebuilt when
        someone has moved skin/2. ``"auto"``: :func:`sfm_env.stability.auto_skin` of the step
        (grows with dt so that a list lasts ~25 steps at large steps; 0.06 m at the paper's 1e-4 s).
        None (default): ``DEFAULT_SKIN`` (0.06 m), or ``"auto"`` with ``dt="local"``.
    max_speed : float or None
        A speed [m/s] no stable step produces; exceeding it raises :class:`SimulationUnstable`
        (default ``max(50, 10 max v_d)``: the paper's projection walls can kick a pedestrian
        that slides into a jamb's line back at over 10 m/s, which is the model, not a blow-up). It is a detector, not a cap: velocities are never clipped.
    min_distance_fraction : float
        Two centres closer than this fraction of R_i + R_j are reported as unstable (as is a
        centre on a wall's line, within 1 nm).
    seed : seed of the re-injection random stream (default: the scene's seed).
    displacement_limit : float
        "velocity_verlet_limited" only: the most a pedestrian may move in one step [m] (LAMMPS
        ``xmax``; default 1 mm, the authors').
    parallel : bool or "auto"
        Force kernel and neighbour-list builds on all numba threads (:mod:`sfm_env.kernels.parallel`:
        equal to the serial one to round-off, deterministic run to run). ``"auto"``: parallel when
        more than one thread is available and the initial force pass holds at least
        ``parallel.BREAK_EVEN_WORK`` (measured: ~225 pedestrians at 7 p/m^2, ~1500 at 1 p/m^2). Default False: sweeps run one process per core, and on cores that
        are already busy a parallel kernel is 2-4x slower than the serial one (docs/performance.md).
    """

    def __init__(self, scene: Scene, dt: float | str = 1e-4, integrator: str = "velocity_verlet", *,
                 skin: float | str | None = None, max_speed: float | None = None, min_distance_fraction: float = 0.1,
                 seed: int | None = None, parallel: bool | str = False,
                 displacement_limit: float = DEFAULT_DISPLACEMENT_LIMIT, local_steps: LocalSteps | None = None):
        if not isinstance(scene, Scene):
            raise InvalidParameter(f"scene must be a Scene, got {type(scene).__name__}")
        require_choice("integrator", integrator, INTEGRATORS)
        self.scene = scene
        if isinstance(dt, str) and dt not in ("auto", "local"):
            raise InvalidParameter(f"dt must be a positive number of seconds, 'auto' or 'local', got {dt!r}")
        self.local_dt = dt == "local"
        self.auto_dt = dt == "auto"
        if local_steps is not None and not isinstance(local_steps, LocalSteps):
            raise InvalidType(f"local_steps must be a LocalSteps or None, got {type(local_steps).__name__}")
        if local_steps is not None and not self.local_dt:
            raise InvalidParameter(f"local_steps is an option of dt='local', got dt={dt!r}")
        self.local_steps = (local_steps or LocalSteps()) if self.local_dt else None
        if self.local_dt and integrator != "velocity_verlet":
            raise InvalidParameter(f"dt='local' integrates with velocity Verlet only (its multiple-time-step form), "
                                   f"got integrator={integrator!r}")
        if self.local_dt:
            check_local_terms(scene.params)
        if self.local_dt and parallel is True:
            raise InvalidParameter("dt='local' runs serially only, got parallel=True")
        if self.local_dt:
            parallel = False
        self.physics_steps = 0
        self._step_classes = StepClassRecord()
        self._local_state = new_local_state(scene.n_pedestrians, self.local_steps.max_level) if self.local_dt else None
        self._auto_countdown = 0  # dt="auto": steps until the next choice of the step
        self._run_end: float | None = None  # the end [s] the last run() asked for ...
        self._run_stopped_at: float | None = None  # ... and the time it stopped at
        if skin is None:
            skin = "auto" if self.local_dt else DEFAULT_SKIN
        if isinstance(dt, str):  # the first step of "auto", the first coarse step of "local"
            self.dt = self.local_steps.dt_max if self.local_dt else stability.DT_MAX
        else:
            self.dt = require_at_most("dt", require_positive("dt", dt, "s"), MAX_DT, "s", "sfm_env.simulator.MAX_DT: "
                                      "no step resolves pedestrian dynamics beyond it (tau = 0.5 s)")
        self.dt_history: list[tuple[float, float]] = []
        self.integrator = integrator
        self._integrator_code = INTEGRATORS[integrator]
        check_split_flows(integrator, scene.params)
        check_random_terms(scene.params, dt)
        self.displacement_limit = require_positive("displacement_limit", displacement_limit, "m")
        capped = self._integrator_code == VELOCITY_VERLET_LIMITED
        if capped and self.auto_dt:
            raise InvalidParameter("integrator 'velocity_verlet_limited' takes a fixed dt (its cap is a speed of "
                                   "displacement_limit / dt), got dt='auto'")
        if capped and parallel is not False:
            raise InvalidParameter(f"integrator 'velocity_verlet_limited' runs serially only, got parallel={parallel!r}")
        if skin == "auto":
            skin = stability.auto_skin(dt=self.dt,
                                       desired_speed=float(scene.desired_speeds.max(initial=0.0)))
        elif isinstance(skin, str):
            raise InvalidParameter(f"skin must be a positive length in m or 'auto', got {skin!r}")
        self.skin = require_positive("skin", skin, "m")
        p = scene.params
        if scene.periodic_x is not None and scene.periodic_x < 3.0 * (p.cutoff + self.skin):
            raise InvalidParameter(f"periodic_x = {scene.periodic_x} m is too short: it must be at least "
                                   f"3 (cutoff + skin) = {3 * (p.cutoff + self.skin):.3g} m")
        vmax = max(50.0, 10.0 * float(scene.desired_speeds.max(initial=0.0)))
        self.max_speed = require_positive("max_speed", vmax if max_speed is None else max_speed, "m/s")
        self.min_distance_fraction = require_non_negative("min_distance_fraction", min_distance_fraction)
        self._rng = np.random.default_rng(scene.seed if seed is None else require_seed("seed", seed))

        n = scene.n_pedestrians
        self.exit_events: list[tuple[float, int]] = []
        self.time = 0.0
        self.steps = 0
        self.rebuilds = 0
        self.bodies = Bodies(scene.positions.copy(), scene.velocities.copy(), np.zeros((n, 2)), scene.radii.copy(),
                             scene.masses.copy(), np.ones(n, dtype=np.bool_))
        fluctuating = force_law.term("fluctuation").is_on(p)
        self.desire = Desire(scene.desired_speeds.copy(), HEADING_TARGET, np.ones(n), np.zeros(n),
                             np.zeros((n if fluctuating else 0, 2)))
        # the fluctuation's schedule: its interval in steps, its seed, the interval whose draws it holds
        self._fluctuation_steps = interval_steps(p.fluctuation_interval, self.dt) if fluctuating else 0
        self._fluctuation_seed = int((scene.seed or 0) if seed is None else seed)
        self._fluctuation_drawn = -1
        self.routes = Routes(scene.route_ptr, scene.route_kind, scene.route_a, scene.route_b, np.zeros(n, np.int64),
                             np.zeros(n))
        self.boundary = Boundary(scene.boundary_segments, scene.wall_properties, scene.wall_model == "projection",
                                 float(scene.periodic_x or 0.0))
        self.exits = Exits(scene.exits, -1.0 if scene.removal_distance is None else float(scene.removal_distance),
                           np.zeros(n, dtype=np.bool_), np.full(n, np.inf), np.full(n, -1, np.int64), np.zeros(n))
        self.model = model_record(p)
        self.guards = Guards(self.max_speed, self.min_distance_fraction, self.displacement_limit if capped else 0.0,
                             np.zeros(1, np.int64))
        self.upkeep = Upkeep(np.empty((n, 2)), self.skin)
        self._partial = None  # the first lists are built serially: "auto" weighs them
        for i in range(n):
            self._restart_route(i)
        self._rebuild()
        self._partial = force_scratch(parallel=parallel, n_pedestrians=n, lists=self.neighbor_lists)
        if self._partial is not None:  # the parallel pass needs the lists' inverted form and buffers
            self._rebuild()
        self._forces_valid = False
        if self._fluctuation_steps:
            self._draw_fluctuation()  # the first interval's, so that F at t = 0 holds it too
        if self.auto_dt:
            self._choose_dt()
            self._auto_countdown = stability.AUTO_INTERVAL

    @property
    def limited_velocities(self) -> int:
        """How many times "velocity_verlet_limited" rescaled a pedestrian's velocity (once per capped
        half kick) since the start; always 0 for the other integrators. Nonzero means the cap changed
        the dynamics: with an uncapped integrator that step might have been reported unstable."""
        return int(self.guards.limited[0])

    # ------------------------------------------------------------------ the engine state (public)
    @property
    def state(self) -> EngineState:
        """The engine's named records (:mod:`sfm_env.kernels.state`), whose arrays are the live
        state: read them freely; write only through the methods (``set_desire``, ``step``...)."""
        return EngineState(self.bodies, self.desire, self.routes, self.boundary, self.exits, self.model,
                           self.guards, self.upkeep)

    @property
    def integrator_code(self) -> int:
        """The kernel code of the integrator (:mod:`sfm_env.kernels.integrators`)."""
        return self._integrator_code

    @property
    def force_scratch(self):
        """The parallel kernel's ``(blocks, N, 2)`` scratch, or None for the serial kernel."""
        return self._partial

    def per_pedestrian_arrays(self) -> dict[str, np.ndarray]:
        """Every per-pedestrian state array by ``"record.field"`` name (what a batch stacks)."""
        return {f"{record}.{name}": getattr(getattr(self, record), name)
                for record, names in PER_PEDESTRIAN_STATE.items() for name in names}

    def attach_arrays(self, arrays: dict[str, np.ndarray]) -> None:
        """Continue with ``arrays`` (same names and shapes as :meth:`per_pedestrian_arrays`, e.g.
        views into a batch's stacked arrays) as this simulator's state; their values are set to
        the current ones first."""
        for record, names in PER_PEDESTRIAN_STATE.items():
            fields = {}
            for name in names:
                key = f"{record}.{name}"
                target = arrays[key]
                current = getattr(getattr(self, record), name)
                if target.shape != current.shape or target.dtype != current.dtype:
                    raise InvalidParameter(f"{key}: expected {current.dtype} {current.shape}, got "
                                           f"{target.dtype} {target.shape}")
                target[...] = current
                fields[name] = target
            setattr(self, record, getattr(self, record)._replace(**fields))

    def evaluate_forces(self, out: np.ndarray | None = None) -> np.ndarray:
        """The total forces F(x, v) [N] of the current state into ``out`` (a new (N, 2) array by
        default); the integrator's own force buffer is left untouched."""
        out = np.zeros_like(self.bodies.f) if out is None else out
        state = self.state._replace(bodies=self.bodies._replace(f=out))
        code, culprit, wall = compute_forces(state, self.neighbor_lists, self._partial, True, 0.0)
        if code:
            self.report_instability(culprit, code, wall)
        return out

    def ensure_forces(self) -> None:
        """Make the integrator's force buffer hold F of the current state (velocity Verlet needs it
        at the start of a step)."""
        if not self._forces_valid:
            self.evaluate_forces(self.bodies.f)
            self._forces_valid = True

    def invalidate_forces(self) -> None:
        """Mark the force buffer stale (the state or the desire changed outside a step)."""
        self._forces_valid = False

    def note_time_loop(self, *, time: float, steps: int, rebuilds: int, lists, forces_valid: bool,
                       exits_since: float | None = None) -> None:
        """Book a time-loop run made outside :meth:`step` (a batch): the new time, the steps and
        rebuilds done, the neighbour lists it left (None: the ones it was given, not rebuilt), and
        (``exits_since``; None: nobody exited) the exits after that time."""
        self.time = float(time)
        self.steps += int(steps)
        self.rebuilds += int(rebuilds)
        if lists is not None:
            self.neighbor_lists = lists
        self._forces_valid = forces_valid
        if exits_since is not None:
            for i in self._exits_after(exits_since):
                self.exit_events.append((float(self.exits.exit_time[i]), int(i)))

    # ------------------------------------------------------------------ state access
    @property
    def n_pedestrians(self) -> int:
        return self.bodies.x.shape[0]

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) positions [m], in the scene's order (x wrapped into [0, period) when periodic)."""
        x = self.bodies.x.copy()
        x[:, 0] = wrap_x(x[:, 0], period=self.boundary.period)
        return x

    @property
    def velocities(self) -> np.ndarray:
        """(N, 2) velocities [m/s], in the scene's order."""
        return self.bodies.v.copy()

    @property
    def forces(self) -> np.ndarray:
        """(N, 2) total forces F(x, v) [N] of the current positions and velocities (freshly
        evaluated; the integrator's own force buffer is left untouched)."""
        return self.evaluate_forces()

    @property
    def active(self) -> np.ndarray:
        """(N,) bool: pedestrians still simulated (False once removed beyond the exit)."""
        return self.bodies.active.copy()

    @property
    def evacuated(self) -> np.ndarray:
        """(N,) bool: pedestrians that have crossed an exit (and were not re-injected since)."""
        return self.exits.evacuated.copy()

    @property
    def n_evacuated(self) -> int:
        """Number of exit crossings so far (with re-injection: every crossing counts)."""
        return len(self.exit_events)

    @property
    def exit_times(self) -> np.ndarray:
        """(N,) time [s] of each pedestrian's exit crossing (the latest one with re-injection), ``inf`` if never out."""
        return self.exits.exit_time.copy()

    @property
    def route_stage(self) -> np.ndarray:
        """(N,) index of each pedestrian's current target in its route (0 until it passes the first segment)."""
        return self.routes.stage.copy()

    @property
    def desired_speed(self) -> np.ndarray:
        """(N,) desired speeds v_d [m/s] in use (live; change them with :meth:`set_desire`)."""
        return self.desire.speed

    @property
    def heading_mode(self) -> str:
        """The desire's heading mode: ``"target"``, ``"relative"`` or ``"absolute"`` (:meth:`set_desire`)."""
        return next(name for name, code in HEADING_MODES.items() if code == self.desire.mode)

    def target_directions(self) -> np.ndarray:
        """(N, 2) unit vectors e_i toward each pedestrian's current target, as the desire force uses
        them (zero for a target None and for removed pedestrians; the heading offset not applied).

        Evaluated by the desire kernel itself at v = 0 for unit mass, speed and tau."""
        n = self.n_pedestrians
        e = np.empty((n, 2))
        still = Bodies(self.bodies.x, np.zeros((n, 2)), e, self.bodies.radius, np.ones(n), self.bodies.active)
        desire_forces(still, e, Desire(np.ones(n), HEADING_TARGET, self.desire.cos, self.desire.sin,
                                             np.zeros((0, 2))), self.routes, 1.0)
        return e

    @property
    def radii(self) -> np.ndarray:
        return self.bodies.radius.copy()

    # ------------------------------------------------------------------ policy hooks
    def set_desire(self, *, speed=None, heading=None, mode: str = "target") -> None:
        """Set the desire of every pedestrian (used by policies and the RL environment).

        speed : (N,) desired speeds [m/s] (None keeps them).
        heading : (N,) angles [rad]: with ``mode="relative"`` the rotation of the direction to
            the target; with ``mode="absolute"`` the direction itself (from +x); with
            ``mode="direction"`` (N, 2) unit vectors, the direction itself (no angle: no
            trigonometry). ``mode="target"`` (the plain SFM) ignores ``heading``. The change takes
            effect at the next force evaluation. Angles go through
            :func:`sfm_env.kernels.ieee_math.cos_sin` (the same bits on every CPU).
        """
        code = int(write_desire(self.desire.speed, self.desire.cos, self.desire.sin, speed=speed, heading=heading,
                                mode=mode))
        if code != self.desire.mode:
            self.desire = self.desire._replace(mode=code)

    # ------------------------------------------------------------------ stepping
    def step(self, n: int = 1) -> None:
        """Advance ``n`` steps of ``dt`` (with ``dt="local"``: ``n`` coarse steps)."""
        self._advance(require_integer("n", n, minimum=0))

    def run(self, duration: float, *, progress: bool = False) -> None:
        """Advance ``duration`` [s] of simulated time: to the step boundary nearest to the end with a
        fixed ``dt``; with ``dt="auto"`` and ``dt="local"`` to the first boundary of their own steps
        at or after it (at most one step beyond: a step is never shortened to land, so a run made in
        many calls takes the steps of one call, bit for bit). The end is counted from the end the
        last ``run`` asked for when nothing else moved the time since, so ``run(0.1)`` ten times
        ends where ``run(1.0)`` does and the overshoots never add up."""
        duration = require_non_negative("duration", duration, "s")
        progress = require_bool("progress", progress)
        end = (self._run_end if self._run_end is not None and self.time == self._run_stopped_at else self.time) + duration
        bar = ProgressBar(total=end, start=self.time, enabled=progress, unit="s")
        if self.auto_dt or self.local_dt:
            # a boundary within a billionth of the end is the end (sums of durations differ in their last bits)
            reached = end - 1e-9 * max(1.0, abs(end))
            while self.time < reached:
                if self.local_dt:
                    self._advance_local(LOCAL_CHUNK, reached)
                else:
                    self._advance(min(RUN_CHUNK, math.ceil((reached - self.time) / self.dt)))
                bar.update(self.time)
        else:
            n = int(round((end - self.time) / self.dt))
            chunk = max(1, int(round(0.5 / self.dt)))
            while n > 0:
                k = min(n, chunk)
                self._advance(k)
                n -= k
                bar.update(self.time)
        bar.close()
        self._run_end = end
        self._run_stopped_at = self.time

    def run_until_evacuated(self, fraction: float = 0.8, t_max: float = 600.0, *, progress: bool = False) -> float:
        """Run until ``ceil(fraction N)`` pedestrians are out; returns that evacuation time [s].

        Returns ``inf`` if ``t_max`` [s] is reached first. Needs a scene with exits and without
        re-injection.
        """
        if not len(self.scene.exits):
            raise InvalidParameter("run_until_evacuated needs a scene with exits")
        if self.scene.reinjection is not None:
            raise InvalidParameter("run_until_evacuated needs a scene without re-injection")
        t_max = require_positive("t_max", t_max, "s")
        progress = require_bool("progress", progress)
        needed = evacuated_needed(n_pedestrians=self.n_pedestrians, fraction=fraction)
        bar = ProgressBar(total=needed, start=self.n_evacuated, enabled=progress, unit="out")
        chunk = max(1, int(round(0.5 / self.dt)))
        while self.n_evacuated < needed and self.time < t_max - 0.5 * self.dt:
            k = min(chunk, int(round((t_max - self.time) / self.dt)))
            self._advance(max(k, 1), stop_on_exit=True)
            bar.update(self.n_evacuated)
        bar.close()
        return evacuation_time(exit_times=self.exits.exit_time, n_pedestrians=self.n_pedestrians, fraction=fraction)

    # ------------------------------------------------------------------ internals
    def _rebuild(self) -> None:
        self.neighbor_lists = rebuild(self.bodies, self.boundary, self.model, self.upkeep,
                                      0 if self._partial is None else self._partial.shape[0])
        self.rebuilds += 1

    def _choose_dt(self) -> None:
        self.dt = stability.choose_dt(self)
        self.dt_history.append((self.time, self.dt))

    def _advance(self, n_steps: int, stop_on_exit: bool = False) -> None:
        if self.local_dt:
            while n_steps > 0:
                done, stopped = self._advance_local(min(n_steps, LOCAL_CHUNK), math.inf, stop_on_exit)
                if done == 0:
                    raise RuntimeError(f"local time stepping made no step at t = {self.time} s (an engine bug)")
                n_steps -= done
                if stopped:
                    return
            return
        if not self.auto_dt:
            self._advance_fixed(n_steps, stop_on_exit)
            return
        # dt="auto": a new step every AUTO_INTERVAL steps counted from the start, whatever the calls
        while n_steps > 0:
            if self._auto_countdown == 0:
                self._choose_dt()
                self._auto_countdown = stability.AUTO_INTERVAL
            k = min(n_steps, self._auto_countdown)
            before = self.steps
            stopped = self._advance_fixed(k, stop_on_exit)
            done = self.steps - before
            self._auto_countdown -= done
            n_steps -= done
            if stopped:
                return

    def _advance_fixed(self, n_steps: int, stop_on_exit: bool = False) -> bool:
        """``n_steps`` steps of ``self.dt``; True if it stopped early on an exit (``stop_on_exit``)."""
        want_exit_events = stop_on_exit or self.scene.reinjection is not None or len(self.scene.exits) > 0
        verlet = self._integrator_code in (VELOCITY_VERLET, VELOCITY_VERLET_LIMITED)
        while n_steps > 0:
            chunk = self._draw_fluctuation() if self._fluctuation_steps else n_steps
            if verlet:
                self.ensure_forces()
            (done, t, event, culprit, code, wall, rebuilds), self.neighbor_lists = advance(
                min(n_steps, chunk), self.dt, self.time, self._integrator_code, want_exit_events, self.state, self.neighbor_lists,
                self._partial)
            self.time = t
            self.steps += done
            self.rebuilds += rebuilds
            n_steps -= done
            self._forces_valid = verlet
            if event == EVENT_UNSTABLE:
                self.report_instability(culprit, code, wall)
            if event == EVENT_EXIT:
                self._handle_exits()
                if stop_on_exit:
                    return True
        return False

    def _draw_fluctuation(self) -> int:
        """The fluctuation force of the interval the next step lies in (``self.steps // interval``),
        drawn anew when it starts (the force buffer is then stale); returns the steps left in it."""
        k, into = divmod(self.steps, self._fluctuation_steps)
        if k != self._fluctuation_drawn:
            p = self.scene.params
            self.desire.fluctuation[...] = fluctuation_draws(self._fluctuation_seed, k, self.n_pedestrians,
                                                             p.fluctuation, p.fluctuation_interval)
            self._fluctuation_drawn = k
            self._forces_valid = False
        return self._fluctuation_steps - into

    def _advance_local(self, max_steps: int, t_end: float, stop_on_exit: bool = False) -> tuple[int, bool]:
        """Up to ``max_steps`` coarse steps of local time stepping, until the time reaches ``t_end`` [s]
        (continuing the run's classes and split: :data:`~.kernels.local_steps.LocalState`); returns
        ``(steps done, stopped on an exit)``."""
        options = self.local_steps
        want_exit_events = stop_on_exit or self.scene.reinjection is not None or len(self.scene.exits) > 0
        levels = options.max_level + 1
        record = StepRecord(np.empty(max_steps), np.empty(max_steps), np.empty((max_steps, levels), np.int64))
        record_t, record_h, record_counts = record
        start = self.time
        local = LocalOptions(options.dt_max, options.safety, options.max_level, options.reclassify,
                             float(self.desire.speed.max(initial=0.0)))
        (done, t, event, culprit, code, wall, rebuilds), self.neighbor_lists, physics_steps, self._local_state = \
            advance_local(max_steps, t_end, self.time, want_exit_events, self.state, self.neighbor_lists, local,
                          self._local_state, self._forces_valid, record)
        self.time = t
        self.steps += done
        self.rebuilds += rebuilds
        self.physics_steps += physics_steps
        self._forces_valid = event != LOCAL_UNSTABLE
        if done:
            self._step_classes.add(record_t[:done], record_h[:done], record_counts[:done])
            self.dt = float(record_h[done - 1])
            self.dt_history.append((float(record_t[done - 1]), self.dt))
        if event == LOCAL_UNSTABLE:
            self.report_instability(culprit, code, wall)
        if event == LOCAL_EXIT:
            self._handle_exits(since=start)
            return done, stop_on_exit
        return done, False

    @property
    def step_classes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``dt="local"``: ``(start [s], coarse step H [s], counts)`` per coarse step so far, counts
        (steps, max_level + 1) the active pedestrians of each class c (step ``H / 2^c``). Kept as runs
        of equal steps (a uniform stretch of a million steps is one row in memory)."""
        if not self.local_dt:
            raise InvalidParameter("step_classes is recorded with dt='local' only")
        return self._step_classes.expanded(self.local_steps.max_level + 1)

    def _exits_after(self, since: float) -> np.ndarray:
        """The evacuees whose exit time is after ``since`` [s], in order of their exit times."""
        exit_time = self.exits.exit_time
        new = np.flatnonzero(self.exits.evacuated & (exit_time > since))
        return new[np.argsort(exit_time[new], kind="stable")]

    def _handle_exits(self, since: float | None = None) -> None:
        """Book the exits of the last call (those at ``self.time``, or after ``since`` [s] with local
        steps, where a pedestrian exits at its own sub-step) and re-inject them."""
        exit_time = self.exits.exit_time
        if since is None:
            new = np.flatnonzero(self.exits.evacuated & (exit_time == self.time))
        else:
            new = self._exits_after(since)
        for i in new:
            self.exit_events.append((float(exit_time[i]), int(i)))
        if self.scene.reinjection is not None and len(new):
            for i in new:
                self._reinject(int(i))
            self._rebuild()
            self._forces_valid = False

    def _restart_route(self, i: int) -> None:
        routes = self.routes
        routes.stage[i] = 0
        t = routes.ptr[i]
        if routes.kind[t] == TARGET_SEGMENT:
            a, b = routes.a[t], routes.b[t]
            x = self.bodies.x[i]
            side = (b[0] - a[0]) * (x[1] - a[1]) - (b[1] - a[1]) * (x[0] - a[0])
            routes.stage_side[i] = 1.0 if side >= 0 else -1.0

    def _reinject(self, i: int) -> None:
        """Place pedestrian i at a free spot at the rear of the room (see :class:`Reinjection`)."""
        spec = self.scene.reinjection
        x, radius = self.bodies.x, self.bodies.radius
        r = radius[i]
        others = np.flatnonzero(self.bodies.active)
        others = others[others != i]
        x0, x1 = spec.x_range
        y0, y1 = spec.y_range
        margin = 1e-3
        for column in np.arange(x0 + r + margin, x1 - r, 2.0 * r):
            ys = self._rng.uniform(y0 + r + margin, y1 - r - margin, size=64)
            for y in ys:
                p = np.array([column, y])
                offset = x[others] - p
                d = norm_of(offset[:, 0], offset[:, 1])
                if np.all(d >= radius[others] + r) and (
                        not len(self.scene.boundary_segments) or self.scene.wall_distances(p[None, :]).min() >= r):
                    x[i] = p
                    self.bodies.v[i] = 0.0
                    self.exits.evacuated[i] = False
                    self.exits.exit_id[i] = -1
                    self._restart_route(i)
                    return
        raise SimulationUnstable(time=self.time, pedestrian=i, dt=self.dt,
                                 reason=f"no free spot to re-inject it in x {spec.x_range}, y {spec.y_range}")

    def _wall_distance(self, i: int, wall: int) -> float:
        """Distance [m] of pedestrian i from a wall as the force uses it (negative: beyond a one-sided
        wall's line)."""
        return float(self.scene.wall_distances(self.positions[i])[0, wall])

    def report_instability(self, culprit: int, code: int, wall: int = -1) -> None:
        """Raise the :class:`SimulationUnstable` of a guard's verdict (``code``, the culprit
        pedestrian and wall from the time loop) with its diagnosis and suggested step."""
        x = self.positions[culprit]
        v = self.bodies.v[culprit]
        speed = float(norm_of(v[0], v[1]))
        suggested = stability.suggest_dt(self, failed_dt=self.dt)
        where = f"at ({x[0]:.6g}, {x[1]:.6g}) m"
        hint = None
        # a wall's force on it when its centre reaches the line (d = 0, overlap R): every
        # position-dependent term, from the kernels' own law [N]
        wall_push = float(wall_normal_magnitude(float(self.bodies.radius[culprit]), self.model))
        if code == WALL_CROSSING:
            reason = (f"its centre crossed {self.scene.describe_wall(wall)} in this step and is now "
                      f"{where}, beyond it (the projection rule would push it further out: the escape would be "
                      f"permanent)")
            limit = stability.state_dt_limit(self)
            jump = speed * self.dt
            radius = float(self.bodies.radius[culprit])
            if jump > 0.5 * radius:
                suggested = min(suggested, 0.25 * radius / speed)
                hint = (f"the step carries it {jump:.3g} m at {speed:.3g} m/s, more than half its radius: "
                        f"too long a step to resolve walls - use dt <= {suggested:.3g} s or dt='auto'")
            elif math.isfinite(limit) and self.dt <= stability.SAFETY * limit:
                suggested = self.dt
                hint = (f"dt = {self.dt:.3g} s is within the stability estimate of this state ({limit:.3g} s): "
                        f"the crowd pushed it through the wall, and a smaller step will not help - a wall's push "
                        f"is bounded ({wall_push:.3g} N when the centre reaches the line: social plus body force at overlap R). "
                        f"Make walls with nothing walkable behind them one-sided (Scene(wall_sides=...), "
                        f"docs/model.md 'Walls'), or lower the desired speed or the density: in this model the "
                        f"crowd's pressure exceeds what the wall can hold")
            else:
                hint = (f"the step is beyond the stability estimate of this state ({limit:.3g} s): use a smaller "
                        f"time step (dt <= {suggested:.3g} s) or dt='auto'")
        elif code == UNSTABLE_OVERLAP and wall >= 0 and self._wall_distance(culprit, wall) < 0.0:
            reason = (f"centre more than its radius beyond the line of one-sided {self.scene.describe_wall(wall)} "
                      f"({where})" if wall < len(self.scene.walls) else
                      f"centre more than its radius inside the surface of {self.scene.describe_wall(wall)} ({where})")
            limit = stability.state_dt_limit(self)
            if math.isfinite(limit) and self.dt > stability.SAFETY * limit:
                hint = (f"the step is beyond the stability estimate of this state ({limit:.3g} s): use a "
                        f"smaller time step (dt <= {suggested:.3g} s) or dt='auto'")
            else:
                suggested = self.dt
                hint = (f"dt = {self.dt:.3g} s is within the stability estimate of this state ({limit:.3g} s): "
                        f"the crowd pushed it into the wall, whose push at the line (social plus body force at "
                        f"overlap R) is {wall_push:.3g} N; lower the density or the desired speed, or stiffen the body force (k_n)")
        elif code == UNSTABLE_OVERLAP and wall >= 0:
            reason = (f"centre on the line of {self.scene.describe_wall(wall)} (within {ON_LINE:g} m: no normal "
                      f"is defined), or more than its radius beyond a one-sided wall or inside an obstacle "
                      f"({where}): an impossible overlap")
        elif code == UNSTABLE_OVERLAP:
            reason = (f"centre came closer than {self.min_distance_fraction:g} x the contact distance "
                      f"to another pedestrian ({where})")
        elif code == UNSTABLE_STIFF:
            ladder = self.local_steps.dt_max * 0.5 ** MAX_LADDER_HALVINGS
            reason = (f"its stability limit ({stability.state_dt_limit(self):.3g} s for the stiffest) asks for a step "
                      f"below local time stepping's finest, dt_max / 2^{MAX_LADDER_HALVINGS} = {ladder:.3g} s, or is "
                      f"not a number ({where}): the state is not one a step can resolve")
        elif not np.isfinite(v).all() or not np.isfinite(self.bodies.x[culprit]).all():
            reason = "non-finite position or velocity (NaN/inf)"
        else:
            reason = f"speed {speed:.4g} m/s exceeds the physical limit {self.max_speed:.4g} m/s ({where})"
        if self.local_dt:
            hint = (hint + "; " if hint else "") + (
                f"with dt='local' dt is the last coarse step ({self.dt:.3g} s; each pedestrian stepped H/2^c of "
                f"its class): lower LocalSteps.safety (now {self.local_steps.safety:g}) or dt_max, or use a fixed dt")
        raise SimulationUnstable(time=self.time, pedestrian=culprit, reason=reason, dt=self.dt,
                                 suggested_dt=suggested, wall=None if wall < 0 else wall,
                                 position=tuple(float(c) for c in x), hint=hint)
