"""The control step is written once (sfm_env.envs.control.ControlStep): both envs are faces of it.

Structural checks (they fail if a face grows its own copy of the sequence again) and the one
behaviour that only the shared step has: the same ControlStep class drives a batch of one
Simulator (the PettingZoo env) and a BatchedSimulator (the vector env).
"""
import inspect
import re

import numpy as np
import pettingzoo

import sfm_env
from sfm_env.envs import base, control
from sfm_env import vector

#: the calls that make up the step's sequence: only control.py may make them
SEQUENCE_CALLS = ("step_start(", ".outcome(", "task.observe(", "task.desire(", "merged_desire(", "background_actions(")


def code_of(obj) -> str:
    """Source without docstrings and comments."""
    source = inspect.getsource(obj)
    source = re.sub(r'"""(.|\n)*?"""', "", source)
    return "\n".join(line.split("#")[0] for line in source.splitlines())


def test_the_pettingzoo_step_is_an_adapter_of_at_most_30_lines():
    lines = [line for line in inspect.getsource(base.SFMParallelEnv.step).splitlines() if line.strip()]
    assert len(lines) <= 30, len(lines)
    assert "self.control.step(" in code_of(base.SFMParallelEnv.step)
    assert "control.step(" in code_of(vector.SFMVectorEnv.step)


def test_no_face_repeats_the_step_sequence():
    for module in (base, vector):
        source = code_of(module)
        for call in SEQUENCE_CALLS:
            assert call not in source, f"{module.__name__} calls {call!r}: the step sequence belongs to envs/control.py"
    source = code_of(control)
    for call in SEQUENCE_CALLS[:4]:
        assert call in source


def test_both_faces_run_the_same_control_step_class():
    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=9, max_cycles=5)
    vec = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=9, max_cycles=5)
    env.reset(seed=0)
    vec.reset(seed=0)
    assert type(env.control) is type(vec.control) is control.ControlStep
    assert isinstance(env.control.world, control.OneScene) and env.control.world.sim is env.sim
    assert vec.control.world is vec.batch
    # the PettingZoo env's episode state is the control step's (no second copy to drift)
    env.step({a: np.array([1.0, 0.0], np.float32) for a in env.agents})
    assert env.cycles == env.control.cycles[0] == 1
    assert env._alive is not None and np.shares_memory(env._alive, env.control.alive)


def test_step_crowd_is_the_same_step_without_learner_actions():
    env = sfm_env.envs.make("sfm_env/Bottleneck-v0", n_pedestrians=20, controlled=2, max_cycles=400)
    env.reset(seed=3)
    while env.agents:
        env.step({a: np.array([2.0, 0.0], np.float32) for a in env.agents})
    inside = int(env._alive.sum())
    cycles = env.cycles
    assert env.step_crowd() and env.cycles == cycles + 1
    assert env._alive.sum() <= inside
