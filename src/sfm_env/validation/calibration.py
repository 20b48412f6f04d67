"""Calibration of the ``validated`` parameter set: CMA-ES over the reduced numbers and the opt-in terms.

The search space (:data:`SPACE`; each coordinate scaled to [0, 1], log-scaled where marked):

=============  ===============================  ==========================================
coordinate     range                            meaning
=============  ===============================  ==========================================
anisotropy     [0, 1]                           lambda of the anisotropic social force [-]
A_reduced      [2, 40] (log)                    𝒜 = A tau/(m v_d) [-] (paper 14.3 at v_d = 1)
B              [0.03, 0.3] m (log)              social fall-off length
tau            [0.25, 1.0] s                    relaxation time
K              [10, 400] (log)                  𝒦 = k_t B tau/m [-] (paper 137)
K_c            [10, 300] (log)                  𝒦c = k_n B tau/(m v_d) [-] (paper 68.6)
desired_speed  [0.9, 1.5] m/s                   mean desired speed
radius         [0.17, 0.24] m                   mean body radius
=============  ===============================  ==========================================

``space="walls"`` (:data:`SPACES`) adds a wall's own social strength and range (the opt-in
``wall_A_factor`` in [0.1, 2] and ``wall_B_factor`` in [0.2, 2], log scales: docs/model.md); it
starts where the base search ended (:data:`BASE_BEST`, its confirmed best, with both factors at 1),
a refinement: the base coordinates' first steps are 0.4 ``sigma`` (:data:`STEP_SCALES`), the wall
factors' ``sigma`` (0.15 in docs/validation.md). The default ``"base"``
space leaves the factors at 1 (the candidates and their runs are those of the searches before the
term existed). ``space="jambs"`` adds, to the walls space, the depth of the corridor openings' jambs
``opening_depth`` in [0, 0.3] m (a scene option of :func:`sfm_env.scenarios.uo_corridor`, passed to the
corridor runs by :func:`candidate_scene_options`), starting at the walls search's best
(:data:`WALLS_BEST`) with 0.05 m (tried 2026-12-25, not published: docs/validation.md).
``space="range"`` adds, to the walls space, the opt-in speed-dependent social range ``range_time`` =
T_r in [0, 0.4] s (docs/model.md), starting at the walls search's best with T_r = 0.1 s.
``space="fluctuation"`` adds, to the range space, the opt-in fluctuation force's strength
``fluctuation`` = sigma in [0, 1] m s^-3/2 (interval 0.1 s, docs/model.md), starting at the range
search's best (:data:`RANGE_BEST`) with sigma = 0.3 m s^-3/2; its eleven coordinates refined (first
steps 0.4 ``sigma``), sigma explored. ``space="refit"`` is the fluctuation space searched again under an
objective without the bottleneck's density (``left_out``, below): it starts at the fluctuation search's
evaluation that scores best under that objective (:data:`REFIT_START`), every coordinate explored.
``space="wide"`` is the refit space with the three boxes its confirmed best (:data:`REFIT_BEST`, the
published set) sits on the edge of widened (:data:`WIDENED`: A_reduced [0.5, 40], B [0.03, 0.8] m,
desired_speed [0.9, 2.0] m/s), started there under the refit search's objective: those three explored,
the other nine refined (first steps 0.4 ``sigma``).

Not searched: m = 70 kg, the cut-off 0.88 m, and the spread of the desired speeds,
``desired_speed_sd = SPEED_CV * desired_speed`` with :data:`SPEED_CV` = 0.13, the coefficient of
variation of the individual mean speeds measured in the lowest-density run uo-050-180-180 (47
pedestrians in the measurement area: mean 1.37 m/s, sd 0.18 m/s; a normal distribution truncated
at 2 sd, :func:`sfm_env.params.draw_heterogeneous`).

Objective of a candidate (:func:`cost`): the mean over the fit runs of
``e_density^2 + e_speed^2 + e_flow^2 + L^2``, e the relative error of the seed mean against the
measured value and L the mean fraction of pedestrians a clog left behind; a run that raised
(unstable, no steady state) counts e = 1 and L = 1; with ``clog_failures`` (the range search's
``("040_c_56_h-",)``; none in the searches before it) a clogged seed of those runs counts L = 1; with
``left_out`` (the refit search's ``(("040_c_56_h-", "density"),)``) those measured quantities are
reported but not counted: the bottleneck's density is -40 to -51 % in every candidate of the fluctuation
search (discs cannot pack as people do before a door, docs/validation.md), a squared error of 0.16-0.26,
three quarters of that search's confirmed best's cost: a miss no candidate fixes that ranked them. Runs use velocity Verlet at :data:`DT`
(1 ms: inside the accuracy noise and stable to 1.25 ms at the paper's friction, docs/accuracy.md)
and the analysis' frame means over every :data:`FRAME_STRIDE`-th frame.

Each generation's runs go through :func:`sfm_env.sweep.sweep` (one file per run under
``out_dir/runs``: an interrupted search replays the evaluations done and continues; ``workers``
processes or a Dask cluster), and each evaluated candidate is appended to
``out_dir/evaluations.jsonl``. CMA-ES (the ``cma`` package, the ``[calibration]`` extra) is seeded,
so a rerun asks for the same candidates and finds their runs on disk.
"""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np

