"""Model parameters of the Social Force Model with body force and sliding friction.

Equation of motion (Helbing, Farkas, Vicsek 2000; Sticco, Frank, Dorso 2020), per pedestrian i::

    m dv_i/dt = m (v_d e_i - v_i) / tau                                     desire
              + sum_j A exp((R_ij - r_ij)/B) n_ij                            social
              + sum_j g [(k_n + k_n2 g) n_ij + k_t (dv_ji . t_ij) t_ij]         body + sliding friction
                                                          (g = g(R_ij - r_ij), k_n2 = 0 in the paper)
              + the same three terms against every wall

Opt-in terms (defaults: off, the paper's model bit for bit; docs/model.md, "Opt-in terms"):

* ``anisotropy`` = lambda in [0, 1]: the social term on i from j weighted by
  ``lambda + (1 - lambda)(1 + cos phi_ij)/2``, phi_ij the angle between i's direction of motion
  and the direction from i to j (Helbing & Molnar 1995); 1 = isotropic (the paper).
* ``range_time`` = T_r [s] >= 0: a speed-dependent social range; i sees j as if
  ``T_r max(0, v_i . e_ij)`` closer (``e_ij`` the direction from i to j): the required space grows
  with the speed (Seyfried et al. 2005; Chraibi, Seyfried & Schadschneider 2010); 0 = off (the paper).
* ``desired_speed_sd`` [m/s], ``radius_sd`` [m]: heterogeneous pedestrians. A scene draws each
  pedestrian's v_d and R (where not given per pedestrian) from normal distributions of mean
  ``desired_speed`` / ``radius`` and these standard deviations, truncated at
  :data:`TRUNCATION` standard deviations (:func:`draw_heterogeneous`); 0 = identical pedestrians.
* ``wall_A_factor``, ``wall_B_factor`` [-]: a wall's own social force, ``A_w exp((R_i - d_iW)/B_w)``
  with ``A_w = wall_A_factor A`` and ``B_w = wall_B_factor B`` (many calibrated SFMs give walls
  their own strength and range); 1, 1 = the pedestrians' A, B (the paper).
* ``fluctuation`` = sigma [m s^-3/2] >= 0, ``fluctuation_interval`` = Delta [s] > 0: a random force
  ``m xi_i`` on every pedestrian with a target (Helbing, Farkas & Vicsek 2000's fluctuation term),
  constant over each interval of Delta and drawn anew at its start, each component of ``xi_i``
  [m/s^2] of mean 0 and variance ``sigma^2/Delta`` (:func:`sfm_env.fluctuation.fluctuation_draws`):
  the velocity diffuses with ``sigma^2`` per unit time, a free walker's speed deviation reaches the
  variance ``sigma^2 tau/2`` per component for Delta << tau; 0 = off (the paper). Fixed global steps
  only (velocity Verlet or semi-implicit Euler).

Reduced numbers (paper appendix): ``𝒜 = A tau/(m v_d)``, ``𝒦 = k_t B tau/m``,
``𝒦c = k_n B tau/(m v_d)``. Exact dynamical similarity between two parameter sets needs
these three numbers *and* ``v_d tau / B`` and every length divided by ``B`` to be equal.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import functools

from .errors import InvalidParameter, UnknownOption, require_at_most, require_non_negative, require_positive

_POSITIVE = ("mass", "radius", "tau", "B", "cutoff", "wall_B_factor", "fluctuation_interval")
_NON_NEGATIVE = ("desired_speed", "A", "k_n", "k_t", "k_n2", "desired_speed_sd", "radius_sd", "anisotropy",
                 "wall_A_factor", "range_time", "fluctuation")
#: the per-pedestrian draws of ``desired_speed_sd`` / ``radius_sd`` are cut at this many standard deviations
TRUNCATION = 2.0
#: largest desired speed accepted [m/s] (10x the paper's largest v_d): beyond it nothing the model
#: describes is left, and speeds like 1e300 m/s would carry positions to 1e295 m without a word
MAX_DESIRED_SPEED = 100.0


@dataclass(frozen=True)
class SFMParams:
    """Social Force Model parameters (SI units); defaults are the paper's (Helbing 2000, m = 70 kg, R = 0.23 m)."""

    mass: float = 70.0  # pedestrian mass m [kg]
    radius: float = 0.23  # pedestrian radius R [m]
    tau: float = 0.5  # relaxation time tau [s]
    desired_speed: float = 1.0  # desired speed v_d [m/s]
    A: float = 2000.0  # social force intensity A [N]
    B: float = 0.08  # social force fall-off length B [m]
    k_n: float = 1.2e5  # body stiffness k_n [kg/s^2]
    k_t: float = 2.4e5  # sliding friction coefficient k_t [kg/(m s)]
    cutoff: float = 0.88  # interaction cut-off on centre distance ("privacy sphere") [m]
    k_n2: float = 0.0  # overlap-dependent body stiffness [kg/(m s^2)]: F_n = (k_n + k_n2 g) g, g the overlap [m]
    anisotropy: float = 1.0  # social-force anisotropy lambda [-] in [0, 1]: weight lambda + (1 - lambda)(1 + cos phi)/2 (1: isotropic)
    desired_speed_sd: float = 0.0  # standard deviation of the per-pedestrian desired speeds [m/s] (0: all v_d)
    radius_sd: float = 0.0  # standard deviation of the per-pedestrian radii [m] (0: all R)
    wall_A_factor: float = 1.0  # a wall's social strength A_w = wall_A_factor A [-] (1: the pedestrians' A)
    wall_B_factor: float = 1.0  # a wall's social range B_w = wall_B_factor B [-] (1: the pedestrians' B)
    range_time: float = 0.0  # speed-dependent social range T_r [s]: j seen T_r max(0, v_i . e_ij) closer (0: off)
    fluctuation: float = 0.0  # fluctuation strength sigma [m s^-3/2]: a random force m xi_i of variance sigma^2/Delta per component (0: off)
    fluctuation_interval: float = 0.1  # fluctuation interval Delta [s]: the random force is drawn anew every Delta

    def __post_init__(self) -> None:
        for name in _POSITIVE:
            object.__setattr__(self, name, require_positive(f"SFMParams.{name}", getattr(self, name)))
        for name in _NON_NEGATIVE:
            object.__setattr__(self, name, require_non_negative(f"SFMParams.{name}", getattr(self, name)))
        require_at_most("SFMParams.desired_speed", self.desired_speed, MAX_DESIRED_SPEED, "m/s",
                        "sfm_env.params.MAX_DESIRED_SPEED")
        if not 0.0 <= self.anisotropy <= 1.0:
            raise InvalidParameter(f"SFMParams.anisotropy (lambda) must be in [0, 1] (1: the isotropic social force), "
                                   f"got {self.anisotropy!r}")
        smallest = self.radius - TRUNCATION * self.radius_sd
        if smallest <= 0.0:
            raise InvalidParameter(f"SFMParams.radius_sd = {self.radius_sd!r} m draws radii down to radius - "
                                   f"{TRUNCATION:g} radius_sd = {smallest:g} m; it must stay positive")
        if self.desired_speed + TRUNCATION * self.desired_speed_sd > MAX_DESIRED_SPEED:
            raise InvalidParameter(f"SFMParams.desired_speed_sd = {self.desired_speed_sd!r} m/s draws desired speeds "
                                   f"above MAX_DESIRED_SPEED = {MAX_DESIRED_SPEED:g} m/s")
        largest = self.radius + TRUNCATION * self.radius_sd
        if self.cutoff <= 2.0 * largest and self.radius_sd > 0.0:
            raise InvalidParameter(f"SFMParams.cutoff = {self.cutoff!r} m must exceed the largest contact distance "
                                   f"2 (radius + {TRUNCATION:g} radius_sd) = {2 * largest:g} m")
        if self.cutoff <= 2.0 * self.radius:
            raise InvalidParameter(
                f"SFMParams.cutoff must exceed the contact distance 2*radius = {2 * self.radius:g} m, "
                f"got {self.cutoff!r} (valid range: ({2 * self.radius:g}, inf))")

    def replace(self, **changes) -> "SFMParams":
        """Return a copy with some fields changed (validated again)."""
        unknown = set(changes) - {f.name for f in dataclasses.fields(self)}
        if unknown:
            raise UnknownOption(f"SFMParams has no field(s) {sorted(unknown)}; "
                                f"fields are {[f.name for f in dataclasses.fields(self)]}")
        return dataclasses.replace(self, **changes)

    def reduced(self) -> dict[str, float]:
        """The paper's dimensionless numbers.

        ``A = A tau/(m v_d)``, ``K = k_t B tau/m``, ``K_c = k_n B tau/(m v_d)``
        (defaults: 14.3, 137, 68.6).
        """
        if self.desired_speed == 0.0:
            raise InvalidParameter("SFMParams.reduced() needs desired_speed > 0 (𝒜 and 𝒦c divide by v_d), got 0.0")
        return {
            "A": self.A * self.tau / (self.mass * self.desired_speed),
            "K": self.k_t * self.B * self.tau / self.mass,
            "K_c": self.k_n * self.B * self.tau / (self.mass * self.desired_speed),
        }

    @classmethod
    def validated(cls) -> "SFMParams":
        """The ``validated`` set (docs/validation.md; :mod:`sfm_env.validation.parameters`): fitted by
        CMA-ES on three Jülich corridor runs and the Wuppertal bottleneck, with the anisotropic social
        force, heterogeneous desired speeds, a wall social force of its own and the speed-dependent
        social range; validated at a physics step of
        :data:`sfm_env.validation.parameters.VALIDATED_DT` (velocity Verlet)."""
        from .validation.parameters import parameter_set

        return parameter_set("validated")

    @classmethod
    def from_reduced(cls, *, A: float, K: float, K_c: float, **fields) -> "SFMParams":
        """Parameters with the given reduced numbers; the other fields (m, tau, v_d, B, ...) from ``fields`` or defaults.

        Inverts ``A = A tau/(m v_d)``, ``K = k_t B tau/m``, ``K_c = k_n B tau/(m v_d)`` for
        the raw ``A``, ``k_t`` and ``k_n``.
        """
        for forbidden in ("k_n", "k_t"):
            if forbidden in fields:
                raise InvalidParameter(f"from_reduced() derives {forbidden} from the reduced numbers; do not pass it")
        base = cls(**fields)
        if base.desired_speed == 0.0:
            raise InvalidParameter("from_reduced() needs desired_speed > 0, got 0.0")
        A = require_non_negative("reduced A", A)
        K = require_non_negative("reduced K", K)
        K_c = require_non_negative("reduced K_c", K_c)
        m, tau, vd, B = base.mass, base.tau, base.desired_speed, base.B
        return base.replace(A=A * m * vd / tau, k_t=K * m / (B * tau), k_n=K_c * m * vd / (B * tau))


