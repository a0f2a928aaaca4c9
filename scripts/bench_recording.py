#!/usr/bin/env python3
"""Benchmark ``write_recording``: file size and write time of a full-size recording.

On a surface of about 200k vertices (the ``focus`` scene at ``--resolution``
when the scene registry exists, else a torus of car-like size; recorded in
the JSON) with a synthetic but realistic run:

* three stages of cells (geometric: 12 cells sharing vertices; topological
  and path: 24 and 48 cells on cut, vertex-disjoint surfaces);
* ``--film-frames`` film frames (a painted front sweeping along x over a
  smooth final film) of which ``--keyframes`` are logged;
* a ``--waypoints`` lawn-mower trajectory over the body with a spray cone,
  its pass lines, an IK-error series, and two robots of 9 links with
  ``--robot-frames`` frames each (boxes and cylinders).

It writes the recording twice, with and without the film, to report the
film's share, and measures ``rerun rrd verify`` on the full file.

Usage: scripts/bench_recording.py [--out bench_out/recording.json] [--resolution R] [--keyframes K]
                                  [--film-frames N] [--waypoints N] [--robot-frames N] [--keep FILE]
"""
from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from autoseg_sim.atomic_io import write_json  # noqa: E402
from autoseg_sim.geometry import primitives as P  # noqa: E402
from autoseg_sim.geometry.isocut import split_by_labels  # noqa: E402
from autoseg_sim.geometry.surface import Surface  # noqa: E402
from autoseg_sim.paint.film_target import FilmTarget  # noqa: E402
from autoseg_sim.recording import (  # noqa: E402
    LinkShape, PassLines, Rail, RecordingConfig, RobotAnimation, write_recording)
from autoseg_sim.segmentation.result import Segmentation, StageResult  # noqa: E402
from autoseg_sim.trajectory import Trajectory  # noqa: E402

DEFAULT_RESOLUTION = 0.0084  # edge length giving about 200k vertices on focus


def load_surface(resolution: float) -> tuple[Surface, str]:
    try:
        from autoseg_sim.scenes.registry import scene

        sc = scene("focus", resolution=resolution)
        surf = getattr(sc, "surface", sc)
        if isinstance(surf, Surface):
            return surf, f"focus scene at {resolution} m"
    except Exception as exc:  # noqa: BLE001 - a benchmark falls back and says so
        print(f"focus scene unavailable ({type(exc).__name__}: {exc}); using a torus", file=sys.stderr)
    V, F = P.torus(1.6, 0.55, 0.0165)
    return Surface(V, F, name="torus"), "torus R=1.6 r=0.55 edge 0.0165 m"


def bins(values: np.ndarray, n: int) -> np.ndarray:
    q = np.quantile(values, np.linspace(0, 1, n + 1)[1:-1])
    return np.searchsorted(q, values)


def segmentation(s: Surface) -> Segmentation:
    c = s.face_centroids
    geo = bins(c[:, 0], 6) * 2 + (c[:, 2] > np.median(c[:, 2]))
    st = [StageResult.from_labels("geometric", s, geo, np.arange(s.n_faces))]
    prev = geo
    for name, extra in (("topological", c[:, 1]), ("path", c[:, 0] * 7.3 + c[:, 1])):
        lab = prev * 2 + bins(extra, 2)
        V2, F2, _ = split_by_labels(s.vertices, s.faces, lab)
        st.append(StageResult.from_labels(name, Surface(V2, F2), lab, np.arange(s.n_faces), parent_labels=prev,
                                          cuts_surface=True))
        prev = lab
    return Segmentation(s, tuple(st))


def trajectory(s: Surface, n: int) -> Trajectory:
    lo, hi = s.bounds
    rows = 40
    u = np.linspace(0, 1, n)
    row = np.minimum((u * rows).astype(int), rows - 1)
    frac = u * rows - row
    x = np.where(row % 2 == 0, lo[0] + frac * (hi[0] - lo[0]), hi[0] - frac * (hi[0] - lo[0]))
    y = lo[1] + (row + 0.5) / rows * (hi[1] - lo[1])
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = np.c_[x, y, np.full(n, hi[2] + 0.2)]
    T[:, :3, :3] = np.diag([1.0, -1.0, -1.0])  # spray axis down
    spray = (frac > 0.02) & (frac < 0.98)
    return Trajectory(np.linspace(0, 0.8 * n / 100, n), T, spray, cell_id=np.where(spray, row % 48, -1))


