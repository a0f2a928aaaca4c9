#!/usr/bin/env python3
"""Benchmark parameter sweeps: eight small cases on two Dask workers against the same eight run one
after another in one process.

The cases: sphere_cap and cuboid_corner at 0.06 m, hierarchical and raster, plan.spacing_m 0.06 and
0.08, no robots, scores only.  Both runs start from empty folders (nothing reused).  The JSON holds
the wall time of each, the speed-up (sequential / parallel), and the scheduling overhead per case:
(parallel wall time x workers - the cases' own seconds in the parallel run) / cases, which counts
the idle tail and the task traffic.  The sequential run is warm (one case run first, outside the
timing); the parallel run is timed from the moment the cluster is up and its workers have imported
the pipeline (``engine.warm_worker``), so both compare running the cases; the cluster's start-up and
the workers' imports are reported beside (``cluster_start_s``) and in ``speedup_end_to_end``.

Usage: scripts/bench_sweep.py [--out bench_out/sweep.json] [--workers 2]
"""
from __future__ import annotations

import platform
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from _script_cli import parser_from_doc  # noqa: E402 (scripts/ is on sys.path)

SPEC = {
    "sweep": {"bodies": ["sphere_cap", "cuboid_corner"], "planners": ["hierarchical", "raster"], "robots": False,
              "outputs": "scores"},
    "fixed": {"surface.resolution_m": 0.06},
    "vary": {"plan.spacing_m": [0.06, 0.08]},
}


def main(argv=None) -> int:
    p = parser_from_doc("bench_sweep.py", __doc__)
    p.add_argument("--out", default="bench_out/sweep.json")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)

    from autoseg_sim.atomic_io import write_json
    from autoseg_sim.sweep.case_run import run_case
    from autoseg_sim.sweep.engine import local_client, run_sweep, warm_worker
    from autoseg_sim.sweep.spec import parse_spec

    spec = parse_spec(SPEC, base_dir=REPO)
    with tempfile.TemporaryDirectory() as tmp:
        # warm the numba caches and imports once, outside both timings
        run_case(spec.cases[0], Path(tmp) / "warm", spec.outputs)
        t0 = time.perf_counter()
        seq_rows = [run_case(c, Path(tmp) / "seq", spec.outputs) for c in spec.cases]
        t_seq = time.perf_counter() - t0
        t0 = time.perf_counter()
        client, cluster = local_client(workers=args.workers)
        try:
            client.run(warm_worker)
            t_start = time.perf_counter() - t0
            t1 = time.perf_counter()
            par_rows = run_sweep(spec, Path(tmp) / "par", client=client)
            t_par = time.perf_counter() - t1
        finally:
            client.close()
            cluster.close()
    errors = [r["error"] for r in seq_rows + par_rows if r["error"]]
    own = sum(r["seconds.total"] for r in par_rows)
    n = len(spec.cases)
    doc = {
        "cases": n, "workers": args.workers, "errors": errors,
        "sequential_s": round(t_seq, 2), "parallel_s": round(t_par, 2), "speedup": round(t_seq / t_par, 3),
        "cluster_start_s": round(t_start, 2), "speedup_end_to_end": round(t_seq / (t_par + t_start), 3),
        "case_seconds_sequential": round(sum(r["seconds.total"] for r in seq_rows), 2),
        "case_seconds_parallel": round(own, 2),
        "scheduling_overhead_per_case_s": round((t_par * args.workers - own) / n, 3),
        "machine": {"python": platform.python_version(), "cpus": __import__("os").cpu_count()},
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    write_json(args.out, doc)
    print(f"{n} cases: sequential {t_seq:.1f} s, {args.workers} workers {t_par:.1f} s, speed-up "
          f"{t_seq / t_par:.2f}, overhead {doc['scheduling_overhead_per_case_s']:.2f} s per case -> {args.out}")
    return 0 if not errors else 1


if __name__ == "__main__":
    sys.exit(main())
