#!/usr/bin/env python3
"""Benchmark the headless robot replay: waypoints per second (IK + FK check + collisions).

The trajectory is ``--trajectory FILE`` (a ``trajectory.npz``) when given, else the
``focus`` scene planned by ``autoseg_sim.planning.plan`` (when the planner and the
scene registry exist; the scene's planner, the raster planner if that one fails;
``--resolution`` sets the mesh), else -- or with ``--synthetic``
-- a long synthetic sweep along a car-sized box (4.4 x 1.8 x 1.2 m: both sides and
both roof halves, 0.1 m pass spacing, 2 cm waypoints, 1 m/s), labelled as such in the
JSON.  The booth is the scene's ``[robot]`` table (focus), or the ``RobotConfig``
defaults for the synthetic sweep.

The JSON holds the waypoint count, the set-up and replay wall times, waypoints per
second, and the replay report's reach, error, collision (by kind, at the margin),
speed-holding (held and flow-scaled shares, sprayed vs planned spray time) and timing
figures.

Usage: scripts/bench_replay.py [--out bench_out/replay.json] [--trajectory FILE]
                               [--resolution R] [--synthetic]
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

from autoseg_sim.atomic_io import write_json  # noqa: E402
from autoseg_sim.errors import AutosegError  # noqa: E402
from autoseg_sim.geometry.surface import Surface  # noqa: E402
from autoseg_sim.sim.config import RobotConfig  # noqa: E402
from autoseg_sim.sim.ik import frame_with_axis  # noqa: E402
from autoseg_sim.sim.replay import Replayer  # noqa: E402
from autoseg_sim.trajectory import Trajectory  # noqa: E402


def _raster(p0, along, across, n_pass, length, spacing, spray_axis, standoff=0.2, step=0.02):
    along, across, p0 = (np.asarray(v, float) for v in (along, across, p0))
    normal = -np.asarray(spray_axis, float)
    P, S, K = [], [], []
    s = np.linspace(0.0, length, int(round(length / step)) + 1)
    for k in range(n_pass):
        pts = p0 + np.outer(s if k % 2 == 0 else s[::-1], along) + k * spacing * across + standoff * normal
        P.append(pts), S.append(np.ones(len(pts), bool)), K.append(np.full(len(pts), k))
        if k < n_pass - 1:  # half-circle turn beyond the end, spray off
            sgn = 1.0 if k % 2 == 0 else -1.0
            th = np.linspace(0, np.pi, 9)[1:-1]
            r = spacing / 2
            tp = pts[-1] + np.outer(sgn * np.sin(th) * r, along) + np.outer(r - r * np.cos(th), across)
            P.append(tp), S.append(np.zeros(len(tp), bool)), K.append(np.full(len(tp), -1))
    return np.concatenate(P), np.concatenate(S), np.concatenate(K)


def synthetic_sweep(L=4.4, W=1.8, z0=0.3, H=1.2, spacing=0.1, speed=1.0):
    """(Surface of the box, Trajectory): four cells (left side, two roof halves, right side)."""
    import trimesh

    box = trimesh.creation.box([L, W, H])
    box.apply_translation([0, 0, z0 + H / 2])
    box = box.subdivide().subdivide()
    surface = Surface(box.vertices, box.faces, name="car-sized box")
    x0, top = -L / 2 + 0.05, z0 + H
    n_side, n_roof = int((H - 0.2) / spacing) + 1, int((W / 2 - 0.05) / spacing) + 1
    cells = [
        (_raster([x0, W / 2, z0 + 0.1], [1, 0, 0], [0, 0, 1], n_side, L - 0.1, spacing, [0, -1, 0]), [0, -1, 0]),
        (_raster([x0, W / 2 - 0.05, top], [1, 0, 0], [0, -1, 0], n_roof, L - 0.1, spacing, [0, 0, -1]), [0, 0, -1]),
        (_raster([x0, -0.05, top], [1, 0, 0], [0, -1, 0], n_roof, L - 0.1, spacing, [0, 0, -1]), [0, 0, -1]),
        (_raster([x0, -W / 2, z0 + 0.1], [1, 0, 0], [0, 0, 1], n_side, L - 0.1, spacing, [0, 1, 0]), [0, 1, 0]),
    ]
    P, S, C, K, Z = [], [], [], [], []
    for c, ((p, s, k), z) in enumerate(cells):
        if P:  # air move lifted 0.3 m between cells
            a, b = P[-1][-1], p[0]
            f = np.linspace(0, 1, 12)[1:-1]
            P.append(a + np.outer(f, b - a) + np.outer(np.sin(np.pi * f) * 0.3, [0, 0, 1]))
            Z.append(np.outer(1 - f, Z[-1][-1]) + np.outer(f, z))
            S.append(np.zeros(len(f), bool)), C.append(np.full(len(f), -1)), K.append(np.full(len(f), -1))
        P.append(p), S.append(s), C.append(np.where(k >= 0, c, -1)), K.append(k)
        Z.append(np.tile(np.asarray(z, float), (len(p), 1)))
    P, S, C, K, Z = (np.concatenate(a) for a in (P, S, C, K, Z))
    T = np.tile(np.eye(4), (len(P), 1, 1))
    for i in range(len(P)):
        z = Z[i] / np.linalg.norm(Z[i])
        T[i, :3, :3] = frame_with_axis(z, np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0]))
        T[i, :3, 3] = P[i]
    t = np.r_[0.0, np.cumsum(np.maximum(np.linalg.norm(np.diff(P, axis=0), axis=1), 1e-4) / speed)]
    return surface, Trajectory(t, T, S, C, K)


def _focus(resolution):
    from autoseg_sim.planning.plan import plan  # noqa: F401 (availability check)
    from autoseg_sim.scenes.registry import scene

    sc = scene("focus", resolution=resolution)
    return sc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(REPO / "bench_out" / "replay.json"), help="JSON output path")
    ap.add_argument("--trajectory", help="trajectory.npz to replay (on the focus body, or the box)")
    ap.add_argument("--resolution", type=float, default=None, help="focus mesh edge length, m (default: scene's)")
    ap.add_argument("--synthetic", action="store_true", help="use the synthetic box sweep")
    args = ap.parse_args(argv)

    source = None
    t0 = time.perf_counter()
    surface = traj = None
    cfg = RobotConfig()
    plan_s = None
    if not args.synthetic:
        try:
            sc = _focus(args.resolution)
            surface = sc.surface
            cfg = RobotConfig.from_mapping(sc.stage_config.get("robot", {}))
            if args.trajectory:
                traj, source = Trajectory.load(args.trajectory), f"file {args.trajectory} on focus"
            else:
                from autoseg_sim.planning.plan import plan

                tp = time.perf_counter()
                table = dict(sc.stage_config.get("plan") or {})
                try:
                    traj = plan(surface, config=table).trajectory
                    source = f"focus scene, planned by autoseg_sim.planning.plan ({table.get('planner', 'hierarchical')})"
                except AutosegError as exc:  # the hierarchical planner may refuse a body: fall back
                    print(f"planner failed ({exc}); planning with the raster planner", file=sys.stderr)
                    traj = plan(surface, config={**table, "planner": "raster"}).trajectory
                    source = f"focus scene, planned by autoseg_sim.planning.plan (raster; hierarchical failed: {exc})"
                plan_s = time.perf_counter() - tp
        except ImportError as exc:
            print(f"focus scene or planner unavailable ({exc}); using the synthetic sweep", file=sys.stderr)
    if traj is None:
        surface, traj = synthetic_sweep()
        source = "SYNTHETIC sweep along a 4.4 x 1.8 x 1.2 m box (no planner/focus scene)"
        if args.trajectory:
            traj, source = Trajectory.load(args.trajectory), f"file {args.trajectory} on the synthetic box"
    prep_s = time.perf_counter() - t0

    t1 = time.perf_counter()
    with Replayer(surface, cfg) as rp:
        t2 = time.perf_counter()
        res = rp.run(traj)
    t3 = time.perf_counter()
    rep = res.report
    out = {
        "benchmark": "replay",
        "trajectory_source": source,
        "surface_faces": int(surface.n_faces),
        "waypoints": len(traj),
        "robots": rep["robots"],
        "booth": {k: getattr(cfg, k) for k in ("sides", "lateral_offset_m", "rail_length_m", "rail_height_m",
                                               "center_on_surface")},
        "prepare_s": prep_s,
        "plan_s": plan_s,
        "setup_s": t2 - t1,
        "replay_s": t3 - t2,
        "waypoints_per_s": len(traj) / (t3 - t2),
        "reachable_fraction": rep["reachable_fraction"],
        "unreachable": rep["unreachable"],
        "unreachable_spray": rep["unreachable_spray"],
        "unassigned": rep["unassigned"],
        "inserted_waypoints": rep["inserted_waypoints"],
        "untracked_segments": rep["untracked_segments"],
        "max_position_error_mm": rep["max_position_error_mm"],
        "p95_position_error_mm": rep["p95_position_error_mm"],
        "max_angle_error_deg": rep["max_angle_error_deg"],
        "collisions": rep["collisions"],
        "collisions_body": rep["collisions_body"],
        "collisions_robot": rep["collisions_robot"],
        "collision_margin_m": rep["collision_margin_m"],
        "collision_samples": rep["collision_samples"],
        "speed_held_fraction": rep["speed_held_fraction"],
        "sprayed_slow_fraction": rep["sprayed_slow_fraction"],
        "flow_scaled_fraction": rep["flow_scaled_fraction"],
        "flow_scaled_passes": rep["flow_scaled_passes"],
        "flow_limited_passes": rep["flow_limited_passes"],
        "planned_spray_time_s": rep["planned_spray_time_s"],
        "sprayed_time_s": rep["sprayed_time_s"],
        "min_joint_limit_margin_rad": rep["min_joint_limit_margin_rad"],
        "joint_jumps": rep["joint_jumps"],
        "min_clearance_m": rep["min_clearance_m"],
        "rail_travel_m": rep["rail_travel_m"],
        "collision_kinds": rep["collision_kinds"],
        "time_scaling": rep["time_scaling"],
        "planned_duration_s": rep["planned_duration_s"],
        "cycle_time_s": rep["cycle_time_s"],
        "assignment": rep["assignment"],
        "split_cells": rep["split_cells"],
        "machine": {"python": platform.python_version(), "platform": platform.platform()},
    }
    write_json(args.out, out)
    print(f"{source}: {len(traj)} waypoints, replay {t3 - t2:.1f} s = {out['waypoints_per_s']:.0f} waypoints/s, "
          f"reachable {rep['reachable_fraction']:.3f}, collisions {rep['collisions']}, cycle {rep['cycle_time_s']:.1f} s"
          f" -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
