"""Loading a script of baselines/ as a module in the tests (its helpers, _common, live beside it)."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

BASELINES = Path(__file__).resolve().parents[1] / "baselines"


def load_baseline(name: str):
    """baselines/<name>.py as a fresh module."""
    if str(BASELINES) not in sys.path:
        sys.path.insert(0, str(BASELINES))
    spec = importlib.util.spec_from_file_location(name, BASELINES / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
