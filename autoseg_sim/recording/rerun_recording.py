"""``DIR/recording.rrd``: a Rerun recording of a whole run, written to file (no viewer).

This is the only module of the project that imports rerun.  It is called by
the run layer with plain data (the surface, the segmentation, pass polylines,
the trajectory, film snapshots, scalar series and robot link transforms) and
never from inside an algorithm.

Entity layout
-------------
Static (fixed geometry, logged once)::

    /world                                   ViewCoordinates RIGHT_HAND_Z_UP
    /world/surface                           Mesh3D: positions, triangles, normals of the input surface
    /world/cells/<stage>                     Mesh3D with per-vertex class ids = cell ids, one per stage
                                             (geometric, topological, path); the vertices are split along
                                             cell boundaries so that each has one class id; AnnotationContext
                                             (name and colour per cell); faces in the stage's face order; when
                                             the vertices were split, AnyValues ``vertex_parent`` (uint32: the
                                             vertex of the stage's surface each mesh vertex copies)
    /world/plan/start_curves/cell_<k>        LineStrips3D, the start curve(s) of path cell k
    /world/plan/passes/cell_<k>              LineStrips3D, the passes of path cell k (cell colour)
    /world/trajectory/spray, /air            LineStrips3D, the tool path with the spray on / off
    /world/bell/cup                          Cylinders3D, the bell cup (tool frame)
    /world/bell/cone                         Mesh3D, the spray cone: apex at the cup, base of the pattern
                                             radius at the standoff along the tool z axis
    /world/robots/<robot>/rail               Transform3D world_from_rail, shapes below it
    /world/robots/<robot>/links/<link>/shape_<j>   Transform3D link_from_shape + Boxes3D / Cylinders3D /
                                             Capsules3D / Ellipsoids3D / Mesh3D
    /info/legend                             TextDocument: colour map, range and layout

On the ``sim_time`` timeline (duration, seconds), sent in columns::

    /world/surface                           Mesh3D:vertex_colors and AnyValues ``thickness_um`` (float32,
                                             one per vertex) at each film keyframe
    /world/bell                              Transform3D world_from_tool at every waypoint
    /world/bell/cone                         Mesh3D:albedo_factor: orange while spraying, faint grey when off
    /world/robots/<robot>/links/<link>       Transform3D world_from_link at every robot frame
    /scalars/<name>                          Scalars: film statistics (``film/mean_um``, ``film/min_um``,
                                             ``film/max_um``, ``film/cv``, ``film/in_spec_fraction``), TCP
                                             speed (``tcp/speed_m_s``), spray state (``tcp/spray_on``), and
                                             every series the caller gives (IK error, ...)

A blueprint (stored in the file as the default) shows tabs of 3D views (film
and robots; the cells of each stage with the passes) beside the time series.

Example
-------
>>> import tempfile, pathlib, numpy as np
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*P.plane(1.0, 1.0, 0.25))
>>> film = np.linspace(0, 1, 5)[:, None] * np.full((1, s.n_vertices), 20.0)
>>> out = pathlib.Path(tempfile.mkdtemp()) / "recording.rrd"
>>> info = write_recording(out, surface=s, film_time_s=np.arange(5.0), film_thickness_um=film,
...                        film_target=FilmTarget(target_thickness_um=20.0))
>>> info["film_keyframes"], info["thickness_range_um"], "/world/surface" in info["entities"]
(5, [0.0, 40.0], True)
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from ..atomic_io import atomic_path
from ..errors import InputError
from ..geometry.isocut import split_by_labels
from ..geometry.surface import Surface
from ..paint.film_target import FilmTarget
from ..paint.score import film_series
from ..segmentation.result import Segmentation, StageResult
from ..trajectory import Trajectory
from .config import RecordingConfig
from .data import LinkShape, PassLines, RobotAnimation, check_name

APPLICATION_ID = "autoseg_sim"
TIMELINE = "sim_time"
SURFACE = "/world/surface"
CELLS = "/world/cells"
PLAN = "/world/plan"
TOOL_PATH = "/world/trajectory"
BELL = "/world/bell"
ROBOTS = "/world/robots"
SCALARS = "/scalars"
LEGEND = "/info/legend"

#: Spray cone colours (RGBA 0-255): while spraying, and while the spray is off.
CONE_ON = (255, 140, 0, 110)
CONE_OFF = (150, 150, 150, 25)
#: Colour of vertices whose thickness is NaN (not computed).
NAN_RGBA = (128, 128, 128, 255)
_PLURAL = {"pass": "passes", "start_curve": "start_curves"}


# ------------------------------------------------------------------ pure helpers
def film_keyframe_indices(n_frames: int, n_keyframes: int) -> np.ndarray:
    """Indices of ``min(n_frames, n_keyframes)`` frames evenly spaced from the first to the last.

    >>> film_keyframe_indices(10, 4).tolist(), film_keyframe_indices(3, 20).tolist()
    ([0, 3, 6, 9], [0, 1, 2])
    """
    if n_frames <= 0:
        return np.zeros(0, dtype=np.int64)
    k = max(1, min(int(n_frames), int(n_keyframes)))
    if k == 1:
        return np.array([n_frames - 1], dtype=np.int64)
    return np.round(np.linspace(0, n_frames - 1, k)).astype(np.int64)


def film_keyframe_times(start_s: float, end_s: float, n_keyframes: int) -> np.ndarray:
    """``n_keyframes`` times evenly spaced over ``(start_s, end_s]`` (the last is ``end_s``), seconds:
    where a run should take its film snapshots so that every one becomes a keyframe.

    >>> film_keyframe_times(0.0, 10.0, 4).tolist()
    [2.5, 5.0, 7.5, 10.0]
    """
    if not end_s > start_s or n_keyframes < 1:
        return np.array([float(end_s)])
    return start_s + (end_s - start_s) * np.arange(1, n_keyframes + 1) / n_keyframes


def film_colors(thickness_um: np.ndarray, vmin: float, vmax: float, colormap: str = "viridis") -> np.ndarray:
    """(..., 4) uint8 RGBA of thickness values through a fixed colour map over ``[vmin, vmax]`` um.

    Values outside the range get the end colours; NaN gets ``NAN_RGBA``.

    >>> film_colors(np.array([0.0, 40.0, np.nan]), 0.0, 40.0).tolist()
    [[68, 1, 84, 255], [253, 231, 37, 255], [128, 128, 128, 255]]
    """
    import matplotlib

    x = np.asarray(thickness_um, dtype=np.float64)
    finite = np.isfinite(x)
    u = np.clip((np.where(finite, x, vmin) - vmin) / max(vmax - vmin, 1e-300), 0.0, 1.0)
    lut = (np.asarray(matplotlib.colormaps[colormap](np.linspace(0, 1, 256))) * 255 + 0.5).astype(np.uint8)
    rgba = lut[np.round(u * 255).astype(np.int64)]
    rgba[~finite] = NAN_RGBA
    return rgba


def film_statistics(surface: Surface, film_thickness_um: np.ndarray, film: FilmTarget | None,
                    face_mask: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per film frame the score's statistics (``paint.score.film_series``: area-weighted over the
    faces of the paint target), as ``film/<key>`` series: ``film/mean_um``, ``film/min_um``,
    ``film/max_um``, ``film/cv`` and, with a target, ``film/in_spec_fraction``.  The last frame's
    values are score.json's.

    >>> from autoseg_sim.geometry import primitives as P
    >>> s = Surface(*P.plane(1.0, 1.0, 0.5))
    >>> st = film_statistics(s, np.full((1, s.n_vertices), 10.0), FilmTarget(target_thickness_um=10.0))
    >>> [round(float(st[k][0]), 12) for k in ("film/mean_um", "film/cv", "film/in_spec_fraction")]
    [10.0, 0.0, 1.0]
    """
    target = film if film is not None else FilmTarget()
    st = film_series(surface, film_thickness_um, target.target_thickness_um, target.tolerance_fraction, face_mask)
    keys = ("mean_um", "min_um", "max_um", "cv") + (("in_spec_fraction",) if film is not None else ())
    return {f"film/{k}": st[k] for k in keys}


