"""Parameter sweeps: a grid of experiment arguments x seeds, run in parallel, one tidy table.

    >>> from sfm_env.sweep import sweep
    >>> table = sweep(experiment="evacuation", grid={"desired_speed": [2, 4], "k_n": [0, 1.2e5]},
    ...               seeds=3, out_dir="runs/evac")          # -> list of row dicts, also runs/evac/results.csv

Properties:

- **Resumable.** Each finished run is written atomically (temporary file + ``os.replace``) to
  ``out_dir/runs/<run_id>.json``, where ``run_id`` is a hash of the experiment name, its
  arguments and the seed. A re-run skips every run whose file holds a valid record of that run,
  so a killed sweep loses at most the runs in flight and never duplicates one. A damaged file
  (truncated, empty, not JSON, another run's or another experiment's record) is moved to
  ``out_dir/runs/quarantine/`` with a warning naming it, and its run is done again.
- **Restorable from the table.** The per-run files may be left out of version control and the
  table kept: a run whose file is missing but whose ``run_id`` has a row in ``out_dir/results.csv``
  is restored from that row (its file written again, metrics, error, wall time and version as the
  row holds them) instead of being computed. The id is a hash of the experiment, the arguments and
  the seed, so a row is only ever taken for exactly its own run; numbers round-trip exactly
  (integers stay integers, floats are written at repr precision), a metric the row leaves empty is
  absent from the restored record.
- **One folder, several sweeps.** Before running a job a sweep claims it
  (``runs/<run_id>.claim``, created exclusively and whole - written to a draft, then hard-linked -
  holding its host and process id); a second
  sweep on the same folder skips the runs claimed by a live sweep and waits for their results
  instead of computing them again. A claim left by a process that died (same host, pid gone) is
  taken over.
- **Deterministic.** Rows are ordered by the grid (``itertools.product`` over the grid keys in
  the given order, seeds innermost), not by completion; every metric depends only on the
  arguments and the seed, so serial and parallel sweeps give the same table except for the
  ``wall_time_s`` column.
- **Progress.** A bar on stderr with runs done / total and an ETA.
- **Backends.** ``backend="process"`` (default): a local process pool (``workers=1`` runs in
  this process). ``backend="dask"``: ``dask.distributed`` (the ``[distributed]`` extra), on
  the cluster at ``scheduler="tcp://host:port"`` or, without one, on a new ``LocalCluster``.
  Workers only compute; this process writes every result file, so the workers need no shared
  disk (except for trajectories, which the worker writes to ``out_dir/trajectories``).
- **Trajectories** on request (``trajectories=True``): one PedPy text file per run.

The table (``out_dir/results.csv``) has one row per run: ``experiment``, ``run_id``, every
argument (grid and fixed), ``seed``, the metrics, ``error`` (empty, or the
:class:`~sfm_env.SFMError` that stopped the run, whose metrics are then empty), ``wall_time_s``
and ``sfm_env_version``.
"""
from __future__ import annotations

import argparse
import csv
import hashlib
import inspect
import itertools
import json
import os
import socket
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path

from .errors import InvalidParameter, SFMError, UnknownOption, require_integer, require_seed
from .progress import ProgressBar

RESULTS_FILE = "results.csv"
RUNS_DIR = "runs"
QUARANTINE_DIR = "quarantine"
CLAIM_SUFFIX = ".claim"
WAIT_POLL_S = 1.0  # [s] how often a sweep looks for the results of runs another sweep claimed
RECORD_KEYS = ("experiment", "run_id", "arguments", "seed", "metrics", "error", "wall_time_s", "sfm_env_version")
TRAJECTORIES_DIR = "trajectories"
BACKENDS = ("process", "dask")
WALL_TIME = "wall_time_s"
VERSION = "sfm_env_version"
ERROR = "error"


def resolve_experiment(experiment: str | Callable) -> tuple[str, Callable]:
    """(name, function) of an experiment given by name (see :data:`sfm_env.measure.EXPERIMENTS`) or as a function."""
    from .measure import EXPERIMENTS

    if callable(experiment):
        return f"{experiment.__module__}.{experiment.__qualname__}", experiment
    if experiment not in EXPERIMENTS:
        raise UnknownOption(f"unknown experiment {experiment!r}; valid: {sorted(EXPERIMENTS)}")
    return experiment, EXPERIMENTS[experiment]


