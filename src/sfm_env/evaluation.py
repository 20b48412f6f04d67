"""Score a policy on an sfm_env environment by its evacuation time (``sfm_env.evaluate``).

    >>> from sfm_env import evaluate
    >>> from sfm_env.policies import DesireForcePolicy
    >>> result = evaluate(DesireForcePolicy(), "sfm_env/Bottleneck-v0", seeds=[0, 1], n_pedestrians=50)
    >>> result.mean, result.std       # evacuation time [s] of 80 % of the crowd

The evacuation time is the time the ``ceil(fraction N)``-th pedestrian crossed the exit
(:func:`sfm_env.analysis.evacuation.evacuation_time`; ``inf`` if not reached within ``max_cycles``).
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
from .envs.task import describe_value, real_array
from .errors import InvalidParameter, PolicyError, SFMError, require_finite, require_seed
from .policies import POLICIES, Policy, act_on_dict, make_policy


def _one_line(error: BaseException) -> str:
    return " ".join(f"{type(error).__name__}: {error}".split())


class CheckedPolicy:
    """``policy`` whose ``act`` must return one action (2 real numbers) per observation row: a policy
    that raises, or returns None, too few or too many rows, strings..., is a :class:`PolicyError`
    naming it (a policy's wrong row count used to be zipped away: one agent acted, the rest walked on)."""

    def __init__(self, policy: Policy, name: str | None = None):
        self.policy = policy
        self.name = name or type(policy).__qualname__

    def act(self, observations: np.ndarray) -> np.ndarray:
        try:
            actions = self.policy.act(observations)
        except SFMError:
            raise
        except Exception as error:
            raise PolicyError(f"policy {self.name} raised in act(): {_one_line(error)}") from error
        values = real_array(actions)
        if values is None or values.shape != (len(observations), 2):
            raise PolicyError(f"policy {self.name}: act() must return ({len(observations)}, 2) real numbers, one "
                              f"action per agent (one row per observation row), got {describe_value(actions)}")
        return values


@dataclass
class EvaluationResult:
    """Evacuation times per seed [s], their mean/std, the exit-time curves and the returns."""

    env_id: str
    fraction: float
    seeds: list[int]
    evacuation_times: list[float]
    exit_curves: list[np.ndarray] = field(repr=False)  # per seed: sorted exit times [s]; k-th = k+1 out
    shared_returns: list[float] = field(default_factory=list)  # per seed: -(total person-seconds inside)

    @property
    def mean(self) -> float:
        return float(np.mean(self.evacuation_times))

    @property
    def std(self) -> float:
        return float(np.std(self.evacuation_times))

    def summary(self) -> dict:
        return {"env_id": self.env_id, "fraction": self.fraction, "seeds": self.seeds,
                "evacuation_times": self.evacuation_times, "mean": self.mean, "std": self.std,
                "shared_returns": self.shared_returns}


def run_episode(*, policy: Policy, env, seed: int, fraction: float = 0.8, stop_at_fraction: bool = True):
    """One episode; returns (evacuation time [s], sorted exit times [s], shared return [person-s])."""
    policy = policy if isinstance(policy, CheckedPolicy) else CheckedPolicy(policy)
    observations, _ = env.reset(seed=seed)
    n = len(env.possible_agents)
    needed = evacuated_needed(n_pedestrians=n, fraction=fraction)
    exit_times = np.full(n, np.inf)
    inside_time = 0.0
    out = 0
    while env.agents and not (stop_at_fraction and out >= needed):
        t0 = env.sim.time
        observations, _, terminated, _, infos = env.step(act_on_dict(policy, observations))
        for agent, info in infos.items():
            if "exit_time" in info:
                exit_times[env.agent_index[agent]] = info["exit_time"]
                out += 1
        inside_time += sum(min(info.get("exit_time", env.sim.time), env.sim.time) - t0 for info in infos.values())
    t_e = evacuation_time(exit_times=exit_times, n_pedestrians=n, fraction=fraction)
    return t_e, np.sort(exit_times[np.isfinite(exit_times)]), -inside_time


def evaluate(policy: Policy, env_id: str, *, seeds=(0,), fraction: float = 0.8, stop_at_fraction: bool = True,
             **env_kwargs) -> EvaluationResult:
    """Evacuation time of ``policy`` on ``env_id`` for every seed (episodes stop once ``fraction`` is out).

    ``env_kwargs`` go to the env (``n_pedestrians=50``, ``desired_speed=2``, ``max_cycles``...).
    """
    from .envs import make

    fraction = require_finite("fraction", fraction)
    if not 0.0 < fraction <= 1.0:
        raise InvalidParameter(f"fraction must be in (0, 1], got {fraction!r}")
    if not isinstance(policy, Policy):
        raise InvalidParameter(f"policy must have an act(observations) method, got {type(policy).__name__}")
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise InvalidParameter(f"seeds must be a list of non-negative integers, got {seeds!r}")
    seeds = [require_seed(f"seeds[{k}]", s) for k, s in enumerate(seeds)]
    if not seeds:
        raise InvalidParameter("seeds must name at least one episode seed, got none")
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
                            evacuation_times=times, exit_curves=curves, shared_returns=returns)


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
    parser.add_argument("env_id", nargs="?", default="sfm_env/Bottleneck-v0", help="registered env id")
    parser.add_argument("--policy", default="desire",
                        help=f"a built-in policy ({', '.join(sorted(POLICIES))}) or your own as module:Class or "
                             f"path/to/file.py:Class (an object with act(observations) -> actions)")
    parser.add_argument("--policy-arg", dest="policy_args", type=_env_option, action="append", default=[],
                        metavar="KEY=VALUE", help="keyword argument of the policy, e.g. --policy-arg speed=1.5")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="episode seeds")
    parser.add_argument("--fraction", type=float, default=0.8, help="evacuated fraction that defines t_e")
    parser.add_argument("--set", dest="env_options", type=_env_option, action="append", default=[],
                        metavar="KEY=VALUE", help="env option, e.g. --set n_pedestrians=50 --set desired_speed=2")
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
    """Run ``sfm-env evaluate`` from parsed arguments; prints the result."""
    with _working_folder_importable():
        result = evaluate(policy_from_args(args), args.env_id, seeds=args.seeds, fraction=args.fraction,
                          **dict(args.env_options))
    if args.json:
        print(json.dumps(result.summary()))
    else:
        times = ", ".join(f"{t:.2f}" for t in result.evacuation_times)
        print(f"{args.env_id} policy={args.policy}: t_e({args.fraction:g}) = {result.mean:.2f} +- "
              f"{result.std:.2f} s over seeds {args.seeds} [{times}]")
    return result


def evaluate_main(argv=None) -> int:
    """``python -m sfm_env.evaluation ...``: the CLI's ``evaluate`` sub-command (errors as one line, exit 2)."""
    from .cli import main

    return main(["evaluate", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    raise SystemExit(evaluate_main())