def cell_mesh(stage: StageResult) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The mesh logged for a stage's cells: ``(V2 (n2, 3), F2 (m, 3), class_ids (n2,), vertex_parent (n2,))``.

    Faces keep their order, so face ``f``'s cell is ``class_ids[F2[f, 0]]``; ``vertex_parent`` is the
    vertex of ``stage.surface`` each mesh vertex copies.  A stage whose cells are already vertex-disjoint
    (cut stages) is used as it is; otherwise the vertices are split along the cell boundaries.
    """
    V, F = stage.surface.vertices, stage.surface.faces
    labels = np.asarray(stage.face_labels, dtype=np.int64)
    vl = np.zeros(len(V), dtype=np.int64)
    vl[F.ravel()] = np.repeat(labels, 3)
    if np.all(vl[F] == labels[:, None]):
        return np.array(V), np.array(F), vl, np.arange(len(V), dtype=np.int64)
    V2, F2, parent = split_by_labels(V, F, labels)
    cls = np.zeros(len(V2), dtype=np.int64)
    cls[F2.ravel()] = np.repeat(labels, 3)
    return V2, F2, cls, parent


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(np.asarray(R).reshape(-1, 3, 3)).as_quat()


def _rgba8(c) -> tuple[int, int, int, int]:
    return tuple(int(round(255 * float(x))) for x in c)  # type: ignore[return-value]


def _cone_mesh(radius_m: float, standoff_m: float, segments: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """Open cone, apex at the origin, base circle of ``radius_m`` at ``z = standoff_m`` (plus its disc)."""
    a = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    ring = np.stack([radius_m * np.cos(a), radius_m * np.sin(a), np.full(segments, standoff_m)], axis=1)
    V = np.vstack([[0.0, 0.0, 0.0], ring, [0.0, 0.0, standoff_m]])
    i = np.arange(segments)
    j = (i + 1) % segments
    side = np.stack([np.zeros(segments, np.int64), 1 + i, 1 + j], axis=1)
    base = np.stack([np.full(segments, segments + 1), 1 + j, 1 + i], axis=1)
    return V, np.vstack([side, base])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs [a, b) of True in a bool array."""
    m = np.r_[False, np.asarray(mask, bool), False].astype(np.int8)
    d = np.diff(m)
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def _check_times(t, what: str) -> np.ndarray:
    t = np.array(t, dtype=np.float64).reshape(-1)
    if not np.all(np.isfinite(t)):
        raise InputError(f"{what} has NaN or inf values")
    if np.any(np.diff(t) < 0):
        raise InputError(f"{what} must be non-decreasing")
    return t


