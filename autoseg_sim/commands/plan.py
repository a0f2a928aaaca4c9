"""``autoseg-sim plan SCENE_OR_MESH --out DIR``: coverage passes and a timed tool trajectory.

Writes, through ``atomic_io``:

* ``DIR/plan.json``: the planner, ``parameters`` (spacing_m, speed_m_s,
  standoff_m, overshoot_m, geodesic_curvature_limit_per_m, ... and where
  each came from), per-cell summaries (``cells``: passes, turns, sprayed
  length and time, area, band coverage, ...), ``passes`` (each with its
  ``cell``, ``length_m`` and ``mean_geodesic_curvature_per_m``), ``totals``
  and ``fingerprint`` (surface and the tables the plan depends on);
* ``DIR/trajectory.npz``: ``Trajectory.save`` (time_s, world_from_tool,
  spray_on, speed_m_s, cell_id, pass_id);
* for the hierarchical planner, ``DIR/segmentation.json`` and
  ``DIR/segmentation.npz`` with the ``path`` stage appended.  The
  segmentation stages it needs (geometric, topological) are taken from
  ``DIR/segmentation.json``/``.npz`` when these were made from the same
  surface with the same ``[geometric]``/``[topological]`` tables, else run.

Configuration: the scene's tables overlaid by ``--config FILE`` (``[plan]``,
``[spray]``, ``[paint]``, ``[geometric]``, ``[topological]``); ``--planner``
overrides ``[plan] planner``.  Progress goes to stderr, the summary to stdout.
"""
from __future__ import annotations

import argparse

from ._common import add_job_arguments, job_in_dir


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "plan",
        help="plan coverage passes and a timed tool trajectory (hierarchical or raster)",
        description="Plan spray passes over a built-in scene, a scene file or a mesh file and write "
                    "DIR/plan.json and DIR/trajectory.npz.",
    )
    add_job_arguments(p)
    p.add_argument("--planner", choices=("hierarchical", "raster"), default=None,
                   help="hierarchical (paper, section V; default) or raster (plane slicer baseline)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    from ..workflow import plan_step

    with job_in_dir(args) as (job, rd, bar):
        planned = plan_step(job, rd, args.planner, progress=bar)
        t = planned.doc.get("totals", {})
        extra = f" and {rd.file('segmentation.json')}" if planned.segmentation is not None else ""
        print(f"wrote {rd.file('plan.json')}, {rd.file('trajectory.npz')}{extra}: {planned.planner}, "
              f"{t.get('cells')} cells, {t.get('passes')} passes, {t.get('duration_s', 0):.1f} s "
              f"({t.get('spray_time_s', 0):.1f} s spraying)")
    return 0