from ..errors import InvalidParameter, UnknownOption, require_integer
from ..params import SFMParams

#: (name, low, high, log scale)
SPACE = (("anisotropy", 0.0, 1.0, False), ("A_reduced", 2.0, 40.0, True), ("B", 0.03, 0.3, True),
         ("tau", 0.25, 1.0, False), ("K", 10.0, 400.0, True), ("K_c", 10.0, 300.0, True),
         ("desired_speed", 0.9, 1.5, False), ("radius", 0.17, 0.24, False))
#: where the search starts (in the space's units): the paper's numbers (A 2000 N, B 0.08 m, tau 0.5 s,
#: k_t 2.4e5, k_n 1.2e5) at the measured free-flow speed v_d = 1.34 m/s, lambda 0.5, R 0.21 m
START = {"anisotropy": 0.5, "A_reduced": 10.66, "B": 0.08, "tau": 0.5, "K": 137.0, "K_c": 51.2,
         "desired_speed": 1.34, "radius": 0.21}
#: the opt-in wall coordinates of the ``"walls"`` space (multiples of A and B)
WALL_COORDINATES = (("wall_A_factor", 0.1, 2.0, True), ("wall_B_factor", 0.2, 2.0, True))
#: the ``"jambs"`` space's extra coordinate: the depth [m] of the corridor openings' jambs (a scene option)
JAMB_COORDINATES = (("opening_depth", 0.0, 0.3, False),)
#: the ``"range"`` space's extra coordinate: the speed-dependent social range T_r [s]
RANGE_COORDINATES = (("range_time", 0.0, 0.4, False),)
#: the ``"fluctuation"`` space's extra coordinate: the fluctuation force's strength sigma [m s^-3/2]
FLUCTUATION_COORDINATES = (("fluctuation", 0.0, 1.0, False),)
SPACES = {"base": SPACE, "walls": SPACE + WALL_COORDINATES, "jambs": SPACE + WALL_COORDINATES + JAMB_COORDINATES,
          "range": SPACE + WALL_COORDINATES + RANGE_COORDINATES,
          "fluctuation": SPACE + WALL_COORDINATES + RANGE_COORDINATES + FLUCTUATION_COORDINATES}
SPACES["refit"] = SPACES["fluctuation"]
#: the base search's confirmed best (docs/validation/cma/best.json, generation 8 of 16)
BASE_BEST = {"anisotropy": 0.566963, "A_reduced": 3.406304, "B": 0.153468, "tau": 0.900446, "K": 20.665038,
             "K_c": 27.519294, "desired_speed": 1.127401, "radius": 0.204769}
#: the walls search's confirmed best (docs/validation/cma-walls/best.json, generation 10 of 12)
WALLS_BEST = {"anisotropy": 0.502867, "A_reduced": 2.081664, "B": 0.24224, "tau": 0.909183, "K": 10.987165,
              "K_c": 30.264451, "desired_speed": 1.256625, "radius": 0.200871, "wall_A_factor": 0.578882,
              "wall_B_factor": 0.925453}