def draw_heterogeneous(params: SFMParams, n: int, seed) -> tuple:
    """``(radii [m] or None, desired_speeds [m/s] or None)`` for ``n`` pedestrians: each drawn from a
    normal distribution N(radius, radius_sd^2) resp. N(desired_speed, desired_speed_sd^2) truncated
    at ``TRUNCATION`` standard deviations (clipped), from the stream ``numpy.random.default_rng([seed,
    HETEROGENEITY_STREAM])`` (seed None: 0); None where the standard deviation is 0 (no draw, no
    random number used: the paper's scenes are unchanged)."""
    import numpy as np

    if params.radius_sd == 0.0 and params.desired_speed_sd == 0.0:
        return None, None
    rng = np.random.default_rng([0 if seed is None else int(seed), HETEROGENEITY_STREAM])
    draws = rng.standard_normal((2, n)).clip(-TRUNCATION, TRUNCATION)
    radii = params.radius + params.radius_sd * draws[0] if params.radius_sd > 0.0 else None
    speeds = params.desired_speed + params.desired_speed_sd * draws[1] if params.desired_speed_sd > 0.0 else None
    if speeds is not None:
        speeds = np.maximum(speeds, 0.0)
    return radii, speeds


#: the random stream of :func:`draw_heterogeneous` (apart from every scene's own streams)
HETEROGENEITY_STREAM = 0x5FD


