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

Any other search's result can be run by the path of its record instead of a name: a JSON file with
a ``"candidate"`` (a point of a :mod:`.calibration` space) and its ``"fit_runs"``, as every search's
``best.json`` (docs/validation/<search>/) and ``validated.json`` are, e.g. ``sfm-env validate
uo-180-180-120 --parameters validated docs/validation/cma-fluctuation/best.json``; it runs at the
searches' step :data:`.calibration.DT` with its candidate's scene options, as the search ran it.
"""
from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

from ..errors import InvalidParameter, UnknownOption
from ..params import SFMParams

FREE_FLOW_RUN = "uo-050-180-180"
FREE_FLOW_SPEED = 1.34  # [m/s] (1.09 as PedPy's plain frame mean, which counts empty frames as 0)
CALIBRATION_RUNS = ("uo-050-180-180", "uo-180-180-070")
#: the fit's result (baselines/calibrate_validation.py; docs/validation.md gives its command and objective)
CALIBRATED = {"desired_speed": 1.123, "tau": 0.506, "A": 809.0, "B": 0.0601}
#: the ``validated`` set as a point of :data:`.calibration.SPACE`, with its fit runs, cost and errors
#: (``validated.json``: written by ``baselines/calibrate_validated.py --publish`` from a search's best.json,
#: today docs/validation/cma-refit/)
VALIDATED_RECORD = json.loads((resources.files("sfm_env.validation") / "validated.json").read_text())
VALIDATED = VALIDATED_RECORD["candidate"]
VALIDATED_FIT_RUNS = tuple(VALIDATED_RECORD["fit_runs"])
#: the validated set's physics step [s] (velocity Verlet; the fit's, docs/accuracy.md: 1 ms is inside the noise)
VALIDATED_DT = 1e-3
PARAMETER_SETS = ("paper", "calibrated", "validated")


def search_record(path) -> dict:
    """The record of a search's result at ``path`` (a JSON file with ``"candidate"``, a point of a
    :mod:`.calibration` space, and ``"fit_runs"``: a search's ``best.json``, ``validated.json``); a
    missing or unreadable file, one without those keys, a candidate lacking a coordinate of
    :data:`.calibration.SPACE` or with one no space has, or values :class:`SFMParams` refuses, raise
    :class:`InvalidParameter` naming it."""
    from .calibration import SPACE, SPACES, candidate_params

    path = Path(path)
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise InvalidParameter(f"parameters {str(path)!r}: not a readable JSON record of a search ({error}); "
                               f"give a set's name {list(PARAMETER_SETS)} or a search's best.json") from error
    if not isinstance(record, dict) or not isinstance(record.get("candidate"), dict) or "fit_runs" not in record:
        raise InvalidParameter(f"parameters {str(path)!r}: a search's record needs 'candidate' (an object) and "
                               f"'fit_runs', as docs/validation/<search>/best.json has")
    known = {name for space in SPACES.values() for name, *_ in space}
    unknown = sorted(set(record["candidate"]) - known)
    if unknown:
        raise InvalidParameter(f"parameters {str(path)!r}: unknown coordinates {unknown}; known: {sorted(known)}")
    missing = [name for name, *_ in SPACE if name not in record["candidate"]]
    if missing:
        raise InvalidParameter(f"parameters {str(path)!r}: the candidate lacks the coordinates {missing}")
    candidate_params(record["candidate"])  # its values checked once, here
    return record


def _record(name: str) -> dict | None:
    """The record behind set ``name``: the package's for ``"validated"``, the file's for the path of a
    search's record, None for the paper's and the calibrated set; an unknown non-path name raises."""
    if name == "validated":
        return VALIDATED_RECORD
    if name in PARAMETER_SETS:
        return None
    if not str(name).endswith(".json"):
        raise UnknownOption(f"unknown parameter set {name!r}; choose one of {list(PARAMETER_SETS)} "
                            f"or give the path of a search's record (a .json file)")
    return search_record(name)


def parameter_set(name: str) -> SFMParams:
    """``"paper"``, ``"calibrated"``, ``"validated"`` or the path of a search's record (see the module
    docstring)."""
    record = _record(name)
    if record is not None:
        from .calibration import candidate_params

        return candidate_params(record["candidate"])
    return SFMParams(desired_speed=FREE_FLOW_SPEED) if name == "paper" else SFMParams(**CALIBRATED)


def physics_step(name: str) -> float | str:
    """The step a set is validated at: ``"auto"`` (:data:`.predict.DT`) for paper and calibrated,
    :data:`VALIDATED_DT`; a search's record the searches' :data:`.calibration.DT`."""
    if _record(name) is None:
        return "auto"
    if name == "validated":
        return VALIDATED_DT
    from .calibration import DT

    return DT


def scene_options(name: str, experiment_name: str) -> dict:
    """The scene options set ``name`` is validated with on experiment ``experiment_name``: a fitted
    ``opening_depth`` (the jambs of the corridor's openings) where the set's record has one, on the
    Jülich corridors only (the bottleneck's passage is the data's geometry). The published sets have
    none (thin walls: docs/validation.md, "The openings' jambs"), so this is ``{}`` for them today."""
    from .calibration import candidate_scene_options
    from .experiments import experiment

    record = _record(name)
    exp = experiment(experiment_name)
    return {} if record is None else candidate_scene_options(record["candidate"], exp)


def fit_runs(name: str) -> tuple:
    """The runs a set (or a search's record) was fitted on (never report them as a test): none for the paper's."""
    record = _record(name)
    if record is not None:
        return tuple(record["fit_runs"])
    return () if name == "paper" else CALIBRATION_RUNS
