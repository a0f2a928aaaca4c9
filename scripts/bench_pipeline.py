#!/usr/bin/env python3
"""Benchmark the whole run on ``focus`` at several resolutions: seconds per stage and peak memory.

Each resolution runs in its own Python subprocess (so peak memory is that
run's alone) exactly what ``autoseg-sim run focus --resolution R`` does:
scene generation (``load_job``), ``surface_step`` (report, paint target,
curvature picture) and ``simulate_step`` (segmentation, plan, robots unless
``--no-robot``, film, score, recording, pictures), in a fresh output folder.
Stage times come from the progress events the steps emit (geometric,
topological, plan, robots, film, recording, pictures); ``other`` is the rest
of ``simulate_step`` (paint target, score, writing the outputs).  After each
stage the process's peak resident memory so far (``getrusage`` max RSS) is
recorded, so the stage that sets the peak can be seen.

Default resolutions 0.024, 0.012 and 0.005 m give about 50k, 200k and 1.15M
faces.  Target (issue 9): the 1M-face run without robots under 5 minutes
on the development machine (``meets_target`` on runs of at least 1M faces
with ``--no-robot``).  The JSON also records the CPU count and the load
average before and after each run (the machine is shared).

Exit codes: 0 written (a failed run is recorded with its error), 2 bad arguments.

Usage: scripts/bench_pipeline.py [--out bench_out/pipeline.json] [--resolutions 0.024 0.012 0.005]
                                 [--no-robot] [--scene focus] [--config FILE] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

#: Target for the 1M-face run without robots, seconds.
TARGET_S = 300.0
TARGET_MIN_FACES = 1_000_000


from _script_cli import parser_from_doc, positive_length  # noqa: E402 (scripts/ is on sys.path)


def build_parser() -> argparse.ArgumentParser:
    ap = parser_from_doc("bench_pipeline.py", __doc__)
    ap.add_argument("--out", default=str(REPO / "bench_out" / "pipeline.json"), metavar="FILE",
                    help="JSON output path (default bench_out/pipeline.json)")
    ap.add_argument("--resolutions", type=positive_length, nargs="+", default=[0.024, 0.012, 0.005], metavar="R",
                    help="target edge lengths in metres (default 0.024 0.012 0.005: about 50k, 200k, 1.15M faces)")
    ap.add_argument("--no-robot", action="store_true", help="score the ideal planned trajectory, no robots")
    ap.add_argument("--scene", default="focus", help="built-in scene (default focus)")
    ap.add_argument("--config", default=None, metavar="FILE",
                    help="TOML file of stage tables overriding the scene's, as `autoseg-sim run --config` "
                         "(e.g. [topological] coarsen_cuts = true)")
    ap.add_argument("--keep", default=None, metavar="DIR",
                    help="write each run's outputs to DIR/r<R> and keep them (default: temporary, removed)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)       # internal: run one resolution
    ap.add_argument("--child-out", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--run-dir", default=None, help=argparse.SUPPRESS)
    return ap


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kilobytes


class _StageClock:
    """Progress callback recording each stage's wall time and the peak RSS when it ends."""

    def __init__(self):
        self.started: dict[str, float] = {}
        self.seconds: dict[str, float] = {}
        self.peak_rss_mb: dict[str, float] = {}

    def __call__(self, name: str, fraction: float) -> None:
        now = time.perf_counter()
        if fraction <= 0.0 or name not in self.started:
            self.started.setdefault(name, now)
        if fraction >= 1.0 and name not in self.seconds:
            self.seconds[name] = now - self.started[name]
            self.peak_rss_mb[name] = _rss_mb()

    def note(self, message: str) -> None:  # "reusing ..." lines: none in a fresh folder
        pass


