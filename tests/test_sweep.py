"""Sweeps: grid expansion, resumability (a killed sweep), determinism (serial vs 2 workers), Dask."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from sfm_env.errors import InvalidParameter, UnknownOption
from sfm_env.sweep import (ERROR, RESULTS_FILE, RUNS_DIR, WALL_TIME, add_sweep_arguments, expand_grid, read_table,
                           run_id, run_sweep_from_args, sweep)

TESTS = Path(__file__).resolve().parent
SMALL_EVACUATION = {"n_pedestrians": 9, "t_max": 30.0}


def toy_experiment(*, a: float, b: float = 0.0, seed: int, log: str = "", delay: float = 0.0) -> dict:
    """A cheap seeded 'experiment': a + b + N(0,1) from the seed; logs each call to ``log``."""
    if log:
        with open(log, "a") as handle:
            handle.write(f"{a} {b} {seed}\n")
    time.sleep(delay)
    return {"value": a + b + float(np.random.default_rng(seed).normal()), "a_squared": a * a}


def strip_wall_time(rows):
    return [{k: v for k, v in row.items() if k != WALL_TIME} for row in rows]


def test_expand_grid_is_the_product_with_seeds_innermost():
    runs = expand_grid(grid={"a": [1, 2], "b": [10, 20, 30]}, seeds=2, fixed={"c": 5})
    assert len(runs) == 12
    assert runs[0] == ({"a": 1, "b": 10, "c": 5}, 0)
    assert runs[1] == ({"a": 1, "b": 10, "c": 5}, 1)
    assert runs[2] == ({"a": 1, "b": 20, "c": 5}, 0)
    assert runs[-1] == ({"a": 2, "b": 30, "c": 5}, 1)
    assert [s for _, s in expand_grid(grid={"a": [1]}, seeds=[7, 3])] == [7, 3]
    with pytest.raises(InvalidParameter):
        expand_grid(grid={"a": [1]}, seeds=1, fixed={"a": 2})
    with pytest.raises(InvalidParameter):
        expand_grid(grid={"a": []}, seeds=1)


def test_run_id_depends_on_arguments_and_seed_only():
    one = run_id(experiment_name="x", arguments={"a": 1, "b": 2}, seed=0)
    assert one == run_id(experiment_name="x", arguments={"b": 2, "a": 1}, seed=0)
    assert one != run_id(experiment_name="x", arguments={"a": 1, "b": 2}, seed=1)
    assert one != run_id(experiment_name="x", arguments={"a": 1, "b": 3}, seed=0)
    assert len(one) == 16


def test_sweep_table_has_parameters_seed_metrics_wall_time_and_version(tmp_path):
    import sfm_env

    rows = sweep(experiment=toy_experiment, grid={"a": [1.0, 2.0]}, seeds=2, fixed={"b": 0.5},
                 out_dir=tmp_path, workers=1, progress=False)
    table = read_table(tmp_path / RESULTS_FILE)
    assert len(table) == 4
    assert list(table[0])[:6] == ["experiment", "run_id", "a", "b", "seed", "value"]
    assert [r["a"] for r in table] == [1.0, 1.0, 2.0, 2.0]
    assert [r["seed"] for r in table] == [0.0, 1.0, 0.0, 1.0]
    expected = 2.0 + 0.5 + np.random.default_rng(1).normal()
    assert table[3]["value"] == pytest.approx(expected, rel=1e-15)
    assert all(r[WALL_TIME] >= 0 and r["sfm_env_version"] == sfm_env.__version__ for r in table)
    assert rows[3]["value"] == table[3]["value"]


def test_unknown_experiment_and_backend_are_rejected(tmp_path):
    with pytest.raises(UnknownOption):
        sweep(experiment="nope", grid={"a": [1]}, out_dir=tmp_path)
    with pytest.raises(UnknownOption):
        sweep(experiment=toy_experiment, grid={"a": [1]}, out_dir=tmp_path, backend="spark")
    with pytest.raises(InvalidParameter):
        sweep(experiment=toy_experiment, grid={"a": [1]}, out_dir=tmp_path, scheduler="tcp://x:1")


def test_killed_sweep_resumes_without_losing_or_duplicating_runs(tmp_path):
    """Start a sweep of 8 slow runs in a subprocess, SIGKILL it after >= 3 have finished, re-run."""
    out, log_first, log_second = tmp_path / "sweep", tmp_path / "first.log", tmp_path / "second.log"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from test_sweep import toy_experiment
        from sfm_env.sweep import sweep
        sweep(experiment=toy_experiment, grid={{"a": [1.0, 2.0, 3.0, 4.0]}}, seeds=2,
              fixed={{"log": {str(log_first)!r}, "delay": 0.4}}, out_dir={str(out)!r}, workers=1, progress=False)
    """)
    process = subprocess.Popen([sys.executable, "-c", script])
    runs_dir = out / RUNS_DIR
    deadline = time.time() + 60
    while time.time() < deadline and (not runs_dir.exists() or len(list(runs_dir.glob("*.json"))) < 3):
        time.sleep(0.05)
    os.kill(process.pid, signal.SIGKILL)
    process.wait()
    finished_before = {p.name: p.read_text() for p in runs_dir.glob("*.json")}
    assert 3 <= len(finished_before) < 8, "the sweep must be killed mid-way"
    assert not (out / RESULTS_FILE).exists()

    # The reference: the same grid, uninterrupted, in another folder (its own log, so other ids).
    rows = sweep(experiment=toy_experiment, grid={"a": [1.0, 2.0, 3.0, 4.0]}, seeds=2,
                 fixed={"log": str(log_second), "delay": 0.0}, out_dir=tmp_path / "reference", workers=1,
                 progress=False)
    calls_before = len(log_first.read_text().splitlines())
    resumed = sweep(experiment=toy_experiment, grid={"a": [1.0, 2.0, 3.0, 4.0]}, seeds=2,
                    fixed={"log": str(log_first), "delay": 0.4}, out_dir=out, workers=1, progress=False)
    calls_resumed = len(log_first.read_text().splitlines()) - calls_before
    assert calls_resumed == 8 - len(finished_before)  # only the missing runs were executed
    for name, text in finished_before.items():  # finished runs untouched
        assert (runs_dir / name).read_text() == text
    table = read_table(out / RESULTS_FILE)
    assert len(table) == 8 and len({r["run_id"] for r in table}) == 8  # nothing lost, nothing duplicated
    assert [r["value"] for r in table] == [r["value"] for r in rows]
    assert len(resumed) == 8


