"""Command line: ``sfm-env run SCENE ...`` for any registered scene (and the subcommands other modules add).

    sfm-env run bottleneck --desired-speed 4 --k-n 1.2e5 --seed 0 --plot final.png
    sfm-env run corridor --density 7 --duration 5 --out run.npz

prints a one-line JSON summary (evacuation time, mean speed, wall time, steps, ...).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InvalidParameter, SFMError
from .scenarios.registry import all_scenes, option_descriptions, scene_names, scene_spec
from .params import SFMParams, field_descriptions
from .simulator import DEFAULT_DISPLACEMENT_LIMIT, INTEGRATORS
from .kernels.ieee_math import norm_of

def _add_param_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("model parameters (SFMParams; paper defaults)")
    descriptions = field_descriptions()
    for field in dataclasses.fields(SFMParams):
        flag = "--" + field.name.replace("_", "-").lower()
        if field.name in ("A", "B"):
            flag = f"--{field.name}"
        group.add_argument(flag, dest=field.name, type=float, default=None,
                           help=f"{descriptions[field.name]} (default {field.default:g})")
    group.add_argument("--reduced", nargs=3, type=float, metavar=("A", "K", "K_C"), default=None,
                       help="set the reduced numbers (𝒜, 𝒦, 𝒦c) instead of A, k_t, k_n (paper: 14.3 137 68.6)")


def _params_from_args(args) -> SFMParams:
    fields = {f.name: getattr(args, f.name) for f in dataclasses.fields(SFMParams)
              if getattr(args, f.name) is not None}
    if args.reduced is not None:
        clash = {"A", "k_n", "k_t"} & set(fields)
        if clash:
            raise SystemExit(f"sfm-env: --reduced sets A, k_t and k_n; do not also pass {sorted(clash)}")
        a, k, kc = args.reduced
        return SFMParams.from_reduced(A=a, K=k, K_c=kc, **fields)
    return SFMParams(**fields)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="sfm-env", description="Social Force Model crowd simulator")
    parser.add_argument("--version", action="version", version=f"sfm_env {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run a registered scene and print a JSON summary",
                         formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    run.add_argument("scene", choices=scene_names(), help="registered scene (sfm_env.scenarios.registry)")
    run.add_argument("--seed", type=int, default=0, help="random seed (initial velocities, re-injection)")
    run.add_argument("--dt", type=_dt_value, default=1e-4,
                     help="time step [s], 'auto' (the stability estimate's step) or 'local' (local time stepping: "
                          "each pedestrian in a step class of its own; velocity Verlet)")
    run.add_argument("--integrator", default="velocity_verlet", choices=sorted(INTEGRATORS),
                     help="time integrator (velocity_verlet_limited: the authors' capped method, never a default; "
                          "the JSON then reports limited_velocities)")
    run.add_argument("--displacement-limit", type=float, default=DEFAULT_DISPLACEMENT_LIMIT,
                     help="velocity_verlet_limited only: the most a pedestrian moves in one step [m]")
    _add_param_arguments(run)
    _add_scene_arguments(run)
    r = run.add_argument_group("run")
    r.add_argument("--fraction", type=float, default=0.8,
                   help="evacuated fraction that ends a run of a scene with exits (0.8 = 180 of 225)")
    r.add_argument("--t-max", type=float, default=600.0, help="give up after this simulated time [s]")
    r.add_argument("--duration", type=float, default=None,
                   help="simulated time [s] (default 5 for scenes without exits or with --reinject; scenes with "
                        "exits run to --fraction)")
    o = run.add_argument_group("output")
    o.add_argument("--out", type=Path, default=None,
                   help="write the trajectory: .npz (arrays) or any other suffix as PedPy text (id frame x y z)")
    o.add_argument("--record-interval", type=float, default=0.1,
                   help="seconds between recorded trajectory/video frames [s]")
    o.add_argument("--plot", type=Path, default=None, help="write a picture of the final state (PNG/PDF/SVG)")
    o.add_argument("--video", type=Path, default=None,
                   help="write an animation (.gif, or .mp4 with imageio-ffmpeg; needs the [video] extra)")
    o.add_argument("--color-by", choices=["speed", "contacts"], default="speed", help="video colouring")
    o.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    run.set_defaults(handler=run_command)

    from .evaluation import add_evaluate_arguments, run_evaluate
    evaluate = sub.add_parser("evaluate", help="score a policy on an environment by evacuation time",
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_evaluate_arguments(evaluate)
    evaluate.set_defaults(handler=run_evaluate)

    from .sweep import add_sweep_arguments, run_sweep_from_args
    sweep = sub.add_parser("sweep", help="run a parameter grid x seeds (resumable) into one table",
                           formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_sweep_arguments(sweep)
    sweep.set_defaults(handler=run_sweep_from_args)

    from .validation.cli import add_validate_arguments, run_validate
    validate = sub.add_parser("validate", help="predict laboratory experiments (Jülich corridor, Wuppertal "
                              "bottleneck) and compare with their trajectories (PedPy; docs/validation.md)",
                              formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add_validate_arguments(validate)
    validate.set_defaults(handler=run_validate)
    return parser


def _option_flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def _parse_optional_float(text: str):
    return None if text.strip().lower() == "none" else float(text)


def _dt_value(text: str):
    """``--dt``: a step [s], ``auto`` or ``local``."""
    if text in ("auto", "local"):
        return text
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a step in s, 'auto' or 'local', got {text!r}") from None


def _add_scene_arguments(parser: argparse.ArgumentParser) -> None:
    """A flag for every option of every registered scene (from the builders' signatures and the
    ``name : description`` lines of their docstrings); each applies to the scenes that take it."""
    group = parser.add_argument_group("scene options (default: the scene's own; each flag names the scenes "
                                      "that take it)")
    takers: dict[str, list[str]] = {}
    first: dict[str, tuple] = {}
    for spec in all_scenes():
        descriptions = option_descriptions(spec.builder)
        for name, default in spec.options.items():
            takers.setdefault(name, []).append(spec.name)
            first.setdefault(name, (default, descriptions.get(name, name)))
    for name, (default, description) in first.items():
        kind = {bool: None, int: int, float: float, str: str}.get(type(default), _parse_optional_float)
        text = f"{description} [{', '.join(takers[name])}; default {default!r}]"
        if kind is None:
            group.add_argument(_option_flag(name), dest=f"scene_{name}", action=argparse.BooleanOptionalAction,
                               default=argparse.SUPPRESS, help=text)
        else:
            group.add_argument(_option_flag(name), dest=f"scene_{name}", type=kind, default=argparse.SUPPRESS,
                               metavar=name.upper(), help=text)


def _make_scene(args, params: SFMParams):
    spec = scene_spec(args.scene)
    given = {key[len("scene_"):]: value for key, value in vars(args).items() if key.startswith("scene_")}
    foreign = sorted(set(given) - set(spec.options))
    if foreign:
        raise InvalidParameter(f"{', '.join(_option_flag(n) for n in foreign)} is not an option of scene "
                               f"{args.scene!r}; its options: {', '.join(_option_flag(n) for n in spec.options)}")
    return spec.build(params=params, seed=args.seed, **given)


def run_command(args) -> dict:
    """Run one scene as the flags say; returns (and prints) the summary dict."""
    from .simulator import Simulator
    from .trajectories import TrajectoryRecorder

    for flag, path in (("--out", args.out), ("--plot", args.plot), ("--video", args.video)):
        if path is not None:
            _prepare_output(flag, path)
    params = _params_from_args(args)
    scene = _make_scene(args, params)
    compile0 = time.perf_counter()
    warm_up = Simulator(scene.subset(range(min(scene.n_pedestrians, 4))), dt=args.dt, integrator=args.integrator,
                        displacement_limit=args.displacement_limit)
    warm_up.step(2)  # loads (or compiles) every kernel the run needs, so that wall_time is the run's alone
    compile_time = time.perf_counter() - compile0
    sim = Simulator(scene, dt=args.dt, integrator=args.integrator, displacement_limit=args.displacement_limit)
    recorder = TrajectoryRecorder(frame_interval=args.record_interval) if args.out else None
    frames: list = []
    observers = []
    if recorder is not None:
        observers.append(recorder.record)
    if args.video is not None:
        from .rendering import render_frame
        observers.append(lambda s: frames.append(render_frame(simulator=s, color_by=args.color_by)))
    progress = not args.no_progress and not observers
    wall0 = time.perf_counter()
    evacuation = None
    if len(scene.exits) and scene.reinjection is None:
        evacuation = _run_observed(sim, observers, args.record_interval,
                                   until_evacuated=(args.fraction, args.t_max), progress=progress)
    else:
        duration = args.duration if args.duration is not None else 5.0
        _run_observed(sim, observers, args.record_interval, duration=duration, progress=progress)
    wall = time.perf_counter() - wall0
    v = sim.velocities[sim.active]
    summary = {
        "scene": args.scene,
        "n_pedestrians": scene.n_pedestrians,
        "params": dataclasses.asdict(params),
        "reduced": params.reduced() if params.desired_speed > 0 else None,
        "seed": args.seed,
        "dt": sim.dt,
        "dt_mode": "local" if sim.local_dt else "auto" if sim.auto_dt else "fixed",
        "integrator": sim.integrator,
        "simulated_time": round(sim.time, 6),
        "steps": sim.steps,
        "wall_time": round(wall, 3),
        "compile_time": round(compile_time, 3),
        "wall_seconds_per_simulated_second": round(wall / sim.time, 4) if sim.time else None,
        # one physics step = one pedestrian advanced by one step (with dt="local": by one step of its class)
        "physics_steps": sim.physics_steps if sim.local_dt else sim.steps * scene.n_pedestrians,
        "ns_per_physics_step": round(wall / max(sim.physics_steps if sim.local_dt else sim.steps * scene.n_pedestrians,
                                                1) * 1e9, 1),
        "mean_speed": float(norm_of(*v.T).mean()) if len(v) else 0.0,
        "mean_vx": float(v[:, 0].mean()) if len(v) else 0.0,
        "n_evacuated": sim.n_evacuated,
        **({"limited_velocities": sim.limited_velocities} if sim.integrator == "velocity_verlet_limited" else {}),
    }
    if evacuation is not None:
        summary["evacuation_fraction"] = args.fraction
        summary["evacuation_time"] = evacuation if math.isfinite(evacuation) else None
    if recorder is not None:
        summary["trajectory"] = str(_write_trajectory(args.out, recorder, summary))
    if args.video is not None:
        from .rendering import render_frames_to_video
        render_frames_to_video(frames, args.video, fps=max(1, int(round(1.0 / args.record_interval))))
        summary["video"] = str(args.video)
    if args.plot:
        summary["plot"] = str(_plot_final_state(args.plot, sim, scene, summary))
    print(json.dumps(summary))
    return summary


def _prepare_output(flag: str, path: Path) -> None:
    """Before the run: ``path`` must name a file, and its folder is created if it does not exist."""
    if path.is_dir():
        raise InvalidParameter(f"{flag} {str(path)!r} is a directory; give a file name (e.g. {path / 'run.npz'})")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InvalidParameter(f"{flag} {str(path)!r}: cannot create its folder {str(path.parent)!r} ({error})") from None


def _run_observed(sim, observers, interval: float, *, duration: float | None = None,
                  until_evacuated: tuple[float, float] | None = None, progress: bool = False):
    """Run for ``duration`` [s] or until evacuated, calling each observer(sim) every ``interval`` [s]
    (and at start and end). Returns the evacuation time when ``until_evacuated=(fraction, t_max)``."""
    if not observers:
        if until_evacuated is not None:
            return sim.run_until_evacuated(fraction=until_evacuated[0], t_max=until_evacuated[1], progress=progress)
        sim.run(duration, progress=progress)
        return None

    def observe():
        for observer in observers:
            observer(sim)

    observe()
    if until_evacuated is None:
        whole = int(math.floor(duration / interval + 1e-9))
        for _ in range(whole):
            sim.run(interval)
            observe()
        if duration - whole * interval > 1e-9 * max(duration, 1.0):  # a duration not a multiple of the interval
            sim.run(duration - whole * interval)
            observe()
        return None
    fraction, t_max = until_evacuated
    while True:
        evacuation = sim.run_until_evacuated(fraction=fraction, t_max=min(sim.time + interval, t_max))
        done = math.isfinite(evacuation) or sim.time >= t_max - 0.5 * sim.dt
        observe()
        if done:
            return evacuation


def _write_trajectory(path: Path, recorder, summary: dict) -> Path:
    if path.suffix == ".npz":
        path.parent.mkdir(parents=True, exist_ok=True)
        rows = recorder.rows()
        np.savez_compressed(path, id=rows[:, 0].astype(np.int64), frame=rows[:, 1].astype(np.int64),
                            x=rows[:, 2], y=rows[:, 3], frame_rate=recorder.frame_rate,
                            summary=json.dumps(summary))
        return path
    return recorder.write(path)


def _plot_final_state(path: Path, sim, scene, summary: dict) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .analysis import contact_graph
    from .analysis.plotting import plot_contact_network

    active = np.flatnonzero(sim.active)
    positions = sim.positions[active]
    radii = sim.radii[active]
    graph = contact_graph(positions=positions, radii=radii, periodic_x=scene.periodic_x)
    fig, ax = plt.subplots(figsize=(9, 5) if scene.name == "bottleneck" else (8, 6.5))
    plot_contact_network(positions=positions, radii=radii, graph=graph, walls=scene.walls.tolist(), ax=ax)
    title = f"{scene.name}: t = {sim.time:.1f} s, v_d = {scene.params.desired_speed:g} m/s, k_n = {scene.params.k_n:g}"
    if summary.get("evacuation_time"):
        title += f", t_e(80%) = {summary['evacuation_time']:.1f} s"
    ax.set_title(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.handler(args)
    except SFMError as err:
        print(f"sfm-env: error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
