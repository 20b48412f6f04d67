"""Policies for the sfm_env environments: array in (observations, one row per agent), array out
(actions, one row per agent), with a dict adapter for the PettingZoo API.

The observation layout is :mod:`sfm_env.envs.observations` (column 2 is the agent's preferred
speed v_d, the last column the local density [p/m^2]); actions are ``action_mode="relative"``
``[speed (m/s), heading offset (rad)]``.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from .errors import InvalidParameter, PolicyError, SFMError, require_non_negative, require_positive

from .envs.observations import LOCAL_DENSITY, PREFERRED_SPEED  # named observation columns
from .envs.task import describe_value, real_array
from .kernels.ieee_math import dot_of, sigmoid_of, tanh_of


@runtime_checkable
class Policy(Protocol):
    """Anything with ``act((B, obs_size) observations) -> (B, 2) actions``."""

    def act(self, observations: np.ndarray) -> np.ndarray: ...


def checked_act(policy: Policy, observations: np.ndarray, *, name: str, role: str = "policy") -> np.ndarray:
    """``policy.act(observations)`` as a float array of one action (2 real numbers) per observation
    row: a policy that raises (other than an :class:`~sfm_env.SFMError`), or returns None, too few or
    too many rows, strings..., is a :class:`PolicyError` naming it (``role`` and ``name``), with the
    policy's own error as the cause."""
    try:
        actions = policy.act(observations)
    except SFMError:
        raise
    except Exception as error:
        raise PolicyError(f"{role} {name} raised in act(): {' '.join(f'{type(error).__name__}: {error}'.split())}"
                          ) from error
    values = real_array(actions)
    if values is None or values.shape != (len(observations), 2):
        raise PolicyError(f"{role} {name}: act() must return ({len(observations)}, 2) real numbers, one action per "
                          f"agent (one row per observation row), got {describe_value(actions)}")
    return values


def act_on_dict(policy: Policy, observations: dict) -> dict:
    """Apply a batch policy to a PettingZoo observation dict: ``{agent: action}``."""
    if not observations:
        return {}
    agents = list(observations)
    given = policy.act(np.array([observations[a] for a in agents]))
    actions = real_array(given)
    if actions is None or actions.shape != (len(agents), 2):  # zip would drop or ignore rows silently
        raise PolicyError(f"policy {type(policy).__qualname__}: act() must return ({len(agents)}, 2) real numbers, "
                          f"one action per agent, got {describe_value(given)}")
    return dict(zip(agents, actions.astype(np.float32)))


class BatchPolicy:
    """Base: ``policy(obs_dict) -> action_dict`` on top of :meth:`act`."""

    def act(self, observations: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, observations: dict) -> dict:
        return act_on_dict(self, observations)


class DesireForcePolicy(BatchPolicy):
    """The plain SFM (the default): ``(v_d, 0)`` - desired speed v_d toward the target.

    ``desired_speed`` (m/s) overrides the observed v_d (which is float32: a v_d not exactly
    representable in float32 then differs from the simulator's by < 1e-7 relative).
    """

    def __init__(self, desired_speed: float | None = None):
        self.desired_speed = None if desired_speed is None else require_non_negative("desired_speed", desired_speed,
                                                                                        "m/s")

    def act(self, observations):
        obs = np.asarray(observations)
        speed = obs[:, PREFERRED_SPEED].astype(float) if self.desired_speed is None else \
            np.full(len(obs), self.desired_speed)
        return np.stack([speed, np.zeros(len(obs))], axis=1)


class RandomPolicy(BatchPolicy):
    """Uniform random actions in ``[0, max_speed] x [-max_heading, max_heading]`` from a seeded generator."""

    def __init__(self, *, max_speed: float = 2.0, max_heading: float = np.pi, seed: int = 0):
        self.max_speed = require_positive("max_speed", max_speed, "m/s")
        self.max_heading = require_positive("max_heading", max_heading, "rad")
        self.rng = np.random.default_rng(seed)

    def act(self, observations):
        n = len(observations)
        return np.stack([self.rng.uniform(0.0, self.max_speed, n),
                         self.rng.uniform(-self.max_heading, self.max_heading, n)], axis=1)


class DensityAwarePolicy(BatchPolicy):
    """Slow down in a dense crowd: speed = v_d where the local density rho <= ``threshold`` (p/m^2),
    else v_d x ``slow_factor``; heading straight to the target. A hand-made alternative that shows the hook."""

    def __init__(self, *, threshold: float = 2.0, slow_factor: float = 0.5):
        self.threshold = require_non_negative("threshold", threshold, "p/m^2")
        self.slow_factor = require_non_negative("slow_factor", slow_factor)

    def act(self, observations):
        obs = np.asarray(observations)
        v_d = obs[:, PREFERRED_SPEED].astype(float)
        speed = np.where(obs[:, LOCAL_DENSITY] > self.threshold, self.slow_factor * v_d, v_d)
        return np.stack([speed, np.zeros(len(obs))], axis=1)