# ------------------------------------------------------------------ the writer
class _Writer:
    def __init__(self, rec: rr.RecordingStream, config: RecordingConfig):
        self.rec = rec
        self.config = config
        self.entities: set[str] = set()

    def log_static(self, path: str, *items) -> None:
        self.rec.log(path, *items, static=True)
        self.entities.add(path)

    def columns(self, path: str, time_s: np.ndarray, columns) -> None:
        self.rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(time_s, np.float64))],
                              columns=columns)
        self.entities.add(path)

    def transform_static(self, path: str, T: np.ndarray) -> None:
        q = rr.Quaternion(xyzw=_quat_xyzw(T[:3, :3])[0])
        self.log_static(path, rr.Transform3D(translation=T[:3, 3], quaternion=q))

    def transforms(self, path: str, time_s: np.ndarray, T: np.ndarray) -> None:
        self.columns(path, time_s, rr.Transform3D.columns(translation=T[:, :3, 3], quaternion=_quat_xyzw(T[:, :3, :3])))

    def shape(self, path: str, s: LinkShape) -> None:
        self.transform_static(path, s.link_from_shape)
        color = None if s.color is None else [_rgba8(s.color)]
        solid = rr.components.FillMode.Solid
        if s.kind == "box":
            item = rr.Boxes3D(half_sizes=[s.half_sizes], colors=color, fill_mode=solid)
        elif s.kind == "cylinder":
            item = rr.Cylinders3D(lengths=[s.length], radii=[s.radius], centers=[[0.0, 0.0, 0.0]], colors=color,
                                  fill_mode=solid)
        elif s.kind == "capsule":  # rerun's capsule runs from the origin along +z; ours is centred
            item = rr.Capsules3D(lengths=[s.length], radii=[s.radius], translations=[[0.0, 0.0, -s.length / 2]],
                                 colors=color, fill_mode=solid)
        elif s.kind == "sphere":
            item = rr.Ellipsoids3D(half_sizes=[[s.radius] * 3], colors=color, fill_mode=solid)
        else:
            item = rr.Mesh3D(vertex_positions=s.vertices, triangle_indices=s.faces,
                             albedo_factor=None if color is None else color[0])
        self.log_static(path, item)


