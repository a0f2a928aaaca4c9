#!/usr/bin/env python3
"""Run every built-in paper scene headlessly through ``autoseg-sim run``, one folder per scene.

For each scene (``autoseg-sim scenes``: cuboid_corner, extruded_hole, focus,
sphere_cap) this calls the command line in-process,
``autoseg-sim run SCENE --out DIR/SCENE --quiet [--resolution R] [--no-robot]
[--planner P]``, so DIR/SCENE gets every output of a run (score.json,
recording.rrd, thickness.png, cells.png, ...), and prints one line per scene:
faces, cells, passes, film cv, in-spec fraction, coverage, transfer
efficiency, cycle time and wall time.  A scene that fails prints the
command's one-line error and the others still run.

Exit codes: 0 every scene ran, 1 a scene failed, 2 bad arguments.

Usage: scripts/run_paper_scenes.py [--out out/paper_scenes] [--resolution R] [--no-robot]
                                   [--planner hierarchical|raster] [--scenes NAME ...]
"""
from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


from _script_cli import parser_from_doc, positive_length  # noqa: E402 (scripts/ is on sys.path)


def build_parser() -> argparse.ArgumentParser:
    ap = parser_from_doc("run_paper_scenes.py", __doc__)
    ap.add_argument("--out", default=str(REPO / "out" / "paper_scenes"), metavar="DIR",
                    help="output folder; each scene goes to DIR/<scene> (default out/paper_scenes)")
    ap.add_argument("--resolution", type=positive_length, default=None, metavar="R",
                    help="target edge length in metres for every scene (default: each scene file's)")
    ap.add_argument("--no-robot", action="store_true", help="score the ideal planned trajectory, no robots")
    ap.add_argument("--planner", choices=("hierarchical", "raster"), default=None,
                    help="planner (default: the scene's, hierarchical)")
    ap.add_argument("--scenes", nargs="+", default=None, metavar="NAME",
                    help="only these built-in scenes (default: all)")
    return ap


def summary(scene: str, doc: dict, seconds: float) -> str:
    """One line of the main numbers of a score.json."""
    def pct(x):
        return "n/a" if x is None else f"{100 * x:.1f}%"

    cv = doc.get("cv")
    robot = doc.get("robot")
    reach = f", robots reached {pct(robot.get('reachable_fraction'))}" if robot else ", ideal path"
    return (f"{scene:<14} {doc['scene']['faces']:>8} faces  {doc['cells']:>3} cells {doc['passes']:>4} passes  "
            f"cv {'n/a' if cv is None else f'{cv:.3f}'}  in spec {pct(doc.get('in_spec_fraction'))}  "
            f"coverage {pct(doc.get('coverage_fraction'))}  TE {doc.get('transfer_efficiency', float('nan')):.3f}  "
            f"cycle {doc.get('cycle_time_s', float('nan')):.0f} s{reach}  [{doc['planner']}, {seconds:.0f} s]")


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    from autoseg_sim.cli import main as cli_main
    from autoseg_sim.errors import InputError
    from autoseg_sim.scenes.registry import list_scenes

    try:
        names = [n for n, _ in list_scenes()]
    except InputError as exc:
        print(f"run_paper_scenes.py: error: {exc}", file=sys.stderr)
        return 2
    if args.scenes:
        bad = [s for s in args.scenes if s not in names]
        if bad:
            print(f"run_paper_scenes.py: error: unknown scene {bad[0]!r} (built-in: {', '.join(names)})",
                  file=sys.stderr)
            return 2
        names = list(dict.fromkeys(args.scenes))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"run_paper_scenes.py: error: --out {out} exists and is not a folder", file=sys.stderr)
        return 2
    worst = 0
    for name in names:
        cmd = ["run", name, "--out", str(out / name), "--quiet"]
        if args.resolution is not None:
            cmd += ["--resolution", repr(args.resolution)]
        if args.no_robot:
            cmd.append("--no-robot")
        if args.planner:
            cmd += ["--planner", args.planner]
        t0 = time.perf_counter()
        err = io.StringIO()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
            rc = cli_main(cmd)
        dt = time.perf_counter() - t0
        score_file = out / name / "score.json"
        if rc == 0 and score_file.exists():
            print(summary(name, json.loads(score_file.read_text()), dt), flush=True)
        else:
            msg = " ".join(err.getvalue().strip().splitlines()[-1:]) or f"exit code {rc}"
            print(f"{name:<14} FAILED (exit {rc}) after {dt:.0f} s: {msg}", flush=True)
            worst = max(worst, 1)
    print(f"outputs in {out}", flush=True)
    return worst


if __name__ == "__main__":
    sys.exit(main())
