"""The policy benchmark of docs/benchmark.md: every policy on a task's held-out seeds, by evacuation time.

    python baselines/policy_benchmark.py --task stiff                       # hand-made policies (~3 min)
    python baselines/policy_benchmark.py --task stiff --cem runs/cem-stiff \
        --ppo "shared reward=runs/ppo-stiff-shared" --ppo "time reward=runs/ppo-stiff-time" \
        --figure docs/figures/ppo_curves.png

Policies: the plain SFM (everyone at the task's v_d), the best constant desired speed (a grid),
:class:`~sfm_env.policies.DensityAwarePolicy` (a grid of its two settings, best reported),
CEM's linear policy (``--cem`` folder of ``baselines/train_cem.py``) and PPO models
(``--ppo name=folder`` of ``baselines/train_ppo.py``: the final model, not the best of its
evaluation curve, which would be a selection on the test seeds). Every
policy is scored on the same ``rl_tasks.EVAL_SEEDS`` (never trained on). Results go to
``docs/benchmark/<task>.json`` (``--out``); the table is printed as markdown.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.policies import ConstantSpeedPolicy, DensityAwarePolicy, DesireForcePolicy, LinearPolicy

import rl_tasks
from _common import key_value

REPO = Path(__file__).resolve().parents[1]
SPEEDS = (1.0, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0)
DENSITY_SETTINGS = ((2.0, 0.5), (3.0, 0.5), (3.0, 0.3), (4.0, 0.3), (5.0, 0.3))


def timed_score(policy, task, **overrides):
    t0 = time.perf_counter()
    s = rl_tasks.score(policy, task, **overrides)
    s["wall_s"] = round(time.perf_counter() - t0, 1)
    return s


def hand_made(task: str, log=print, **overrides) -> dict:
    rows = {}
    rows["SFM (v_d everywhere)"] = timed_score(DesireForcePolicy(), task, **overrides)
    log("SFM", rows["SFM (v_d everywhere)"]["mean"])
    grid = {}
    for v in SPEEDS:
        grid[v] = timed_score(ConstantSpeedPolicy(v), task, **overrides)
        log(f"constant {v}", grid[v]["mean"])
    best = min(grid, key=lambda v: grid[v]["mean"])
    rows[f"best constant speed ({best:g} m/s of {len(SPEEDS)})"] = {**grid[best], "grid": {
        str(v): round(s["mean"], 3) for v, s in grid.items()}}
    dgrid = {}
    for threshold, factor in DENSITY_SETTINGS:
        dgrid[(threshold, factor)] = timed_score(DensityAwarePolicy(threshold=threshold, slow_factor=factor), task,
                                                 **overrides)
        log(f"density {threshold} {factor}", dgrid[(threshold, factor)]["mean"])
    th, fa = min(dgrid, key=lambda k: dgrid[k]["mean"])
    rows[f"DensityAwarePolicy (best of {len(DENSITY_SETTINGS)}: rho > {th:g} -> x{fa:g})"] = {
        **dgrid[(th, fa)], "grid": {f"{a:g},{b:g}": round(s["mean"], 3) for (a, b), s in dgrid.items()}}
    return rows


def cem_policy(task: str, folder: Path, **overrides) -> LinearPolicy:
    """The linear policy of a ``train_cem.py`` run (``params.npy``), scaled by the task env's bounds."""
    env = sfm_env.envs.make(rl_tasks.ENV_ID, **rl_tasks.task_kwargs(task, **overrides))
    scale = np.maximum(np.abs(env.obs_high.astype(float)), 1e-6)
    return LinearPolicy(np.load(folder / "params.npy"), scale=scale)


def cem_row(task: str, folder: Path, **overrides) -> dict:
    result = json.loads((folder / "result.json").read_text())
    return {**timed_score(cem_policy(task, folder, **overrides), task, **overrides),
            "train_wall_s": round(result["wall_s"], 1)}


