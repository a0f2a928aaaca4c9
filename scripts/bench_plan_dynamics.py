#!/usr/bin/env python3
"""How hard the planned sprayed stretches are to follow: bell acceleration and spray-axis rates on focus.

Plans ``focus`` (at its scene resolution unless --resolution) with the hierarchical and the raster
planner and the scene's tables (overlaid by --config), and writes, per planner, p50 / p90 / p99 / max
over the sprayed waypoints of the bell's acceleration (total, tangential: the change of speed, and
normal), of the spray axis's angular speed and angular acceleration
(``planning.trajectory_dynamics``), with the share of sprayed waypoints above the robots' figures of
issue 15 (4 m/s^2 for the bell, the rail's limit; 30 rad/s^2 for the axis, the wrist's), and the
planned duration and sprayed length.  --trajectory FILE measures a ``trajectory.npz`` instead (a
run folder's plan, or a replay's reached trajectory), without planning.

Usage: scripts/bench_plan_dynamics.py [--out bench_out/plan_dynamics.json] [--resolution R]
                                      [--planners hierarchical,raster] [--config FILE]
                                      [--trajectory FILE]
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "scripts"))

from _script_cli import parser_from_doc, positive_length  # noqa: E402

#: Figures the shares are counted against (issue 15): the rail's acceleration (m/s^2) and the
#: wrist's (rad/s^2).
BELL_LIMIT_M_S2 = 4.0
AXIS_LIMIT_RAD_S2 = 30.0


def summary(traj) -> dict:
    """The JSON record of one trajectory (module doc)."""
    from autoseg_sim.planning.trajectory_dynamics import trajectory_dynamics

    d = trajectory_dynamics(traj)
    m = d.sprayed
    out = {"sprayed_waypoints": int(m.sum()), "duration_s": traj.duration_s,
           "spray_time_s": traj.spray_time_s, "sprayed_length_m": traj.sprayed_length_m}
    out.update(d.sprayed_percentiles())
    n = max(int(m.sum()), 1)
    out["share_over_bell_limit"] = float((d.acceleration_m_s2[m] > BELL_LIMIT_M_S2).sum() / n)
    out["share_over_axis_limit"] = float((d.axis_acceleration_rad_s2[m] > AXIS_LIMIT_RAD_S2).sum() / n)
    # passes whose every sprayed waypoint is within both figures (could be held at the planned speed
    # by a robot whose joints map them one to one)
    pid = np.asarray(traj.pass_id)
    ok = (d.acceleration_m_s2 <= BELL_LIMIT_M_S2) & (d.axis_acceleration_rad_s2 <= AXIS_LIMIT_RAD_S2)
    passes = np.unique(pid[m & (pid >= 0)])
    bad = np.unique(pid[m & (pid >= 0) & ~ok])
    out["passes"] = int(len(passes))
    out["passes_within_limits_fraction"] = float(1.0 - len(bad) / max(len(passes), 1))
    return out


def main(argv=None) -> int:
    ap = parser_from_doc("bench_plan_dynamics.py", __doc__)
    ap.add_argument("--out", default=str(REPO / "bench_out" / "plan_dynamics.json"), help="JSON output path")
    ap.add_argument("--resolution", type=positive_length, default=None,
                    help="focus target edge length in metres (default: the scene's)")
    ap.add_argument("--planners", default="hierarchical,raster", help="comma-separated planners")
    ap.add_argument("--config", default=None, help="a --config TOML overlaid on the scene's tables")
    ap.add_argument("--trajectory", default=None, help="measure this trajectory.npz instead of planning")
    args = ap.parse_args(argv)

    from dataclasses import replace

    from autoseg_sim.atomic_io import write_json
    from autoseg_sim.trajectory import Trajectory

    out: dict = {"bell_limit_m_s2": BELL_LIMIT_M_S2, "axis_limit_rad_s2": AXIS_LIMIT_RAD_S2}
    if args.trajectory:
        out["trajectory"] = str(args.trajectory)
        out["dynamics"] = summary(Trajectory.load(args.trajectory))
        write_json(args.out, out)
        print(f"wrote {args.out}")
        return 0

    from autoseg_sim.job import load_job
    from autoseg_sim.planning.plan import plan
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment
    from autoseg_sim.workflow import paint_target_for

    job = load_job("focus", resolution=args.resolution, config_path=args.config)
    surface, config = job.surface, job.config
    out.update({"scene": "focus", "faces": surface.n_faces, "config": args.config, "planners": {}})
    planners = [p.strip() for p in args.planners.split(",") if p.strip()]
    seg = None
    if "hierarchical" in planners:
        seg = segment(surface, SegmentConfig({"geometric": config.geometric, "topological": config.topological}),
                      spray=config.spray)
    target_faces = paint_target_for(job).face_mask
    for name in planners:
        t0 = time.perf_counter()
        res = plan(surface, seg if name == "hierarchical" else None, replace(config.plan, planner=name),
                   path_config=config.path, spray_config=config.spray,
                   target_thickness_um=config.paint.target_thickness_um,
                   tolerance_fraction=config.paint.tolerance_fraction, target_faces=target_faces)
        rec = summary(res.trajectory)
        rec["plan_seconds"] = time.perf_counter() - t0
        out["planners"][name] = rec
        print(f"{name}: bell p90/p99 {rec['acceleration_m_s2']['p90']:.2f}/{rec['acceleration_m_s2']['p99']:.2f} "
              f"m/s^2, axis p90/p99 {rec['axis_acceleration_rad_s2']['p90']:.1f}/"
              f"{rec['axis_acceleration_rad_s2']['p99']:.1f} rad/s^2", file=sys.stderr)
    write_json(args.out, out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
