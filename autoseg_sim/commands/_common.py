"""Arguments shared by the commands that work on a scene and an output folder."""
from __future__ import annotations

import argparse
import contextlib


def add_job_arguments(p: argparse.ArgumentParser, *, out_required: bool = True) -> None:
    """SCENE_OR_MESH, --out, --resolution, --units, --config and --quiet."""
    p.add_argument("source", metavar="SCENE_OR_MESH",
                   help="built-in scene name (see `autoseg-sim scenes`), scene .toml file or mesh file "
                        "(obj, stl, ply, off, glb, gltf)")
    p.add_argument("--out", required=out_required, metavar="DIR", help="output folder (created if missing)")
    p.add_argument("--resolution", type=float, default=None, metavar="R",
                   help="target edge length in metres (generated scenes; refinement target for meshes)")
    p.add_argument("--units", default=None, metavar="U", help="units of a mesh file: m, cm, mm, in, ft")
    p.add_argument("--config", default=None, metavar="FILE",
                   help="TOML file of stage tables ([geometric], [topological], [plan], [spray], [robot], "
                        "[score], [paint], [paint_target], [recording]) overriding the scene's")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")


@contextlib.contextmanager
def job_in_dir(args):
    """``(Job, RunDir, ProgressBar)`` from the parsed arguments, with the output folder locked for
    the duration of the command.  Every input is checked (scene, mesh, configuration) before the
    folder is created or touched, so bad input leaves it as it was."""
    from ..job import RunDir, load_job
    from ..progress import ProgressBar

    job = load_job(args.source, resolution=args.resolution, units=args.units, config_path=args.config)
    rd = RunDir.create(args.out)
    with rd.locked():
        yield job, rd, ProgressBar(enabled=not args.quiet)