def _check_film(surface: Surface, film_time_s, film_thickness_um):
    if film_thickness_um is None:
        if film_time_s is not None:
            raise InputError("film_time_s given without film_thickness_um")
        return None, None
    X = np.asarray(film_thickness_um, dtype=np.float64)
    if X.ndim == 1:
        X = X[None, :]
    if X.ndim != 2 or X.shape[1] != surface.n_vertices:
        raise InputError(f"film_thickness_um must have shape (K, {surface.n_vertices}) (one value per vertex), "
                         f"got {np.shape(film_thickness_um)}")
    if len(X) == 0:
        raise InputError("film_thickness_um has no frames")
    if film_time_s is None:
        if len(X) != 1:
            raise InputError("film_time_s is required with more than one film frame")
        t = np.zeros(1)
    else:
        t = _check_times(film_time_s, "film_time_s")
        if t.shape != (len(X),):
            raise InputError(f"film_time_s must have one time per film frame ({len(X)}), got {t.shape}")
    return t, X


def _check_scalars(scalars) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    out = {}
    for name, tv in dict(scalars or {}).items():
        for part in str(name).split("/"):
            check_name(part, f"scalar name {name!r}: part")
        try:
            t, v = tv
        except (TypeError, ValueError):
            raise InputError(f"scalar {name!r} must be a (time_s, values) pair") from None
        t = np.array(t, dtype=np.float64).reshape(-1)
        v = np.array(v, dtype=np.float64).reshape(-1)
        if t.shape != v.shape:
            raise InputError(f"scalar {name!r}: {len(t)} times for {len(v)} values")
        if not np.all(np.isfinite(t)):
            raise InputError(f"scalar {name!r} has NaN or inf times")
        out[str(name)] = (t, v)
    return out


