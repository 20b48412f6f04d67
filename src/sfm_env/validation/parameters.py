"""The three parameter sets the model is validated with (docs/validation.md).

* ``"paper"``: the paper's parameters (:class:`~sfm_env.SFMParams` defaults: m = 70 kg, R = 0.23 m,
  tau = 0.5 s, A = 2000 N, B = 0.08 m, k_n = 1.2e5 kg/s^2, k_t = 2.4e5 kg/(m s)) with the desired
  speed set to the experiments' free-flow speed: :data:`FREE_FLOW_SPEED`, the mean speed in the
  measurement area of the lowest-density run, :data:`FREE_FLOW_RUN`, over the frames with someone
  inside (measured, not fitted; a test recomputes it; :func:`.analysis.analyse`).
* ``"calibrated"``: v_d, tau, A and B fitted by ``baselines/calibrate_validation.py`` on the runs
  :data:`CALIBRATION_RUNS` only (the other runs are the test); body force and friction stay the paper's.
* ``"validated"``: the CMA-ES fit of :mod:`.calibration` (reduced numbers, anisotropy lambda, body
  radius, mean desired speed, the walls' own social strength and range, the speed-dependent social
  range T_r; desired speeds spread by 13 %) on :data:`VALIDATED_FIT_RUNS` only,
  run at its physics step :data:`VALIDATED_DT` (velocity Verlet); ``SFMParams.validated()``.
"""
from __future__ import annotations

import json
from importlib import resources

from ..errors import UnknownOption
from ..params import SFMParams

FREE_FLOW_RUN = "uo-050-180-180"
FREE_FLOW_SPEED = 1.34  # [m/s] (1.09 as PedPy's plain frame mean, which counts empty frames as 0)
CALIBRATION_RUNS = ("uo-050-180-180", "uo-180-180-070")
#: the fit's result (baselines/calibrate_validation.py; docs/validation.md gives its command and objective)
CALIBRATED = {"desired_speed": 1.123, "tau": 0.506, "A": 809.0, "B": 0.0601}
#: the ``validated`` set as a point of :data:`.calibration.SPACE`, with its fit runs, cost and errors
#: (``validated.json``: written by ``baselines/calibrate_validated.py --publish`` from a search's best.json,
#: today docs/validation/cma-range/)
VALIDATED_RECORD = json.loads((resources.files("sfm_env.validation") / "validated.json").read_text())
VALIDATED = VALIDATED_RECORD["candidate"]
VALIDATED_FIT_RUNS = tuple(VALIDATED_RECORD["fit_runs"])
#: the validated set's physics step [s] (velocity Verlet; the fit's, docs/accuracy.md: 1 ms is inside the noise)
VALIDATED_DT = 1e-3
PARAMETER_SETS = ("paper", "calibrated", "validated")


def parameter_set(name: str) -> SFMParams:
    """``"paper"``, ``"calibrated"`` or ``"validated"`` (see the module docstring)."""
    if name == "paper":
        return SFMParams(desired_speed=FREE_FLOW_SPEED)
    if name == "calibrated":
        return SFMParams(**CALIBRATED)
    if name == "validated":
        from .calibration import candidate_params

        return candidate_params(VALIDATED)
    raise UnknownOption(f"unknown parameter set {name!r}; choose one of {list(PARAMETER_SETS)}")


def physics_step(name: str) -> float | str:
    """The step a set is validated at: ``"auto"`` (:data:`.predict.DT`) for paper and calibrated, :data:`VALIDATED_DT`."""
    parameter_set(name)
    return VALIDATED_DT if name == "validated" else "auto"


def scene_options(name: str, experiment_name: str) -> dict:
    """The scene options set ``name`` is validated with on experiment ``experiment_name``: a fitted
    ``opening_depth`` (the jambs of the corridor's openings) where the set's record has one, on the
    Jülich corridors only (the bottleneck's passage is the data's geometry). The published sets have
    none (thin walls: docs/validation.md, "The openings' jambs"), so this is ``{}`` for them today."""
    parameter_set(name)
    from .calibration import candidate_scene_options
    from .experiments import experiment

    return candidate_scene_options(VALIDATED, experiment(experiment_name)) if name == "validated" else {}


def fit_runs(name: str) -> tuple:
    """The runs a set was fitted on (never report them as a test): none for the paper's."""
    parameter_set(name)
    return {"paper": (), "calibrated": CALIBRATION_RUNS, "validated": VALIDATED_FIT_RUNS}[name]
