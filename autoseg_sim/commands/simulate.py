"""``autoseg-sim simulate SCENE_OR_MESH --out DIR``: replay the plan on the robots and score the film.

Plans first (``plan``, reusing DIR/plan.json when it matches), then replays
the trajectory on the booth's PyBullet robots (``--no-robot`` scores the
ideal trajectory), builds the film with the ESRB spray model and writes
DIR/thickness.npz, DIR/score.json, DIR/joints.npz (robots), DIR/recording.rrd,
DIR/thickness.png and DIR/cells.png.
"""
from __future__ import annotations

import argparse

from ._common import add_job_arguments, job_in_dir


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "simulate",
        help="replay the plan on the robots, build the paint film and score its uniformity",
        description="Plan (or reuse DIR/plan.json), replay on the PyBullet robots, deposit paint with the "
                    "ESRB spray model and score the film; writes thickness.npz, score.json, joints.npz, "
                    "recording.rrd, thickness.png and cells.png in DIR.",
    )
    add_job_arguments(p)
    p.add_argument("--planner", choices=("hierarchical", "raster"), default=None,
                   help="planner if DIR holds no matching plan (default: [plan] planner, hierarchical)")
    p.add_argument("--no-robot", action="store_true", help="score the ideal planned trajectory, no robots")
    p.set_defaults(func=run)
    return p


def summary_line(doc) -> str:
    r = doc.get("robot") or {}
    robot = (f", robots reached {r.get('reachable_fraction', 0) * 100:.1f}% of waypoints, "
             f"{r.get('collisions', 0)} colliding samples") if r else " (ideal trajectory)"
    te = doc.get("transfer_efficiency")
    te_text = f"{te:.3f}" if te is not None else "n/a"
    return (f"film mean {doc['mean_um']:.1f} um, cv {doc['cv']:.3f}, in spec {doc['in_spec_fraction'] * 100:.1f}%, "
            f"coverage {doc['coverage_fraction'] * 100:.1f}%, transfer efficiency {te_text}, "
            f"cycle time {doc['cycle_time_s']:.1f} s{robot}")


def run(args) -> int:
    from ..workflow import simulate_step

    with job_in_dir(args) as (job, rd, bar):
        doc = simulate_step(job, rd, planner=args.planner, use_robot=not args.no_robot, progress=bar)
        print(f"wrote {rd.file('score.json')}: {summary_line(doc)}")
    return 0
