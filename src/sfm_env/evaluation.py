"""Score a policy on an sfm_env environment by its evacuation time (``sfm_env.evaluate``).

    >>> from sfm_env import evaluate
    >>> from sfm_env.policies import DesireForcePolicy
    >>> result = evaluate(DesireForcePolicy(), "sfm_env/Bottleneck-v0", seeds=[0, 1], n_pedestrians=50)
    >>> result.mean, result.sample_std    # evacuation time [s] of 80 % of the crowd
    >>> evaluate(DesireForcePolicy(), task="guides", seeds=[500_000])   # a task of sfm_env.tasks

The evacuation time is the time the ``ceil(fraction N)``-th pedestrian of the whole crowd crossed the
exit (:func:`sfm_env.analysis.evacuation.evacuation_time`; ``inf`` if not reached within ``max_cycles``).
With ``controlled=`` (learners inside a crowd, :mod:`sfm_env.envs.crowd`) the policy acts for the
learners only, the env's ``background`` for the rest, and an episode whose learners are all out goes
on with the background alone (:meth:`~sfm_env.envs.base.SFMParallelEnv.step_crowd`) until the
fraction is out or ``max_cycles`` control steps have passed.

A policy may say which action mode its actions are in with an ``action_mode`` attribute (the PPO
folders of :func:`sfm_env.rl.sb3.load_ppo_policy`: ``"residual"``): the env is then made in that
mode, and an ``action_mode=`` keyword that differs is an :class:`InvalidParameter`.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from dataclasses import dataclass, field

import numpy as np

from .analysis.evacuation import evacuated_needed, evacuation_time
from .errors import InvalidParameter, PolicyError, SFMError, require_finite, require_seed
from .policies import POLICIES, Policy, act_on_dict, checked_act, make_policy


#: the env ``sfm-env evaluate`` scores on without an env id or a task
DEFAULT_ENV_ID = "sfm_env/Bottleneck-v0"


def _one_line(error: BaseException) -> str:
    return " ".join(f"{type(error).__name__}: {error}".split())


class CheckedPolicy:
    """``policy`` whose ``act`` must return one action (2 real numbers) per observation row: a policy
    that raises, or returns None, too few or too many rows, strings..., is a :class:`PolicyError`
    naming it (a policy's wrong row count used to be zipped away: one agent acted, the rest walked on)."""

    def __init__(self, policy: Policy, name: str | None = None):
        self.policy = policy
        self.name = name or type(policy).__qualname__
        if getattr(policy, "action_mode", None) is not None:
            self.action_mode = policy.action_mode

    def act(self, observations: np.ndarray) -> np.ndarray:
        return checked_act(self.policy, observations, name=self.name)


@dataclass
class EvaluationResult:
    """Evacuation times per seed [s], their mean/std, the exit-time curves and the returns."""

    env_id: str
    fraction: float
    seeds: list[int]
    evacuation_times: list[float]
    exit_curves: list[np.ndarray] = field(repr=False)  # per seed: sorted exit times [s]; k-th = k+1 out
    shared_returns: list[float] = field(default_factory=list)  # per seed: -(total person-seconds inside)
    settings: dict = field(default_factory=dict)  # the env's keyword arguments the episodes ran with
    task: str | None = None  # the sfm_env.tasks name, if one was given

    @property
    def mean(self) -> float:
        """Mean evacuation time [s] over the seeds."""
        return float(np.mean(self.evacuation_times))

    @property
    def std(self) -> float:
        """Population standard deviation [s] of the evacuation times (``ddof=0``; see :attr:`sample_std`)."""
        return float(np.std(self.evacuation_times))

    @property
    def sample_std(self) -> float:
        """Sample standard deviation [s] of the evacuation times (``ddof=1``; 0 for one seed)."""
        times = np.asarray(self.evacuation_times, float)
        return float(times.std(ddof=1)) if len(times) > 1 else 0.0

    def summary(self) -> dict:
        return {"env_id": self.env_id, "task": self.task, "fraction": self.fraction, "seeds": self.seeds,
                "evacuation_times": self.evacuation_times, "mean": self.mean, "std": self.std,
                "sample_std": self.sample_std, "shared_returns": self.shared_returns,
                "settings": {k: _plain(v) for k, v in self.settings.items()}}


def _plain(value):
    """``value`` as JSON can hold it (a policy object by its class name, numpy numbers as numbers)."""
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    return type(value).__qualname__


def _time_inside(sim, *, since: float, inside: np.ndarray) -> float:
    """Person-seconds [s] the pedestrians ``inside`` at time ``since`` [s] spent inside up to now
    (summed in pedestrian order, as Python floats)."""
    t = sim.time
    return sum(min(e, t) - since for e in sim.exit_times[inside].tolist())


def run_episode(*, policy: Policy, env, seed: int, fraction: float = 0.8, stop_at_fraction: bool = True):
    """One episode; returns (evacuation time [s], sorted exit times [s], shared return [person-s]) of the
    whole crowd (with ``controlled``: learners and background; after the learners are out the
    background goes on alone, :meth:`~sfm_env.envs.base.SFMParallelEnv.step_crowd`)."""
    policy = policy if isinstance(policy, CheckedPolicy) else CheckedPolicy(policy)
    observations, _ = env.reset(seed=seed)
    sim = env.sim
    n = sim.n_pedestrians
    needed = evacuated_needed(n_pedestrians=n, fraction=fraction)
    inside_time = 0.0

    def done() -> bool:
        out = int(np.isfinite(sim.exit_times).sum())
        return out >= (needed if stop_at_fraction else n)

    while env.agents and not done():
        t0, inside = sim.time, ~sim.evacuated  # the pedestrians in at the step's start
        observations, *_ = env.step(act_on_dict(policy, observations))
        inside_time += _time_inside(sim, since=t0, inside=inside)
    while env.controlled is not None and not env.agents and not done():
        t0, inside = sim.time, ~sim.evacuated
        if not env.step_crowd():
            break
        inside_time += _time_inside(sim, since=t0, inside=inside)
    exit_times = sim.exit_times
    t_e = evacuation_time(exit_times=exit_times, n_pedestrians=n, fraction=fraction)
    return t_e, np.sort(exit_times[np.isfinite(exit_times)]), -inside_time


def evaluate(policy: Policy, env_id: str | None = None, *, seeds=None, fraction: float | None = None,
             stop_at_fraction: bool = True, task: str | None = None, **env_kwargs) -> EvaluationResult:
    """Evacuation time of ``policy`` on ``env_id`` for every seed (episodes stop once ``fraction`` is out).

    ``env_kwargs`` go to the env (``n_pedestrians=50``, ``desired_speed=2``, ``max_cycles``,
    ``controlled=10``, ``background=``...). ``task`` (a name of :mod:`sfm_env.tasks`) gives the env id,
    its settings (``env_kwargs`` override them), the fraction and, without ``seeds``, its test seeds.
    ``seeds`` default: ``[0]`` (the task's ``test_seeds`` with a task); ``fraction`` default 0.8.
    """
    from .envs import make

    if task is not None:
        from .tasks import get_task

        benchmark_task = get_task(task)
        env_id, env_kwargs = benchmark_task.resolve(env_id, env_kwargs)
        task = benchmark_task.name
        seeds = benchmark_task.test_seeds if seeds is None else seeds
        fraction = benchmark_task.fraction if fraction is None else fraction
    elif env_id is None:
        raise InvalidParameter("evaluate needs an env id (e.g. 'sfm_env/Bottleneck-v0') or task= (a name of "
                               "sfm_env.tasks)")
    seeds = (0,) if seeds is None else seeds
    fraction = require_finite("fraction", 0.8 if fraction is None else fraction)
    if not 0.0 < fraction <= 1.0:
        raise InvalidParameter(f"fraction must be in (0, 1], got {fraction!r}")
    if not isinstance(policy, Policy):
        raise InvalidParameter(f"policy must have an act(observations) method, got {type(policy).__name__}")
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise InvalidParameter(f"seeds must be a list of non-negative integers, got {seeds!r}")
    seeds = [require_seed(f"seeds[{k}]", s) for k, s in enumerate(seeds)]
    if not seeds:
        raise InvalidParameter("seeds must name at least one episode seed, got none")
    env_kwargs = with_policy_action_mode(policy, env_kwargs)
    env = make(env_id, **env_kwargs)
    times, curves, returns = [], [], []
    for seed in seeds:
        t_e, curve, ret = run_episode(policy=policy, env=env, seed=seed, fraction=fraction,
                                      stop_at_fraction=stop_at_fraction)
        times.append(float(t_e))
        curves.append(curve)
        returns.append(float(ret))
    env.close()
    return EvaluationResult(env_id=env_id, fraction=fraction, seeds=[int(s) for s in seeds],
                            evacuation_times=times, exit_curves=curves, shared_returns=returns,
                            settings=dict(env_kwargs), task=task)


def with_policy_action_mode(policy, env_kwargs: dict) -> dict:
    """``env_kwargs`` with ``action_mode`` set to the policy's declared one (an ``action_mode``
    attribute), if it declares one; a different ``action_mode`` already given is an :class:`InvalidParameter`."""
    declared = getattr(policy, "action_mode", None)
    if declared is None:
        return dict(env_kwargs)
    given = env_kwargs.get("action_mode", declared)
    if given != declared:
        raise InvalidParameter(f"policy {getattr(policy, 'name', type(policy).__qualname__)} acts in action_mode="
                               f"{declared!r}, but the env was asked for action_mode={given!r}")
    return {**env_kwargs, "action_mode": declared}


def _env_option(text: str):
    key, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        return key, json.loads(value)
    except json.JSONDecodeError:
        return key, value


def add_evaluate_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Arguments of ``sfm-env evaluate`` (the CLI wires them)."""
    from .tasks import task_names

    parser.add_argument("env_id", nargs="?", default=None,
                        help=f"registered env id (default {DEFAULT_ENV_ID}, or the --task's)")
    parser.add_argument("--task", default=None, choices=task_names(),
                        help="a task of sfm_env.tasks: its env id, settings (--set overrides them), fraction and "
                             "seeds (default its test seeds)")
    parser.add_argument("--policy", default="desire",
                        help=f"a built-in policy ({', '.join(sorted(POLICIES))}), a trained PPO folder as "
                             f"ppo:FOLDER (baselines/train_ppo.py's; needs the [rl] extra), or your own as "
                             f"module:Class (the current folder is searched) or path/to/file.py:Class (an "
                             f"object with act(observations) -> actions)")
    parser.add_argument("--policy-arg", dest="policy_args", type=_env_option, action="append", default=[],
                        metavar="KEY=VALUE", help="keyword argument of the policy, e.g. --policy-arg speed=1.5")
    seeds = parser.add_mutually_exclusive_group()
    seeds.add_argument("--seeds", type=int, nargs="+", default=None,
                       help="episode seeds (default 0, or the --task's test seeds)")
    seeds.add_argument("--seed-set", choices=("train", "validation", "test"), default=None,
                       help="the --task's seed set (train: its first 10)")
    parser.add_argument("--fraction", type=float, default=None,
                        help="evacuated fraction that defines t_e (default 0.8, or the --task's)")
    parser.add_argument("--set", dest="env_options", type=_env_option, action="append", default=[],
                        metavar="KEY=VALUE", help="env option, e.g. --set n_pedestrians=50 --set desired_speed=2")
    parser.add_argument("--background", default=None,
                        help="with --set controlled=K: the policy driving the other pedestrians (a --policy "
                             "value; default the plain SFM)")
    parser.add_argument("--background-arg", dest="background_args", type=_env_option, action="append", default=[],
                        metavar="KEY=VALUE", help="keyword argument of the --background policy, e.g. speed=1.5")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    return parser


@contextlib.contextmanager
def _working_folder_importable():
    """The current folder first on ``sys.path`` (as ``python -m`` has it; a console script has its own
    folder there instead), so that ``--policy mypol:MyPolicy`` finds ./mypol.py; restored after."""
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        yield
    finally:
        if added and cwd in sys.path:
            sys.path.remove(cwd)


def policy_from_args(args: argparse.Namespace) -> CheckedPolicy:
    """The policy of ``--policy`` and ``--policy-arg``; a constructor that refuses its arguments or
    raises is an :class:`InvalidParameter` / :class:`PolicyError` naming both."""
    kwargs = dict(args.policy_args)
    try:
        policy = make_policy(args.policy, **kwargs)
    except SFMError:
        raise
    except TypeError as error:
        raise InvalidParameter(f"--policy {args.policy} does not take --policy-arg {kwargs}: "
                               f"{_one_line(error)}") from None
    except Exception as error:
        raise PolicyError(f"--policy {args.policy} could not be made (--policy-arg {kwargs}): "
                          f"{_one_line(error)}") from error
    return CheckedPolicy(policy, args.policy)


def run_evaluate(args: argparse.Namespace) -> EvaluationResult:
    """Run ``sfm-env evaluate`` from parsed arguments; prints the result: t_e mean and sample standard
    deviation over the seeds, the times, and the settings the env was made with (``--json``: all of it)."""
    seeds = args.seeds
    if args.seed_set is not None:
        if args.task is None:
            raise InvalidParameter(f"--seed-set {args.seed_set} needs a --task (whose seed sets it names)")
        from .tasks import get_task

        seeds = get_task(args.task).seeds(args.seed_set)
    env_id = args.env_id if args.env_id is not None or args.task is not None else DEFAULT_ENV_ID
    env_options = dict(args.env_options)
    with _working_folder_importable():
        if args.background is not None:
            env_options["background"] = policy_from_args(argparse.Namespace(policy=args.background,
                                                                             policy_args=args.background_args))
        result = evaluate(policy_from_args(args), env_id, seeds=seeds, fraction=args.fraction, task=args.task,
                          **env_options)
    if args.json:
        print(json.dumps(result.summary()))
    else:
        times = ", ".join(f"{t:.2f}" for t in result.evacuation_times)
        settings = ", ".join(f"{k}={v!r}" for k, v in result.summary()["settings"].items())
        where = f"task {result.task} ({result.env_id})" if result.task else result.env_id
        print(f"{where} policy={args.policy}: t_e({result.fraction:g}) = {result.mean:.2f} +- "
              f"{result.sample_std:.2f} s (mean +- sample std) over {len(result.seeds)} seeds {result.seeds} "
              f"[{times}]\nsettings: {settings or '(the env defaults)'}")
    return result


def evaluate_main(argv=None) -> int:
    """``python -m sfm_env.evaluation ...``: the CLI's ``evaluate`` sub-command (errors as one line, exit 2)."""
    from .cli import main

    return main(["evaluate", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(evaluate_main())
