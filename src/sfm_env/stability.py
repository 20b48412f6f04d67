"""Stability limits of the time step, from the stiffest active terms of the current state.

Per pedestrian i (Gershgorin bound of the linearised dynamics, masses m_i)::

    omega_i^2  = sum_j K_ij (1/m_i + 1/m_j) + sum_W K_iW/m_i               [1/s^2]
    lambda_i   = 1/tau + sum_j gamma_ij (1/m_i + 1/m_j) + sum_W gamma_iW/m_i   [1/s]

with the normal stiffness ``K = -d f_n/d r = (A/B) exp((R_ij - r_ij)/B) + k_n + 2 k_n2 g`` [N/m]
(the contact terms only in contact; read off the force law's position-dependent part
:func:`~sfm_env.kernels.force_law.normal_magnitude` by a finite difference, so the force law lives
in one place) and the friction rate ``gamma = k_t g(R_ij - r_ij)`` [kg/s]
(:func:`~sfm_env.kernels.force_law.friction_coefficient`).
Every overlap is taken ``lookahead`` [m] deeper than it is now (contacts that are about to
form or deepen before the next re-evaluation count already; ``dt="auto"`` uses the approach
distance of two pedestrians at the top speed over ``AUTO_INTERVAL`` steps, at least ``LOOKAHEAD``).

An explicit method (velocity Verlet, semi-implicit Euler) on the damped oscillator
``x'' = -omega^2 x - lambda x'`` is stable for ``omega^2 dt^2 + 2 lambda dt < 4``, i.e.::

    dt_i < 2 / (lambda_i/2 + sqrt(lambda_i^2/4 + omega_i^2))      (-> 2/omega, 2/lambda)

The ``"split"`` and ``"split_implicit"`` integrators treat the desire and friction exactly /
implicitly (unconditionally stable): ``lambda = 0``, ``dt_i < 2/omega_i``.
``dt="auto"`` takes the largest dt not above ``SAFETY`` times the smallest ``dt_i`` evaluated
with the look-ahead of that dt, capped by ``DT_MAX`` and by the neighbour-list skin (nobody may
move more than a quarter skin in one step).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import (InvalidParameter, reject_unknown_options, require_at_least, require_choice, require_integer,
                     require_non_negative, require_positive)
from .kernels import force_law
from .kernels.force_law import friction_coefficient
from .kernels.local_steps import MAX_LEVEL
from .kernels.state import model_record
from .kernels.stiffness import contact_rates, normal_stiffness, pedestrian_limits

#: fraction of the estimated stability limit used by ``dt="auto"`` (measured margin: docs/accuracy.md)
SAFETY = 0.5
#: overlaps are estimated this much deeper than they are [m]
LOOKAHEAD = 0.01
#: largest automatic step [s] (tau/50 with the paper's tau = 0.5 s: keeps the desire relaxation accurate)
DT_MAX = 0.01
#: steps between two re-evaluations of the automatic step
AUTO_INTERVAL = 10
#: ``skin="auto"``: the neighbour list should last this many steps at 4 v_d (speeds seen in dense crowds)
AUTO_SKIN_STEPS = 25
#: bounds of ``skin="auto"`` [m] (below: the paper's skin; above: the list grows faster than rebuilds shrink)
AUTO_SKIN_RANGE = (0.06, 0.2)
#: fraction of each pedestrian's own stability limit its class may use with ``dt="local"``
#: (measured, docs/accuracy.md: the stability grid passes at 1.0 and 1.5, and every benchmark case is
#: inside the noise at 0.5, 1.0 and 1.5; the estimate is ~2x below the measured explicit limit)
LOCAL_SAFETY = 1.0
#: simulated time between two classifications of ``dt="local"`` [s] (every coarse step when they are
#: longer: the bottleneck's 5-10 ms; every ~70 steps of the stiff-friction corridor's 30 us)
LOCAL_RECLASSIFY = 2e-3
#: most classes ``dt="local"`` accepts (its force buffers hold one layer per class)
LOCAL_MAX_LEVELS = 16
#: smallest ``LocalSteps.dt_max`` [s]: a tenth of the paper's step. The coarse step is the free walkers'
#: step; stiff pedestrians get finer ones from their classes, so a finer coarse step buys no accuracy,
#: only steps (``dt_max=1e-9`` ran on for 10 min without reaching 1 s)
LOCAL_MIN_DT_MAX = 1e-5
#: smallest ``LocalSteps.safety``: five times below the lowest safety measured (0.5, already inside the
#: accuracy noise in every benchmark case, docs/accuracy.md); lower values only multiply the steps
#: (``safety=1e-9`` would take a billion steps per stability limit)
LOCAL_MIN_SAFETY = 0.1
#: integrators whose friction and desire terms are unconditionally stable
EXACT_DAMPING = ("split", "split_implicit")  # friction and desire unconditionally stable

@dataclass(frozen=True, kw_only=True)
class LocalSteps:
    """Options of local time stepping, ``Simulator(scene, dt="local", local_steps=LocalSteps(...))``
    (:mod:`sfm_env.kernels.local_steps`); keyword arguments only.

    dt_max : the largest coarse step H [s] (default ``DT_MAX``; also at most a quarter skin at the
        top speed, as ``dt="auto"``), in [``LOCAL_MIN_DT_MAX``, 1] s.
    safety : pedestrian i's step ``H / 2^c_i`` is at most ``safety`` x its own stability limit
        (:func:`state_dt_limit`'s per-pedestrian term, overlaps deepened by the relative approach
        over two coarse steps); default ``LOCAL_SAFETY``, in [``LOCAL_MIN_SAFETY``, 2]. Lower is more
        accurate where contacts are deep (soft crowds at high v_d), and costs only there.
    max_level : the finest class: H / 2^max_level (0: one class for everyone - velocity Verlet with
        the automatic step of the stiffest pedestrian; at most ``LOCAL_MAX_LEVELS``).
    reclassify : simulated time [s] between two classifications, at least one coarse step (the
        look-ahead covers it; a removal or a faster crowd classifies at once);
        default ``LOCAL_RECLASSIFY``.
    """

    dt_max: float = DT_MAX
    safety: float = LOCAL_SAFETY
    max_level: int = MAX_LEVEL
    reclassify: float = LOCAL_RECLASSIFY

    def __post_init__(self):
        dt_max = require_positive("LocalSteps.dt_max", self.dt_max, "s")
        if dt_max > 1.0:
            raise InvalidParameter(f"LocalSteps.dt_max must be at most 1 s (tau = 0.5 s), got {self.dt_max!r}")
        require_at_least("LocalSteps.dt_max", dt_max, LOCAL_MIN_DT_MAX, "s",
                         "sfm_env.stability.LOCAL_MIN_DT_MAX: the coarse step is the free walkers' step, stiff "
                         "pedestrians get finer ones from their classes; for a uniform small step use a fixed dt")
        safety = require_positive("LocalSteps.safety", self.safety)
        if safety > 2.0:
            raise InvalidParameter(f"LocalSteps.safety is a fraction of the stability limit, at most 2 "
                                   f"(beyond it the explicit step is unstable by construction), got {self.safety!r}")
        require_at_least("LocalSteps.safety", safety, LOCAL_MIN_SAFETY, "",
                         "sfm_env.stability.LOCAL_MIN_SAFETY: 0.5 is already inside the accuracy noise "
                         "(docs/accuracy.md); lower values only multiply the steps")
        require_integer("LocalSteps.max_level", self.max_level, minimum=0, maximum=LOCAL_MAX_LEVELS)
        require_non_negative("LocalSteps.reclassify", self.reclassify, "s")


# six positional values (or a misspelt option) are an UnknownOption naming the fields, not a TypeError
LocalSteps.__init__ = reject_unknown_options(LocalSteps.__init__)


def stable_dt_limit(*, omega2, damping) -> float:
    """Largest stable explicit step [s]: ``min_i 2/(lambda_i/2 + sqrt(lambda_i^2/4 + omega_i^2))``.

    ``omega2`` [1/s^2] and ``damping`` [1/s] are arrays (or scalars); pass ``damping=0`` for
    the split integrator. Returns ``inf`` when nothing acts.
    """
    omega2 = np.ascontiguousarray(np.atleast_1d(np.asarray(omega2, float)))
    damping = np.ascontiguousarray(np.broadcast_to(np.asarray(damping, float), omega2.shape))
    limits = pedestrian_limits(omega2, damping, np.ones(omega2.shape[0], dtype=np.bool_))
    if np.isnan(limits).any():  # a non-finite state: no step is stable
        return 0.0
    return float(limits.min(initial=math.inf))


def state_dt_limit(sim, *, integrator: str | None = None, lookahead: float = LOOKAHEAD) -> float:
    """The stability limit [s] (no safety factor) of the simulator's current state for
    ``integrator`` (default: the simulator's own)."""
    omega2, rate = contact_rates(sim.bodies, sim.neighbor_lists, sim.boundary, sim.model, lookahead)
    if not (np.isfinite(omega2).all() and np.isfinite(rate).all()):
        return math.nan
    exact = (integrator or sim.integrator) in EXACT_DAMPING
    return stable_dt_limit(omega2=omega2, damping=0.0 if exact else rate)


def auto_lookahead(*, dt: float, top_speed: float) -> float:
    """Overlap look-ahead [m] for a step ``dt`` [s]: at least ``LOOKAHEAD``, and the closest
    approach of two pedestrians at ``top_speed`` [m/s] before the next re-evaluation
    (``2 top_speed dt AUTO_INTERVAL``: contacts that form and deepen in between count already)."""
    return max(LOOKAHEAD, 2.0 * top_speed * dt * AUTO_INTERVAL)


def choose_dt(sim, *, safety: float = SAFETY, dt_max: float = DT_MAX) -> float:
    """The automatic step [s]: a ``dt`` with ``dt <= safety x`` the stability limit evaluated
    with the look-ahead :func:`auto_lookahead` of ``dt`` itself ("consistent"), at most
    ``dt_max`` and a quarter skin per step at the current top speed (at least v_d).

    The limit falls as dt grows, so the consistent steps are ``dt <= dt*``. Warm start from the
    step in use: if it is consistent, grow it to the limit it allows when that is consistent
    too (2 evaluations); if not, ``allowed(dt)`` is consistent and 3 log-bisections between it
    and ``dt`` return the safe end (5 evaluations)."""
    top = max(float(np.sqrt((sim.bodies.v[sim.bodies.active] ** 2).sum(axis=1)).max(initial=0.0)),
              float(sim.desired_speed.max(initial=0.0)), 1e-9)

    def allowed(dt):
        return safety * state_dt_limit(sim, lookahead=auto_lookahead(dt=dt, top_speed=top))

    cap = min(dt_max, 0.25 * sim.skin / top)
    start = min(cap, sim.dt)
    limit = allowed(start)
    if not limit < start:  # consistent (or a non-finite state: the step will report it)
        grown = min(cap, limit)
        return grown if grown > start and allowed(grown) >= grown else start
    low, high = limit, start
    for _ in range(3):
        mid = math.sqrt(low * high)
        if allowed(mid) >= mid:
            low = mid
        else:
            high = mid
    return low


def auto_skin(*, dt: float, desired_speed: float) -> float:
    """The neighbour-list skin [m] for ``skin="auto"``: a list is rebuilt when someone moved skin/2,
    so lasting ``AUTO_SKIN_STEPS`` steps at 4 v_d needs ``skin = 2 AUTO_SKIN_STEPS dt 4 v_d``
    (v_d at least 1 m/s), clipped to ``AUTO_SKIN_RANGE``. Measured (docs/accuracy.md): a rebuild
    costs about as much as 5-10 force evaluations, so with the fixed 0.06 m skin the rebuilds per
    simulated second do not fall with dt and cap the speed-up of large steps."""
    low, high = AUTO_SKIN_RANGE
    return float(min(max(8.0 * AUTO_SKIN_STEPS * dt * max(desired_speed, 1.0), low), high))


def suggest_dt(sim, *, failed_dt: float, safety: float = SAFETY) -> float:
    """A step [s] that should be stable after a failure at ``failed_dt``: the estimate of the
    current state (halved at most to a quarter of ``failed_dt`` when the state is no longer
    finite), never above ``failed_dt/2``."""
    limit = state_dt_limit(sim)
    if not math.isfinite(limit):
        return failed_dt / 4.0
    return min(safety * limit, failed_dt / 2.0)


def theoretical_dt_limit(*, params, integrator: str, overlap: float, contacts: int) -> float:
    """A-priori stability limit [s] for a pedestrian of mass ``params.mass`` with ``contacts``
    equal contacts of depth ``overlap`` [m] to equal pedestrians (e.g. 6 in a dense crowd)."""
    d = 2.0 * params.radius - overlap
    w = 2.0 / params.mass
    model = model_record(params)
    stiffness = normal_stiffness(d, 2.0 * params.radius, model)
    gamma = friction_coefficient(max(overlap, 0.0), model)
    damping = 0.0 if integrator in EXACT_DAMPING else 1.0 / params.tau + contacts * gamma * w
    return stable_dt_limit(omega2=contacts * stiffness * w, damping=damping)


PAPER_DT = 1e-4


@dataclass(frozen=True)
class ValidatedStep:
    """A step ``dt`` [s] of one ``integrator`` (velocity Verlet unless stated) validated inside the
    accuracy noise against the paper's 1e-4 s for a region of a scene's parameters; a scene declares
    its own (``register_scene(..., validated_steps=...)``) with the evidence's location. A step
    covers only runs of its own integrator: another integrator's step was not what the evidence ran.

    The region: ``k_n_min <= k_n <= k_n_max`` [kg/s^2], ``k_t <= k_t_max`` [kg/(m s)],
    ``k_n2 <= k_n2_max`` [kg/(m s^2)] (no step above the paper's was validated with the
    overlap-dependent stiffness, so the default 0 keeps it out), a top desired speed
    ``<= desired_speed_max`` [m/s] (the largest desired speed anyone can have in the run: the scene's
    own, or in an env the agents' ``max_desired_speed`` where that is larger; the evidence grids stop
    at some v_d, and a soft crowd's error grows with v_d), and, for a periodic scene, a global density
    ``N / (period x width)`` in ``[density_min, density_max)`` [p/m^2] (a region with a density bound
    never covers a scene without a period).
    """

    dt: float
    evidence: str  # where the evidence is and what it showed
    k_n_min: float = 0.0
    k_t_max: float = math.inf
    k_n2_max: float = 0.0
    density_min: float = 0.0
    density_max: float = math.inf
    k_n_max: float = math.inf
    desired_speed_max: float = math.inf
    #: other force-term parameters the evidence covers: ``(name, low, high)`` triples (any term
    #: parameter not bounded here or by the fields above must be at its default)
    bounds: tuple = ()
    #: the integrator the evidence ran (a name of :data:`sfm_env.simulator.INTEGRATORS`)
    integrator: str = "velocity_verlet"

    def __post_init__(self):
        require_positive("ValidatedStep.dt", self.dt, "s")
        if self.k_n_max < self.k_n_min:
            raise InvalidParameter(f"ValidatedStep: k_n_max = {self.k_n_max!r} is below k_n_min = {self.k_n_min!r}")
        if not self.desired_speed_max > 0.0:
            raise InvalidParameter(f"ValidatedStep.desired_speed_max must be > 0 m/s (inf: no bound), got "
                                   f"{self.desired_speed_max!r}")
        from .simulator import INTEGRATORS

        require_choice("ValidatedStep.integrator", self.integrator, INTEGRATORS)

    @property
    def region(self) -> str:
        """The region in words, e.g. ``"k_n >= 1.2e5, k_t <= 2.4e5"`` (led by the integrator when it is
        not velocity Verlet)."""
        lead = [] if self.integrator == "velocity_verlet" else [f"integrator {self.integrator}"]
        return ", ".join(lead + self._parameter_region())

    def _parameter_region(self) -> list[str]:
        if self.k_n_max == self.k_n_min:
            parts = [f"k_n = {self.k_n_min:g}"]
        else:
            parts = [f"k_n >= {self.k_n_min:g}"] if self.k_n_min > 0.0 else []
            if self.k_n_max < math.inf:
                parts.append(f"k_n <= {self.k_n_max:g}")
        if self.k_t_max < math.inf:
            parts.append(f"k_t <= {self.k_t_max:g}")
        parts.append("k_n2 = 0" if self.k_n2_max == 0.0 else f"k_n2 <= {self.k_n2_max:g}")
        if self.desired_speed_max < math.inf:
            parts.append(f"desired speeds <= {self.desired_speed_max:g} m/s")
        parts.extend(f"{low:g} <= {name} <= {high:g}" for name, low, high in self.bounds)
        if self.density_min > 0.0:
            parts.append(f"density >= {self.density_min:g}")
        if self.density_max < math.inf:
            parts.append(f"density < {self.density_max:g}")
        return parts

    def covers(self, params, scene=None, *, desired_speed: float | None = None,
               integrator: str = "velocity_verlet") -> bool:
        """Whether a run of ``integrator`` with ``params`` (and the built ``scene``'s density, where the
        region bounds it) lies in the region. ``desired_speed`` [m/s]: the top desired speed of the
        run (an env's ``max_desired_speed``); the scene's own desired speeds (``params.desired_speed``
        without a scene) count as well."""
        if integrator != self.integrator:
            return False
        if (params.k_n < self.k_n_min or params.k_n > self.k_n_max or params.k_t > self.k_t_max
                or params.k_n2 > self.k_n2_max):
            return False
        if top_desired_speed(params, scene, desired_speed) > self.desired_speed_max:
            return False
        if unvalidated_term_parameters(params, self.bounds):
            return False
        if self.density_min > 0.0 or self.density_max < math.inf:
            density = periodic_density(scene)
            return density is not None and self.density_min <= density < self.density_max
        return True


#: the term parameters every validated step bounds by its named fields (k_n_min/k_n_max, k_t_max,
#: k_n2_max, desired_speed_max)
BOUNDED_BY_FIELDS = ("k_n", "k_t", "k_n2", "desired_speed")


def unvalidated_term_parameters(params, bounds=()) -> list[str]:
    """The parameters of the declared force terms (:data:`sfm_env.kernels.force_law.TERMS`) that
    ``params`` sets outside what a validated step's evidence ran: a parameter the step bounds by a
    named field or in ``bounds`` (``(name, low, high)`` triples) is checked against them; any other
    must be at its :class:`~sfm_env.SFMParams` default - the evidence ran the paper's values, so a new
    term (or a changed A, B, tau) is covered by no step until a step's evidence bounds it."""
    from .params import SFMParams

    given = {name: (low, high) for name, low, high in bounds}
    try:
        defaults = type(params)()  # the parameter set's own defaults (SFMParams, or an extension of it)
    except TypeError:
        defaults = SFMParams()
    outside = []
    for term in force_law.TERMS:
        for name in term.parameters:
            if name in BOUNDED_BY_FIELDS or not hasattr(params, name):
                continue
            value = getattr(params, name)
            if name in given:
                low, high = given[name]
                if not low <= value <= high:
                    outside.append(name)
            elif value != getattr(defaults, name, value):
                outside.append(name)
    return outside


def top_desired_speed(params, scene=None, desired_speed: float | None = None) -> float:
    """The largest desired speed [m/s] of a run: the scene's pedestrians' (``params.desired_speed``
    without a scene) and ``desired_speed`` (e.g. an env's ``max_desired_speed``), whichever is larger."""
    speeds = getattr(scene, "desired_speeds", None)
    top = float(np.max(speeds)) if speeds is not None and len(speeds) else float(params.desired_speed)
    return top if desired_speed is None else max(top, float(desired_speed))


def periodic_density(scene) -> float | None:
    """Global density ``N / (period x width)`` [p/m^2] of a periodic scene (width from its y
    bounds), None for a scene without a period (or None)."""
    if scene is None or not scene.periodic_x or not scene.bounds:
        return None
    (_, _), (y0, y1) = scene.bounds
    return scene.n_pedestrians / (scene.periodic_x * (y1 - y0))


def validated_dt(*, scene_name: str, params, scene=None, desired_speed: float | None = None,
                 integrator: str = "velocity_verlet") -> tuple[float, str]:
    """``(dt [s], why)``: the first of the registered scene's declared :class:`ValidatedStep` of
    ``integrator`` whose region covers ``params`` (and the built ``scene``; ``desired_speed`` [m/s]:
    the run's top desired speed where it can exceed the scene's, an env's ``max_desired_speed``),
    else the paper's 1e-4 s
    (soft crowds at high v_d, stiff friction, the overlap-dependent stiffness and scenes not studied:
    none was validated at a larger step). A name that is not a registered scene (a scene file's)
    gets 1e-4 s. A scene lists its steps largest first."""
    from .scenarios.registry import registered_scene

    spec = registered_scene(scene_name)
    for step in spec.validated_steps if spec is not None else ():
        if step.covers(params, scene, desired_speed=desired_speed, integrator=integrator):
            return step.dt, f"validated for {scene_name} with {step.region}: {step.evidence}"
    return PAPER_DT, "the paper's step (no larger step validated for this scene and parameters)"
