"""The RL benchmark's tasks and its scoring (docs/benchmark.md): named env settings and the
held-out evaluation every policy gets.

A task is a set of keyword arguments of ``sfm_env/Bottleneck-v0``; the evaluation runs a policy
on ``EVAL_SEEDS`` (never used in training: training episodes take seeds 0, 1, 2, ...) with the
task's own start, and reports the evacuation time (80 % out) per seed.

* ``stiff``: the paper's bottleneck, 225 pedestrians, k_n = 1.2e5 N/m (the paper's default), v_d = 4
  m/s - inside its faster-is-slower regime (t_e 50.8 s at v_d = 4 against 38.5 s at 2 m/s), at the
  validated physics step of that region (1 ms); jittered starts (the positions change with the
  seed).
* ``soft``: the same with k_n = 0 (the strongest faster-is-slower of the paper: t_e ~108 s at
  v_d = 4 against ~48 s at 1.5 m/s), at the paper's 1e-4 s (no larger step validated there).
"""
from __future__ import annotations

import numpy as np

import sfm_env

ENV_ID = "sfm_env/Bottleneck-v0"
TASKS = {
    "stiff": dict(n_pedestrians=225, desired_speed=4.0, k_n=1.2e5, start="jittered", max_cycles=1500),
    "soft": dict(n_pedestrians=225, desired_speed=4.0, k_n=0.0, start="jittered", max_cycles=3000),
}
#: held-out evaluation seeds (training consumes 0, 1, 2, ... one per episode)
EVAL_SEEDS = tuple(range(1_000_000, 1_000_010))


def task_kwargs(task: str, **overrides) -> dict:
    if task not in TASKS:
        raise SystemExit(f"unknown task {task!r}; tasks: {sorted(TASKS)}")
    return {**TASKS[task], **overrides}


def score(policy, task: str, *, seeds=None, **overrides) -> dict:
    """Evacuation times [s] of ``policy`` on the task's held-out seeds (``seeds``: default ``EVAL_SEEDS``):
    ``{"mean", "std", "sem", "times"}``
    (``std``: the sample standard deviation over the seeds; ``sem = std / sqrt(n)``)."""
    seeds = EVAL_SEEDS if seeds is None else seeds
    result = sfm_env.evaluate(policy, ENV_ID, seeds=list(seeds), **task_kwargs(task, **overrides))
    times = np.asarray(result.evacuation_times, float)
    std = float(times.std(ddof=1)) if len(times) > 1 else 0.0
    return {"mean": float(times.mean()), "std": std, "sem": std / np.sqrt(len(times)), "times": times.round(3).tolist()}