def expand_grid(*, grid: Mapping[str, Sequence], seeds: int | Iterable[int],
                fixed: Mapping | None = None) -> list[tuple[dict, int]]:
    """All (arguments, seed) pairs: the product of the grid values (keys in order), seeds innermost.

    ``seeds`` is a count (seeds 0..n-1) or an explicit list; ``fixed`` arguments join every run.
    """
    if isinstance(seeds, (int, float)) and not isinstance(seeds, bool):
        seed_list = list(range(require_integer("seeds", seeds, minimum=1)))
    elif isinstance(seeds, Iterable) and not isinstance(seeds, (str, bytes)):
        seed_list = [require_seed(f"seeds[{k}]", s) for k, s in enumerate(seeds)]
    else:
        raise InvalidParameter(f"seeds must be a positive count or a list of non-negative integers, got {seeds!r}")
    if not seed_list:
        raise InvalidParameter("seeds must be a positive count or a non-empty list of seeds")
    if not isinstance(grid, Mapping):
        raise InvalidParameter(f"grid must be a mapping {{argument: [values, ...]}}, got {grid!r}")
    if fixed is not None and not isinstance(fixed, Mapping):
        raise InvalidParameter(f"fixed must be a mapping {{argument: value}}, got {fixed!r}")
    fixed = dict(fixed or {})
    overlap = set(fixed) & set(grid)
    if overlap or "seed" in grid or "seed" in fixed:
        raise InvalidParameter(f"argument(s) {sorted(overlap | ({'seed'} & (set(grid) | set(fixed))))} given "
                               "twice (in grid and fixed, or 'seed' outside seeds=)")
    keys = list(grid)
    for key in keys:
        if isinstance(grid[key], (str, bytes)) or not isinstance(grid[key], Sequence) or len(grid[key]) == 0:
            raise InvalidParameter(f"grid[{key!r}] must be a non-empty list of values, got {grid[key]!r}")
    return [({**dict(zip(keys, values)), **fixed}, seed)
            for values in itertools.product(*(grid[k] for k in keys)) for seed in seed_list]


