"""``autoseg-sim segment SCENE_OR_MESH --out DIR``: segment a scene or a mesh file.

Writes, through ``atomic_io``:

* ``DIR/segmentation.json``: ``Segmentation.to_json()`` (surface counts,
  stages, per-stage parameters and summary, cells, adjacency) plus the
  scene and the ``fingerprint`` of the surface and stage tables it was made
  with (``plan`` reuses it when they match);
* ``DIR/segmentation.npz``: ``Segmentation.to_npz_arrays()`` (one face-label
  array per stage keyed by the stage name; a stage that cuts the surface
  adds ``<stage>_vertices``, ``<stage>_faces``, ``<stage>_parent_face``; and
  ``<stage>_<field>`` per-vertex fields such as ``geometric_height``).

Configuration: the scene's own stage tables, overridden key by key by the
tables of ``--config FILE`` (TOML: ``[geometric]``, ``[topological]``, ...).
Progress goes to stderr, one line per stage; the summary to stdout.
"""
from __future__ import annotations

import argparse

from ._common import add_job_arguments, job_in_dir


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "segment",
        help="segment a scene or mesh into cells (geometric, topological stages)",
        description="Segment a built-in scene, a scene file or a mesh file into cells and write "
                    "DIR/segmentation.json and DIR/segmentation.npz.",
    )
    add_job_arguments(p)
    p.add_argument("--stages", default=None, metavar="LIST",
                   help="comma-separated stages in pipeline order (default: geometric,topological)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..workflow import segment_step

    stages = None
    if args.stages is not None:
        stages = [x.strip() for x in args.stages.split(",") if x.strip()]
    with job_in_dir(args) as (job, rd, bar):
        seg = segment_step(job, rd, stages, progress=bar)
        cells = ", ".join(f"{s.name} {s.n_cells} cells" for s in seg.stages)
        print(f"wrote {rd.file('segmentation.json')} and {rd.file('segmentation.npz')}: {cells}")
    return 0