def child(args) -> int:
    """One run at ``args.child`` metres; writes its numbers as JSON to ``args.child_out``."""
    from autoseg_sim.atomic_io import write_json
    from autoseg_sim.job import RunDir, load_job
    from autoseg_sim.workflow import simulate_step, surface_step

    res = float(args.child)
    out = {"resolution_m": res, "robots": not args.no_robot, "load_average_before": list(os.getloadavg())}
    stages: dict[str, float] = {}
    peaks: dict[str, float] = {}
    t_all = time.perf_counter()
    t0 = time.perf_counter()
    job = load_job(args.scene, resolution=res, config_path=args.config)
    stages["scene"] = time.perf_counter() - t0
    peaks["scene"] = _rss_mb()
    out.update(faces=job.surface.n_faces, vertices=job.surface.n_vertices)
    rd = RunDir.create(args.run_dir)
    clock = _StageClock()
    t0 = time.perf_counter()
    surface_step(job, rd, progress=clock)
    stages["inspect"] = time.perf_counter() - t0
    peaks["inspect"] = _rss_mb()
    clock = _StageClock()
    t0 = time.perf_counter()
    doc = simulate_step(job, rd, use_robot=not args.no_robot, progress=clock)
    t_sim = time.perf_counter() - t0
    for name, s in clock.seconds.items():
        stages[name] = s
        peaks[name] = clock.peak_rss_mb[name]
    stages["other"] = max(t_sim - sum(clock.seconds.values()), 0.0)
    peaks["other"] = _rss_mb()
    out.update(
        stage_order=list(stages),  # the JSON sorts keys; this is the order the stages ran in
        stages_s=stages, peak_rss_mb_after=peaks, total_s=time.perf_counter() - t_all, peak_rss_mb=_rss_mb(),
        load_average_after=list(os.getloadavg()),
        result={"cells": doc.get("cells"), "passes": doc.get("passes"), "cv": doc.get("cv"),
                "in_spec_fraction": doc.get("in_spec_fraction"), "transfer_efficiency": doc.get("transfer_efficiency"),
                "cycle_time_s": doc.get("cycle_time_s"),
                "robot_reachable_fraction": (doc.get("robot") or {}).get("reachable_fraction")},
        output_mb={f.name: round(f.stat().st_size / 2**20, 3) for f in sorted(rd.path.iterdir()) if f.is_file()},
    )
    write_json(args.child_out, out)
    return 0


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.child is not None:
        return child(args)
    from autoseg_sim.atomic_io import write_json
    from autoseg_sim.errors import InputError
    from autoseg_sim.scenes.registry import list_scenes

    try:
        names = [n for n, _ in list_scenes()]
    except InputError as exc:
        print(f"bench_pipeline.py: error: {exc}", file=sys.stderr)
        return 2
    if args.scene not in names:
        print(f"bench_pipeline.py: error: unknown scene {args.scene!r} (built-in: {', '.join(names)})",
              file=sys.stderr)
        return 2
    if args.config is not None:
        try:
            from autoseg_sim.config import read_toml
            read_toml(args.config)
        except InputError as exc:
            print(f"bench_pipeline.py: error: {exc}", file=sys.stderr)
            return 2
    if Path(args.out).is_dir():
        print(f"bench_pipeline.py: error: --out {args.out} is a folder, give a file", file=sys.stderr)
        return 2
    if args.keep is not None and Path(args.keep).exists() and not Path(args.keep).is_dir():
        print(f"bench_pipeline.py: error: --keep {args.keep} exists and is not a folder", file=sys.stderr)
        return 2
    report = {
        "scene": args.scene, "robots": not args.no_robot, "target_s": TARGET_S, "config": args.config,
        "target": f"the >= {TARGET_MIN_FACES} face run without robots under {TARGET_S:.0f} s",
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cpus": os.cpu_count()},
        "runs": [],
    }
    with tempfile.TemporaryDirectory(prefix="autoseg_bench_pipeline_") as tmp:
        for res in args.resolutions:
            root = Path(args.keep) if args.keep is not None else Path(tmp)
            run_dir = root / f"r{res:g}"
            if run_dir.is_dir():
                for f in run_dir.iterdir():
                    if f.is_file():
                        f.unlink()
            child_out = Path(tmp) / f"child_{res:g}.json"
            cmd = [sys.executable, str(Path(__file__).resolve()), "--child", repr(res), "--child-out", str(child_out),
                   "--run-dir", str(run_dir), "--scene", args.scene] + (["--no-robot"] if args.no_robot else []) \
                + (["--config", str(Path(args.config).resolve())] if args.config else [])
            print(f"{args.scene} at {res:g} m ...", file=sys.stderr, flush=True)
            t0 = time.perf_counter()
            proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            wall = time.perf_counter() - t0
            if proc.returncode != 0 or not child_out.exists():
                tail = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()][-1:] or ["(no message)"]
                run = {"resolution_m": res, "error": f"exit {proc.returncode}: {tail[0]}", "wall_s": wall}
                print(f"  FAILED: {run['error']}", file=sys.stderr, flush=True)
            else:
                run = json.loads(child_out.read_text())
                run["wall_s"] = wall
                if not args.no_robot or run["faces"] < TARGET_MIN_FACES:
                    run["meets_target"] = None
                else:
                    run["meets_target"] = run["total_s"] < TARGET_S
                st = ", ".join(f"{k} {run['stages_s'][k]:.1f}" for k in run["stage_order"])
                print(f"  {run['faces']} faces: {run['total_s']:.1f} s ({st}); peak RSS {run['peak_rss_mb']:.0f} MB",
                      file=sys.stderr, flush=True)
            report["runs"].append(run)
    write_json(args.out, report)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