def write_recording(
    path: str | os.PathLike,
    *,
    surface: Surface,
    segmentation: Segmentation | None = None,
    passes: Sequence[PassLines] = (),
    trajectory: Trajectory | None = None,
    film_time_s: np.ndarray | None = None,
    film_thickness_um: np.ndarray | None = None,
    scalars: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    robots: Sequence[RobotAnimation] = (),
    spray_cone: tuple[float, float] | None = None,
    film_target: FilmTarget | None = None,
    face_mask: np.ndarray | None = None,
    config: RecordingConfig | None = None,
    name: str = "",
) -> dict[str, Any]:
    """Write the recording of one run to ``path`` (atomically: temporary file, then rename).

    Parameters
    ----------
    surface : the input surface (world frame, metres)
    segmentation : its segmentation (each stage's cells become class ids), or None
    passes : ``PassLines`` per path cell (``kind="pass"`` and ``"start_curve"``)
    trajectory : the tool trajectory (bell poses over ``sim_time``, TCP speed, tool path)
    film_time_s : (K,) non-decreasing times of the film frames, seconds
    film_thickness_um : (K, n_vertices) film thickness per vertex of ``surface`` at those times, um;
        ``config.film_keyframes`` of them (evenly spaced, always the last) are logged as colours and
        raw values; the film statistics use every frame
    scalars : ``name -> (time_s (k,), values (k,))``; ``name`` may have ``/`` parts (``"ik/error_mm"``);
        non-finite values are left out (gaps); given names replace the computed ones
    robots : ``RobotAnimation`` per robot
    spray_cone : ``(pattern radius m, standoff m)`` of the cone drawn at the bell, or None
    film_target : the ``[paint]`` film target (sets the colour range and the in-spec statistic), or None
    face_mask : (m,) bool paint target over which the film statistics are taken (default every face)
    config : ``RecordingConfig`` (default ``RecordingConfig()``)
    name : recording name shown by the viewer (default: the surface's name)

    Returns
    -------
    dict : ``path``, ``bytes``, ``entities`` (sorted), ``film_keyframes``, ``film_keyframe_times_s``,
        ``thickness_range_um``, ``colormap``, ``stages`` (per stage: cells, mesh vertices), ``scalars``
        (rows per series), ``robots`` (frames per robot), ``bell_poses``
    """
    config = config or RecordingConfig()
    if not isinstance(surface, Surface):
        raise InputError("surface must be a Surface")
    if segmentation is not None and segmentation.surface.n_vertices != surface.n_vertices:
        raise InputError("segmentation is of another surface (vertex counts differ)")
    if trajectory is not None and not isinstance(trajectory, Trajectory):
        raise InputError("trajectory must be a Trajectory")
    if film_target is not None and not isinstance(film_target, FilmTarget):
        raise InputError(f"film_target must be a FilmTarget (the [paint] table), got {type(film_target).__name__}")
    if face_mask is not None and np.asarray(face_mask).shape != (surface.n_faces,):
        raise InputError(f"face_mask must have one entry per face ({surface.n_faces})")
    target_thickness_um = None if film_target is None else film_target.target_thickness_um
    if spray_cone is not None:
        try:
            cone_r, cone_d = (float(x) for x in spray_cone)
        except (TypeError, ValueError):
            raise InputError("spray_cone must be (pattern radius m, standoff m)") from None
        if not (cone_r > 0 and cone_d > 0 and np.isfinite(cone_r) and np.isfinite(cone_d)):
            raise InputError(f"spray_cone radius and standoff must be > 0 (got {spray_cone})")
    passes = tuple(passes)
    if not all(isinstance(p, PassLines) for p in passes):
        raise InputError("passes must be PassLines objects")
    robots = tuple(robots)
    if not all(isinstance(r, RobotAnimation) for r in robots):
        raise InputError("robots must be RobotAnimation objects")
    if len({r.name for r in robots}) != len(robots):
        raise InputError("robot names must be unique")
    film_t, film = _check_film(surface, film_time_s, film_thickness_um)
    user_scalars = _check_scalars(scalars)

    final_max = float(np.nanmax(film[-1])) if film is not None and np.isfinite(film[-1]).any() else None
    vmin, vmax = config.thickness_range_um(target_thickness_um, final_max)

    # computed series first; the caller's replace those of the same name
    series: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    if film is not None:
        for k, v in film_statistics(surface, film, film_target, face_mask).items():
            series[k] = (film_t, v)
    if trajectory is not None:
        series["tcp/speed_m_s"] = (trajectory.time_s, trajectory.speed_m_s)
        series["tcp/spray_on"] = (trajectory.time_s, trajectory.spray_on.astype(np.float64))
    series.update(user_scalars)

    path = Path(path)
    summary: dict[str, Any] = {"stages": {}, "scalars": {}, "robots": {}, "bell_poses": 0}
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(APPLICATION_ID, send_properties=True)
        try:
            rec.save(tmp)
            w = _Writer(rec, config)
            rec.send_recording_name(name or surface.name or "autoseg_sim run")
            _write_all(w, summary, surface, segmentation, passes, trajectory, film_t, film, series, robots,
                       spray_cone, target_thickness_um, (vmin, vmax), config)
            rec.send_blueprint(_blueprint(segmentation, series, passes, robots, trajectory), make_active=True,
                               make_default=True)
            rec.flush()
        finally:
            rec.disconnect()
    summary.update({
        "path": str(path),
        "bytes": path.stat().st_size,
        "entities": sorted(w.entities),
        "thickness_range_um": [vmin, vmax],
        "colormap": config.colormap,
    })
    return summary