def test_a_sweep_whose_run_files_are_gone_restores_them_from_its_table(tmp_path):
    """The per-run files are not committed, the table is: a re-run from a fresh checkout computes only
    the runs the table lacks, and the table comes back byte for byte."""
    import shutil

    log = tmp_path / "calls.log"
    grid = {"a": [1.0, 2.0, 3]}
    sweep(experiment=toy_experiment, grid=grid, seeds=2, fixed={"log": str(log)}, out_dir=tmp_path / "s",
          workers=1, progress=False)
    table_text = (tmp_path / "s" / RESULTS_FILE).read_text()
    assert len(log.read_text().splitlines()) == 6
    shutil.rmtree(tmp_path / "s" / RUNS_DIR)
    again = sweep(experiment=toy_experiment, grid=grid, seeds=2, fixed={"log": str(log)}, out_dir=tmp_path / "s",
                  workers=1, progress=False)
    assert len(log.read_text().splitlines()) == 6  # nothing computed again
    assert (tmp_path / "s" / RESULTS_FILE).read_text() == table_text  # wall times and versions included
    assert [type(r["a"]) for r in again] == [float, float, float, float, int, int]
    assert len(list((tmp_path / "s" / RUNS_DIR).glob("*.json"))) == 6

    # a table row lost as well: that run alone is computed; a larger grid computes only its new runs
    lines = table_text.splitlines(keepends=True)
    (tmp_path / "s" / RESULTS_FILE).write_text("".join(lines[:2] + lines[3:]))
    shutil.rmtree(tmp_path / "s" / RUNS_DIR)
    sweep(experiment=toy_experiment, grid={"a": [1.0, 2.0, 3, 4.0]}, seeds=2, fixed={"log": str(log)},
          out_dir=tmp_path / "s", workers=1, progress=False)
    assert log.read_text().splitlines()[6:] == ["1.0 0.0 1", "4.0 0.0 0", "4.0 0.0 1"]
    new_lines, old_lines = (tmp_path / "s" / RESULTS_FILE).read_text().splitlines(), table_text.splitlines()
    assert new_lines[:2] + new_lines[3:7] == old_lines[:2] + old_lines[3:]  # restored rows as they were


