"""Adapters to RL libraries (optional extras, imported lazily): :func:`sb3.sb3_vec_env` turns an
:class:`sfm_env.vector.SFMVectorEnv` into a Stable-Baselines3 ``VecEnv``."""
