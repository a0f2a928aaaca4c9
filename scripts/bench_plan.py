#!/usr/bin/env python3
"""Benchmark the planners on ``focus`` at about 200k faces: hierarchical and raster.

Times ``autoseg_sim.planning.plan`` (the path stage, tool poses, linking and
trajectory assembly; for the hierarchical planner on a segmentation computed
beforehand and timed separately) with the scene's ``[plan]`` table and the
spray model's spacing and speed, and records per planner: seconds, cells,
passes (regular and fill), waypoints, trajectory duration and spray time,
area-weighted and worst band coverage, and how many passes at least the
minimum length exceed the geodesic-curvature limit.  Target (issue 5):
under 60 s per planner on this machine.

The segmentation is ``segment(surface)`` with the scene's tables; with
``--stage geometric`` (or when the topological stage fails on this mesh) the
path stage runs on the geometric cells instead, which is recorded.

Usage: scripts/bench_plan.py [--out bench_out/plan.json] [--resolution 0.012]
                             [--planners hierarchical,raster] [--stage topological|geometric]
"""
from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _summary(result, seconds: float) -> dict:
    cells = result.cells
    A = np.array([c["area_m2"] for c in cells])
    cov = np.array([c["band_coverage"] for c in cells])
    lim = result.parameters["geodesic_curvature_limit_per_m"]
    mn = result.parameters["min_pass_length_m"]
    k = np.array([abs(p.mean_geodesic_curvature_per_m) for p in result.passes])
    L = np.array([p.length_m for p in result.passes])
    st = result.stats
    return {
        "seconds": seconds,
        "cells": len(cells),
        "passes": len(result.passes),
        "fill_passes": int(sum(p.fill for p in result.passes)),
        "waypoints": st["waypoints"],
        "trajectory_duration_s": st["duration_s"],
        "spray_time_s": st["spray_time_s"],
        "air_moves": st["air_moves"],
        "unclear_air_moves": st["unclear_air_moves"],
        "band_coverage_area_weighted": float((A * cov).sum() / max(A.sum(), 1e-300)),
        "band_coverage_min": float(cov.min()) if len(cov) else None,
        "cells_below_99pct_coverage": int((cov < 0.99).sum()),
        "passes_over_curvature_limit": int(((k > lim) & (L >= mn)).sum()),
        "passes_at_least_min_length": int((L >= mn).sum()),
        "step_seconds": {k: float(v) for k, v in result.timings.items()},
        "film_speeds": {k: v for k, v in result.modifiers.get("film_speeds", {}).items()
                        if k not in ("unreachable", "under_target")},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(REPO / "bench_out" / "plan.json"), help="JSON output path")
    ap.add_argument("--resolution", type=float, default=0.012,
                    help="focus target edge length in metres (0.012 gives about 200k faces)")
    ap.add_argument("--planners", default="hierarchical,raster", help="comma-separated planners")
    ap.add_argument("--stage", default="topological", choices=("topological", "geometric"),
                    help="segmentation stage the path stage refines (default topological)")
    args = ap.parse_args(argv)

    from autoseg_sim.atomic_io import write_json
    from autoseg_sim.errors import AutosegError
    from dataclasses import replace

    from autoseg_sim.job import load_job
    from autoseg_sim.planning.plan import plan
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    t0 = time.perf_counter()
    job = load_job("focus", resolution=args.resolution)
    surface, config = job.surface, job.config
    t_scene = time.perf_counter() - t0
    seg_config = SegmentConfig({"geometric": config.geometric, "topological": config.topological})
    out: dict = {
        "scene": "focus", "resolution_m": args.resolution, "faces": surface.n_faces,
        "vertices": surface.n_vertices, "scene_seconds": t_scene, "target_seconds": 60.0,
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "planners": {},
    }
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    seg = None
    if "hierarchical" in planners:
        stages = ["geometric"] if args.stage == "geometric" else ["geometric", "topological"]
        t0 = time.perf_counter()
        try:
            seg = segment(surface, seg_config, stages=stages)
            out["segmentation_stage"] = stages[-1]
        except AutosegError as exc:
            out["topological_error"] = str(exc)
            seg = segment(surface, seg_config, stages=["geometric"])
            out["segmentation_stage"] = "geometric"
        out["segment_seconds"] = time.perf_counter() - t0
        out["segment_cells"] = {s.name: s.n_cells for s in seg.stages}
    for name in planners:
        cfg = replace(config.plan, planner=name)
        t0 = time.perf_counter()
        res = plan(surface, seg if name == "hierarchical" else None, cfg, spray_config=config.spray,
                   target_thickness_um=config.paint.target_thickness_um)
        dt = time.perf_counter() - t0
        out["planners"][name] = _summary(res, dt)
        out["planners"][name]["meets_target"] = dt < 60.0
        out["parameters"] = {k: res.parameters[k] for k in ("spacing_m", "speed_m_s", "standoff_m", "overshoot_m",
                                                             "geodesic_curvature_limit_per_m")}
        print(f"{name}: {dt:.1f} s, {len(res.cells)} cells, {len(res.passes)} passes", file=sys.stderr)
    write_json(args.out, out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
