"""``autoseg-sim inspect SCENE_OR_MESH``: print the surface report.

Loads (and repairs) the surface, estimates curvature, decides the paint
target and prints sizes, components, boundary loops, Euler characteristic,
repairs, curvature statistics and the Gauss-Bonnet check.  ``--json FILE``
writes the report as JSON; ``--out DIR`` writes ``DIR/surface_report.json``
and a curvature picture ``DIR/curvature.png``.
"""
from __future__ import annotations

import argparse


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "inspect",
        help="print the surface report of a scene or mesh (repairs, topology, curvature)",
        description="Load and repair a built-in scene, a scene file or a mesh file and print its surface "
                    "report: sizes, components, boundary loops, Euler characteristic, repairs, curvature "
                    "statistics and the Gauss-Bonnet check.",
    )
    p.add_argument("source", metavar="SCENE_OR_MESH", help="built-in scene name, scene .toml file or mesh file")
    p.add_argument("--units", default=None, metavar="U", help="units of a mesh file: m, cm, mm, in, ft")
    p.add_argument("--resolution", type=float, default=None, metavar="R",
                   help="target edge length in metres for generated scenes")
    p.add_argument("--config", default=None, metavar="FILE", help="TOML file with stage tables")
    p.add_argument("--json", default=None, metavar="FILE", help="also write the report as JSON to FILE")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write DIR/surface_report.json and DIR/curvature.png")
    p.set_defaults(func=run)
    return p


def build_report(job) -> dict:
    """The surface report of a job, with its paint target and fingerprint."""
    from ..paint.paint_target import paint_target_from_config
    from ..surface_report import surface_report

    pt = paint_target_from_config(job.surface, job.config.paint_target, job.config.spray.standoff_m)
    report = surface_report(job.surface, scene=job.scene, paint_target=pt)
    return report, pt


def write_curvature_picture(surface, path) -> None:
    import numpy as np

    from ..pictures import render_scalar_field

    rms = surface.curvature.face_rms()
    render_scalar_field(surface, np.log10(np.maximum(rms, 1e-3)), path,
                        label="log10 RMS curvature (1/m)", title=f"{surface.name}: RMS curvature")


def run(args) -> int:
    from ..atomic_io import write_json
    from ..job import RunDir, load_job
    from ..surface_report import format_surface_report

    job = load_job(args.source, resolution=args.resolution, units=args.units, config_path=args.config)
    report, _ = build_report(job)
    print(format_surface_report(report))
    if args.json:
        write_json(args.json, {**report, "fingerprint": job.surface_fingerprint})
    if args.out:
        rd = RunDir.create(args.out)
        with rd.locked():
            rd.write_json("surface_report.json", report, job.surface_fingerprint)
            write_curvature_picture(job.surface, rd.file("curvature.png"))
            rd.record("curvature.png", job.surface_fingerprint)
        print(f"wrote {rd.file('surface_report.json')} and {rd.file('curvature.png')}")
    return 0
