"""Cross-entropy method on a linear policy (numpy only) for the shared crowd reward.

    nice -n 10 python baselines/train_cem.py --n-pedestrians 40 --horizon 100 --iterations 6 --population 10
    python baselines/train_cem.py --task stiff --horizon 400 --iterations 8 --population 12 --out runs/cem-stiff

Policy: :class:`sfm_env.policies.LinearPolicy` (all-zero parameters = the plain SFM, the
starting mean). Score of a parameter vector: the shared return (minus the person-seconds spent
inside the room during ``horizon`` control steps) averaged over ``--seeds``. Each iteration
samples ``population`` vectors from N(mean, sigma^2), keeps the best ``elite`` fraction and
refits mean and sigma. Prints the default policy's score and the best mean's.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.policies import LinearPolicy, act_on_dict


def shared_return(env, policy, seeds) -> float:
    """Mean over seeds of minus the crowd's person-seconds inside (the shared reward, summed once)."""
    total = 0.0
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        while env.agents:
            obs, rew, *_ = env.step(act_on_dict(policy, obs))
            total += next(iter(rew.values()), 0.0)
    return total / len(seeds)


def train(*, n_pedestrians=40, horizon=100, iterations=6, population=10, elite=0.3, sigma=0.5, seeds=(0, 1),
          desired_speed=2.0, seed=0, log=print, env_kwargs=None, env_id="sfm_env/Bottleneck-v0"):
    """CEM on ``env_id`` (``env_kwargs``: a benchmark task's settings, :mod:`sfm_env.tasks`, instead
    of ``n_pedestrians``/``desired_speed``); returns ``(default score, best score, best params)``."""
    settings = dict(n_pedestrians=n_pedestrians, desired_speed=desired_speed) if env_kwargs is None else env_kwargs
    env = sfm_env.envs.make(env_id, **{**settings, "max_cycles": horizon, "reward": "shared"})
    scale = np.maximum(np.abs(env.obs_high.astype(float)), 1e-6)
    size = LinearPolicy.n_params(len(scale))
    rng = np.random.default_rng(seed)
    mean, std = np.zeros(size), np.full(size, sigma)
    baseline = shared_return(env, LinearPolicy(mean, scale=scale), seeds)
    log(f"default policy (SFM): shared return {baseline:.2f} person-s")
    n_elite = max(1, int(round(elite * population)))
    best = (baseline, mean.copy())
    for it in range(iterations):
        samples = mean + std * rng.standard_normal((population, size))
        scores = np.array([shared_return(env, LinearPolicy(p, scale=scale), seeds) for p in samples])
        top = samples[np.argsort(scores)[::-1][:n_elite]]
        mean, std = top.mean(axis=0), top.std(axis=0) + 0.02
        score = shared_return(env, LinearPolicy(mean, scale=scale), seeds)
        if score > best[0]:
            best = (score, mean.copy())
        log(f"iter {it + 1}: best sample {scores.max():.2f}, elite mean {score:.2f} person-s")
    log(f"improvement over the SFM: {best[0] - baseline:+.2f} person-s ({100 * (1 - best[0] / baseline):.1f} % less "
        f"time inside)")
    return baseline, best[0], best[1]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n-pedestrians", type=int, default=40)
    parser.add_argument("--horizon", type=int, default=100, help="control steps per episode")
    parser.add_argument("--iterations", type=int, default=6)
    parser.add_argument("--population", type=int, default=10)
    parser.add_argument("--sigma", type=float, default=0.5)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--desired-speed", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--task", default=None, help="a task of sfm_env.tasks (its env and settings)")
    parser.add_argument("--out", default=None, help="folder for params.npy and result.json")
    args = parser.parse_args(argv)
    env_kwargs, env_id = None, "sfm_env/Bottleneck-v0"
    if args.task:
        from sfm_env.tasks import get_task

        task = get_task(args.task)
        env_kwargs, env_id = {k: v for k, v in task.kwargs().items() if k != "max_cycles"}, task.env_id
    t0 = time.perf_counter()
    baseline, best, params = train(n_pedestrians=args.n_pedestrians, horizon=args.horizon, iterations=args.iterations,
                                   population=args.population, sigma=args.sigma, seeds=args.seeds,
                                   desired_speed=args.desired_speed, seed=args.seed, env_kwargs=env_kwargs,
                                   env_id=env_id)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        np.save(out / "params.npy", params)
        used = {k: v for k, v in vars(args).items()
                if not (args.task and k in ("n_pedestrians", "desired_speed"))}  # a task's settings win
        (out / "result.json").write_text(json.dumps({"task": args.task, "env": env_kwargs, "default_score": baseline,
                                                     "best_score": best, "wall_s": time.perf_counter() - t0,
                                                     "args": used}, indent=1))


if __name__ == "__main__":
    main()
