"""The ``validated`` set's fit: CMA-ES over the reduced numbers and the opt-in terms (docs/validation.md).

    python baselines/calibrate_validated.py [--generations 10] [--population 8] [--seeds 0 1]
        [--workers 1] [--backend process|dask] [--scheduler tcp://host:port] [--out docs/validation/cma]
    python baselines/calibrate_validated.py --confirm 3 [--confirm-seeds 0 1 2]   # re-rank the best on more seeds

Space, objective, step and fit runs: :mod:`sfm_env.validation.calibration`. Resumable: a rerun with
the same options replays the evaluations already in ``--out`` (one file per run) and goes on.
Only the fit runs (``FIT_RUNS``) are simulated; the test runs are never looked at here.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from sfm_env.validation.calibration import FIT_RUNS, calibrate, confirm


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
    parser.add_argument("--confirm", type=int, default=0, help="only re-evaluate the N best candidates on more seeds")
    parser.add_argument("--confirm-seeds", nargs="+", type=int, default=[0, 1, 2])
    args = parser.parse_args(argv)
    if args.confirm:
        best = confirm(args.out, top=args.confirm, seeds=args.confirm_seeds, workers=args.workers,
                       backend=args.backend, scheduler=args.scheduler, fit_runs=tuple(args.fit_runs),
                       log=lambda text: print(text, flush=True))
        print(json.dumps(best))
        return 0
    best = calibrate(args.out, generations=args.generations, population=args.population, seeds=args.seeds,
                     sigma=args.sigma, workers=args.workers, backend=args.backend, scheduler=args.scheduler,
                     fit_runs=tuple(args.fit_runs), log=lambda text: print(text, flush=True))
    print(json.dumps(best))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
