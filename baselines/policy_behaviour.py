"""What a policy does, by distance to the door: its desired speed and heading against the plain SFM's.

    python baselines/policy_behaviour.py --task stiff --ppo runs/ppo-stiff-shared
    python baselines/policy_behaviour.py --task stiff --cem runs/cem-stiff
    python baselines/policy_behaviour.py --task stiff --density 3 0.3      # DensityAwarePolicy(3, 0.3)

Runs the policy on held-out seeds (the task's test seeds, the first ``--seeds``) until 80 % are out
and bins every agent decision by the agent's distance to the door's nearest point (observation
column ``TARGET_DISTANCE``). Per bin: the number of decisions, the desired speed as a multiple of
v_d (the plain SFM: x1.00), the mean |heading offset| from the direction to the door [deg] (the
SFM: 0), the *outward* heading [deg] (positive: turned away from the door's axis, towards the
wall the agent is closer to; negative: towards the axis) and the local density [p/m^2]. The
heading offset is the action's second component (``action_mode`` "relative" and "residual").
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import sfm_env
from sfm_env.envs.observations import LOCAL_DENSITY, PREFERRED_SPEED, TARGET_DISTANCE, TARGET_VECTOR
from sfm_env.envs.task import RESIDUAL_HEADING
from sfm_env.policies import DensityAwarePolicy, DesireForcePolicy
from sfm_env.tasks import get_task, task_names

BINS = (0.0, 1.0, 2.0, 3.0, 5.0, 8.0, 12.0, 30.0)  # distance to the door [m]


def decisions(policy, task: str, seeds, action_mode: str, fraction: float = 0.8) -> np.ndarray:
    """Rows (distance [m], density [p/m^2], speed / v_d, heading offset [rad], outward sign) of every
    agent decision until ``fraction`` of the crowd is out, over ``seeds``."""
    env = sfm_env.envs.make(task=task, action_mode=action_mode)
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        goal = fraction * env.sim.n_pedestrians  # the whole crowd (learners and background with controlled=)
        while env.agents and env.sim.n_evacuated < goal:
            names = list(obs)
            o = np.array([obs[a] for a in names])
            act = np.asarray(policy.act(o), float)
            act = np.clip(act, env.action_space(names[0]).low, env.action_space(names[0]).high)
            v_d = o[:, PREFERRED_SPEED]
            if action_mode == "residual":
                speed, heading = 1.0 + act[:, 0], RESIDUAL_HEADING * act[:, 1]  # the task's residual decoding
            else:
                speed, heading = act[:, 0] / v_d, act[:, 1]
            # the door is along +x; target vector y > 0: the door's axis is above, so turning
            # clockwise (negative offset) turns away from the axis
            outward = -np.sign(o[:, TARGET_VECTOR][:, 1])
            rows.append(np.c_[o[:, TARGET_DISTANCE], o[:, LOCAL_DENSITY], speed, heading, outward])
            obs, *_ = env.step(dict(zip(names, act.astype(np.float32))))
    env.close()
    return np.concatenate(rows)


def table(rows: np.ndarray) -> list[dict]:
    d, rho, speed, heading, outward = rows.T
    out = []
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        m = (d >= lo) & (d < hi)
        if not m.any():
            continue
        side = m & (outward != 0)
        out.append({"distance_m": f"{lo:g}-{hi:g}", "decisions": int(m.sum()),
                    "speed_over_v_d": float(speed[m].mean()),
                    "abs_heading_deg": float(np.degrees(np.abs(heading[m]).mean())),
                    "outward_heading_deg": float(np.degrees((heading[side] * outward[side]).mean())),
                    "density": float(rho[m].mean())})
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--task", choices=task_names(), default="stiff")
    ap.add_argument("--ppo", type=Path, default=None, help="folder of a train_ppo.py run (its final model)")
    ap.add_argument("--cem", type=Path, default=None, help="folder of a train_cem.py run")
    ap.add_argument("--density", type=float, nargs=2, default=None, metavar=("THRESHOLD", "FACTOR"),
                    help="DensityAwarePolicy(threshold, slow_factor) instead")
    ap.add_argument("--seeds", type=int, default=2, help="how many of the held-out seeds")
    ap.add_argument("--json", type=Path, default=None, help="also write the table here")
    args = ap.parse_args(argv)
    seeds = get_task(args.task).test_seeds[:args.seeds]
    if args.ppo:
        from policy_benchmark import ppo_policy

        policy, mode = ppo_policy(args.ppo), "residual"
    elif args.cem:
        from policy_benchmark import cem_policy

        policy, mode = cem_policy(args.task, args.cem), "relative"
    elif args.density:
        policy, mode = DensityAwarePolicy(threshold=args.density[0], slow_factor=args.density[1]), "relative"
    else:
        policy, mode = DesireForcePolicy(), "relative"
    rows = table(decisions(policy, args.task, seeds, mode))
    print("| distance to the door (m) | decisions | desired speed / v_d | abs heading (deg) | outward heading (deg) "
          "| density (p/m^2) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['distance_m']} | {r['decisions']} | {r['speed_over_v_d']:.2f} | {r['abs_heading_deg']:.1f} | "
              f"{r['outward_heading_deg']:+.1f} | {r['density']:.1f} |")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