#: the range search's confirmed best (docs/validation/cma-range/best.json, generation 15 of 20)
RANGE_BEST = {"anisotropy": 0.560358, "A_reduced": 2.022121, "B": 0.256606, "tau": 0.909161, "K": 13.006461,
              "K_c": 22.037438, "desired_speed": 1.393699, "radius": 0.194391, "wall_A_factor": 0.612978,
              "wall_B_factor": 1.040035, "range_time": 0.138899}
#: the refit search's start: the fluctuation search's evaluation (generation 17) with the lowest cost
#: under its objective, the bottleneck's density left out (docs/validation/cma-fluctuation/evaluations.jsonl)
REFIT_START = {"anisotropy": 0.499091, "A_reduced": 2.552446, "B": 0.242406, "tau": 0.691352, "K": 10.084811,
               "K_c": 30.602335, "desired_speed": 1.418892, "radius": 0.187027, "wall_A_factor": 0.497742,
               "wall_B_factor": 0.927451, "range_time": 0.120089, "fluctuation": 0.238658}
#: the refit search's confirmed best, the published ``validated`` set (docs/validation/cma-refit/best.json,
#: generation 8 of 20): three of its coordinates on the box's edge (A_reduced 2.09 of [2, 40], B 0.2997 of
#: [0.03, 0.3] m, desired_speed 1.4956 of [0.9, 1.5] m/s)
REFIT_BEST = {"anisotropy": 0.483218, "A_reduced": 2.092946, "B": 0.299709, "tau": 0.590372, "K": 38.115616,
              "K_c": 78.995598, "desired_speed": 1.495595, "radius": 0.197071, "wall_A_factor": 0.876852,
              "wall_B_factor": 0.606668, "range_time": 0.145289, "fluctuation": 0.69823}
#: the ``"wide"`` space's widened coordinates: the refit space with the three edges its best sits on moved
#: out (A_reduced down to 0.5, B up to 0.8 m, desired_speed up to 2 m/s); every other box unchanged
WIDENED = {"A_reduced": ("A_reduced", 0.5, 40.0, True), "B": ("B", 0.03, 0.8, True),
           "desired_speed": ("desired_speed", 0.9, 2.0, False)}
SPACES["wide"] = tuple(WIDENED.get(coordinate[0], coordinate) for coordinate in SPACES["refit"])
STARTS = {"base": START, "walls": {**BASE_BEST, "wall_A_factor": 1.0, "wall_B_factor": 1.0},
          "jambs": {**WALLS_BEST, "opening_depth": 0.05}, "range": {**WALLS_BEST, "range_time": 0.1},
          "fluctuation": {**RANGE_BEST, "fluctuation": 0.3}, "refit": REFIT_START, "wide": REFIT_BEST}
#: each coordinate's initial CMA step as a multiple of ``sigma`` (cma's ``CMA_stds``): the walls search
#: refines the base coordinates near their optimum (0.4 sigma) and explores the two new ones (sigma)
#: (the jambs and range searches the same way from the walls search's best, the fluctuation search from the
#: range search's: its coordinates refined, the new one explored)
STEP_SCALES = {"base": (1.0,) * len(SPACE), "walls": (0.4,) * len(SPACE) + (1.0,) * len(WALL_COORDINATES),
               **{name: (0.4,) * len(SPACES[start]) + (1.0,) * (len(SPACES[name]) - len(SPACES[start]))
                  for name, start in (("jambs", "walls"), ("range", "walls"), ("fluctuation", "range"))},
               "refit": (1.0,) * len(SPACES["refit"]),
               "wide": tuple(1.0 if coordinate[0] in WIDENED else 0.4 for coordinate in SPACES["wide"])}
#: the search's settings recorded in ``best.json`` (and kept there by :func:`confirm`)
SEARCH_SETTINGS = ("space", "seeds", "sigma", "step_scales", "random_seed", "clog_failures", "left_out")
SPEED_CV = 0.13
MASS = 70.0  # [kg]
DT = 1e-3  # [s]
FRAME_STRIDE = 4
FIT_RUNS = ("uo-050-180-180", "uo-180-180-070", "uo-180-180-180", "040_c_56_h-")
KEYS = ("density", "speed", "flow")
EVALUATIONS_FILE = "evaluations.jsonl"