def robots(frames: int, duration: float) -> list[RobotAnimation]:
    out = []
    t = np.linspace(0, duration, frames)
    for k, name in enumerate(("left", "right")):
        L = 9
        W = np.tile(np.eye(4), (frames, L, 1, 1))
        for li in range(L):
            ang = 0.3 * li * np.sin(t / duration * 2 * np.pi + k)
            W[:, li, 0, 0] = W[:, li, 1, 1] = np.cos(ang)
            W[:, li, 0, 1], W[:, li, 1, 0] = -np.sin(ang), np.sin(ang)
            W[:, li, :3, 3] = np.c_[np.linspace(-2, 2, frames), np.full(frames, 2.4 * (1 - 2 * k)),
                                    np.full(frames, 0.25 * li)]
        shapes = [[LinkShape.box([0.2, 0.2, 0.1]), LinkShape.cylinder(0.1, 0.3)] for _ in range(L)]
        out.append(RobotAnimation(name, tuple(f"link_{i}" for i in range(L)), t, W, shapes,
                                  rail=Rail(np.eye(4), (LinkShape.box([3.3, 0.25, 0.075]),))))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="bench_out/recording.json", help="JSON file with the numbers")
    ap.add_argument("--resolution", type=float, default=DEFAULT_RESOLUTION, help="focus scene edge length, m")
    ap.add_argument("--keyframes", type=int, default=20, help="film keyframes logged (RecordingConfig)")
    ap.add_argument("--film-frames", type=int, default=200, help="film frames given to the writer")
    ap.add_argument("--waypoints", type=int, default=20000, help="trajectory waypoints")
    ap.add_argument("--robot-frames", type=int, default=4000, help="frames per robot")
    ap.add_argument("--keep", default=None, help="also keep the full recording at this path")
    args = ap.parse_args()

    t0 = time.perf_counter()
    s, source = load_surface(args.resolution)
    seg = segmentation(s)
    traj = trajectory(s, args.waypoints)
    rng = np.random.default_rng(0)
    x = (s.vertices[:, 0] - s.bounds[0, 0]) / max(s.extents[0], 1e-9)
    final = 45.0 * (1.0 + 0.15 * np.sin(9.0 * s.vertices[:, 1]) * np.cos(5.0 * s.vertices[:, 0]))
    ft = np.linspace(0, traj.time_s[-1], args.film_frames)
    front = ft / ft[-1]
    film = np.where(x[None, :] <= front[:, None] + 1e-12, final[None, :], 0.0)
    passes = PassLines.group(traj.cell_id[traj.spray_on][::200], [traj.positions[i:i + 200] for i in
                             range(0, int(traj.spray_on.sum()), 200)][: len(traj.cell_id[traj.spray_on][::200])])
    ik = rng.uniform(0, 1.5, len(traj))
    anim = robots(args.robot_frames, float(traj.time_s[-1]))
    setup_s = time.perf_counter() - t0

    cfg = RecordingConfig(film_keyframes=args.keyframes)
    common = dict(surface=s, segmentation=seg, passes=passes, trajectory=traj,
                  scalars={"ik/error_mm": (traj.time_s, ik)}, robots=anim, spray_cone=(0.12, 0.2),
                  film_target=FilmTarget(target_thickness_um=45.0), config=cfg)
    with tempfile.TemporaryDirectory() as d:
        full = Path(args.keep) if args.keep else Path(d) / "recording.rrd"
        t0 = time.perf_counter()
        info = write_recording(full, film_time_s=ft, film_thickness_um=film, **common)
        write_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        no_film = write_recording(Path(d) / "nofilm.rrd", **common)
        write_nofilm_s = time.perf_counter() - t0
        exe = Path(sys.executable).parent / "rerun"
        t0 = time.perf_counter()
        rc = subprocess.run([str(exe), "rrd", "verify", str(full)], capture_output=True, text=True).returncode \
            if exe.exists() else None
        verify_s = time.perf_counter() - t0
    film_bytes = info["bytes"] - no_film["bytes"]
    result = {
        "machine": {"python": platform.python_version(), "platform": platform.platform(),
                    "processor": platform.processor()},
        "surface": {"source": source, "vertices": s.n_vertices, "faces": s.n_faces},
        "stages": info["stages"],
        "film_frames_given": args.film_frames,
        "film_keyframes": info["film_keyframes"],
        "waypoints": len(traj),
        "robot_frames": {r.name: r.n_frames for r in anim},
        "entities": len(info["entities"]),
        "bytes_total": info["bytes"],
        "megabytes_total": info["bytes"] / 1e6,
        "bytes_without_film": no_film["bytes"],
        "bytes_film": film_bytes,
        "bytes_per_film_keyframe": film_bytes / max(info["film_keyframes"], 1),
        "bytes_per_film_keyframe_per_vertex": film_bytes / max(info["film_keyframes"], 1) / s.n_vertices,
        "write_s": write_s,
        "write_without_film_s": write_nofilm_s,
        "setup_s": setup_s,
        "rrd_verify_rc": rc,
        "rrd_verify_s": verify_s,
    }
    write_json(args.out, result)
    print(f"{s.n_vertices} vertices, {info['film_keyframes']} keyframes: {info['bytes'] / 1e6:.1f} MB "
          f"(film {film_bytes / 1e6:.1f} MB) in {write_s:.1f} s; verify rc={rc}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
