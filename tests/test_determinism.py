"""Same seed, same numbers, on every machine (docs/architecture.md, "Determinism").

Golden values: the README's evacuation time and a few other numbers users are told about,
asserted exactly, and the SHA-256 of the full state after the short runs of
:mod:`determinism_runs` (positions and velocities to the last bit). They were computed on this
project's development machine (AMD EPYC, AVX2 + FMA); CI runs them on whatever machine it gets,
so a pass there is the cross-machine check. The compile-target test shows the same on one machine:
the kernels compiled for the host, for ``haswell`` (AVX2 + FMA) and for ``generic`` x86-64 (SSE2,
no FMA: the C library's correctly rounded ``fma``) give the same bits.

A golden value moves only when the physics or the arithmetic of a step changes on purpose: then
recompute them (``python tests/determinism_runs.py``, the numbers below) and say so in the commit.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sfm_env
from sfm_env import SFMParams, Simulator, scenarios

import determinism_runs

HERE = Path(__file__).resolve().parent

#: the README's main job: ``sfm-env run bottleneck --desired-speed 4 --seed 0`` [s]
README_EVACUATION_TIME = 53.498800000652444
GOLDEN_DIGESTS = {
    "bottleneck": "6cb3d6953d24be8401dd27e55e715d61fe91ae3c0ab93c56d055503dfbd372b4",
    "corridor": "eb33b72fd3d1c746b6eb1f4290c49d60531c7e51de9a1d0e2c2e6991e0e1cd8f",
    "adaptive": "6ad700bd611fda147c407bfa95b1e66f058083864658b83305f4b763f673a551",
    "vector": "db422d497986544ca7df49a1a656c32e5896ce178edff6b6db4e2a7601a7d417",
    "relative": "8afe6f139f00c5a9b83df49d404a85d5eda5ce4d3c97bec24edd86124a39a207",
}


def test_the_readme_evacuation_time_is_the_golden_one():
    sim = Simulator(scenarios.bottleneck(params=SFMParams(desired_speed=4.0), seed=0), dt=1e-4)
    assert sim.run_until_evacuated(fraction=0.8) == README_EVACUATION_TIME
    readme = (HERE.parent / "README.md").read_text()
    assert f"{README_EVACUATION_TIME:.4f}" in readme  # the number the README states


@pytest.mark.parametrize("name", sorted(GOLDEN_DIGESTS))
def test_short_runs_end_in_the_golden_state(name):
    assert determinism_runs.RUNS[name]() == GOLDEN_DIGESTS[name]


def test_a_corridors_mean_speed_after_one_second_is_the_golden_one():
    sim = Simulator(scenarios.corridor(params=SFMParams(), density=7.0, seed=0), dt=1e-4)
    sim.run(1.0)
    assert float(sim.velocities[:, 0].mean()) == 0.7045718248766636


def test_one_pettingzoo_episode_and_one_evaluation_are_the_golden_ones():
    import pettingzoo

    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=30, desired_speed=2.0, max_cycles=400,
                          dt=determinism_runs.GOLDEN_ENV_DT)
    observations, _ = env.reset(seed=0)
    policy = sfm_env.policies.DesireForcePolicy()
    total = 0.0
    while env.agents:
        observations, rewards, _, _, _ = env.step(policy(observations))
        total += sum(rewards.values())
    assert total == -243.9949999999928
    result = sfm_env.evaluate(policy, "sfm_env/Bottleneck-v0", seeds=[0], n_pedestrians=30, desired_speed=2.0,
                              dt=determinism_runs.GOLDEN_ENV_DT)
    assert result.evacuation_times == [11.552999999999036]


def test_one_make_vec_episode_is_the_golden_one():
    env = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=30, desired_speed=2.0, max_cycles=400,
                           seed=0, dt=determinism_runs.GOLDEN_ENV_DT)
    env.reset(seed=0)
    actions = np.tile([2.0, 0.0], (env.num_envs, 1)).astype(np.float32)
    returns = np.zeros(env.num_envs)
    done = np.zeros(env.num_envs, bool)
    while not done.all():
        _, rewards, terminated, truncated, _ = env.step(actions)
        returns += np.where(done, 0.0, rewards)
        done |= terminated | truncated
    assert float(returns.sum()) == -493.4840072989464


def _fingerprints_compiled_for(target: str, names, cache: Path) -> dict[str, str]:
    """The runs' digests from a fresh interpreter whose kernels are compiled for ``target`` into
    their own cache folder."""
    env = dict(os.environ, NUMBA_CPU_NAME=target, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, str(HERE / "determinism_runs.py"), *names], env=env, capture_output=True,
                         text=True, check=True, timeout=900).stdout
    return json.loads(out.strip().splitlines()[-1])


def test_kernels_compiled_for_generic_x86_64_give_the_hosts_bits(tmp_path):
    """The short version (one compile, ~70 s): the README's scene compiled for the oldest x86-64
    (SSE2, no AVX, no FMA: fused multiply-adds in the C library) against this machine's own."""
    host = {"bottleneck": determinism_runs.bottleneck_run()}
    assert _fingerprints_compiled_for("generic", ["bottleneck"], tmp_path / "generic") == host


@pytest.mark.slow
@pytest.mark.parametrize("target", ["haswell", "generic"])
def test_every_run_compiled_for_another_target_gives_the_hosts_bits(target, tmp_path):
    host = determinism_runs.fingerprints(determinism_runs.RUNS)
    assert _fingerprints_compiled_for(target, list(determinism_runs.RUNS), tmp_path / target) == host
