"""RL throughput: agent decisions/s and physics steps/s of the batched env on the RL tasks, at the
physics step they ran before and at the one they run now, and the PettingZoo env's dict-API
overhead against its physics, in one run.

    python benchmarks/rl_throughput.py                       # stiff and soft, 64 scenes x 225, both steps
    python benchmarks/rl_throughput.py --scenes 8 --steps 5  # quick

Names (never mixed): an **agent decision** is one agent's action in one control step; a
**physics step** is one pedestrian advanced by one integration step (dt). At control interval
0.1 s and dt = 1 ms one decision costs 100 physics steps.

Tasks (``sfm_env.tasks``): ``stiff`` (the paper's bottleneck, 225 pedestrians, k_n = 1.2e5,
v_d = 4) and ``soft`` (k_n = 0), each at :data:`PREVIOUS` (the step and integrator the task ran at
before issue #26: velocity Verlet at 1 ms and at the paper's 1e-4 s) and as the task runs now (its
integrator, split_implicit for both since 2026-12-25 (10 ms for ``stiff``, 2 ms for ``soft``), at the
validated step of its parameter region, ``dt=None``: ``sfm_env.stability.validated_dt``); the default policy's
actions (the plain SFM), full observations (9 + 5 K = 39 floats) and the task's reward. The
batched env (``sfm_env.make_vec``) is timed serially (``parallel=False``) and with its scenes
spread over the cores (``parallel=True``), alternately, fastest of ``--repeats``; within a step
it reports where the time goes (physics, observations, the rest). Speed-ups are new / previous
of the same run.
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
import pettingzoo

import sfm_env
from sfm_env.policies import DesireForcePolicy, act_on_dict

ENV_ID = "sfm_env/Bottleneck-v0"
#: the physics step [s] and integrator each task ran at before the steps validated in docs/accuracy.md
#: were adopted
PREVIOUS = {"stiff": {"dt": 1e-3, "integrator": "velocity_verlet"},
            "soft": {"dt": 1e-4, "integrator": "velocity_verlet"}}


def batched_run(*, scenes: int, steps: int, parallel: bool, env_kwargs: dict, task: str | None = None) -> dict:
    vec = sfm_env.make_vec(None if task else ENV_ID, num_envs=scenes, parallel=parallel, task=task,
                           **{"max_cycles": 100_000, **env_kwargs})
    obs, _ = vec.reset(seed=0)
    actions = np.c_[obs[:, 2], np.zeros(len(obs))].astype(np.float32)  # (v_d, 0): the plain SFM
    vec.step(actions)  # compile / warm
    physics = observe = 0.0
    step_of = vec.batch.step
    observe_of = vec.control.observe

    def timed_step(*args, **kwargs):
        nonlocal physics
        t = time.perf_counter()
        out = step_of(*args, **kwargs)
        physics += time.perf_counter() - t
        return out

    def timed_observe():
        nonlocal observe
        t = time.perf_counter()
        out = observe_of()
        observe += time.perf_counter() - t
        return out

    vec.batch.step = timed_step
    vec.control.observe = timed_observe
    start = time.perf_counter()
    for _ in range(steps):
        vec.step(actions)
    wall = time.perf_counter() - start
    decisions = steps * vec.num_envs
    physics_steps = decisions * vec.template.substeps
    return {"parallel": parallel, "scenes": scenes, "agents": vec.n_agents, "steps": steps, "wall_s": wall,
            "decisions_per_s": decisions / wall, "physics_steps_per_s": physics_steps / wall,
            "share_physics": physics / wall, "share_observations": observe / wall,
            "share_rest": 1.0 - (physics + observe) / wall, "dt": vec.template.dt, "integrator": vec.template.integrator,
            "task": task}


def parallel_env_overhead(*, steps: int, env_kwargs: dict) -> dict:
    """The PettingZoo env stepped with the plain SFM's actions; times inside one run: the whole
    ``env.step``, its physics (``sim.step``), observations and actions-in, and the policy's own
    dict -> array -> dict (``act_on_dict``, outside ``env.step``)."""
    env = pettingzoo.make("parallel", ENV_ID, **env_kwargs)
    obs, _ = env.reset(seed=0)
    policy = DesireForcePolicy()
    env.step(act_on_dict(policy, obs))
    parts = {"physics": 0.0, "observations": 0.0, "actions_in": 0.0}

    def timed(owner, name, key):
        inner = getattr(owner, name)

        def call(*args, **kwargs):
            t = time.perf_counter()
            out = inner(*args, **kwargs)
            parts[key] += time.perf_counter() - t
            return out
        setattr(owner, name, call)

    timed(env.sim, "step", "physics")
    timed(env.control, "observe", "observations")
    timed(env, "_action_arrays", "actions_in")
    timed(env.control, "set_desire", "actions_in")
    in_step = in_policy = 0.0
    for _ in range(steps):
        t = time.perf_counter()
        actions = act_on_dict(policy, obs)
        t1 = time.perf_counter()
        obs, *_ = env.step(actions)
        in_policy += t1 - t
        in_step += time.perf_counter() - t1
    physics = parts["physics"]
    wall = in_step + in_policy
    return {"steps": steps, "wall_s": wall, "decisions_per_s": steps * len(env.possible_agents) / wall,
            "ms_per_step": {"env_step": 1e3 * in_step / steps, "policy_dicts": 1e3 * in_policy / steps,
                            **{k: 1e3 * v / steps for k, v in parts.items()},
                            "rest": 1e3 * (in_step - sum(parts.values())) / steps},
            "overhead_vs_physics": (in_step - physics) / physics,
            "overhead_with_policy_dicts": (wall - physics) / physics, "dt": env.dt}


def describe(key: str, r: dict) -> str:
    return (f"{key:24s} {r['scenes']} x {r['agents']} agents, {r['integrator']} dt {r['dt']:g} s: "
            f"{r['decisions_per_s']:,.0f} agent decisions/s, {r['physics_steps_per_s'] / 1e6:,.1f} M physics steps/s "
            f"(physics {100 * r['share_physics']:.0f} %, observations {100 * r['share_observations']:.0f} %, "
            f"rest {100 * r['share_rest']:.0f} %)")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=64)
    ap.add_argument("--steps", type=int, default=20, help="control steps timed per run")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tasks", nargs="+", default=list(PREVIOUS), choices=sorted(PREVIOUS))
    ap.add_argument("--no-parallel", action="store_true", help="time the serial batch only")
    args = ap.parse_args(argv)
    best: dict = {}
    modes = (False,) if args.no_parallel else (False, True)
    for _ in range(args.repeats):
        for task in args.tasks:
            for which, physics in (("previous", PREVIOUS[task]), ("now", {"dt": None})):
                for parallel in modes:
                    run = batched_run(scenes=args.scenes, steps=args.steps, parallel=parallel,
                                      env_kwargs=physics, task=task)
                    key = f"{task} {which} {'parallel' if parallel else 'serial'}"
                    if key not in best or run["wall_s"] < best[key]["wall_s"]:
                        best[key] = run
        run = parallel_env_overhead(steps=args.steps * 3, env_kwargs=dict(
            n_pedestrians=225, desired_speed=4.0, k_n=1.2e5, max_cycles=100_000))
        if "parallel_env" not in best or run["wall_s"] < best["parallel_env"]["wall_s"]:
            best["parallel_env"] = run
    for task in args.tasks:
        for mode in ("serial", "parallel")[:len(modes)]:
            old, new = best[f"{task} previous {mode}"], best[f"{task} now {mode}"]
            print(describe(f"{task} previous {mode}", old))
            print(describe(f"{task} now {mode}", new))
            print(f"{task} {mode}: {new['decisions_per_s'] / old['decisions_per_s']:.2f}x the agent decisions/s")
    r = best["parallel_env"]
    ms = r["ms_per_step"]
    print(f"parallel_env      1 x 225 agents, dt {r['dt']:g} s: {r['decisions_per_s']:,.0f} agent "
          f"decisions/s; env.step outside its physics = {100 * r['overhead_vs_physics']:.1f} % of the physics "
          f"({100 * r['overhead_with_policy_dicts']:.1f} % with the policy's dict<->array); ms per step: physics "
          f"{ms['physics']:.3f}, observations {ms['observations']:.3f}, actions in {ms['actions_in']:.3f}, rest "
          f"{ms['rest']:.3f}, policy dicts {ms['policy_dicts']:.3f}")
    print(json.dumps(best))
    return best


if __name__ == "__main__":
    main()