def _write_all(w: _Writer, summary, surface, segmentation, passes, trajectory, film_t, film, series, robots,
               spray_cone, target, vrange, config: RecordingConfig) -> None:
    vmin, vmax = vrange
    w.log_static("/world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)

    # surface and film
    w.log_static(SURFACE, rr.Mesh3D(vertex_positions=surface.vertices, triangle_indices=surface.faces,
                                    vertex_normals=surface.vertex_normals))
    n = surface.n_vertices
    if film is not None:
        idx = film_keyframe_indices(len(film), config.film_keyframes)
        key = film[idx]
        cols = film_colors(key, vmin, vmax, config.colormap).reshape(-1, 4)
        w.columns(SURFACE, film_t[idx], [
            *rr.Mesh3D.columns(vertex_colors=cols).partition([n] * len(idx)),
            # a pyarrow array: AnyValues would turn a numpy array into a Python list of lists (slow)
            *rr.AnyValues.columns(thickness_um=pa.array(key.astype(np.float32).reshape(-1))).partition(
                [n] * len(idx)),
        ])
        summary["film_keyframes"] = int(len(idx))
        summary["film_keyframe_times_s"] = [float(x) for x in film_t[idx]]
    else:
        summary["film_keyframes"] = 0
        summary["film_keyframe_times_s"] = []

    # cells of each stage
    from ..pictures import cell_colors

    if segmentation is not None:
        for st in segmentation.stages:
            check_name(st.name, "stage name")
            if st.n_cells > 65535:
                raise InputError(f"stage {st.name} has {st.n_cells} cells; the recording supports at most 65535")
            V2, F2, cls, parent = cell_mesh(st)
            split = len(V2) != st.surface.n_vertices or not np.array_equal(parent, np.arange(len(V2)))
            colors = cell_colors(max(st.n_cells, 1))
            infos = []
            for c in st.cells:
                label = f"{st.name} cell {c.id}: {c.area_m2:.3g} m2, {c.face_count} faces"
                if c.parent is not None:
                    label += f", in cell {c.parent}"
                infos.append(rr.AnnotationInfo(id=int(c.id), label=label, color=_rgba8(colors[c.id])[:3]))
            ent = f"{CELLS}/{st.name}"
            normals = st.surface.vertex_normals[parent]
            w.log_static(ent, rr.AnnotationContext(infos),
                         rr.Mesh3D(vertex_positions=V2, triangle_indices=F2, vertex_normals=normals,
                                   class_ids=cls.astype(np.uint16)))
            if split:
                w.log_static(ent, rr.AnyValues(vertex_parent=pa.array(parent.astype(np.uint32))))
            summary["stages"][st.name] = {"cells": int(st.n_cells), "mesh_vertices": int(len(V2))}

    # passes and start curves
    merged: dict[tuple[str, int], list[np.ndarray]] = {}
    for pl in passes:
        merged.setdefault((pl.kind, pl.cell), []).extend(pl.strips())
    # cell_colors is prefix-consistent: cell k has the colour it has in the stages' annotation contexts
    palette = cell_colors(max((c for _, c in merged), default=0) + 1)
    for (kind, cell), strips in sorted(merged.items()):
        col = _rgba8(palette[cell]) if kind == "pass" else (230, 30, 30, 255)
        radius = config.line_radius_m * (1.5 if kind == "start_curve" else 1.0)
        w.log_static(f"{PLAN}/{_PLURAL[kind]}/cell_{cell}", rr.LineStrips3D(strips, radii=radius, colors=col))

    # tool path and bell
    if trajectory is not None:
        P = trajectory.positions
        if config.tool_path and len(trajectory) > 1:
            seg_on = trajectory.segment_spray
            for kind, mask, col in (("spray", seg_on, (255, 120, 0, 255)), ("air", ~seg_on, (120, 120, 200, 160))):
                strips = [P[a:b + 1] for a, b in _runs(mask)]
                if strips:
                    w.log_static(f"{TOOL_PATH}/{kind}", rr.LineStrips3D(strips, radii=config.line_radius_m / 2,
                                                                        colors=col))
        w.transforms(BELL, trajectory.time_s, trajectory.world_from_tool)
        summary["bell_poses"] = int(len(trajectory))
        w.log_static(f"{BELL}/cup", rr.Cylinders3D(lengths=[0.06], radii=[0.035], centers=[[0.0, 0.0, -0.03]],
                                                   colors=[(235, 235, 235, 255)],
                                                   fill_mode=rr.components.FillMode.Solid))
        if spray_cone is not None:
            CV, CF = _cone_mesh(float(spray_cone[0]), float(spray_cone[1]))
            w.log_static(f"{BELL}/cone", rr.Mesh3D(vertex_positions=CV, triangle_indices=CF))
            on = trajectory.spray_on
            change = np.r_[0, np.flatnonzero(on[1:] != on[:-1]) + 1]
            albedo = np.where(on[change][:, None], np.array(CONE_ON), np.array(CONE_OFF)).astype(np.uint8)
            w.columns(f"{BELL}/cone", trajectory.time_s[change], rr.Mesh3D.columns(albedo_factor=albedo))

    # robots
    for r in robots:
        base = f"{ROBOTS}/{r.name}"
        if r.rail is not None:
            w.transform_static(f"{base}/rail", r.rail.world_from_rail)
            for j, s in enumerate(r.rail.shapes):
                w.shape(f"{base}/rail/shape_{j}", s)
        for li, ln in enumerate(r.link_names):
            w.transforms(f"{base}/links/{ln}", r.time_s, r.world_from_link[:, li])
            for j, s in enumerate(r.link_shapes[li]):
                w.shape(f"{base}/links/{ln}/shape_{j}", s)
        summary["robots"][r.name] = int(r.n_frames)

    # scalar series
    for name, (t, v) in sorted(series.items()):
        keep = np.isfinite(v)
        t, v = t[keep], v[keep]
        order = np.argsort(t, kind="stable")
        ent = f"{SCALARS}/{name}"
        w.log_static(ent, rr.SeriesLines(names=[name]))
        if len(t):
            w.columns(ent, t[order], rr.Scalars.columns(scalars=v[order]))
        summary["scalars"][name] = int(len(t))

    # legend
    stages = ", ".join(summary["stages"]) or "none"
    target_txt = f"{target:g} um" if target is not None else "none given"
    w.log_static(LEGEND, rr.TextDocument(
        f"# autoseg_sim run\n\n"
        f"* film colour: `{config.colormap}` from {vmin:g} um to {vmax:g} um (target {target_txt}); "
        f"thicker film shows the top colour; raw values: `thickness_um` on `{SURFACE}`\n"
        f"* film keyframes: {summary['film_keyframes']} on the `{TIMELINE}` timeline\n"
        f"* cells (class ids, one mesh per stage): {stages}, under `{CELLS}`\n"
        f"* passes and start curves: `{PLAN}`; tool path: `{TOOL_PATH}`; bell: `{BELL}`; robots: `{ROBOTS}`\n"
        f"* time series: `{SCALARS}`\n",
        media_type=rr.MediaType.MARKDOWN))


def _blueprint(segmentation, series, passes, robots, trajectory) -> rrb.Blueprint:
    views = [rrb.Spatial3DView(origin="/world", name="film and robots",
                               contents=["+ /world/**", f"- {CELLS}/**", f"- {PLAN}/**"])]
    if segmentation is not None:
        last = segmentation.stages[-1].name if segmentation.stages else None
        for st in segmentation.stages:
            contents = [f"+ {CELLS}/{st.name}/**"]
            if st.name == last and passes:
                contents.append(f"+ {PLAN}/**")
            views.append(rrb.Spatial3DView(origin="/world", name=f"{st.name} cells", contents=contents))
    groups = sorted({name.split("/")[0] for name in series})
    plots = [rrb.TimeSeriesView(origin=f"{SCALARS}/{g}", name=g) for g in groups]
    right = plots + [rrb.TextDocumentView(origin=LEGEND, name="legend")]
    return rrb.Blueprint(rrb.Horizontal(rrb.Tabs(*views), rrb.Vertical(*right), column_shares=[3, 2]),
                         collapse_panels=False)