def run_id(*, experiment_name: str, arguments: Mapping, seed: int) -> str:
    """Stable 16-hex-digit id of one run: sha256 of the experiment, sorted arguments and seed."""
    text = json.dumps({"experiment": experiment_name, "arguments": dict(sorted(arguments.items())), "seed": seed},
                      sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def execute_run(function: Callable, arguments: Mapping, seed: int, trajectory_path: str | None) -> dict:
    """Run one experiment (in a worker) and return its result record (metrics, error, wall time)."""
    from . import __version__

    start = time.perf_counter()
    extra = {} if trajectory_path is None else {"trajectory_path": trajectory_path}
    try:
        metrics, error = function(**arguments, seed=seed, **extra), ""
    except SFMError as exc:
        metrics, error = {}, f"{type(exc).__name__}: {exc}"
    return {"metrics": metrics, ERROR: error, WALL_TIME: time.perf_counter() - start, VERSION: __version__}


def write_json_atomically(path: Path, record: Mapping) -> None:
    """Write ``record`` as JSON to ``path`` via a temporary file and ``os.replace`` (never half-written)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as handle:
        json.dump(record, handle, allow_nan=True)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(tmp, path)


def _run_files(out_dir: Path) -> Path:
    if out_dir.exists() and not out_dir.is_dir():
        raise InvalidParameter(f"out_dir {str(out_dir)!r} exists and is not a directory")
    table = out_dir / RESULTS_FILE
    if table.is_dir():
        raise InvalidParameter(f"{str(table)!r} is a directory: the sweep writes its table there; move it away or "
                               f"choose another out_dir")
    runs = out_dir / RUNS_DIR
    try:
        runs.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InvalidParameter(f"cannot create the sweep folder {str(runs)!r}: {error}") from None
    return runs


def check_arguments(function: Callable, arguments: Mapping) -> None:
    """Refuse argument names the experiment does not take (an :class:`UnknownOption` listing those it
    does). An experiment with a ``scene`` argument and ``**scene_options`` also takes the options of
    that registered scene (:mod:`sfm_env.scenarios.registry`)."""
    parameters = inspect.signature(function).parameters
    valid = [n for n, p in parameters.items() if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)
             and n not in ("seed", "trajectory_path")]
    if any(p.kind is p.VAR_KEYWORD for p in parameters.values()):
        if "scene" not in parameters:
            return
        from .scenarios.registry import scene_spec

        scene = arguments.get("scene", parameters["scene"].default)
        valid += [name for name in scene_spec(scene).options if name not in valid]
    unknown = sorted(set(arguments) - set(valid))
    if unknown:
        raise UnknownOption(f"experiment {getattr(function, '__name__', function)!r} takes no argument(s) {unknown}; "
                            f"valid: {valid}")


def validate_record(path: Path, *, rid: str, experiment_name: str, arguments: Mapping, seed: int) -> str:
    """Why the run file at ``path`` is not a valid record of run ``rid`` ('' if it is)."""
    try:
        with open(path) as handle:
            record = json.load(handle)
    except (OSError, UnicodeDecodeError, ValueError) as error:
        return f"unreadable ({type(error).__name__}: {error})"
    if not isinstance(record, dict):
        return f"not a run record (a JSON {type(record).__name__})"
    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        return f"missing key(s) {missing}"
    if record["run_id"] != rid:
        return f"the record of another run ({record['run_id']!r})"
    if record["experiment"] != experiment_name:
        return f"a record of experiment {record['experiment']!r}"
    if record["seed"] != seed or json.dumps(record["arguments"], sort_keys=True, default=repr) != json.dumps(
            dict(arguments), sort_keys=True, default=repr):
        return "its arguments or seed differ from the run's"
    if not isinstance(record["metrics"], dict) or not isinstance(record["error"], str):
        return "malformed metrics or error"
    return ""


def quarantine(path: Path, reason: str) -> Path:
    """Move a damaged run file into ``runs/quarantine/`` (warning with its name and why); returns the new path."""
    folder = path.parent / QUARANTINE_DIR
    folder.mkdir(exist_ok=True)
    target = folder / f"{path.name}.{time.strftime('%Y%m%dT%H%M%S')}.{os.getpid()}"
    os.replace(path, target)
    warnings.warn(f"sweep: {path} is {reason}; moved to {target} and the run is done again", stacklevel=3)
    return target


def _claim_path(runs_dir: Path, rid: str) -> Path:
    return runs_dir / f"{rid}{CLAIM_SUFFIX}"


def _claimer_alive(claim: Path) -> bool:
    """Whether the process that wrote ``claim`` may still be running (unknown hosts count as alive)."""
    try:
        owner = json.loads(claim.read_text())
        host, pid = owner["host"], int(owner["pid"])
    except (OSError, ValueError, KeyError, TypeError):
        return False  # unreadable: a claim half-written by a process that died
    if host != socket.gethostname():
        return True
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def try_claim(runs_dir: Path, rid: str) -> bool:
    """Claim run ``rid`` for this process; False if a live sweep holds it (a dead one's claim is taken over)."""
    claim = _claim_path(runs_dir, rid)
    owner = json.dumps({"host": socket.gethostname(), "pid": os.getpid(), "time": time.time()})
    # the claim appears whole or not at all: written to a private file, then hard-linked to its name
    # (link fails if the name exists). Creating it empty and writing after let a second sweep read
    # the empty file as "half-written by a dead process", take it over and compute the run twice.
    draft = runs_dir / f"{rid}{CLAIM_SUFFIX}.{socket.gethostname()}.{os.getpid()}.draft"
    draft.write_text(owner)
    try:
        for _ in range(2):
            try:
                _link_or_create(draft, claim, owner)
            except FileExistsError:
                if _claimer_alive(claim):
                    return False
                try:
                    claim.unlink()
                except FileNotFoundError:
                    pass
                continue
            return True
        return False
    finally:
        draft.unlink()


def _link_or_create(draft: Path, claim: Path, owner: str) -> None:
    """``claim`` as a hard link to the whole ``draft``; where the filesystem has no hard links, an
    exclusive create and a write (a short window in which the claim is empty)."""
    try:
        os.link(draft, claim)
    except FileExistsError:
        raise
    except OSError:
        fd = os.open(claim, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        with os.fdopen(fd, "w") as handle:
            handle.write(owner)


def release_claim(runs_dir: Path, rid: str) -> None:
    try:
        _claim_path(runs_dir, rid).unlink()
    except FileNotFoundError:
        pass


def _record(*, experiment_name: str, rid: str, arguments: Mapping, seed: int, result: Mapping) -> dict:
    return {"experiment": experiment_name, "run_id": rid, "arguments": dict(arguments), "seed": seed, **result}


def _submit_process(function, jobs, workers):
    """Yield (rid, result) as the process pool finishes them (in this process when workers == 1)."""
    if workers == 1:
        for rid, arguments, seed, trajectory in jobs:
            yield rid, execute_run(function, arguments, seed, trajectory)
        return
    from concurrent.futures import ProcessPoolExecutor, as_completed

    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(execute_run, function, a, s, t): rid for rid, a, s, t in jobs}
        for future in as_completed(futures):
            yield futures[future], future.result()


def _submit_dask(function, jobs, scheduler, workers):
    """Yield (rid, result) from a dask.distributed cluster (``scheduler`` address or a new LocalCluster)."""
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as error:
        raise ImportError("backend='dask' needs dask.distributed: pip install 'sfm_env[distributed]'") from error
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        futures = {client.submit(execute_run, function, a, s, t, pure=False, key=f"sfm-run-{rid}"): rid
                   for rid, a, s, t in jobs}
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def sweep(*, experiment: str | Callable, grid: Mapping[str, Sequence], seeds: int | Iterable[int] = 1,
          out_dir: str | os.PathLike, fixed: Mapping | None = None, backend: str = "process",
          workers: int | None = None, scheduler: str | None = None, trajectories: bool = False,
          progress: bool = True) -> list[dict]:
    """Run ``experiment`` over ``grid`` x ``seeds`` and return the table rows (also written to CSV).

    Parameters
    ----------
    experiment : a name of :data:`sfm_env.measure.EXPERIMENTS` (``"evacuation"``,
        ``"stationary_bottleneck"``, ``"corridor"``) or a module-level function taking the
        arguments and ``seed=`` as keywords and returning a dict of metrics.
    grid : {argument: [values, ...]}; every combination is run.
    seeds : a count n (seeds 0..n-1) or a list of seeds.
    out_dir : directory of the per-run files, the trajectories and ``results.csv``.
    fixed : arguments shared by every run (they are part of each run's id and row).
    backend : ``"process"`` (default) or ``"dask"``.
    workers : processes (default ``os.cpu_count()``); with dask and no scheduler, LocalCluster workers.
    scheduler : dask scheduler address ``"tcp://host:port"`` (backend ``"dask"`` only).
    trajectories : also write ``out_dir/trajectories/<run_id>.txt`` (PedPy text format).
    progress : draw the progress bar on stderr.
    """
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise UnknownOption(f"unknown backend {backend!r}; valid: {list(BACKENDS)}")
    if scheduler is not None and backend != "dask":
        raise InvalidParameter(f"scheduler={scheduler!r} needs backend='dask' (got backend={backend!r})")
    workers = (os.cpu_count() or 1) if workers is None else require_integer("workers", workers, minimum=1)
    name, function = resolve_experiment(experiment)
    if not isinstance(out_dir, (str, os.PathLike)):
        raise InvalidParameter(f"out_dir must be a path, got {out_dir!r}")
    out_dir = Path(out_dir)
    combinations = expand_grid(grid=grid, seeds=seeds, fixed=fixed)
    for arguments in {json.dumps(a, sort_keys=True, default=repr): a for a, _ in combinations}.values():
        check_arguments(function, arguments)
    runs_dir = _run_files(out_dir)
    planned = [(run_id(experiment_name=name, arguments=a, seed=s), a, s) for a, s in combinations]
    restore_from_table(out_dir, name, planned)
    missing = []
    for rid, arguments, seed in planned:
        path = runs_dir / f"{rid}.json"
        if path.exists():
            reason = validate_record(path, rid=rid, experiment_name=name, arguments=arguments, seed=seed)
            if not reason:
                continue
            quarantine(path, reason)
        missing.append((rid, arguments, seed))
    bar = ProgressBar(total=len(planned), start=len(planned) - len(missing), enabled=progress, unit="runs")
    claimed, elsewhere = [], []
    try:
        for rid, arguments, seed in missing:
            if try_claim(runs_dir, rid):
                trajectory = str(out_dir / TRAJECTORIES_DIR / f"{rid}.txt") if trajectories else None
                claimed.append((rid, arguments, seed, trajectory))
            else:
                elsewhere.append((rid, arguments, seed))
        done = len(planned) - len(missing)
        if claimed:
            by_id = {rid: (arguments, seed) for rid, arguments, seed, _ in claimed}
            results = (_submit_process(function, claimed, workers) if backend == "process"
                       else _submit_dask(function, claimed, scheduler, workers))
            for rid, result in results:
                arguments, seed = by_id[rid]
                write_json_atomically(runs_dir / f"{rid}.json", _record(experiment_name=name, rid=rid,
                                                                        arguments=arguments, seed=seed, result=result))
                release_claim(runs_dir, rid)
                done += 1
                bar.update(done)
        for rid, arguments, seed in _wait_for_others(runs_dir, elsewhere, name, bar, done):
            # the sweep that claimed it is gone without its result: do it here
            trajectory = str(out_dir / TRAJECTORIES_DIR / f"{rid}.txt") if trajectories else None
            result = execute_run(function, arguments, seed, trajectory)
            write_json_atomically(runs_dir / f"{rid}.json", _record(experiment_name=name, rid=rid,
                                                                    arguments=arguments, seed=seed, result=result))
            release_claim(runs_dir, rid)
    finally:
        for rid, *_ in claimed:
            release_claim(runs_dir, rid)
    bar.close()
    rows = [load_row(runs_dir / f"{rid}.json") for rid, _, _ in planned]
    write_table(out_dir / RESULTS_FILE, rows)
    return rows


def _cell(text: str):
    """A table cell back as the value it was written from: int, then float (repr round-trips), else str."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def restore_from_table(out_dir: Path, experiment_name: str, planned: Sequence) -> int:
    """Write the run file of every planned run that has none but has a row in ``out_dir/results.csv``
    (module docstring, "Restorable from the table"); returns how many were restored."""
    table, runs_dir = out_dir / RESULTS_FILE, out_dir / RUNS_DIR
    absent = [(rid, a, s) for rid, a, s in planned if not (runs_dir / f"{rid}.json").exists()]
    if not absent or not table.exists():
        return 0
    with open(table, newline="") as handle:
        rows = {row["run_id"]: row for row in csv.DictReader(handle) if row.get("run_id")}
    restored = 0
    for rid, arguments, seed in absent:
        row = rows.get(rid)
        if row is None or row.get("experiment") != experiment_name:
            continue
        bookkeeping = {"experiment", "run_id", "seed", ERROR, WALL_TIME, VERSION, *arguments}
        metrics = {k: _cell(v) for k, v in row.items() if k not in bookkeeping and v not in ("", None)}
        result = {"metrics": metrics, ERROR: row.get(ERROR) or "", WALL_TIME: _cell(row.get(WALL_TIME) or "nan"),
                  VERSION: row.get(VERSION) or ""}
        write_json_atomically(runs_dir / f"{rid}.json", _record(experiment_name=experiment_name, rid=rid,
                                                                arguments=arguments, seed=seed, result=result))
        restored += 1
    return restored


def _wait_for_others(runs_dir: Path, elsewhere: list, name: str, bar: ProgressBar, done: int):
    """Wait for the runs another live sweep claimed; yield those whose claimer died without a result
    (claimed for this process, to be run by the caller)."""
    waiting = list(elsewhere)
    while waiting:
        still = []
        for rid, arguments, seed in waiting:
            path = runs_dir / f"{rid}.json"
            if path.exists() and not validate_record(path, rid=rid, experiment_name=name, arguments=arguments,
                                                     seed=seed):
                done += 1
                bar.update(done)
            elif try_claim(runs_dir, rid):
                yield rid, arguments, seed
                done += 1
                bar.update(done)
            else:
                still.append((rid, arguments, seed))
        waiting = still
        if waiting:
            time.sleep(WAIT_POLL_S)


def load_row(path: Path) -> dict:
    """One flat table row from a per-run file: run id, arguments, seed, metrics, error, wall time, version."""
    try:
        with open(path) as handle:
            record = json.load(handle)
        if not isinstance(record, dict) or any(k not in record for k in RECORD_KEYS):
            raise ValueError(f"not a run record (keys {sorted(record) if isinstance(record, dict) else None})")
    except (OSError, ValueError) as error:
        raise InvalidParameter(f"sweep result file {path} is damaged ({error}); delete it and run the sweep "
                               f"again to redo that run") from None
    return {"experiment": record["experiment"], "run_id": record["run_id"], **record["arguments"],
            "seed": record["seed"], **record["metrics"], ERROR: record[ERROR], WALL_TIME: record[WALL_TIME],
            VERSION: record[VERSION]}


def table_columns(rows: Sequence[Mapping]) -> list[str]:
    """Columns in first-seen order, with error, wall time and version last."""
    tail = [ERROR, WALL_TIME, VERSION]
    columns: dict[str, None] = {}
    for row in rows:
        columns.update((key, None) for key in row if key not in tail)
    return list(columns) + tail


def write_table(path: Path, rows: Sequence[Mapping]) -> None:
    """Write the tidy CSV atomically (missing values empty; floats with repr precision)."""
    columns = table_columns(rows)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=columns, restval="")
            writer.writeheader()
            writer.writerows(rows)
        os.replace(tmp, path)
    except OSError as error:
        tmp.unlink(missing_ok=True)
        raise InvalidParameter(f"cannot write the sweep table {str(path)!r}: {error} (the runs are kept in "
                               f"{str(path.parent / RUNS_DIR)!r}; run the sweep again to write it)") from None


def read_table(path: str | os.PathLike) -> list[dict]:
    """Read ``results.csv`` back; numeric cells become floats (``inf``/``nan`` included), others stay strings."""
    def convert(value: str):
        try:
            return float(value)
        except ValueError:
            return value

    with open(path, newline="") as handle:
        return [{k: convert(v) for k, v in row.items()} for row in csv.DictReader(handle)]


# ---------------------------------------------------------------------------- command line
def _parse_value(text: str):
    """'2' -> 2, '1.2e5' -> 120000.0, 'inf' -> inf, 'true'/'false' -> bool, 'none' -> None, else the string."""
    lowered = text.strip().lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    if lowered == "none":
        return None
    return _cell(text)


def _parse_assignment(text: str, *, many: bool):
    if "=" not in text:
        raise InvalidParameter(f"expected NAME=VALUE{'[,VALUE...]' if many else ''}, got {text!r}")
    key, values = text.split("=", 1)
    parsed = [_parse_value(v) for v in values.split(",")] if many else _parse_value(values)
    return key.strip(), parsed


def add_sweep_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``sfm-env sweep`` options to ``parser`` (used by the CLI; see :func:`run_sweep_from_args`)."""
    from .measure import EXPERIMENTS

    parser.add_argument("--experiment", required=True, choices=sorted(EXPERIMENTS), help="what each run measures")
    parser.add_argument("--grid", action="append", default=[], metavar="NAME=V1,V2,...",
                        help="a swept argument and its values (repeat for a product grid), e.g. desired_speed=2,4,6")
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", dest="fixed",
                        help="an argument fixed for every run, e.g. t_max=200")
    parser.add_argument("--seeds", default="1", help="a count n (seeds 0..n-1) or a comma list, e.g. 0,5,7 (one seed: 4,)")
    parser.add_argument("--out", required=True, help="output directory (per-run files and results.csv)")
    parser.add_argument("--backend", choices=BACKENDS, default="process")
    parser.add_argument("--scheduler", default=None, help="dask scheduler address tcp://host:port (backend dask)")
    parser.add_argument("--workers", type=int, default=None, help="parallel workers (default: all cores)")
    parser.add_argument("--trajectories", action="store_true", help="write PedPy trajectory files per run")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def run_sweep_from_args(args: argparse.Namespace) -> list[dict]:
    """Run the sweep described by parsed :func:`add_sweep_arguments` options; prints where the table is."""
    grid = dict(_parse_assignment(g, many=True) for g in args.grid)
    fixed = dict(_parse_assignment(f, many=False) for f in args.fixed)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s.strip()] if "," in args.seeds else int(args.seeds)
    except ValueError:
        raise InvalidParameter(f"--seeds takes a count n or a comma list of seeds, got {args.seeds!r}") from None
    if seeds == 0:
        raise InvalidParameter("--seeds 0 is a count of no seeds; for the single seed 0 write --seeds 0, "
                               "(a comma list of one)")
    rows = sweep(experiment=args.experiment, grid=grid, seeds=seeds, out_dir=args.out, fixed=fixed,
                 backend=args.backend, workers=args.workers, scheduler=args.scheduler,
                 trajectories=args.trajectories, progress=not args.no_progress)
    failed = sum(1 for r in rows if r[ERROR])
    print(f"{len(rows)} runs ({failed} failed) -> {Path(args.out) / RESULTS_FILE}")
    return rows


def sweep_main(argv: Sequence[str] | None = None) -> int:
    """Entry point: ``python -m sfm_env.sweep --experiment evacuation --grid desired_speed=2,4 --out runs``."""
    parser = add_sweep_arguments(argparse.ArgumentParser(prog="sfm-env sweep", description=__doc__.split("\n")[0]))
    run_sweep_from_args(parser.parse_args(argv))
    return 0


if __name__ == "__main__":
    raise SystemExit(sweep_main())
