"""``autoseg-sim sweep SPEC.toml --out DIR [--scheduler ADDRESS] [--workers N]``: run a parameter
sweep (``autoseg_sim.sweep``) and write ``DIR/results.csv``, ``DIR/results.parquet``,
``DIR/pareto.png`` and one picture per varied key; each case is an ordinary run in
``DIR/cases/<case id>/``."""
from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("sweep", help="run many cases (bodies x planners x values) on Dask",
                              description=__doc__)
    p.add_argument("spec", metavar="SPEC.toml", help="the sweep file ([sweep], [fixed], [vary], [zip])")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder (a rerun skips finished cases)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--workers", type=int, metavar="N", help="local worker processes (default: one per core)")
    p.add_argument("--memory-limit", default="auto", metavar="SIZE",
                   help="memory per local worker, e.g. 4GB (default auto: the machine's memory / workers)")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..errors import InputError
    from ..job import RunDir
    from ..progress import ProgressBar
    from ..sweep.engine import run_sweep
    from ..sweep.results import write_pictures, write_tables
    from ..sweep.spec import read_spec

    spec = read_spec(args.spec)
    if args.scheduler is not None and args.workers is not None:
        raise InputError("--workers is for the local cluster; an existing cluster (--scheduler) has its own")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be at least 1 (got {args.workers})")
    rd = RunDir.create(args.out)
    with rd.locked():
        rows = run_sweep(spec, rd.path, scheduler=args.scheduler, workers=args.workers,
                         memory_limit=args.memory_limit, progress=ProgressBar(enabled=not args.quiet))
        csv_path, pq_path = write_tables(rows, spec.varied, rd.path)
        pictures = write_pictures(rows, spec.varied, rd.path)
    failed = [r for r in rows if r.get("error")]
    skipped = sum(bool(r.get("skipped")) for r in rows)
    print(f"{len(rows)} cases ({skipped} finished earlier, {len(failed)} failed): {csv_path}, {pq_path}, "
          f"{', '.join(str(p) for p in pictures)}")
    for r in failed:
        print(f"  case {r['case']} ({r['body']}, {r['planner']}): {r['error']}")
    return 0
