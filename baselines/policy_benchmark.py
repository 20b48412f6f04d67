"""The policy benchmark of docs/benchmark.md: policies on a task's seeds, by evacuation time.

    python baselines/policy_benchmark.py --task stiff                        # hand-made policies (~6 min)
    python baselines/policy_benchmark.py --task stiff --only sfm constant --seeds 1000000 1000001
    python baselines/policy_benchmark.py --task stiff --only ppo --ppo "shared reward=baselines/trained/ppo-stiff-shared"
    python baselines/policy_benchmark.py --task stiff --cem runs/cem-stiff \
        --ppo "shared reward=runs/ppo-stiff-shared" --ppo "time reward=runs/ppo-stiff-time" \
        --figure docs/figures/ppo_curves.png

Policies (``--only`` picks among them; default all that apply): ``sfm`` the plain SFM (everyone at
the task's v_d), ``constant`` the best constant desired speed (a grid), ``density``
:class:`~sfm_env.policies.DensityAwarePolicy` (a grid of its two settings, best reported), ``cem``
CEM's linear policy (``--cem`` folders of ``baselines/train_cem.py``) and ``ppo`` PPO models
(``--ppo name=folder`` of ``baselines/train_ppo.py``: the final model, not the best of its
evaluation curve). Every policy is scored on the same seeds: ``--seeds`` (seeds, or a seed set of
the task: ``test``, default, or ``validation``; :mod:`sfm_env.tasks`). Results go to ``--out``
(default ``runs/benchmark/<task>.json``, outside docs/: the committed tables in
``docs/benchmark/`` are written only when asked for); the table is printed as markdown.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.policies import ConstantSpeedPolicy, DensityAwarePolicy, DesireForcePolicy, LinearPolicy
from sfm_env.tasks import SEED_SETS, get_task, task_names

from _common import key_value

REPO = Path(__file__).resolve().parents[1]
SPEEDS = (1.0, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0)
DENSITY_SETTINGS = ((2.0, 0.5), (3.0, 0.5), (3.0, 0.3), (4.0, 0.3), (5.0, 0.3))
#: the row kinds of --only
ROW_KINDS = ("sfm", "constant", "density", "cem", "ppo")
#: the default --out folder (outside docs/)
DEFAULT_OUT = REPO / "runs" / "benchmark"


def timed_score(policy, task, seeds, **overrides):
    t0 = time.perf_counter()
    s = get_task(task).score(policy, seeds=seeds, **overrides)
    s["wall_s"] = round(time.perf_counter() - t0, 1)
    return s


def best_of(grid_policies: dict, task: str, seeds, select_seeds, **overrides) -> tuple:
    """``(best key, its score on seeds, the grid's means)`` of ``{key: policy}``: the grid scored on
    ``select_seeds`` (None: on ``seeds`` themselves), the winner then scored on ``seeds``."""
    on = seeds if select_seeds is None else select_seeds
    grid = {key: timed_score(policy, task, on, **overrides) for key, policy in grid_policies.items()}
    best = min(grid, key=lambda key: grid[key]["mean"])
    score = grid[best] if select_seeds is None else timed_score(grid_policies[best], task, seeds, **overrides)
    return best, score, {key: round(s["mean"], 3) for key, s in grid.items()}


def hand_made(task: str, seeds, log=print, only=ROW_KINDS, select_seeds=None, **overrides) -> dict:
    """The hand-made rows of ``only`` (``sfm``, ``constant``, ``density``) on ``seeds``; the grids'
    settings chosen on ``select_seeds`` (None: on ``seeds``)."""
    rows = {}
    chosen = "" if select_seeds is None else ", chosen on the validation seeds"
    if "sfm" in only:
        rows["SFM (v_d everywhere)"] = timed_score(DesireForcePolicy(), task, seeds, **overrides)
        log("SFM", rows["SFM (v_d everywhere)"]["mean"])
    if "constant" in only:
        best, score, grid = best_of({v: ConstantSpeedPolicy(v) for v in SPEEDS}, task, seeds, select_seeds,
                                    **overrides)
        log(f"constant grid {grid}; best {best}", score["mean"])
        rows[f"best constant speed ({best:g} m/s of {len(SPEEDS)}{chosen})"] = {
            **score, "grid": {str(v): m for v, m in grid.items()}}
    if "density" in only:
        best, score, grid = best_of({(th, fa): DensityAwarePolicy(threshold=th, slow_factor=fa)
                                     for th, fa in DENSITY_SETTINGS}, task, seeds, select_seeds, **overrides)
        log(f"density grid {grid}; best {best}", score["mean"])
        rows[f"DensityAwarePolicy (best of {len(DENSITY_SETTINGS)}{chosen}: rho > {best[0]:g} -> x{best[1]:g})"] = {
            **score, "grid": {f"{a:g},{b:g}": m for (a, b), m in grid.items()}}
    return rows


def cem_policy(task: str, folder: Path, **overrides) -> LinearPolicy:
    """The linear policy of a ``train_cem.py`` run (``params.npy``), scaled by the task env's bounds."""
    env = sfm_env.envs.make(task=task, **overrides)
    scale = np.maximum(np.abs(env.obs_high.astype(float)), 1e-6)
    return LinearPolicy(np.load(folder / "params.npy"), scale=scale)


def cem_row(task: str, folder: Path, seeds, **overrides) -> dict:
    result = json.loads((folder / "result.json").read_text())
    return {**timed_score(cem_policy(task, folder, **overrides), task, seeds, **overrides),
            "train_wall_s": round(result["wall_s"], 1)}


def ppo_policy(folder: Path):
    """The final model of a ``train_ppo.py`` run (``model.zip``, not the curve's best) with its
    observation normalisation, as an sfm_env policy (residual actions: ``sfm_env.rl.sb3.load_ppo_policy``)."""
    from sfm_env.rl.sb3 import load_ppo_policy

    return load_ppo_policy(folder)


def ppo_row(task: str, folder: Path, seeds, **overrides) -> dict:
    result = json.loads((folder / "result.json").read_text())
    row = timed_score(ppo_policy(folder), task, seeds, **overrides)
    return {**row, "train_wall_s": result["wall_s"], "train_decisions": result["decisions"],
            "best_at_decisions": result["best"]["decisions"]}


def seeds_of(task: str, given: list[str]) -> tuple[list[int], str]:
    """The seeds of ``--seeds`` (integers, or one seed set's name) and how to call them."""
    if len(given) == 1 and given[0] in SEED_SETS:
        return get_task(task).seeds(given[0]), f"{given[0]} seeds"
    try:
        return [int(s) for s in given], "seeds"
    except ValueError:
        raise SystemExit(f"--seeds takes integers or one of {SEED_SETS}, got {given}") from None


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
    ap.add_argument("--task", choices=task_names(), default="stiff")
    ap.add_argument("--seeds", nargs="+", default=["test"],
                    help=f"episode seeds, or one seed set of the task ({', '.join(SEED_SETS)}; default test)")
    ap.add_argument("--only", nargs="+", choices=ROW_KINDS, default=list(ROW_KINDS),
                    help="the rows to score (default all; cem/ppo rows need --cem/--ppo folders)")
    ap.add_argument("--cem", action="append", default=[],
                    help="[NAME=]FOLDER of a train_cem.py run (the row is 'CEM, linear policy (shared return)[, NAME]'; "
                         "repeatable)")
    ap.add_argument("--ppo", action="append", default=[],
                    help="NAME=FOLDER of a train_ppo.py run (the row is 'PPO, NAME'; repeatable)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", type=key_value,
                    help="change an env setting for every policy (e.g. wall_model=segment: policies trained on "
                         "the paper's walls, scored on another wall rule); VALUE is JSON or a string")
    ap.add_argument("--select-on", choices=SEED_SETS, default=None,
                    help="choose the grids' settings (best constant, DensityAware) on this seed set of the task "
                         "and score the choice on --seeds (default: chosen on --seeds themselves)")
    ap.add_argument("--skip-hand-made", action="store_true", help="reuse the hand-made rows of --out")
    ap.add_argument("--out", type=Path, default=None,
                    help="default runs/benchmark/<task>.json (outside docs/)")
    ap.add_argument("--figure", type=Path, default=None)
    args = ap.parse_args(argv)
    overrides = dict(args.set)
    seeds, seeds_name = seeds_of(args.task, args.seeds)
    suffix = "".join(f"-{k}-{v}" for k, v in overrides.items())
    out = args.out or DEFAULT_OUT / f"{args.task}{suffix}.json"
    if args.skip_hand_made and out.exists():
        rows = json.loads(out.read_text())["policies"]
    else:
        select = None if args.select_on is None else get_task(args.task).seeds(args.select_on)
        rows = hand_made(args.task, seeds, only=args.only, select_seeds=select, **overrides)
    rows = {k: v for k, v in rows.items() if not k.startswith(("CEM", "PPO"))}
    for item in args.cem if "cem" in args.only else ():
        name, _, folder = item.rpartition("=")
        label = "CEM, linear policy (shared return)" + (f", {name}" if name else "")
        rows[label] = cem_row(args.task, Path(folder), seeds, **overrides)
    ppo = dict(item.split("=", 1) for item in args.ppo) if "ppo" in args.only else {}
    for name, folder in ppo.items():
        rows[f"PPO, {name}"] = ppo_row(args.task, Path(folder), seeds, **overrides)
    if not rows:
        raise SystemExit(f"nothing to score: --only {' '.join(args.only)} without the --cem/--ppo folders it needs")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"task": args.task, "settings": get_task(args.task).kwargs(**overrides),
                               "eval_seeds": list(seeds), "select_on": args.select_on, "policies": rows}, indent=1))
    print(f"| policy ({args.task}) | t_e (s), {len(seeds)} {seeds_name}, mean ± sample std | vs the first row |")
    print("|---|---|---|")
    first = next(iter(rows.values()))["mean"]
    for name, r in rows.items():
        std = float(np.std(r["times"], ddof=1)) if len(r["times"]) > 1 else 0.0
        print(f"| {name} | {r['mean']:.2f} ± {std:.2f} | {100 * (r['mean'] / first - 1):+.1f} % |")
    print(f"written to {out}")
    if args.figure and ppo:
        reference = {k: v["mean"] for k, v in rows.items() if k.startswith(("SFM", "best constant"))}
        plot_curves({n: Path(f) for n, f in ppo.items()}, reference, args.figure)


if __name__ == "__main__":
    main()
