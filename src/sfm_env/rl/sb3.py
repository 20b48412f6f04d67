"""Stable-Baselines3 on the batched env: :func:`sb3_vec_env` wraps :class:`~sfm_env.vector.SFMVectorEnv`
(B scenes x N agents = ``num_envs`` slots) as an SB3 ``VecEnv``, so that ``PPO("MlpPolicy", ...)``
trains one policy shared by every agent at the batched engine's speed.

    >>> import sfm_env
    >>> from sfm_env.rl.sb3 import sb3_vec_env
    >>> from stable_baselines3 import PPO
    >>> venv = sb3_vec_env(sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=4, n_pedestrians=50,
    ...                                     action_mode="residual", reward="shared"))
    >>> PPO("MlpPolicy", venv, n_steps=64, seed=0).learn(20_000)

A slot's ``done`` is its agent's exit (``terminated``) or the scene's end (``truncated``; then
``infos[i]["TimeLimit.truncated"]``), with ``infos[i]["terminal_observation"]`` the last observation.
A slot whose agent left stays dead until its scene resets: zero reward, an all-zero observation
(``infos[i]["alive"]`` False) - the "black death" convention of SuperSuit (the vector env itself
freezes the last observation; zeros keep a value function from confusing a dead slot with a
live agent at the door).

:func:`supersuit_vec_env` is the SuperSuit chain for the PettingZoo env (``black_death_v3`` ->
``pettingzoo_env_to_vec_env_v1`` -> ``concat_vec_envs_v1``) with the ``seed`` method SB3 calls when
``PPO(seed=...)`` is given (SuperSuit's ``ConcatVecEnv`` has none and crashes there).
With ``controlled=k`` in ``make_vec`` (learners inside a crowd) the slots are the B k learners only.

:func:`load_ppo_policy` makes a folder of ``baselines/train_ppo.py`` (``model.zip`` and
``vecnormalize.pkl``) an sfm_env policy (:class:`SB3Policy`, ``action_mode = "residual"``), as
``sfm-env evaluate --policy ppo:FOLDER`` and ``make_policy("ppo:FOLDER")`` do.

Needs the ``[rl]`` extra (``pip install 'sfm_env[rl]'``; install the CPU build of torch first).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InvalidParameter

#: what the PPO folders' policies act in (baselines/train_ppo.py trains with action_mode="residual")
PPO_ACTION_MODE = "residual"


def _vec_env_base():
    try:
        from stable_baselines3.common.vec_env import VecEnv
    except ImportError as error:
        raise ImportError("sfm_env.rl.sb3 needs stable-baselines3: pip install 'sfm_env[rl]' (and the CPU build of "
                          "torch first, e.g. pip install torch==2.13.0 on this project's machines)") from error
    return VecEnv


def sb3_vec_env(vec_env):
    """The SB3 ``VecEnv`` of an :class:`~sfm_env.vector.SFMVectorEnv`."""
    VecEnv = _vec_env_base()

    class SFMSB3VecEnv(VecEnv):
        """An :class:`~sfm_env.vector.SFMVectorEnv` as a Stable-Baselines3 ``VecEnv`` (see the module)."""

        def __init__(self, env):
            self.env = env
            super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)
            self._actions = None
            self._seed = None

        def reset(self):
            observations, _ = self.env.reset(seed=self._seed)
            self._seed = None
            return observations

        def step_async(self, actions):
            self._actions = np.asarray(actions)

        def step_wait(self):
            observations, rewards, terminations, truncations, infos = self.env.step(self._actions)
            dones = terminations | truncations
            final = infos.get("_final_obs", np.zeros(self.num_envs, dtype=bool))
            last = infos.get("final_obs")
            alive = infos["alive"]
            slot_infos = [{"alive": bool(alive[i])} for i in range(self.num_envs)]
            for i in np.flatnonzero(dones):
                slot_infos[i]["terminal_observation"] = (last[i] if final[i] else observations[i]).copy()
                slot_infos[i]["TimeLimit.truncated"] = bool(truncations[i] and not terminations[i])
            observations[~alive] = 0.0  # a dead slot sees zeros (black death), not its frozen last view
            return observations, rewards, dones, slot_infos

        def close(self):
            self.env.close()

        def seed(self, seed=None):
            self._seed = seed
            return [seed] * self.num_envs

        def get_attr(self, attr_name, indices=None):
            return [getattr(self.env, attr_name)] * len(self._indices(indices))

        def set_attr(self, attr_name, value, indices=None):
            setattr(self.env, attr_name, value)

        def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
            result = getattr(self.env, method_name)(*method_args, **method_kwargs)
            return [result] * len(self._indices(indices))

        def env_is_wrapped(self, wrapper_class, indices=None):
            return [False] * len(self._indices(indices))

        def _indices(self, indices):
            if indices is None:
                return range(self.num_envs)
            return [indices] if isinstance(indices, int) else list(indices)

    return SFMSB3VecEnv(vec_env)


def supersuit_vec_env(env, copies: int = 1):
    """The SuperSuit chain of a PettingZoo env as an SB3 ``VecEnv`` of ``copies`` x N agent slots, with
    a working ``seed()`` (copy c is reset with seed ``seed + c``; a ``start`` option such as
    ``start="jittered"`` makes the copies differ in positions, not only velocities)."""
    try:
        import supersuit as ss
        from stable_baselines3.common.vec_env import VecEnvWrapper
    except ImportError as error:
        raise ImportError("sfm_env.rl.sb3.supersuit_vec_env needs supersuit and stable-baselines3: "
                          "pip install 'sfm_env[rl]'") from error

    class Seedable(VecEnvWrapper):
        def __init__(self, venv):
            super().__init__(venv)
            self._seed = None

        def seed(self, seed=None):
            self._seed = seed
            return [seed] * self.num_envs

        def reset(self):
            inner = self.venv.venv  # SuperSuit's ConcatVecEnv, below its SB3VecEnvWrapper
            observations, self.venv.reset_infos = inner.reset(seed=self._seed)
            self._seed = None
            return observations

        def step_wait(self):
            return self.venv.step_wait()

    chain = ss.pettingzoo_env_to_vec_env_v1(ss.black_death_v3(env))
    return Seedable(ss.concat_vec_envs_v1(chain, copies, num_cpus=1, base_class="stable_baselines3"))


class SB3Policy:
    """A trained SB3 model as an sfm_env policy: ``act`` normalises the observations as in training
    (``normalizer``: the run's ``VecNormalize``, only its ``normalize_obs`` is used) and returns the
    model's deterministic actions, in ``action_mode`` (default ``"residual"``, as trained)."""

    def __init__(self, model, normalizer=None, *, action_mode: str = PPO_ACTION_MODE):
        self.model = model
        self.normalizer = normalizer
        self.action_mode = action_mode

    def act(self, observations):
        obs = np.asarray(observations, np.float32)
        if self.normalizer is not None:
            obs = self.normalizer.normalize_obs(obs)
        actions, _ = self.model.predict(obs, deterministic=True)
        return actions

    def __call__(self, observations: dict) -> dict:
        from ..policies import act_on_dict

        return act_on_dict(self, observations)


def load_ppo_policy(folder, *, best: bool = False) -> SB3Policy:
    """The PPO policy of a ``baselines/train_ppo.py`` folder: ``model.zip`` with ``vecnormalize.pkl``
    (``best=True``: ``best_model.zip`` / ``best_vecnormalize.pkl``), on the CPU; its action mode is
    the one ``result.json`` records (default ``"residual"``). A folder without the files is an
    :class:`~sfm_env.InvalidParameter` naming it; without stable-baselines3 (or torch) an
    ImportError naming the ``[rl]`` extra."""
    import json
    import pickle

    folder = Path(folder)
    prefix = "best_" if best else ""
    model_path, normalizer_path = folder / f"{prefix}model.zip", folder / f"{prefix}vecnormalize.pkl"
    missing = [str(p) for p in (model_path, normalizer_path) if not p.is_file()]
    if missing:
        raise InvalidParameter(f"PPO folder {str(folder)!r} lacks {', '.join(missing)} (a folder of "
                               f"baselines/train_ppo.py holds model.zip and vecnormalize.pkl)")
    try:
        from stable_baselines3 import PPO
    except ImportError as error:
        raise ImportError(f"loading the PPO policy {str(folder)!r} needs stable-baselines3 and torch: pip install "
                          f"'sfm_env[rl]' (install the CPU build of torch first, e.g. pip install torch==2.13.0 on "
                          f"this project's machines)") from error
    with open(normalizer_path, "rb") as f:
        normalizer = pickle.load(f)  # only normalize_obs is used: no env needed
    normalizer.training = False
    result_path = folder / "result.json"
    recorded = json.loads(result_path.read_text()) if result_path.is_file() else {}
    mode = recorded.get("action_mode", PPO_ACTION_MODE)
    return SB3Policy(PPO.load(model_path, device="cpu"), normalizer, action_mode=mode)
