"""``sfm-env validate NAME [NAME ...] [--json]``: predict laboratory experiments and compare.

For each name (any ``uo-<entrance>-180-<exit>`` of the Jülich corridor series, or the Wuppertal
bottleneck ``040_c_56_h-``) the experiment's scene is simulated for ``--seeds`` with each
``--parameters`` set (a name, or the path of a search's record) and analysed with PedPy (:mod:`sfm_env.validation.analysis`); the measured
values are printed beside the prediction when the package holds the run's trajectories.
``--json``: one JSON object per line with the keys ``name``, ``parameters``, ``density``
[1/m^2], ``speed`` [m/s], ``flow`` [1/(m s)] and ``measured`` (null, or an object with the same
keys), plus ``sd``, ``error``, ``flow_rate`` [1/s], ``time_gaps`` [s] (bottleneck) and ``runs``.
"""
from __future__ import annotations

import json
import math

from .parameters import PARAMETER_SETS, parameter_set
from .predict import validate
from .experiments import experiment


def add_validate_arguments(parser) -> None:
    parser.add_argument("names", nargs="+", metavar="NAME",
                        help="experiments: uo-<entrance>-180-<exit> (widths in cm, e.g. uo-050-180-180) or 040_c_56_h-")
    parser.add_argument("--parameters", nargs="+", type=_parameter_set, default=list(PARAMETER_SETS), metavar="SET",
                        help=f"parameter sets (docs/validation.md): {', '.join(PARAMETER_SETS)} (the paper's with the "
                             "free-flow v_d, the calibrated one, the validated one; each at its own physics step), or "
                             "the path of a search's record, e.g. docs/validation/cma-fluctuation/best.json (at the "
                             "searches' 1 ms step)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2], help="seeds of the simulated runs")
    parser.add_argument("--json", action="store_true", help="one JSON object per experiment and parameter set")


def _parameter_set(text: str) -> str:
    """``--parameters``' type: a set's name or a readable search record, checked before anything runs."""
    import argparse

    from ..errors import InvalidParameter

    try:
        parameter_set(text)
    except InvalidParameter as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    return text


def _number(value, digits=3) -> str:
    return "-" if value is None or (isinstance(value, float) and not math.isfinite(value)) else f"{value:.{digits}f}"


def json_safe(value):
    """``value`` with every non-finite float replaced by None (JSON has no NaN), recursively."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def run_validate(args) -> list[dict]:
    for name in args.names:  # every name checked before anything runs
        experiment(name)
    results = []
    for name in args.names:
        for set_name in args.parameters:
            result = validate(name, set_name, seeds=args.seeds)  # the set's own step and scene options
            result = {"name": name, "parameters": set_name, **{k: v for k, v in result.items() if k != "name"}}
            results.append(result)
            if args.json:
                print(json.dumps(json_safe(result)), flush=True)
            else:
                print(_line(result), flush=True)
    return results


def _line(result: dict) -> str:
    m = result["measured"]
    parts = [f"{result['name']:16s} {result['parameters']:10s}"]
    for key, unit in (("density", "1/m^2"), ("speed", "m/s"), ("flow", "1/(m s)")):
        text = f"{key} {_number(result[key])}"
        if m is not None:
            error = result["error"][key]
            text += f" (measured {_number(m[key])}, " + ("-" if not math.isfinite(error) else f"{100 * error:+.1f} %") + ")"
        parts.append(text + f" {unit}")
    if "time_gaps" in result:
        parts.append(f"door flow {_number(result['flow_rate'], 2)} 1/s"
                     + (f" (measured {_number(m['flow_rate'], 2)})" if m is not None else ""))
        parts.append(f"time gap median {_number(result['time_gaps']['median'], 2)} s"
                     + (f" (measured {_number(m['time_gaps']['median'], 2)} s)" if m is not None else ""))
    if result["clogged"]:
        parts.append(f"clogged in {result['clogged']} of {len(result['seeds'])} runs")
    return "  ".join(parts)