def test_interrupted_write_leaves_no_half_result(tmp_path):
    """A temporary file from an interrupted write is not a finished run: the run is redone."""
    rows = sweep(experiment=toy_experiment, grid={"a": [1.0]}, seeds=1, out_dir=tmp_path, workers=1, progress=False)
    runs_dir = tmp_path / RUNS_DIR
    done = runs_dir / f"{rows[0]['run_id']}.json"
    done.rename(runs_dir / f".{done.name}.999.tmp")  # as if killed between write and rename
    again = sweep(experiment=toy_experiment, grid={"a": [1.0]}, seeds=1, out_dir=tmp_path, workers=1,
                  progress=False)
    assert done.exists() and json.loads(done.read_text())["metrics"]["value"] == again[0]["value"]
    assert strip_wall_time(again) == strip_wall_time(rows)


def test_sweep_is_deterministic_serial_vs_two_workers(tmp_path):
    """The same evacuation grid gives the same table run in this process and on a 2-process pool."""
    grid = {"desired_speed": [2.0, 4.0], "k_n": [0.0, 1.2e5]}
    serial = sweep(experiment="evacuation", grid=grid, seeds=1, fixed=SMALL_EVACUATION, out_dir=tmp_path / "serial",
                   workers=1, progress=False)
    parallel = sweep(experiment="evacuation", grid=grid, seeds=1, fixed=SMALL_EVACUATION,
                     out_dir=tmp_path / "parallel", workers=2, progress=False)
    assert strip_wall_time(serial) == strip_wall_time(parallel)
    assert all(not r[ERROR] and 4.0 < r["evacuation_time"] < 12.0 for r in serial)
    table_serial = (tmp_path / "serial" / RESULTS_FILE).read_text().splitlines()
    table_parallel = (tmp_path / "parallel" / RESULTS_FILE).read_text().splitlines()
    wall = table_serial[0].split(",").index(WALL_TIME)
    drop = lambda lines: [",".join(c for k, c in enumerate(line.split(",")) if k != wall) for line in lines]  # noqa: E731
    assert drop(table_serial) == drop(table_parallel)


