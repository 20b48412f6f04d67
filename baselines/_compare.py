"""Shared plumbing of the people-against-model diagnostics (``neighbour_distances.py``, ``corridor_feed.py``):
their command line and the model variants each run is simulated with."""
from __future__ import annotations

import argparse
from pathlib import Path

from sfm_env.validation.predict import resolve_set

FIT_CORRIDORS = ("uo-180-180-180", "uo-180-180-070")


def comparison_parser(description: str) -> argparse.ArgumentParser:
    """``--runs`` (default: two fit runs), ``--sets``, ``--parameters NAME=VALUE``, ``--seeds``, ``--out``."""
    parser = argparse.ArgumentParser(description=description, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--runs", nargs="+", default=list(FIT_CORRIDORS))
    parser.add_argument("--sets", nargs="+", default=["validated"])
    parser.add_argument("--parameters", nargs="*", default=[], metavar="NAME=VALUE",
                        help="adds a row of the first set with these SFMParams fields changed")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--out", type=Path, default=None)
    return parser


def parse_changes(items) -> dict:
    """{field: float} of ``NAME=VALUE`` items."""
    changes = {}
    for item in items:
        name, _, value = item.partition("=")
        changes[name] = float(value)
    return changes


def model_variants(name: str, args):
    """``(label, params, dt, scene_options)`` for run ``name``: each of ``args.sets``, then the first set with
    ``args.parameters`` changed (when any)."""
    changes = parse_changes(args.parameters)
    variants = [(s, {}) for s in args.sets] + ([(args.sets[0], changes)] if changes else [])
    for set_name, change in variants:
        params, dt, options = resolve_set(name, set_name, None, None)
        params = params.replace(**change) if change else params
        yield set_name + "".join(f", {k} = {v:g}" for k, v in change.items()), params, dt, options
