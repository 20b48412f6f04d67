"""PPO, one policy shared by every pedestrian, on the batched env (Stable-Baselines3).

    python baselines/train_ppo.py --task stiff --reward shared --decisions 20_000_000 --out runs/ppo-stiff-shared
    python baselines/train_ppo.py --task stiff --reward time   --decisions 20_000_000 --out runs/ppo-stiff-time
    python baselines/train_ppo.py --task stiff --quick        # a couple of minutes: does it run, does it move

Needs the ``[rl]`` extra (``pip install 'sfm_env[rl]'``, CPU build of torch first).

Set-up: ``sfm_env.make_vec(task=...)`` (B scenes of the task, :mod:`sfm_env.tasks`) ->
:func:`sfm_env.rl.sb3.sb3_vec_env` (B x 225 agent slots; B x 10 for ``guides``) -> ``VecNormalize``
(observations and rewards) -> ``PPO("MlpPolicy")``.
Actions are ``action_mode="residual"``: zero is the plain SFM, so the policy starts at the SFM with
a small exploration noise (``log_std_init``). Rewards: ``shared`` (every agent gets minus the
crowd's time inside: the evacuation objective) or ``time`` (minus one's own time inside: selfish).

Every ``--eval-every`` agent decisions the deterministic policy is scored on the task's
validation seeds (``--eval-on validation``, default; the test seeds are for the final table) by its
evacuation time; the curve (decisions, wall time, t_e) goes to ``<out>/curve.csv``, the model and
the normalisation to ``<out>/model.zip`` and ``<out>/vecnormalize.pkl``, the best evaluation's to
``<out>/best_*`` (a selection on the validation seeds), a summary to ``<out>/result.json``. A folder
is a policy for ``sfm-env evaluate --policy ppo:FOLDER`` (:func:`sfm_env.rl.sb3.load_ppo_policy`).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.rl.sb3 import PPO_ACTION_MODE, SB3Policy  # noqa: F401  (SB3Policy: for older imports)
from sfm_env.tasks import get_task, task_names


def build(args):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecNormalize

    from sfm_env.rl.sb3 import sb3_vec_env

    extra = {"team_spirit": args.team_spirit} if args.reward == "team" else {}
    if args.reward == "crowd":  # paid until the scene ends, to those out too: the slots absorb
        extra["exit_mode"] = "absorb"
    vec = sfm_env.make_vec(task=args.task, num_envs=args.scenes, seed=0, action_mode=PPO_ACTION_MODE,
                           reward=args.reward, **extra)
    venv = VecNormalize(sb3_vec_env(vec), norm_obs=True, norm_reward=True, gamma=args.gamma)
    model = PPO("MlpPolicy", venv, n_steps=args.n_steps, batch_size=args.batch_size, n_epochs=args.epochs,
                learning_rate=args.learning_rate, gamma=args.gamma, gae_lambda=0.95, clip_range=0.2,
                ent_coef=0.0, seed=args.seed, device="cpu",
                policy_kwargs=dict(net_arch=[64, 64], log_std_init=args.log_std_init), verbose=0)
    if args.start_speed is not None:  # the mean action starts at a constant speed instead of the SFM
        import torch

        v_d = float(np.max(vec.template.task.default_speed))
        with torch.no_grad():
            model.policy.action_net.bias[0] = args.start_speed / v_d - 1.0  # residual: v_d (1 + a_speed)
    return model, venv


def evaluate_policy(model, venv, task, seeds):
    venv.training = False
    try:
        return get_task(task).score(SB3Policy(model, venv), seeds=seeds)
    finally:
        venv.training = True


def train(args) -> dict:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(args.threads)

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    model, venv = build(args)
    seeds = get_task(args.task).seeds(args.eval_on)[:args.eval_seeds]
    curve = []
    start = time.perf_counter()
    best = {"mean": np.inf}

    def record(decisions):
        nonlocal best
        t_eval = time.perf_counter()
        s = evaluate_policy(model, venv, args.task, seeds)
        row = {"decisions": decisions,
               "train_wall_s": round(t_eval - start - sum(r["eval_wall_s"] for r in curve), 1),
               "eval_wall_s": round(time.perf_counter() - t_eval, 1), "t_e": round(s["mean"], 3),
               "t_e_sem": round(s["sem"], 3)}
        curve.append(row)
        print(json.dumps(row), flush=True)
        if s["mean"] < best["mean"]:
            best = {**s, "decisions": decisions}
            model.save(out / "best_model.zip")
            venv.save(str(out / "best_vecnormalize.pkl"))
        with open(out / "curve.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            w.writeheader()
            w.writerows(curve)

    class Evaluate(BaseCallback):
        def __init__(self):
            super().__init__()
            self.next_eval = args.eval_every

        def _on_step(self):
            if self.num_timesteps >= self.next_eval:
                record(self.num_timesteps)
                self.next_eval += args.eval_every
            return True

    record(0)  # the untrained policy: its mean action is ~0 (the action head starts near zero): ~ the SFM
    model.learn(total_timesteps=args.decisions, callback=Evaluate())
    if curve[-1]["decisions"] < model.num_timesteps:
        record(model.num_timesteps)
    model.save(out / "model.zip")
    venv.save(str(out / "vecnormalize.pkl"))
    total = time.perf_counter() - start
    result = {"task": args.task, "reward": args.reward, "action_mode": PPO_ACTION_MODE,
              "eval_seeds": list(seeds), "decisions": int(model.num_timesteps),
              "wall_s": round(total, 1), "best": best, "final": curve[-1], "args": vars(args)}
    (out / "result.json").write_text(json.dumps(result, indent=1, default=str))
    print(json.dumps({k: result[k] for k in ("task", "reward", "decisions", "wall_s")}), flush=True)
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=task_names(), default="stiff")
    ap.add_argument("--reward", choices=("shared", "crowd", "team", "local", "time"), default="shared",
                    help="shared: the crowd's time inside while one is in; crowd: the same to everyone until the "
                         "scene ends (absorbing exits); team: (1 - tau) own + tau crowd / N (--team-spirit); "
                         "local: the time inside within the sensing circle (local shared reward); time: one's own "
                         "(selfish)")
    ap.add_argument("--team-spirit", type=float, default=0.5, help="tau of --reward team, in [0, 1]")
    ap.add_argument("--start-speed", type=float, default=None,
                    help="m/s: start the mean action at this constant speed (e.g. the best constant chosen on the "
                         "validation seeds) instead of the plain SFM (residual action 0)")
    ap.add_argument("--decisions", type=float, default=20e6, help="agent decisions of training (SB3 timesteps)")
    ap.add_argument("--scenes", type=int, default=4, help="scenes stepped together (B); slots = B x 225")
    ap.add_argument("--n-steps", type=int, default=32, help="control steps per slot per rollout")
    ap.add_argument("--batch-size", type=int, default=3600, help="minibatch; divides n_steps x slots (28,800)")
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--learning-rate", type=float, default=3e-4)
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--log-std-init", type=float, default=-1.0)
    ap.add_argument("--eval-every", type=float, default=2e6, help="agent decisions between evaluations")
    ap.add_argument("--eval-seeds", type=int, default=10, help="how many of the --eval-on seeds")
    ap.add_argument("--eval-on", choices=("validation", "test"), default="validation",
                    help="the seed set of the learning curve (and of best_model.zip's selection)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1: two runs share the 2 cores)")
    ap.add_argument("--out", default="runs/ppo")
    ap.add_argument("--quick", action="store_true", help="300k decisions, 2 evaluation seeds")
    args = ap.parse_args(argv)
    if args.quick:
        args.decisions, args.eval_every, args.eval_seeds = 3e5, 1.5e5, 2
    args.decisions, args.eval_every = int(args.decisions), int(args.eval_every)
    return train(args)


if __name__ == "__main__":
    main()
