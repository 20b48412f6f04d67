"""The ``validated`` set's fit: CMA-ES over the reduced numbers and the opt-in terms (docs/validation.md).

    python baselines/calibrate_validated.py [--generations 10] [--population 8] [--seeds 0 1] [--space base|walls|jambs|range|fluctuation|refit|wide]
        [--clog-failures RUN ...] [--leave-out RUN:QUANTITY ...]
        [--workers 1] [--backend process|dask] [--scheduler tcp://host:port] [--out docs/validation/cma]
    python baselines/calibrate_validated.py --confirm 3 [--confirm-seeds 0 1 2]   # re-rank the best on more seeds
    python baselines/calibrate_validated.py --publish      # the confirmed best -> src/sfm_env/validation/validated.json

Space, objective, step and fit runs: :mod:`sfm_env.validation.calibration`. Resumable: a rerun with
the same options replays the evaluations already in ``--out`` (one file per run) and goes on.
Only the fit runs (``FIT_RUNS``) are simulated; the test runs are never looked at here.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from sfm_env.validation.calibration import DT, FIT_RUNS, SPACES, calibrate, confirm

PACKAGE_RECORD = Path(__file__).resolve().parents[1] / "src" / "sfm_env" / "validation" / "validated.json"


def publish(out: Path, target: Path) -> dict:
    """Write the search's best candidate (``out/best.json``, confirmed on more seeds by ``--confirm``)
    with its fit runs, cost, errors, targets and the search's budget to ``target`` (the record
    ``SFMParams.validated()`` reads); returns the record."""
    import cma

    best = json.loads((out / "best.json").read_text())
    records = [json.loads(line) for line in (out / "evaluations.jsonl").read_text().splitlines() if line.strip()]
    runs = [json.loads(path.read_text()) for path in sorted((out / "runs").glob("*.json"))]
    record = {"candidate": best["candidate"], "fit_runs": best["fit_runs"],
              "search": {"optimizer": f"CMA-ES (cma {cma.__version__}), popsize {sum(r['generation'] == 0 for r in records)}, "
                                      f"sigma0 {best.get('sigma', 0.25)} in the unit cube"
                                      + ("" if set(best.get("step_scales", [1.0])) == {1.0}
                                         else f" x {best['step_scales']} per coordinate")
                                      + f", seed {best.get('random_seed', 1)}",
                         "space": best.get("space", "base"),
                         "generations_completed": 1 + max(r["generation"] for r in records),
                         "evaluations": len(records), "seeds_per_evaluation": best.get("seeds", [0, 1]),
                         "confirmed_seeds": best.get("confirmed_seeds"), "dt": DT,
                         **({"clog_failures": best["clog_failures"]} if best.get("clog_failures") else {}),
                         **({"left_out": best["left_out"]} if best.get("left_out") else {}),
                         "runs": len(runs), "run_wall_s_total": round(sum(r["wall_time_s"] for r in runs), 1),
                         "folder": str(out)},
              "fit_cost": best["cost"], "fit_errors": best["errors"], "targets": best["targets"]}
    target.write_text(json.dumps(record, indent=1) + "\n")
    return record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--generations", type=int, default=10)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    parser.add_argument("--sigma", type=float, default=0.25, help="initial CMA step in the unit cube")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--backend", choices=("process", "dask"), default="process")
    parser.add_argument("--scheduler", default=None, help="dask scheduler address (backend dask)")
    parser.add_argument("--fit-runs", nargs="+", default=list(FIT_RUNS))
    parser.add_argument("--out", type=Path, default=Path("docs/validation/cma"))
    parser.add_argument("--space", choices=sorted(SPACES), default="base",
                        help="'walls' adds the wall's own social strength and range, 'jambs' also the openings' depth, 'range' the "
                             "speed-dependent social range, 'fluctuation' to that the fluctuation force, 'refit' the fluctuation space again from REFIT_START, 'wide' the refit space with "
                             "the three edges its best sits on widened, from REFIT_BEST (a new --out folder each)")
    parser.add_argument("--clog-failures", nargs="*", default=[], metavar="RUN",
                        help="fit runs where a clogged seed counts L = 1 (e.g. 040_c_56_h-; default none)")
    parser.add_argument("--leave-out", nargs="*", default=[], metavar="RUN:QUANTITY",
                        help="measured quantities reported but not counted in the cost (the refit search: 040_c_56_h-:density)")
    parser.add_argument("--confirm", type=int, default=0, help="only re-evaluate the N best candidates on more seeds")
    parser.add_argument("--confirm-seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--publish", action="store_true",
                        help="write OUT/best.json (after --confirm) as the package's validated set")
    args = parser.parse_args(argv)
    if args.publish:
        record = publish(args.out, PACKAGE_RECORD)
        print(json.dumps(record["candidate"]))
        return 0
    if args.confirm:
        best = confirm(args.out, top=args.confirm, seeds=args.confirm_seeds, workers=args.workers,
                       backend=args.backend, scheduler=args.scheduler, fit_runs=tuple(args.fit_runs),
                       log=lambda text: print(text, flush=True))
        print(json.dumps(best))
        return 0
    best = calibrate(args.out, generations=args.generations, population=args.population, seeds=args.seeds,
                     sigma=args.sigma, workers=args.workers, backend=args.backend, scheduler=args.scheduler,
                     fit_runs=tuple(args.fit_runs), space=args.space, clog_failures=tuple(args.clog_failures),
                     left_out=tuple(args.leave_out),
                     log=lambda text: print(text, flush=True))
    print(json.dumps(best))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
