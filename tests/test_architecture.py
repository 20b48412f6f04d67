"""The kernels' shape rules (issue #27): no compiled function takes more than
:data:`MAX_PARAMETERS` parameters (state travels as the records of ``kernels/state.py``), the
batch's field lists are derived from that module, and one module chooses serial or parallel."""
from __future__ import annotations

import importlib
import inspect
import pkgutil
from collections import namedtuple
from pathlib import Path

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import sfm_env
from sfm_env import simulator, vector
from sfm_env.kernels import state

#: the most parameters a compiled function may take
MAX_PARAMETERS = 10
KERNELS = Path(sfm_env.__file__).parent / "kernels"


def compiled_functions() -> dict[str, CPUDispatcher]:
    """Every numba dispatcher defined in the package, by qualified name (every module imported)."""
    found = {}
    for info in pkgutil.walk_packages(sfm_env.__path__, "sfm_env."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == module.__name__:
                found[f"{module.__name__}.{name}"] = obj
    return found


def test_no_compiled_function_takes_more_than_ten_parameters():
    functions = compiled_functions()
    assert len(functions) > 100  # the walk found the kernels
    counts = {name: len(inspect.signature(f.py_func).parameters) for name, f in functions.items()}
    assert "sfm_env.kernels.time_loop.advance" in counts and "sfm_env.vector.advance_batch" in counts
    too_many = {name: n for name, n in counts.items() if n > MAX_PARAMETERS}
    assert not too_many, f"more than {MAX_PARAMETERS} parameters (group them into a record): {too_many}"


def test_per_pedestrian_fields_come_from_the_records():
    assert simulator.PER_PEDESTRIAN_STATE is state.PER_PEDESTRIAN_STATE
    for record, cls in state.RECORDS.items():
        shared = set(state.SHARED_FIELDS.get(record, ()))
        values = set(state.SCENE_VALUES.get(record, ()))
        assert shared | values <= set(cls._fields), record  # no stale name
        assert state.per_pedestrian_fields(record) == tuple(f for f in cls._fields if f not in shared | values)
    sim = sfm_env.Simulator(sfm_env.scenarios.bottleneck(n_pedestrians=12, seed=0))
    arrays = sim.per_pedestrian_arrays()
    assert set(arrays) == {f"{r}.{f}" for r, fields in state.PER_PEDESTRIAN_STATE.items() for f in fields}
    assert "bodies.x" in arrays and "desire.mode" not in arrays and "exits.segments" not in arrays


def test_a_new_field_is_stacked_without_touching_the_batch(monkeypatch):
    grown = namedtuple("Bodies", state.Bodies._fields + ("charge",))
    monkeypatch.setitem(state.RECORDS, "bodies", grown)
    assert state.per_pedestrian_fields("bodies")[-1] == "charge"
    assert "def scene_of_impl" in state._scene_of_source() and "stacked.bodies.charge[b]" in state._scene_of_source()


def test_the_batch_lists_no_fields():
    """vector.py builds no record: the per-scene slices come from state.scene_of."""
    source = inspect.getsource(vector)
    for cls in state.RECORDS.values():
        assert f"{cls.__name__}(" not in source, cls.__name__


def test_a_scene_of_the_stacked_state_is_the_scene():
    sims = [sfm_env.Simulator(sfm_env.scenarios.bottleneck(n_pedestrians=12, seed=seed)) for seed in (0, 1)]
    sims[1].set_desire(speed=np.full(12, 0.5), heading=np.full(12, 0.1), mode="relative")
    stacked = state.stacked_state([sim.state for sim in sims])
    for b, sim in enumerate(sims):
        one = state.slice_scene(stacked, b)
        for record in state.RECORDS:
            for name, got, want in zip(state.RECORDS[record]._fields, getattr(one, record), getattr(sim.state, record)):
                assert np.array_equal(got, want), f"scene {b}: {record}.{name}"


@pytest.mark.parametrize("path", sorted(p.name for p in KERNELS.glob("*.py")))
def test_one_module_chooses_serial_or_parallel(path):
    """Only force_pass.py imports the parallel kernels (docs/architecture.md)."""
    if path in ("force_pass.py", "parallel.py"):
        return
    source = (KERNELS / path).read_text()
    assert "from .parallel import" not in source
