"""Short runs whose every bit the determinism tests compare across compile targets (and pin as
golden values): run as ``python tests/determinism_runs.py NAME...`` it prints one JSON line
``{name: sha256 of the state's bytes}``; ``NUMBA_CPU_NAME`` / ``NUMBA_CACHE_DIR`` in the
environment choose the instruction set the kernels are compiled for."""
from __future__ import annotations

import hashlib
import json
import sys

import numpy as np


#: [s] the env step of the golden env runs, pinned: the bottleneck's validated default step (1 ms
#: when these were recorded) may grow with new evidence without moving the determinism contract
GOLDEN_ENV_DT = 1e-3


def digest(*arrays) -> str:
    """SHA-256 of the arrays' bytes (float64 / float32 / bool / int, in order)."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def bottleneck_run():
    """The README's scene (225 pedestrians, v_d = 4 m/s, seed 0), 0.6 s at the paper's 1e-4 s: the
    crowd reaches the door and the contacts begin."""
    import sfm_env

    sim = sfm_env.Simulator(sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=4.0), seed=0),
                            dt=1e-4)
    sim.run(0.6)
    return digest(sim.positions, sim.velocities)


def corridor_run():
    """A dense periodic corridor (7 p/m^2, 12 m x 4 m, friction), 0.3 s: seam crossings and contacts."""
    import sfm_env

    sim = sfm_env.Simulator(sfm_env.scenarios.corridor(density=7.0, length=12.0, width=4.0, seed=0), dt=1e-4)
    sim.run(0.3)
    return digest(sim.positions, sim.velocities)


def adaptive_runs():
    """dt="auto" and dt="local" on 49 pedestrians of the bottleneck at v_d = 6 m/s, 1.5 s."""
    import sfm_env

    scene = sfm_env.scenarios.bottleneck(params=sfm_env.SFMParams(desired_speed=6.0), seed=3, n_pedestrians=49)
    states = []
    for dt in ("auto", "local"):
        sim = sfm_env.Simulator(scene, dt=dt)
        sim.run(1.5)
        states += [sim.positions, sim.velocities, np.array([sim.time, sim.steps])]
    return digest(*states)


def vector_episode():
    """Batched-env steps (2 scenes x 64 agents, "velocity" actions sampled from a seeded action
    space: headings without trigonometry), 30 control steps (3 s: the crowd at the door, in
    contact): observations and rewards."""
    import sfm_env

    env = sfm_env.make_vec("sfm_env/Bottleneck-v0", num_envs=2, n_pedestrians=64, desired_speed=3.0,
                           action_mode="velocity", max_cycles=30, seed=7, dt=GOLDEN_ENV_DT)
    env.action_space.seed(11)
    obs, _ = env.reset(seed=7)
    parts = [obs]
    for _ in range(30):
        obs, rewards, terminated, truncated, _ = env.step(env.action_space.sample())
        parts += [obs, rewards, terminated, truncated]
    return digest(*parts)


def relative_episode():
    """The PettingZoo env with "relative" actions (heading angles: the package's cos/sin), 30 cycles
    of 49 agents (3 s, contacts at the door)."""
    import pettingzoo
    import sfm_env  # noqa: F401 (registers the ids)

    env = pettingzoo.make("parallel", "sfm_env/Bottleneck-v0", n_pedestrians=49, desired_speed=3.0, max_cycles=30,
                          dt=GOLDEN_ENV_DT)
    obs, _ = env.reset(seed=5)
    for agent in env.possible_agents:
        env.action_space(agent).seed(5)
    parts = [np.stack([obs[a] for a in sorted(obs)])]
    while env.agents:
        obs, rewards, _, _, _ = env.step({a: env.action_space(a).sample() for a in env.agents})
        parts += [np.array([rewards[a] for a in sorted(rewards)], float)]
        if obs:
            parts += [np.stack([obs[a] for a in sorted(obs)])]
    return digest(*parts)


RUNS = {"bottleneck": bottleneck_run, "corridor": corridor_run, "adaptive": adaptive_runs, "vector": vector_episode,
        "relative": relative_episode}


def fingerprints(names) -> dict[str, str]:
    return {name: RUNS[name]() for name in names}


if __name__ == "__main__":
    print(json.dumps(fingerprints(sys.argv[1:] or list(RUNS))))
