"""Named RL tasks: an environment, its settings, an episode length and three disjoint seed sets.

    >>> import sfm_env
    >>> task = sfm_env.tasks.get_task("stiff")
    >>> vec = sfm_env.make_vec(task="stiff", num_envs=4, action_mode="residual", reward="shared")
    >>> env = sfm_env.envs.make(task="guides")                     # 10 learners in a 225 crowd
    >>> task.score(sfm_env.policies.ConstantSpeedPolicy(2.0), seeds=task.validation_seeds[:2])

A task is scored by the **evacuation time** t_e [s] of its whole crowd (the time the
``ceil(fraction N)``-th pedestrian crossed the exit, learners and background alike) on a seed
set. Seeds: **train** episodes take ``train_seeds`` (0, 1, 2, ..., what ``make_vec`` and the PettingZoo
env use by default), hyper-parameters and model selection use ``validation_seeds``, the numbers
reported in docs/benchmark.md use ``test_seeds`` (never trained or selected on). The three sets are
disjoint (a test checks it).

Tasks (:data:`TASKS`; ``sfm-env evaluate --task NAME``):

* ``stiff``: the paper's bottleneck (``sfm_env/Bottleneck-v0``: 20 m x 20 m room, 0.92 m door),
  225 pedestrians, k_n = 1.2e5 N/m (the paper's default), v_d = 4 m/s - inside its faster-is-slower
  regime - with the ``split_implicit`` integrator at its step validated for that region and desired
  speeds up to 9 m/s (10 ms; the agents' top speed is 8 m/s; velocity Verlet needs 1 ms there - 2 ms
  blows up once the agents ask for 5 m/s or more -, docs/accuracy.md "Larger steps for the RL tasks");
  jittered starts (the positions change with the seed); at most 150 s.
* ``soft``: the same with k_n = 0 (the strongest faster-is-slower of the paper), with the
  ``split_implicit`` integrator (exact desire, backward-Euler friction) at its step validated for
  k_n = 0 and desired speeds up to 10 m/s (2 ms; the agents' top speed is 8 m/s; velocity Verlet
  needs 0.5 ms there, docs/accuracy.md "Larger steps for the RL tasks"); at most 300 s.
* ``column``: ``stiff`` with a round column (0.8 m diameter, centred 1.5 m before the door:
  ``sfm_env/BottleneckColumn-v0``), the obstacle the paper puts in front of the exit; velocity Verlet at
  1 ms (no split_implicit step validated for this scene); at most 150 s.
* ``guides``: ``stiff`` with ``controlled=10``: 10 learners (chosen from each episode's seed) in a
  crowd of 225 driven by the plain SFM, rewarded with the crowd's time inside (``reward="shared"``):
  the learners' job is to get everyone out sooner; at most 150 s.
* ``wuppertal``: the Wuppertal bottleneck experiment 040_c_56_h- (``sfm_env/WuppertalBottleneck-v0``:
  a 5.6 m wide room, a 0.5 m wide, 1 m long bottleneck, 75 pedestrians; docs/validation.md) with the
  validation's ``"paper"`` parameter set: the paper's parameters at the experiment's measured
  free-flow speed v_d = 1.34 m/s (``sfm_env.validation.parameters.FREE_FLOW_SPEED``; the
  ``"calibrated"`` set clogs the 0.5 m passage after 2-4 pedestrians, docs/validation.md); seeded
  random starts in the experiment's start area; the paper's 1e-4 s (no larger step validated for
  this scene); at most 150 s. The plain SFM forms a social arch at the passage after 72-73 of the 75
  (the validation's seeds 0-2 at v_d = 1.34 m/s; 63-70 at the earlier 1.09 m/s; docs/validation.md,
  "Narrow openings clog for good"): the 80 % (60) are usually out before, and a seed whose crowd
  clogs earlier scores ``inf``; un-clogging is the learners' opportunity.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .errors import InvalidParameter, UnknownOption
from .validation.parameters import FREE_FLOW_SPEED

#: the control interval [s] the tasks' ``max_time`` is counted in unless a task or an override sets one
DEFAULT_CONTROL_INTERVAL = 0.1
#: training episodes: seeds 0, 1, 2, ... (the envs' defaults), far below the other two sets
TRAIN_SEEDS = range(0, 500_000)
#: model and hyper-parameter selection
VALIDATION_SEEDS = tuple(range(500_000, 500_010))
#: the held-out seeds of docs/benchmark.md (the same as the benchmark has always used)
TEST_SEEDS = tuple(range(1_000_000, 1_000_010))
SEED_SETS = ("train", "validation", "test")


@dataclass(frozen=True)
class BenchmarkTask:
    """One named task: ``env_id`` with ``env_kwargs`` (its keyword arguments, ``max_cycles`` excepted),
    episodes of at most ``max_time`` [s] of simulated time, the seed sets, and the evacuated
    ``fraction`` that defines the score t_e."""

    name: str
    env_id: str
    env_kwargs: Mapping = field(repr=False)
    max_time: float
    description: str = field(default="", repr=False)
    train_seeds: range = TRAIN_SEEDS
    validation_seeds: tuple = VALIDATION_SEEDS
    test_seeds: tuple = TEST_SEEDS
    fraction: float = 0.8

    def kwargs(self, **overrides) -> dict:
        """The env's keyword arguments with ``overrides`` on top; ``max_cycles`` is ``max_time`` over the
        control interval unless given."""
        merged = {**self.env_kwargs, **overrides}
        if "max_cycles" not in merged:
            interval = float(merged.get("control_interval", DEFAULT_CONTROL_INTERVAL))
            merged["max_cycles"] = max(1, int(math.ceil(self.max_time / interval - 1e-9)))
        return merged

    def resolve(self, env_id: str | None, overrides: dict) -> tuple[str, dict]:
        """``(env id, keyword arguments)`` of a constructor called with ``task=`` this task, ``env_id``
        (None or the task's own; another id is an :class:`InvalidParameter`) and ``overrides``."""
        if env_id is not None and env_id != self.env_id:
            raise InvalidParameter(f"task {self.name!r} runs on {self.env_id!r}, got env id {env_id!r} as well; "
                                   f"give one of the two")
        return self.env_id, self.kwargs(**overrides)

    def seeds(self, which) -> list[int]:
        """A seed set by name (``"validation"``, ``"test"``; ``"train"`` is far too long to score: its
        first 10) or the given seeds themselves."""
        if isinstance(which, str):
            if which not in SEED_SETS:
                raise InvalidParameter(f"seed set must be one of {SEED_SETS} or a list of seeds, got {which!r}")
            chosen = {"train": self.train_seeds[:10], "validation": self.validation_seeds, "test": self.test_seeds}
            return list(chosen[which])
        return list(which)

    def make_env(self, **overrides):
        """The task's PettingZoo env (``sfm_env.envs.make(task=name, **overrides)``)."""
        from .envs import make

        return make(task=self.name, **overrides)

    def make_vec(self, num_envs: int = 1, **overrides):
        """The task's batched env (``sfm_env.make_vec(task=name, num_envs=..., **overrides)``)."""
        from .vector import make_vec

        return make_vec(task=self.name, num_envs=num_envs, **overrides)

    def evaluate(self, policy, *, seeds="test", **overrides):
        """:func:`sfm_env.evaluate` of ``policy`` on this task's ``seeds`` (a set's name or seeds)."""
        from .evaluation import evaluate

        return evaluate(policy, task=self.name, seeds=self.seeds(seeds), fraction=self.fraction, **overrides)

    def score(self, policy, *, seeds="test", **overrides) -> dict:
        """Evacuation times [s] of ``policy`` on ``seeds``: ``{"mean", "std", "sem", "times", "reached"}``
        (``std`` the sample standard deviation over the seeds, ``sem = std / sqrt(n)``; times rounded
        to 1 ms; ``reached``: the seeds whose crowd got the fraction out within ``max_time`` - the others
        score ``inf``, and so do the mean and std)."""
        result = self.evaluate(policy, seeds=seeds, **overrides)
        times = np.asarray(result.evacuation_times, float)
        std = result.sample_std
        return {"mean": float(times.mean()), "std": std, "sem": std / math.sqrt(len(times)),
                "times": times.round(3).tolist(), "reached": int(np.isfinite(times).sum())}


_STIFF = dict(n_pedestrians=225, desired_speed=4.0, k_n=1.2e5, start="jittered")
#: the plain bottleneck's crowds run split_implicit (its 10 ms is validated there at k_n = 1.2e5, its 2 ms
#: at k_n = 0; the column's scene has only velocity Verlet's 1 ms)
_STIFF_SPLIT_IMPLICIT = {**_STIFF, "integrator": "split_implicit"}

#: the registry: name -> :class:`BenchmarkTask`
TASKS: dict[str, BenchmarkTask] = {}


def register_task(task: BenchmarkTask) -> BenchmarkTask:
    """Add ``task`` to :data:`TASKS` (a name already taken by another task is an :class:`InvalidParameter`)."""
    if not isinstance(task, BenchmarkTask):
        raise InvalidParameter(f"register_task takes a BenchmarkTask, got {type(task).__name__}")
    if task.name in TASKS and TASKS[task.name] != task:
        raise InvalidParameter(f"task name {task.name!r} is already registered")
    overlap = ((set(task.validation_seeds) & set(task.test_seeds))
               | {s for s in (*task.validation_seeds, *task.test_seeds) if s in task.train_seeds})
    if overlap:
        raise InvalidParameter(f"task {task.name!r}: its train, validation and test seeds must be disjoint; "
                               f"{sorted(overlap)[:5]} are in two sets")
    TASKS[task.name] = task
    return task


def get_task(name: str) -> BenchmarkTask:
    """The task ``name`` (an :class:`UnknownOption` listing the registered ones otherwise)."""
    if isinstance(name, BenchmarkTask):
        return name
    if not isinstance(name, str) or name not in TASKS:
        raise UnknownOption(f"unknown task {name!r}; tasks: {sorted(TASKS)}")
    return TASKS[name]


def task_names() -> list[str]:
    return sorted(TASKS)


register_task(BenchmarkTask(
    name="stiff", env_id="sfm_env/Bottleneck-v0", env_kwargs=_STIFF_SPLIT_IMPLICIT, max_time=150.0,
    description="the paper's bottleneck, 225 pedestrians, k_n = 1.2e5 N/m, v_d = 4 m/s, jittered start, "
                "split_implicit at dt 10 ms"))
register_task(BenchmarkTask(
    name="soft", env_id="sfm_env/Bottleneck-v0", env_kwargs={**_STIFF_SPLIT_IMPLICIT, "k_n": 0.0},
    max_time=300.0,
    description="the paper's bottleneck without body force (k_n = 0), 225 pedestrians, v_d = 4 m/s, "
                "split_implicit at dt 2 ms"))
register_task(BenchmarkTask(
    name="column", env_id="sfm_env/BottleneckColumn-v0", env_kwargs=_STIFF, max_time=150.0,
    description="stiff with a 0.8 m column centred 1.5 m before the door, dt 1 ms"))
register_task(BenchmarkTask(
    name="guides", env_id="sfm_env/Bottleneck-v0",
    env_kwargs={**_STIFF_SPLIT_IMPLICIT, "controlled": 10, "reward": "shared"},
    max_time=150.0,
    description="stiff with 10 learners (seeded choice) in the 225 crowd, the rest the plain SFM; shared reward"))
register_task(BenchmarkTask(
    name="wuppertal", env_id="sfm_env/WuppertalBottleneck-v0",
    env_kwargs={"n_pedestrians": 75, "desired_speed": FREE_FLOW_SPEED}, max_time=150.0,
    description="the Wuppertal bottleneck 040_c_56_h- (0.5 m wide), 75 pedestrians, the paper's parameters at the "
                "measured free-flow speed 1.34 m/s, dt 1e-4 s"))