def _reject_unknown_fields(init):
    """Wrap the dataclass ``__init__`` so that an unknown field is an :class:`UnknownOption` naming the fields."""
    names = [f.name for f in dataclasses.fields(SFMParams)]

    @functools.wraps(init)
    def checked(self, *args, **fields):
        unknown = sorted(set(fields) - set(names))
        if unknown or len(args) > len(names):
            raise UnknownOption(f"SFMParams has no field(s) {unknown or list(args[len(names):])}; fields are {names}")
        init(self, *args, **fields)

    return checked


SFMParams.__init__ = _reject_unknown_fields(SFMParams.__init__)


def require_params(params) -> SFMParams:
    """``params`` if it is an :class:`SFMParams`, the paper defaults for None, else :class:`InvalidParameter`."""
    if params is None:
        return SFMParams()
    if not isinstance(params, SFMParams):
        raise InvalidParameter(f"params must be an SFMParams (or None for the paper defaults), got {params!r}")
    return params


def field_descriptions() -> dict[str, str]:
    """Each :class:`SFMParams` field's description with its unit, as written beside it in the class
    (``k_n: float = 1.2e5  # body stiffness k_n [kg/s^2]``): one place for the CLI's help, the docs
    and the env's docstring."""
    import inspect
    import re

    found = {}
    for line in inspect.getsource(SFMParams).splitlines():
        match = re.match(r"\s+(\w+): float = [^#]+#\s*(.+)$", line)
        if match:
            found[match.group(1)] = match.group(2).strip()
    return {f.name: found.get(f.name, f.name) for f in dataclasses.fields(SFMParams)}