def to_unit(values: dict, space=SPACE) -> np.ndarray:
    """The point ``values`` ({name: value}) in the unit cube of ``space`` (default :data:`SPACE`)."""
    out = []
    for name, low, high, log in space:
        v = float(values[name])
        out.append((math.log(v / low) / math.log(high / low)) if log else (v - low) / (high - low))
    return np.array(out)


def from_unit(u, space=SPACE) -> dict:
    """{name: value} of a point ``u`` of the unit cube of ``space`` (clipped into it)."""
    values = {}
    for (name, low, high, log), x in zip(space, np.clip(np.asarray(u, dtype=float), 0.0, 1.0)):
        values[name] = float(low * (high / low) ** x) if log else float(low + x * (high - low))
    return {k: round(v, 6) for k, v in values.items()}


def candidate_params(candidate: dict) -> SFMParams:
    """The :class:`SFMParams` of a point of :data:`SPACE` (raw A, k_t, k_n from the reduced numbers)."""
    v_d, tau, B = candidate["desired_speed"], candidate["tau"], candidate["B"]
    return SFMParams(mass=MASS, radius=candidate["radius"], tau=tau, desired_speed=v_d,
                     A=candidate["A_reduced"] * MASS * v_d / tau, B=B,
                     k_t=candidate["K"] * MASS / (B * tau), k_n=candidate["K_c"] * MASS * v_d / (B * tau),
                     anisotropy=candidate["anisotropy"], desired_speed_sd=round(SPEED_CV * v_d, 6),
                     wall_A_factor=candidate.get("wall_A_factor", 1.0), wall_B_factor=candidate.get("wall_B_factor", 1.0),
                     range_time=candidate.get("range_time", 0.0), fluctuation=candidate.get("fluctuation", 0.0))


def candidate_scene_options(candidate: dict, exp) -> dict:
    """The scene options of a candidate on experiment ``exp``: its ``opening_depth`` on the corridors
    (none without one, and none for the bottleneck, whose passage the data's geometry gives)."""
    if exp.kind == "corridor" and "opening_depth" in candidate:
        return {"opening_depth": float(candidate["opening_depth"])}
    return {}


def calibration_run(*, candidate: dict, name: str, seed: int) -> dict:
    """One fit run (a :func:`sfm_env.sweep.sweep` experiment): density, speed, flow and the fraction
    ``left_behind`` of experiment ``name`` simulated with ``candidate`` (see the module docstring)."""
    from .experiments import experiment
    from .predict import measure, simulate

    exp = experiment(name)
    run = simulate(exp, candidate_params(candidate), seed=seed, dt=DT, scene_options=candidate_scene_options(candidate, exp))
    result = measure(run, exp, frame_stride=FRAME_STRIDE)
    n = run.trajectory.data["id"].nunique()
    return {**{k: result[k] for k in KEYS}, "left_behind": run.remaining / max(n, 1), "clogged": run.clogged}


def cost(rows: list, targets: dict, *, clog_failures=(), left_out=()) -> tuple[float, dict]:
    """``(cost, per-run errors)`` of one candidate's sweep rows (see the module docstring).

    ``left_out``: ``(run, quantity)`` pairs whose errors are reported in the per-run errors but not
    summed into the cost (the refit search's bottleneck density).

    ``clog_failures``: runs (e.g. the bottleneck) where a seed that clogged counts ``L = 1``, not the
    fraction left behind: one pedestrian standing before the door is L = 1/75, L^2 = 1.8e-4, which the
    jambs search's best exploited (docs/validation.md, "The openings' jambs"). Default none: the
    searches before the range search."""
    errors = {}
    for name, target in targets.items():
        mine = [r for r in rows if r["name"] == name]
        per_seed = []
        for r in mine:
            if r.get("error") or not all(_finite(r.get(k)) for k in KEYS):
                per_seed.append({"density": 1.0, "speed": 1.0, "flow": 1.0, "left_behind": 1.0})
            else:
                clog = name in clog_failures and str(r.get("clogged")).lower() in ("true", "1")
                per_seed.append({**{k: (float(r[k]) - target[k]) / target[k] for k in KEYS},
                                 "left_behind": 1.0 if clog else float(r["left_behind"])})
        errors[name] = {k: float(np.mean([e[k] for e in per_seed])) for k in (*KEYS, "left_behind")}
    skipped = {tuple(pair) for pair in left_out}
    total = float(np.mean([sum(e[k] ** 2 for k in (*KEYS, "left_behind") if (name, k) not in skipped)
                           for name, e in errors.items()]))
    return total, errors


