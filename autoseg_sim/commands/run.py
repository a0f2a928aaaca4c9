"""``autoseg-sim run SCENE_OR_MESH --out DIR``: the whole job, from mesh to scored, recorded paint job.

Runs every stage with a progress bar per long stage and writes, in DIR:
surface_report.json (+ curvature.png), segmentation.json/.npz, plan.json,
trajectory.npz, plan_geometry.npz, joints.npz (robots), thickness.npz,
score.json, recording.rrd, thickness.png and cells.png.  Exit codes: 0
success, 2 bad input (one-line message), 1 internal error.
"""
from __future__ import annotations

import argparse

from ._common import add_job_arguments, job_in_dir


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "run",
        help="run every stage: inspect, segment, plan, simulate (robots, film, score, recording, pictures)",
        description="Run the whole job on a built-in scene, a scene file or a mesh file and write every "
                    "output to DIR.",
    )
    add_job_arguments(p)
    p.add_argument("--planner", choices=("hierarchical", "raster"), default=None,
                   help="hierarchical (paper; default) or raster (plane slicer baseline)")
    p.add_argument("--no-robot", action="store_true", help="score the ideal planned trajectory, no robots")
    p.add_argument("--fresh", action="store_true", help="recompute every stage even if DIR holds matching outputs")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..workflow import simulate_step, surface_step
    from .simulate import summary_line

    with job_in_dir(args) as (job, rd, bar):
        if args.fresh:
            for name in ("segmentation.json", "plan.json"):
                rd.forget(name)
        surface_step(job, rd, progress=bar)
        doc = simulate_step(job, rd, planner=args.planner, use_robot=not args.no_robot, progress=bar)
        print(f"{job.scene.name}: {doc['cells']} cells, {doc['passes']} passes; {summary_line(doc)}")
        print(f"recording: {rd.file('recording.rrd')}  (open with: autoseg-sim view {rd.path})")
        print(f"pictures:  {rd.file('thickness.png')}, {rd.file('cells.png')}")
    return 0
