"""Learners inside a crowd: which pedestrians are agents (``controlled=``) and what drives the others
(``background=``), shared by the PettingZoo env and the batched vector env.

``controlled``:

* ``None`` (default): every pedestrian is an agent (``ped_0`` ... ``ped_{N-1}``), as always;
* an int k in [1, N]: k pedestrians, chosen afresh at every reset from the episode's seed
  (:func:`choose_controlled`: the same seed, the same pedestrians, in both envs);
* a fraction f in (0, 1] (a float): ``round(f N)`` of them (at least 1), chosen the same way;
* explicit pedestrian indices (a sequence of distinct ints in [0, N)): those, in that order, every episode.

With ``controlled`` given the agents are ``learner_0`` ... ``learner_{k-1}``; ``learner_j`` is the
pedestrian ``env.controlled_indices[j]`` of the current episode. The other pedestrians are the
*background*: ``background=None`` (default) gives them the plain SFM desire force (v_d straight to
the target, what a pedestrian missing from the action dict always got); a policy object (anything
with ``act((n, obs size) observations) -> (n, 2) actions``, :class:`sfm_env.policies.Policy`) acts for
them every control step on their own observations, its actions read in ``background_action_mode``
(default: the policy's ``action_mode`` attribute if it has one, else the env's ``action_mode``).
Observations and rewards of the learners are the task's (:mod:`.task`): the ``"shared"`` reward is
minus the whole crowd's time inside, background included. An episode ends when every learner is out
(or at ``max_cycles``); :meth:`~sfm_env.envs.base.SFMParallelEnv.step_crowd` runs the background on
after that (:func:`sfm_env.evaluate` does, to score the whole crowd's evacuation).
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from ..errors import InvalidParameter, InvalidType
from .task import describe_value, real_array

#: the stream of the seeded choice of the learners: ``default_rng([seed, CONTROLLED_STREAM])``,
#: independent of the scene's own generators (which take ``seed`` alone or ``[seed, 1]``)
CONTROLLED_STREAM = 0x26C0
#: agent name of learner j when ``controlled`` is given
LEARNER_NAME = "learner_{}"
#: action modes whose desires are headings relative to the target direction (they can be mixed in one
#: scene); "velocity" desires are unit directions
RELATIVE_MODES = ("relative", "residual")


class ControlledSpec:
    """A checked ``controlled=`` value for a crowd of ``n_pedestrians``: ``count`` learners, either
    ``indices`` fixed (explicit) or chosen per episode seed (``indices`` None)."""

    def __init__(self, controlled, n_pedestrians: int):
        self.given = controlled
        self.n_pedestrians = int(n_pedestrians)
        self.indices: np.ndarray | None = None
        n = self.n_pedestrians
        if isinstance(controlled, (bool, np.bool_)) or isinstance(controlled, (str, bytes)):
            raise InvalidType(f"controlled must be an int k (1..{n}), a fraction in (0, 1] or a sequence of "
                              f"pedestrian indices, got {controlled!r}")
        if isinstance(controlled, numbers.Integral):
            k = int(controlled)
            if not 1 <= k <= n:
                raise InvalidParameter(f"controlled = {k} learners must be in [1, {n}] (the scene's pedestrians)")
            self.count = k
        elif isinstance(controlled, numbers.Real):
            f = float(controlled)
            if not (math.isfinite(f) and 0.0 < f <= 1.0):
                raise InvalidParameter(f"controlled = {controlled!r} as a fraction of the crowd must be in (0, 1]")
            self.count = max(1, int(round(f * n)))
        else:
            values = real_array(controlled) if hasattr(controlled, "__len__") else None
            if values is None or values.ndim != 1 or len(values) == 0:
                raise InvalidType(f"controlled must be an int k (1..{n}), a fraction in (0, 1] or a non-empty "
                                  f"sequence of pedestrian indices, got {describe_value(controlled)}")
            if not np.all(values == np.floor(values)):
                raise InvalidParameter(f"controlled indices must be integers, got {list(controlled)!r}")
            indices = values.astype(np.int64)
            outside = indices[(indices < 0) | (indices >= n)]
            if len(outside):
                raise InvalidParameter(f"controlled index {int(outside[0])} is outside the scene's pedestrians "
                                       f"0..{n - 1} (controlled={list(controlled)!r})")
            unique, counts = np.unique(indices, return_counts=True)
            if (counts > 1).any():
                raise InvalidParameter(f"controlled index {int(unique[counts > 1][0])} is given more than once "
                                       f"(controlled={list(controlled)!r})")
            self.indices = indices
            self.count = len(indices)

    def choose(self, seed: int) -> np.ndarray:
        """The learners' pedestrian indices (count,) of the episode of ``seed``."""
        if self.indices is not None:
            return self.indices.copy()
        return choose_controlled(n_pedestrians=self.n_pedestrians, count=self.count, seed=seed)