def test_dask_local_cluster_on_loopback_gives_the_serial_table(tmp_path):
    distributed = pytest.importorskip("dask.distributed", reason="dask.distributed not installed "
                                      "(pip install 'sfm_env[distributed]')")
    grid = {"a": [1.0, 2.0, 3.0]}
    serial = sweep(experiment=toy_experiment, grid=grid, seeds=2, out_dir=tmp_path / "serial", workers=1,
                   progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://",
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        on_dask = sweep(experiment=toy_experiment, grid=grid, seeds=2, out_dir=tmp_path / "dask", backend="dask",
                        scheduler=cluster.scheduler_address, progress=False)
    assert strip_wall_time(on_dask) == strip_wall_time(serial)


def test_command_line_arguments_run_a_sweep(tmp_path, capsys):
    import argparse

    parser = add_sweep_arguments(argparse.ArgumentParser())
    args = parser.parse_args(["--experiment", "evacuation", "--grid", "desired_speed=3", "--set", "n_pedestrians=4",
                              "--set", "t_max=20", "--seeds", "0,1", "--out", str(tmp_path), "--workers", "1",
                              "--no-progress", "--trajectories"])
    rows = run_sweep_from_args(args)
    assert [r["seed"] for r in rows] == [0, 1] and rows[0]["n_pedestrians"] == 4
    assert all(r["n_evacuated"] == 4 for r in rows)
    assert len(list((tmp_path / "trajectories").glob("*.txt"))) == 2
    assert "2 runs (0 failed)" in capsys.readouterr().out


def test_one_seed_on_the_command_line_is_a_list_of_one_and_a_zero_count_says_how(tmp_path):
    import argparse

    parser = add_sweep_arguments(argparse.ArgumentParser())
    base = ["--experiment", "evacuation", "--grid", "desired_speed=3", "--set", "n_pedestrians=4", "--set", "t_max=20",
            "--out", str(tmp_path), "--workers", "1", "--no-progress"]
    rows = run_sweep_from_args(parser.parse_args(base + ["--seeds", "3,"]))
    assert [r["seed"] for r in rows] == [3]
    with pytest.raises(ValueError, match="--seeds 0,"):
        run_sweep_from_args(parser.parse_args(base + ["--seeds", "0"]))


# ---------------------------------------------------------------------------- damaged results, two sweeps
@pytest.mark.parametrize("damage", ["truncated", "empty", "not json", "foreign run", "other experiment", "list"])
def test_a_damaged_result_file_is_quarantined_named_and_redone(tmp_path, damage):
    """A truncated, empty or foreign JSON in runs/ counted as done; the sweep then died at the end
    with JSONDecodeError / KeyError: 'run_id' naming no file, and the run was never redone."""
    log = tmp_path / "calls.log"
    kwargs = dict(experiment=toy_experiment, grid={"a": [1.0, 2.0]}, seeds=1, fixed={"log": str(log)},
                  out_dir=tmp_path / "s", workers=1, progress=False)
    first = sweep(**kwargs)
    victim = tmp_path / "s" / RUNS_DIR / f"{first[1]['run_id']}.json"
    record = json.loads(victim.read_text())
    other = json.loads((tmp_path / "s" / RUNS_DIR / f"{first[0]['run_id']}.json").read_text())
    victim.write_text({"truncated": victim.read_text()[:40], "empty": "", "not json": "<html>",
                       "foreign run": json.dumps(other), "other experiment": json.dumps({**record, "experiment": "x"}),
                       "list": "[1, 2]"}[damage])
    with pytest.warns(UserWarning, match=str(victim.name)):
        again = sweep(**kwargs)
    assert len(log.read_text().splitlines()) == 3  # the damaged run, and only it, ran again
    assert strip_wall_time(again) == strip_wall_time(first)
    assert len(list((tmp_path / "s" / RUNS_DIR / "quarantine").iterdir())) == 1


def test_load_row_names_a_damaged_file(tmp_path):
    from sfm_env.sweep import load_row

    path = tmp_path / "bad.json"
    path.write_text("{")
    with pytest.raises(InvalidParameter, match="bad.json"):
        load_row(path)


def test_two_sweeps_on_one_folder_compute_each_run_once(tmp_path):
    """Two sweeps on one folder computed 17 of 20 runs twice: now each claims its runs."""
    out, log = tmp_path / "shared", tmp_path / "calls.log"
    script = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from test_sweep import toy_experiment
        from sfm_env.sweep import sweep
        rows = sweep(experiment=toy_experiment, grid={{"a": [float(a) for a in range(10)]}}, seeds=2,
                     fixed={{"log": {str(log)!r}, "delay": 0.15}}, out_dir={str(out)!r}, workers=1, progress=False)
        print(len(rows))
    """)
    processes = [subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outputs = [p.communicate(timeout=120)[0] for p in processes]
    assert all(p.returncode == 0 for p in processes)
    assert [o.strip() for o in outputs] == ["20", "20"]  # both tables are whole
    calls = log.read_text().splitlines()
    assert len(calls) == 20 and len(set(calls)) == 20
    assert not list((out / RUNS_DIR).glob("*.claim"))


def test_a_claim_left_by_a_dead_sweep_is_taken_over(tmp_path):
    import socket

    from sfm_env.sweep import CLAIM_SUFFIX

    kwargs = dict(experiment=toy_experiment, grid={"a": [1.0]}, seeds=1, out_dir=tmp_path, workers=1, progress=False)
    rid = run_id(experiment_name=f"{toy_experiment.__module__}.{toy_experiment.__qualname__}",
                 arguments={"a": 1.0}, seed=0)
    (tmp_path / RUNS_DIR).mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (tmp_path / RUNS_DIR / f"{rid}{CLAIM_SUFFIX}").write_text(
        json.dumps({"host": socket.gethostname(), "pid": int(dead.stdout), "time": 0.0}))
    rows = sweep(**kwargs)
    assert rows[0]["run_id"] == rid and not rows[0][ERROR]
    assert not (tmp_path / RUNS_DIR / f"{rid}{CLAIM_SUFFIX}").exists()


def _claim_all(runs_dir, ids, start, out):
    import sfm_env.sweep as sweep_module

    start.wait()
    out.put(sorted(rid for rid in ids if sweep_module.try_claim(Path(runs_dir), rid)))


def test_concurrent_claims_never_grant_one_run_twice(tmp_path):
    """Two processes racing for the same 400 claims: each run is granted to exactly one. (Found by
    the two-sweeps test under load: a claim created empty and written after was read by the other
    sweep as "half-written by a dead process" and taken over; claims now appear whole.)"""
    import multiprocessing

    ctx = multiprocessing.get_context("fork")
    ids = [f"{k:016x}" for k in range(400)]
    start, out = ctx.Event(), ctx.Queue()
    workers = [ctx.Process(target=_claim_all, args=(str(tmp_path), ids, start, out)) for _ in range(2)]
    for w in workers:
        w.start()
    start.set()
    first, second = out.get(timeout=60), out.get(timeout=60)
    for w in workers:
        w.join(timeout=60)
    assert not set(first) & set(second)
    assert sorted(first + second) == ids
    assert not list(tmp_path.glob("*.draft"))  # no draft left behind


def test_a_claim_is_whole_the_moment_it_appears(tmp_path, monkeypatch):
    """The race behind the double computation: another sweep that reads a claim between its creation
    and its write sees an empty file and takes it over. Every system call that creates the claim's
    name must leave a readable owner in it."""
    import sfm_env.sweep as sweep_module

    seen = []
    real_link, real_open = os.link, os.open

    def check(path):
        if str(path).endswith(sweep_module.CLAIM_SUFFIX):
            seen.append(Path(path).read_text())

    def link(src, dst, *args, **kwargs):
        real_link(src, dst, *args, **kwargs)
        check(dst)

    def open_(path, flags, *args, **kwargs):
        fd = real_open(path, flags, *args, **kwargs)
        if flags & os.O_CREAT:
            check(path)
        return fd

    monkeypatch.setattr(sweep_module.os, "link", link)
    monkeypatch.setattr(sweep_module.os, "open", open_)
    assert sweep_module.try_claim(tmp_path, "00000000000000aa")
    assert seen and all(json.loads(text)["pid"] == os.getpid() for text in seen)
    assert not sweep_module.try_claim(tmp_path, "00000000000000aa")  # held by a live process (this one's own)


def test_claims_work_without_hard_links(tmp_path, monkeypatch):
    import sfm_env.sweep as sweep_module

    def no_links(*args, **kwargs):
        raise PermissionError("no hard links on this filesystem")

    monkeypatch.setattr(sweep_module.os, "link", no_links)
    assert sweep_module.try_claim(tmp_path, "00000000000000bb")
    assert json.loads((tmp_path / "00000000000000bb.claim").read_text())["pid"] == os.getpid()
    assert not list(tmp_path.glob("*.draft"))