def ppo_policy(folder: Path):
    """The final model of a ``train_ppo.py`` run (``model.zip``, not the curve's best: no selection
    on the test seeds) with its observation normalisation, as an sfm_env policy (residual actions)."""
    import pickle

    from stable_baselines3 import PPO

    from train_ppo import SB3Policy

    with open(folder / "vecnormalize.pkl", "rb") as f:
        normalizer = pickle.load(f)  # only normalize_obs is used: no env needed
    normalizer.training = False
    return SB3Policy(PPO.load(folder / "model.zip", device="cpu"), normalizer)


def ppo_row(task: str, folder: Path, **overrides) -> dict:
    result = json.loads((folder / "result.json").read_text())
    row = timed_score(ppo_policy(folder), task, action_mode="residual", **overrides)
    return {**row, "train_wall_s": result["wall_s"], "train_decisions": result["decisions"],
            "best_at_decisions": result["best"]["decisions"]}


def plot_curves(curves: dict, reference: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for name, folder in curves.items():
        rows = np.genfromtxt(folder / "curve.csv", delimiter=",", names=True)
        ax.errorbar(rows["decisions"] / 1e6, rows["t_e"], yerr=rows["t_e_sem"], marker="o", ms=3, capsize=2,
                    label=f"PPO, {name}")
    for (label, value), style in zip(reference.items(), ("--", ":", "-.")):
        ax.axhline(value, ls=style, color="gray", label=label)
    ax.set_xlabel("training: agent decisions (millions)")
    ax.set_ylabel("evacuation time t_e (s), held-out seeds")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=sorted(rl_tasks.TASKS), default="stiff")
    ap.add_argument("--cem", action="append", default=[],
                    help="[NAME=]FOLDER of a train_cem.py run (the row is 'CEM, linear policy (shared return)[, NAME]'; "
                         "repeatable)")
    ap.add_argument("--ppo", action="append", default=[],
                    help="NAME=FOLDER of a train_ppo.py run (the row is 'PPO, NAME'; repeatable)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", type=key_value,
                    help="change an env setting for every policy (e.g. wall_model=segment: policies trained on "
                         "the paper's walls, scored on another wall rule); VALUE is JSON or a string")
    ap.add_argument("--skip-hand-made", action="store_true", help="reuse the hand-made rows of --out")
    ap.add_argument("--out", type=Path, default=None, help="default docs/benchmark/<task>.json")
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    overrides = dict(args.set)
    suffix = "".join(f"-{k}-{v}" for k, v in overrides.items())
    out = args.out or REPO / "docs" / "benchmark" / f"{args.task}{suffix}.json"
    if args.skip_hand_made and out.exists():
        rows = json.loads(out.read_text())["policies"]
    else:
        rows = hand_made(args.task, **overrides)
    rows = {k: v for k, v in rows.items() if not k.startswith(("CEM", "PPO"))}
    for item in args.cem:
        name, _, folder = item.rpartition("=")
        label = "CEM, linear policy (shared return)" + (f", {name}" if name else "")
        rows[label] = cem_row(args.task, Path(folder), **overrides)
    ppo = dict(item.split("=", 1) for item in args.ppo)
    for name, folder in ppo.items():
        rows[f"PPO, {name}"] = ppo_row(args.task, Path(folder), **overrides)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"task": args.task, "settings": rl_tasks.task_kwargs(args.task, **overrides),
                               "eval_seeds": list(rl_tasks.EVAL_SEEDS), "policies": rows}, indent=1))
    print(f"| policy ({args.task}) | t_e (s), {len(rl_tasks.EVAL_SEEDS)} held-out seeds, mean ± std | vs the SFM |")
    print("|---|---|---|")
    sfm = next(iter(rows.values()))["mean"]
    for name, r in rows.items():
        std = float(np.std(r["times"], ddof=1))
        print(f"| {name} | {r['mean']:.2f} ± {std:.2f} | {100 * (r['mean'] / sfm - 1):+.1f} % |")
    if args.figure and ppo:
        reference = {k: v["mean"] for k, v in rows.items() if k.startswith(("SFM", "best constant"))}
        plot_curves({n: Path(f) for n, f in ppo.items()}, reference, args.figure)


if __name__ == "__main__":
    main()
