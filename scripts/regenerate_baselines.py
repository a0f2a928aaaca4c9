#!/usr/bin/env python3
"""Rewrite the uniformity regression baselines (tests/baselines/<scene>.json) on purpose.

Runs each regression case exactly as ``tests/regression/test_uniformity.py``
does (the cases, resolutions and record layout are defined once, in
``autoseg_sim/regression.py``): the built-in scene at its coarse
resolution through the whole pipeline with the hierarchical planner and the
robots (no recording, no pictures), in a fresh temporary folder, and writes
its record deterministically (sorted keys, 6 significant digits): scene,
resolution, planner, robots, the compared metrics (cv, in_spec_fraction,
transfer_efficiency), the pass-curvature check, and context for reviewing
the diff (cells, passes, turns, mean film, coverage, cycle time, robot
reach).  For each scene it prints the old and new compared metrics and
whether the new run would have passed against the old baseline.

A run that breaks the geodesic-curvature rule is not written (a baseline
that fails its own check could never pass); fix the planner or pass
``--allow-curvature-violations`` to write it anyway, and say why in the commit.

Review the diff (``git diff tests/baselines``) before committing it.

Exit codes: 0 written, 1 a run failed or broke the curvature rule, 2 bad arguments.

Usage: scripts/regenerate_baselines.py [--scenes NAME ...] [--dry-run] [--keep DIR]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

import autoseg_sim.regression as rc  # noqa: E402


from _script_cli import parser_from_doc, positive_length  # noqa: E402 (scripts/ is on sys.path)


def build_parser() -> argparse.ArgumentParser:
    ap = parser_from_doc("regenerate_baselines.py", __doc__)
    ap.add_argument("--scenes", nargs="+", default=None, metavar="NAME",
                    help=f"only these cases (default: all: {', '.join(sorted(rc.CASES))})")
    ap.add_argument("--dry-run", action="store_true", help="run and compare, but write nothing")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="run in DIR/<scene> and keep the outputs (default: a temporary folder, removed)")
    ap.add_argument("--allow-curvature-violations", action="store_true",
                    help="write a baseline even if a pass exceeds the geodesic-curvature limit")
    return ap


def _metrics(rec) -> str:
    if rec is None:
        return "(none)"
    m = rec.get("metrics", {})
    return ", ".join(f"{k} {m.get(k)}" for k in rc.COMPARED)


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        cases = rc.select_cases(args.scenes)
    except ValueError as exc:
        print(f"regenerate_baselines.py: error: {exc}", file=sys.stderr)
        return 2
    if args.keep is not None and Path(args.keep).exists() and not Path(args.keep).is_dir():
        print(f"regenerate_baselines.py: error: --keep {args.keep} exists and is not a folder", file=sys.stderr)
        return 2

    status = 0
    with tempfile.TemporaryDirectory(prefix="autoseg_baselines_") as tmp:
        root = Path(args.keep) if args.keep is not None else Path(tmp)
        for case in cases:
            t0 = time.perf_counter()
            run_dir = root / case.scene
            if args.keep is not None and run_dir.exists():
                # a fresh run: drop what an earlier run left (outputs there would be reused)
                for f in run_dir.iterdir():
                    if f.is_file():
                        f.unlink()
            try:
                record = rc.run_record(case, run_dir)
            except Exception as exc:  # noqa: BLE001 - report and go on with the next scene
                print(f"{case.scene}: run FAILED: {type(exc).__name__}: {' '.join(str(exc).split())}", flush=True)
                status = 1
                continue
            dt = time.perf_counter() - t0
            old = rc.load_baseline(case.scene)
            verdict = "no previous baseline" if old is None else (
                "passes against the previous baseline" if not rc.compare_to_baseline(old, record)
                else "would FAIL against the previous baseline: " + "; ".join(rc.compare_to_baseline(old, record)))
            print(f"{case.scene} (resolution {case.resolution_m} m, {dt:.0f} s): {_metrics(old)} -> "
                  f"{_metrics(record)}; {verdict}", flush=True)
            over = record["curvature"]["over_limit"]
            if over and not args.allow_curvature_violations:
                print(f"{case.scene}: NOT written: {len(over)} pass(es) exceed the geodesic-curvature limit "
                      f"(see --allow-curvature-violations)", flush=True)
                status = 1
                continue
            if not args.dry_run:
                path = rc.write_baseline(record)
                print(f"{case.scene}: wrote {path.relative_to(REPO) if path.is_relative_to(REPO) else path}",
                      flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
