"""``autoseg-sim export-program DIR --format FORMAT [--robot left|right] --out PATH [--force]``: the
robot programs of a run with robots (``DIR/program.npz``) in a controller's format: ``joints-csv``,
``joint-trajectory`` (ROS 2 JointTrajectory as JSON), ``tcp-csv``, ``rapid`` (ABB), ``krl`` (KUKA).
PATH is a folder with one file per robot, or the file itself with ``--robot``."""
from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    from ..export.postprocessor import FORMATS

    p = subparsers.add_parser("export-program", help="write the robots' programs of a run (RAPID, KRL, CSV, JSON)",
                              description=__doc__)
    p.add_argument("run_dir", metavar="DIR", help="the output folder of a run with robots")
    p.add_argument("--format", required=True, choices=sorted(FORMATS), help="the program format")
    p.add_argument("--robot", help="only this robot (then --out is the file)")
    p.add_argument("--out", required=True, metavar="PATH", help="folder (one file per robot) or, with --robot, file")
    p.add_argument("--tolerance-mm", type=float, default=0.5,
                   help="decimation of RAPID/KRL: drop points within this distance of the line (default 0.5)")
    p.add_argument("--force", action="store_true",
                   help="export even when sprayed waypoints were not reached (the program leaves paint out)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    import math
    from pathlib import Path

    from ..errors import InputError
    from ..export.decimate import decimate_program
    from ..export.postprocessor import ExportContext, get_postprocessor
    from ..export.program import load_programs

    if not (math.isfinite(args.tolerance_mm) and 0 < args.tolerance_mm <= 100):
        raise InputError(f"--tolerance-mm must be in (0, 100] (got {args.tolerance_mm})")
    pp = get_postprocessor(args.format)
    programs, meta = load_programs(args.run_dir, force=args.force)
    names = [p.name for p in programs]
    if args.robot is not None:
        if args.robot not in names:
            raise InputError(f"no robot '{args.robot}' in {args.run_dir} (robots: {', '.join(names)})")
        programs = [p for p in programs if p.name == args.robot]
    out = Path(args.out)
    if args.robot is None:
        if out.exists() and not out.is_dir():
            raise InputError(f"--out {out} exists and is not a folder (give --robot to write one file)")
        targets = [out / f"{p.name}{pp.suffix}" for p in programs]
    else:
        if out.is_dir():
            raise InputError(f"--out {out} is a folder; with --robot it names the file to write")
        targets = [out]
    for parent in targets[0].parents:
        if parent.exists() and not parent.is_dir():
            raise InputError(f"--out {out} lies under {parent}, which is a file")
    context = ExportContext(program_name="autoseg", source=str(meta.get("scene", Path(args.run_dir).name)))
    for prog, target in zip(programs, targets):
        if pp.decimated:
            prog = decimate_program(prog, tolerance_m=args.tolerance_mm / 1000.0)
        pp.write(prog, target, context)
        print(f"wrote {target}: {len(prog)} points, {prog.duration_s:.1f} s ({args.format}, robot {prog.name})")
    return 0