def _finite(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def cma_module():
    """The ``cma`` module (a clear message without the ``[calibration]`` extra)."""
    try:
        import cma
    except ImportError as error:
        raise ImportError("the calibration needs CMA-ES: pip install 'sfm_env[calibration]' (the cma package)") from error
    return cma


def calibrate(out_dir, *, generations: int = 10, population: int = 8, seeds=(0, 1), sigma: float = 0.25,
              workers: int = 1, backend: str = "process", scheduler: str | None = None, fit_runs=FIT_RUNS,
              random_seed: int = 1, space: str = "base", clog_failures=(), left_out=(), log=print) -> dict:
    """Run the CMA-ES search (module docstring) over ``SPACES[space]``; returns the best candidate
    found, its cost and errors, and writes it to ``out_dir/best.json``. Resumable: evaluations
    already on disk are reused. ``clog_failures``, ``left_out``: see :func:`cost`."""
    from ..sweep import sweep
    from .predict import measured

    generations = require_integer("generations", generations, minimum=1)
    population = require_integer("population", population, minimum=2)
    if not 0.0 < sigma <= 1.0:
        raise InvalidParameter(f"sigma must be in (0, 1] (a step in the unit cube), got {sigma!r}")
    if space not in SPACES:
        raise UnknownOption(f"unknown calibration space {space!r}; choose one of {sorted(SPACES)}")
    clog_failures = tuple(clog_failures)
    if not set(clog_failures) <= set(fit_runs):
        raise InvalidParameter(f"clog_failures {list(clog_failures)!r} must be fit runs ({list(fit_runs)})")
    left_out = checked_left_out(left_out, fit_runs)
    coordinates = SPACES[space]
    cma = cma_module()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    targets = {name: {k: measured(name)[k] for k in KEYS} for name in fit_runs}
    strategy = cma.CMAEvolutionStrategy(to_unit(STARTS[space], coordinates), sigma, {
        "popsize": population, "bounds": [0.0, 1.0], "seed": random_seed, "verbose": -9,
        **({} if space == "base" else {"CMA_stds": list(STEP_SCALES[space])})})
    logged = _logged(out_dir / EVALUATIONS_FILE)
    best = None
    started = time.process_time()
    for generation in range(generations):
        points = strategy.ask()
        candidates = [from_unit(u, coordinates) for u in points]
        rows = sweep(experiment=calibration_run, grid={"candidate": candidates, "name": list(fit_runs)},
                     seeds=list(seeds), out_dir=out_dir, backend=backend, workers=workers, scheduler=scheduler,
                     progress=False)
        costs = []
        for candidate in candidates:
            mine = [r for r in rows if _same(r["candidate"], candidate)]
            value, errors = cost(mine, targets, clog_failures=clog_failures, left_out=left_out)
            costs.append(value)
            record = {"generation": generation, "candidate": candidate, "cost": value, "errors": errors,
                      "cpu_s": round(time.process_time() - started, 1)}
            key = json.dumps([generation, candidate], sort_keys=True)
            if key not in logged:  # a resumed search replays the evaluations it logged before
                logged.add(key)
                with open(out_dir / EVALUATIONS_FILE, "a") as handle:
                    handle.write(json.dumps(record) + "\n")
            if best is None or value < best["cost"]:
                best = record
        strategy.tell(points, costs)
        log(f"generation {generation}: best {min(costs):.4f}, best so far {best['cost']:.4f} {best['candidate']}")
        (out_dir / "best.json").write_text(json.dumps({**best, "fit_runs": list(fit_runs), "seeds": list(seeds), "space": space,
                                                       "sigma": sigma, "step_scales": list(STEP_SCALES[space]),
                                                       "random_seed": random_seed, "clog_failures": list(clog_failures),
                                                       "left_out": [list(pair) for pair in left_out],
                                                       "targets": targets}, indent=1))
    return best


def confirm(out_dir, *, top: int = 3, seeds=(0, 1, 2), workers: int = 1, backend: str = "process",
            scheduler: str | None = None, fit_runs=FIT_RUNS, log=print) -> dict:
    """Re-evaluate the ``top`` candidates of ``out_dir/evaluations.jsonl`` (lowest cost first) on the fit
    runs with every one of ``seeds`` (runs already on disk reused) and write the best by the
    seed-averaged cost to ``out_dir/best.json`` (with ``confirmed_seeds``); the search's own costs
    come from fewer seeds, so its ranking is noisy."""
    from ..sweep import sweep
    from .predict import measured

    top = require_integer("top", top, minimum=1)
    path = Path(out_dir) / EVALUATIONS_FILE
    if not path.exists():
        raise InvalidParameter(f"no evaluations to confirm in {str(path)!r}: run the search first")
    records = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    ranked, seen = [], set()
    for record in sorted(records, key=lambda r: r["cost"]):
        key = json.dumps(record["candidate"], sort_keys=True)
        if key not in seen:
            seen.add(key)
            ranked.append(record)
    targets = {name: {k: measured(name)[k] for k in KEYS} for name in fit_runs}
    candidates = [r["candidate"] for r in ranked[:top]]
    rows = sweep(experiment=calibration_run, grid={"candidate": candidates, "name": list(fit_runs)},
                 seeds=list(seeds), out_dir=out_dir, backend=backend, workers=workers, scheduler=scheduler,
                 progress=False)
    best_path = Path(out_dir) / "best.json"
    search = json.loads(best_path.read_text()) if best_path.exists() else {}  # how the search ran
    clog_failures = tuple(search.get("clog_failures", ()))  # the search's own objective
    left_out = search.get("left_out", ())  # pairs as lists in the JSON: cost takes either
    best = None
    for record, candidate in zip(ranked, candidates):
        value, errors = cost([r for r in rows if _same(r["candidate"], candidate)], targets, clog_failures=clog_failures,
                             left_out=left_out)
        log(f"confirm: search cost {record['cost']:.4f} -> {value:.4f} over seeds {list(seeds)}: {candidate}")
        if best is None or value < best["cost"]:
            best = {"candidate": candidate, "cost": value, "errors": errors, "search_cost": record["cost"],
                    "generation": record["generation"]}
    best.update(fit_runs=list(fit_runs), confirmed_seeds=list(seeds), evaluations=len(records), targets=targets)
    best.update({k: search[k] for k in SEARCH_SETTINGS if k in search})  # how the search ran, kept
    best_path.write_text(json.dumps(best, indent=1))
    return best


def checked_left_out(left_out, fit_runs) -> tuple:
    """``left_out`` as a tuple of ``(run, quantity)`` pairs, each a fit run and one of :data:`KEYS`
    (``"RUN:QUANTITY"`` text accepted); anything else raises :class:`InvalidParameter` naming it."""
    pairs = []
    for item in left_out:
        pair = tuple(item.split(":", 1)) if isinstance(item, str) else tuple(item)
        if len(pair) != 2 or pair[0] not in fit_runs or pair[1] not in KEYS:
            raise InvalidParameter(f"left_out {item!r} must be RUN:QUANTITY with RUN a fit run ({list(fit_runs)}) "
                                   f"and QUANTITY one of {list(KEYS)}")
        pairs.append(pair)
    return tuple(pairs)


def _logged(path: Path) -> set:
    """The (generation, candidate) keys already in the evaluations file."""
    if not path.exists():
        return set()
    keys = set()
    for line in path.read_text().splitlines():
        if line.strip():
            record = json.loads(line)
            keys.add(json.dumps([record["generation"], record["candidate"]], sort_keys=True))
    return keys


def _same(stored, candidate: dict) -> bool:
    """Whether a sweep row's ``candidate`` cell (a dict, or its text in a reloaded table) is ``candidate``."""
    if isinstance(stored, str):
        import ast

        stored = ast.literal_eval(stored)
    return stored == candidate