def choose_controlled(*, n_pedestrians: int, count: int, seed: int) -> np.ndarray:
    """``count`` distinct pedestrian indices of ``n_pedestrians``, ascending, drawn from
    ``default_rng([seed, CONTROLLED_STREAM])``: a function of the episode seed alone."""
    rng = np.random.default_rng([int(seed), CONTROLLED_STREAM])
    return np.sort(rng.choice(n_pedestrians, size=count, replace=False)).astype(np.int64)


def check_background(background):
    """``background`` if it is None or has a callable ``act``, else an :class:`InvalidParameter`."""
    if background is not None and not callable(getattr(background, "act", None)):
        raise InvalidParameter(f"background must be None (the plain SFM) or a policy with act(observations), got "
                               f"{describe_value(background)}")
    return background


def background_actions(background, observations: np.ndarray) -> np.ndarray:
    """``background.act(observations)`` checked: (n, 2) real numbers (else a :class:`PolicyError`
    naming the policy); a policy that raises is a :class:`PolicyError` with its error as the cause."""
    from ..policies import checked_act

    return checked_act(background, observations, name=type(background).__qualname__, role="background policy")


def merged_desire(learner_task, background_task, *, learner_values, learner_given, background_values,
                  background_given, default_speed, target_directions, name_of=None):
    """The desire of (B, N) pedestrians from the learners' actions (read by ``learner_task``) and the
    background's (read by ``background_task``; its clipping, its mode): ``(speed [m/s], heading, mode)``
    as :meth:`Task.desire` returns; pedestrians in neither ``given`` mask follow the plain SFM."""
    if background_task is learner_task:
        values = np.where(background_given[..., None], background_values, learner_values)
        given = learner_given | background_given
        values = learner_task.check_actions(values, given, name_of)
        return learner_task.desire(values, given, default_speed, target_directions)
    ours = learner_task.check_actions(learner_values, learner_given, name_of)
    theirs = background_task.check_actions(background_values, background_given, name_of)
    speed, heading, mode = learner_task.desire(ours, learner_given, default_speed, target_directions)
    b_speed, b_heading, _ = background_task.desire(theirs, background_given, default_speed, target_directions)
    mask = background_given if np.ndim(heading) == np.ndim(background_given) else background_given[..., None]
    return np.where(background_given, b_speed, speed), np.where(mask, b_heading, heading), mode


def background_task_for(learner_task, background_action_mode: str | None, make_task):
    """The task whose action space reads the background's actions: the learners' own when
    ``background_action_mode`` is None or the same, else ``make_task(mode)``; "velocity" mixes with
    neither "relative" nor "residual" (one desire mode per scene) and is refused."""
    if background_action_mode is None or background_action_mode == learner_task.action_mode:
        return learner_task
    task = make_task(background_action_mode)  # checks the mode's name
    if (task.action_mode in RELATIVE_MODES) != (learner_task.action_mode in RELATIVE_MODES):
        raise InvalidParameter(f"background_action_mode={background_action_mode!r} cannot be mixed with the "
                               f"learners' action_mode={learner_task.action_mode!r} (velocity desires are "
                               f"directions, the others headings relative to the target: one kind per scene)")
    return task