class LinearPolicy(BatchPolicy):
    """A linear policy on observations scaled by their bound ``scale`` (so features lie in [-1, 1])::

        speed   = v_d * 2 sigmoid(w_s . o + b_s)        [m/s]   (in [0, 2 v_d])
        heading = (pi/2) tanh(w_h . o + b_h)            [rad]

    ``params = [w_s, b_s, w_h, b_h]`` (length 2 obs_size + 2); all zeros is the plain SFM exactly.
    """

    def __init__(self, params, *, scale):
        self.scale = np.asarray(scale, dtype=float)
        size = self.scale.shape[0]
        self.params = np.asarray(params, dtype=float)
        if self.params.shape != (2 * size + 2,):
            raise InvalidParameter(f"LinearPolicy params must have length 2 obs_size + 2 = {2 * size + 2}, "
                                   f"got shape {self.params.shape}")

    @classmethod
    def n_params(cls, obs_size: int) -> int:
        return 2 * obs_size + 2

    def act(self, observations):
        o = np.asarray(observations, dtype=float) / self.scale
        size = self.scale.shape[0]
        w_s, b_s = self.params[:size], self.params[size]
        w_h, b_h = self.params[size + 1:2 * size + 1], self.params[2 * size + 1]
        # fixed-order sums and exp/tanh from basic operations: the same actions on every CPU
        speed = o[:, PREFERRED_SPEED] * 2.0 * sigmoid_of(dot_of(o, w_s) + b_s) * self.scale[PREFERRED_SPEED]
        heading = 0.5 * np.pi * tanh_of(dot_of(o, w_h) + b_h)
        return np.stack([speed, heading], axis=1)


class ConstantSpeedPolicy(BatchPolicy):
    """Everyone at one desired speed ``speed`` [m/s], straight to the target (the "best constant
    speed" baseline: a grid over ``speed``)."""

    def __init__(self, speed: float):
        self.speed = require_non_negative("speed", speed, "m/s")

    def act(self, observations):
        n = len(observations)
        return np.stack([np.full(n, self.speed), np.zeros(n)], axis=1)


POLICIES = {"desire": DesireForcePolicy, "random": RandomPolicy, "density": DensityAwarePolicy,
            "constant": ConstantSpeedPolicy}


#: ``make_policy("ppo:FOLDER")``: a trained PPO folder (:func:`sfm_env.rl.sb3.load_ppo_policy`)
PPO_PREFIX = "ppo:"


def make_policy(name: str, **kwargs) -> BatchPolicy:
    """A policy by name - ``"desire"`` (default), ``"random"``, ``"density"``, ``"constant"`` -,
    ``"ppo:FOLDER"`` for a trained PPO folder of ``baselines/train_ppo.py`` (``kwargs``: ``best=True``
    for its best model; needs the ``[rl]`` extra, loaded only then), or ``"module:Class"`` /
    ``"path/to/file.py:Class"`` for your own (any object with ``act``)."""
    if not isinstance(name, str):
        raise InvalidParameter(f"policy must be a name or 'module:Class', got {name!r}")
    if name.startswith(PPO_PREFIX):
        from .rl.sb3 import load_ppo_policy

        return load_ppo_policy(name[len(PPO_PREFIX):], **kwargs)
    if ":" in name:
        return _import_policy(name)(**kwargs)
    if name not in POLICIES:
        raise InvalidParameter(f"policy must be one of {sorted(POLICIES)} or 'module:Class', got {name!r}")
    return POLICIES[name](**kwargs)


def _import_policy(spec: str):
    """The class ``Class`` of ``"module:Class"`` or ``"path/to/file.py:Class"``."""
    import importlib
    import importlib.util
    from pathlib import Path

    where, _, attribute = spec.rpartition(":")
    try:
        if where.endswith(".py"):
            path = Path(where)
            module_spec = importlib.util.spec_from_file_location(path.stem, path)
            if module_spec is None or not path.exists():
                raise FileNotFoundError(where)
            module = importlib.util.module_from_spec(module_spec)
            module_spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
        policy_class = getattr(module, attribute)
    except (ImportError, FileNotFoundError, AttributeError) as error:
        raise InvalidParameter(f"cannot load policy {spec!r}: {error}") from None
    if not callable(getattr(policy_class, "act", None)):
        raise InvalidParameter(f"policy {spec!r} has no act(observations) method")
    return policy_class
