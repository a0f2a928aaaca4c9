"""The stages of a run and the files they leave in the output folder.

Each step takes a ``Job`` (scene + merged stage tables) and a ``RunDir`` and
returns its result; it reuses what an earlier step left in the folder when
that was made from the same surface with the same tables (every JSON output
records a ``fingerprint``), else computes it and writes its files
atomically.  The commands (``segment``, ``plan``, ``simulate``, ``run``) are
thin wrappers around these steps; algorithms below them never write files.

Files (all in DIR):

==========================  ==================================================
surface_report.json         ``surface_step``
segmentation.json / .npz    ``segment_step`` (and ``plan_step``, which adds ``path``)
plan.json, trajectory.npz   ``plan_step``
plan_geometry.npz           ``plan_step``: pass polylines and start curves (for the recording)
thickness.npz, score.json   ``simulate_step``
joints.npz                  ``simulate_step`` with robots
recording.rrd               ``simulate_step``
thickness.png, cells.png    ``simulate_step``
==========================  ==================================================

JSON outputs hold no timings or absolute paths, so the same input and
configuration give byte-identical files; durations go to the progress
stream.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .errors import InputError
from .job import Job, RunDir

SEGMENT_TABLES = ("geometric", "topological", "spray")  # [spray]: the stages' computed thresholds
PLAN_TABLES = ("geometric", "topological", "plan", "path", "spray", "paint", "paint_target")
DEFAULT_STAGES = ("geometric", "topological")

Progress = Callable[[str, float], None]


def _noop(name: str, fraction: float) -> None:
    return None


def _note(progress, message: str) -> None:
    note = getattr(progress, "note", None)
    if callable(note):
        note(message)


def scene_info(job: Job) -> dict[str, Any]:
    """Where the surface came from, without absolute paths (for reproducible JSON)."""
    sc = job.scene
    from pathlib import Path

    src = str(getattr(sc, "source", job.target))
    if "/" in src or "\\" in src:
        src = Path(src).name
    return {"name": sc.name, "source": src, "resolution_m": sc.resolution_m,
            "vertices": job.surface.n_vertices, "faces": job.surface.n_faces}


# --------------------------------------------------------------------- surface
def paint_target_for(job: Job):
    """The faces to be painted (``[paint_target]``: a generated scene's default is every face, a mesh
    scene's the faces visible from outside); computed once per job (the plan and the film both read it)."""
    from .paint.paint_target import paint_target_from_config

    cached = job.__dict__.get("_paint_target")
    if cached is None:
        cached = paint_target_from_config(job.surface, job.config.paint_target, job.config.spray.standoff_m)
        object.__setattr__(job, "_paint_target", cached)  # a cache of the frozen job's own inputs
    return cached


def surface_step(job: Job, rd: RunDir, *, progress: Progress = _noop, picture: bool = True) -> dict[str, Any]:
    """Write ``surface_report.json`` (and ``curvature.png``); returns the report."""
    from .surface_report import surface_report

    progress("inspect", 0.0)
    pt = paint_target_for(job)
    report = surface_report(job.surface, scene=job.scene, paint_target=pt)
    report["scene"]["source"] = scene_info(job)["source"]
    rd.write_json("surface_report.json", report, job.surface_fingerprint)
    if picture:
        from .pictures import render_scalar_field

        rms = job.surface.curvature.face_rms()
        render_scalar_field(job.surface, np.log10(np.maximum(rms, 1e-3)), rd.file("curvature.png"),
                            label="log10 RMS curvature (1/m)", title=f"{job.scene.name}: RMS curvature")
        rd.record("curvature.png", job.surface_fingerprint)
    progress("inspect", 1.0)
    return report


# ---------------------------------------------------------------- segmentation
def segmentation_fingerprint(job: Job, stages: Sequence[str]) -> str:
    return job.fingerprint(*SEGMENT_TABLES) + "-" + ",".join(stages)


def read_segmentation(job: Job, rd: RunDir, fingerprint: str):
    """The segmentation in DIR if it records ``fingerprint``, else None."""
    from .segmentation.result import Segmentation

    doc = rd.matching_json("segmentation.json", fingerprint)
    arrays = rd.matching_npz("segmentation.npz", fingerprint) if doc is not None else None
    if arrays is None:
        return None
    try:
        return Segmentation.from_files(job.surface, doc, arrays)
    except (OSError, ValueError, InputError):
        return None


def write_segmentation(job: Job, rd: RunDir, seg, fingerprint: str) -> None:
    doc = seg.to_json()
    doc["scene"] = scene_info(job)
    doc["config"] = dict(seg.parameters.get("config", {}))
    rd.write_npz("segmentation.npz", seg.to_npz_arrays(), fingerprint)
    rd.write_json("segmentation.json", doc, fingerprint)  # the JSON last: it makes the pair valid


def segment_step(job: Job, rd: RunDir, stages: Sequence[str] | None = None, *, progress: Progress = _noop,
                 reuse: bool = True):
    """The segmentation of ``job`` with ``stages`` (default geometric, topological), from DIR or computed."""
    from .segmentation.pipeline import SegmentConfig, available_stages, segment

    if not stages:
        have = available_stages()
        stages = [s for s in DEFAULT_STAGES if s in have]
    stages = tuple(stages)
    fp = segmentation_fingerprint(job, stages)
    if reuse:
        seg = read_segmentation(job, rd, fp)
        if seg is not None and seg.stage_names[: len(stages)] == stages:
            _note(progress, f"reusing {rd.file('segmentation.json')}")
            from .segmentation.result import Segmentation

            return Segmentation(seg.surface, tuple(seg.stage(n) for n in stages), seg.parameters)
    config = SegmentConfig({k: job.config.table(k) for k in ("geometric", "topological")})
    seg = segment(job.surface, config, stages=list(stages), progress=progress, spray=job.config.spray)
    write_segmentation(job, rd, seg, fp)
    return seg


# ------------------------------------------------------------------------ plan
@dataclass(frozen=True)
class PlannedRun:
    """What ``plan_step`` gives: the trajectory, the final segmentation (None for the raster
    planner), the content of plan.json and the pass/start-curve polylines."""

    trajectory: Any
    segmentation: Any
    doc: dict[str, Any]
    geometry: dict[str, np.ndarray]

    @property
    def planner(self) -> str:
        return self.doc["planner"]

    def cell_labels(self, surface) -> np.ndarray:
        """(m,) cell of every input face: the final stage's cells, or surface components (raster)."""
        if self.segmentation is None:
            return np.asarray(surface.face_components, dtype=np.int64)
        return self.segmentation.final.labels_on_input(surface.n_faces)


def _ragged(lines: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    pts = np.concatenate([np.asarray(p, float).reshape(-1, 3) for p in lines]) if lines else np.zeros((0, 3))
    offsets = np.r_[0, np.cumsum([len(p) for p in lines])].astype(np.int64)
    return pts, offsets


def plan_geometry_arrays(result) -> dict[str, np.ndarray]:
    """Pass polylines and start curves of a ``PlanResult`` as flat arrays (plan_geometry.npz)."""
    pp, po = _ragged([ps.points for ps in result.passes])
    arrays = {
        "pass_points": pp, "pass_offsets": po,
        "pass_cell": np.array([ps.cell for ps in result.passes], np.int64),
        "pass_closed": np.array([ps.closed for ps in result.passes], bool),
    }
    curves = list(result.start_curves or ())
    sp, so = _ragged([c for c in curves if c is not None and len(c) >= 2])
    arrays.update({"start_points": sp, "start_offsets": so,
                   "start_cell": np.array([k for k, c in enumerate(curves) if c is not None and len(c) >= 2],
                                          np.int64)})
    return arrays


def plan_fingerprint(job: Job, planner: str) -> str:
    return f"{job.fingerprint(*PLAN_TABLES)}-{planner}"


def simulate_fingerprint(job: Job, planner: str, use_robot: bool) -> str:
    """What the film, the score, the recording and the pictures were made from."""
    tables = PLAN_TABLES + ("robot", "score", "recording")
    return f"{job.fingerprint(*tables)}-{planner}-{'robots' if use_robot else 'ideal'}"


def plan_step(job: Job, rd: RunDir, planner: str | None = None, *, progress: Progress = _noop,
              reuse: bool = True) -> PlannedRun:
    """The plan of ``job`` (from DIR when it matches, else segmented and planned)."""
    from dataclasses import replace

    from .planning.plan import plan
    from .trajectory import Trajectory

    config = job.config.plan if planner is None else replace(job.config.plan, planner=planner)
    fp = plan_fingerprint(job, config.planner)
    if reuse:
        doc = rd.matching_json("plan.json", fp)
        traj_arrays = rd.matching_npz("trajectory.npz", fp) if doc is not None else None
        geom = rd.matching_npz("plan_geometry.npz", fp) if traj_arrays is not None else None
        if geom is not None:
            seg = None
            ok = True
            if config.planner == "hierarchical":
                seg = read_segmentation(job, rd, fp)
                ok = seg is not None and "path" in seg.stage_names
            if ok:
                try:
                    traj = Trajectory.from_mapping(traj_arrays)
                    _note(progress, f"reusing {rd.file('plan.json')}")
                    return PlannedRun(traj, seg, doc, geom)
                except (ValueError, InputError):
                    pass
    seg = None
    if config.planner == "hierarchical":
        seg = segment_step(job, rd, DEFAULT_STAGES, progress=progress, reuse=reuse)
    progress("plan", 0.0)
    result = plan(job.surface, seg, config, path_config=job.config.path, spray_config=job.config.spray,
                  target_thickness_um=job.config.paint.target_thickness_um,
                  tolerance_fraction=job.config.paint.tolerance_fraction,
                  target_faces=paint_target_for(job).face_mask)
    progress("plan", 1.0)
    doc = result.to_json()
    doc["scene"] = scene_info(job)
    geom = plan_geometry_arrays(result)
    if result.segmentation is not None:
        write_segmentation(job, rd, result.segmentation, fp)
    rd.write_npz("trajectory.npz", result.trajectory.to_arrays(), fp)
    rd.write_npz("plan_geometry.npz", geom, fp)
    rd.write_json("plan.json", doc, fp)  # last: a plan.json names a complete plan
    return PlannedRun(result.trajectory, result.segmentation, doc, geom)


# -------------------------------------------------------------------- simulate
def _pass_lines(geom: dict[str, np.ndarray]):
    from .recording.data import PassLines

    out = []
    for kind, pts, off, cell, closed in (
        ("pass", geom.get("pass_points"), geom.get("pass_offsets"), geom.get("pass_cell"), geom.get("pass_closed")),
        ("start_curve", geom.get("start_points"), geom.get("start_offsets"), geom.get("start_cell"), None),
    ):
        if pts is None or off is None or len(off) < 2:
            continue
        lines = [pts[off[i]:off[i + 1]] for i in range(len(off) - 1)]
        keep = [i for i, ln in enumerate(lines) if len(ln) >= 2]
        by_cell: dict[int, list[int]] = {}
        for i in keep:
            by_cell.setdefault(int(cell[i]), []).append(i)
        for c in sorted(by_cell):
            idx = by_cell[c]
            out.append(PassLines(c, tuple(lines[i] for i in idx), kind,
                                 tuple(bool(closed[i]) for i in idx) if closed is not None else ()))
    return out


def robot_program_arrays(job: Job, rep) -> dict[str, np.ndarray]:
    """``program.npz`` of a replay: each robot's samples, reached tool poses, spray, flow and base
    frame (``export.program``), for ``autoseg-sim export-program``."""
    from .export.program import programs_from_replay, programs_to_arrays
    from .sim.booth import booth_layout

    places = {pl.name: pl.world_from_rail for pl in booth_layout(job.surface.bounds, job.config.robot)}
    programs = programs_from_replay(rep, places, job.config.spray.flow_rate_cm3_min)
    meta = {"scene": job.scene.name, "unreachable_spraying": int(rep.report.get("unreachable_spray", 0) or 0),
            "unreachable": int(rep.report.get("unreachable", 0) or 0)}
    return programs_to_arrays(programs, meta)


def clearance_scalars(rep) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``robots/<name>/clearance_m`` for the recording: each robot's clearance (``ReplayResult.clearance``,
    sampled on the robots' common clock) put on the time axis of the reached trajectory, which the
    recording plays (the robot's samples within its own track, at the reached time of where it is)."""
    out = {}
    for tr in rep.tracks:
        if tr.name not in rep.clearance or len(tr.time_s) == 0:
            continue
        ts, d = rep.clearance[tr.name]
        inside = (ts >= tr.time_s[0]) & (ts <= tr.time_s[-1])
        t_reached = np.asarray(rep.reached.time_s)[np.asarray(tr.reached_index)]
        out[f"robots/{tr.name}/clearance_m"] = (np.interp(ts[inside], tr.time_s, t_reached), d[inside])
    return out


def _robot_animations(job: Job, rep, robot_cfg):
    from .recording.data import Rail, RobotAnimation, link_shapes_from_urdf
    from .sim.link_frames import robot_link_frames

    frames = robot_link_frames(robot_cfg, job.surface.bounds, rep.tracks)
    anims = []
    for tr, fr in zip(rep.tracks, frames):
        if len(fr.frame_index) == 0:
            continue
        t = rep.reached.time_s[np.asarray(tr.reached_index)[fr.frame_index]]
        keep = np.r_[True, np.diff(t) > 0]
        shapes = link_shapes_from_urdf(fr.urdf)
        rail_shapes = tuple(shapes.get(fr.link_names[0], ()))
        names = fr.link_names[1:]
        anims.append(RobotAnimation(tr.name, names, t[keep], fr.world_from_link[keep][:, 1:],
                                    {n: shapes.get(n, []) for n in names}, Rail(fr.world_from_rail, rail_shapes)))
    return anims


def simulate_step(job: Job, rd: RunDir, *, planner: str | None = None, use_robot: bool = True,
                  progress: Progress = _noop, recording: bool = True, pictures: bool = True,
                  planned: "PlannedRun | None" = None) -> dict[str, Any]:
    """Plan (or reuse the plan in DIR), replay on the robots, build and score the film; write
    thickness.npz, score.json, joints.npz, recording.rrd, thickness.png and cells.png.
    ``planned``: the ``plan_step`` result when the caller has it already.  Returns the score."""
    from .paint_simulation import simulate_paint
    from .surface_report import paint_target_report

    rec_cfg = job.config.recording
    if planned is None:
        planned = plan_step(job, rd, planner, progress=progress)
    pt = paint_target_for(job)
    labels = planned.cell_labels(job.surface)
    sim = simulate_paint(job.surface, planned.trajectory, job.config, use_robot=use_robot, face_mask=pt.face_mask,
                         cell_labels=labels, film_keyframes=rec_cfg.film_keyframes, progress=progress)
    doc = dict(sim.score)
    doc["planner"] = planned.planner
    doc["scene"] = scene_info(job)
    doc["paint_target"] = paint_target_report(pt, job.surface, job.scene)
    doc["worst_pass_geodesic_curvature_per_m"] = max(
        (abs(p["mean_geodesic_curvature_per_m"]) for p in planned.doc.get("passes", [])), default=0.0)
    doc["geodesic_curvature_limit_per_m"] = planned.doc.get("parameters", {}).get("geodesic_curvature_limit_per_m")
    sim_fp = simulate_fingerprint(job, planned.planner, use_robot)
    rd.write_npz("thickness.npz", sim.thickness, sim_fp)
    if sim.replay is not None:
        rd.write_npz("joints.npz", sim.replay.joints_arrays(), sim_fp)
        rd.write_npz("program.npz", robot_program_arrays(job, sim.replay), sim_fp)
    else:
        for name in ("joints.npz", "program.npz"):
            rd.forget(name)  # a stale robot run must not sit beside an ideal-path score
    rd.write_json("score.json", doc, sim_fp)
    target = doc["target"]["thickness_um"]
    if recording:
        progress("recording", 0.0)
        from .recording import write_recording

        scalars = {}
        tr = sim.trajectory
        scalars["tcp/speed_m_s"] = (tr.time_s, tr.speed_m_s)
        robots = ()
        if sim.replay is not None:
            err = np.asarray(sim.replay.position_error_m, float) * 1e3
            scalars["ik/position_error_mm"] = (tr.time_s, err)
            scalars["ik/angle_error_deg"] = (tr.time_s, np.asarray(sim.replay.angle_error_deg, float))
            scalars.update(clearance_scalars(sim.replay))
            robots = _robot_animations(job, sim.replay, job.config.robot)
        write_recording(rd.file("recording.rrd"), surface=job.surface, segmentation=planned.segmentation,
                        passes=_pass_lines(planned.geometry), trajectory=tr,
                        film_time_s=sim.deposition.keyframe_time_s,
                        film_thickness_um=sim.deposition.keyframe_thickness_um, scalars=scalars, robots=robots,
                        spray_cone=_cone(job), film_target=job.config.paint, face_mask=pt.face_mask,
                        config=rec_cfg, name=job.scene.name)
        rd.record("recording.rrd", sim_fp)
        progress("recording", 1.0)
    if pictures:
        progress("pictures", 0.0)
        from .pictures import render_cells, render_segmentation, render_thickness

        render_thickness(job.surface, sim.deposition.thickness_um, rd.file("thickness.png"),
                         target_thickness_um=target, title=f"{job.scene.name}: dry film ({planned.planner})",
                         tolerance_fraction=job.config.paint.tolerance_fraction, face_mask=pt.face_mask)
        rd.record("thickness.png", sim_fp)
        if planned.segmentation is not None:
            render_segmentation(planned.segmentation, rd.file("cells.png"), title=f"{job.scene.name}: cells")
        else:
            render_cells([("raster", job.surface, labels)], rd.file("cells.png"),
                         title=f"{job.scene.name}: raster planner (no segmentation)")
        rd.record("cells.png", sim_fp)
        progress("pictures", 1.0)
    return doc


def _cone(job: Job) -> tuple[float, float]:
    s = job.config.spray
    return (s.pattern_radius_m, s.standoff_m)
