"""``plan()``: coverage passes and one timed tool trajectory for a whole surface.

Two planners (``PlanConfig.planner``):

``"hierarchical"`` (the paper's section V)
    Runs the ``path`` stage (``path_stage.PathDecomposer``) on the
    segmentation's topological stage: per cell a geodesic start curve
    halving the integral of Gaussian curvature, passes at the spacing as
    level sets of the signed geodesic distance from it, and splits where a
    pass's average geodesic curvature exceeds the limit.
``"raster"`` (the baseline)
    No segmentation: parallel plane slices across the whole surface
    (``raster.raster_passes``).

Either lays passes on the paint target only (``target_faces``, from
``[paint_target]``; default every face): the path stage cuts each cell to its
target faces (``path_stage``, ``target_pieces``), the raster slices only the
target faces (``raster.raster_passes(faces=...)``); the hidden faces stay part
of the body for the clearance of turns and air moves.  ``plan.json`` lists
the planned cells and, in its totals, what was left out (``not_paint_target``).

The passes of either then go through the same chain of pass modifiers
(``pass_modifiers``, options in the ``[path]`` table, ``path_config``):
paint past the free edges of the body (``free_edges``) and set the pass
speeds from their area shares, across the seams between cells
(``area_speeds``), so the two planners stay comparable.  Both then share the tool poses
(``tool_poses``), the overshoot, turns, air moves and cell ordering
(``linking``), and give a ``PlanResult`` of the same form; the paint flow of
each segment relative to the nominal flow (the flows of the passes along
free edges) is the trajectory's ``flow_scale``.  Spacing and speed default to the spray model's
``paint.uniform_spacing`` (the spacing giving the most uniform film on a
plane and the speed giving the target mean thickness) for the given
``SprayConfig`` (default ``SprayConfig()``) and target thickness (default
``FilmTarget()``'s 40 um clearcoat); the standoff is the spray model's
reference standoff (``[spray] standoff_m``).

Pass speeds (``PlanConfig.pass_speed``).  At the planned speed a pass lays
the film of a plane raster over its length times the spacing.  Passes whose
nearest-area share of their cell is smaller (fill passes among the offsets,
the outer pass of a cell whose width is no multiple of the spacing, a
single pass along a strip narrower than a spacing) would lay more paint
than their area needs, and where two cells meet both cells' outer passes
do; with ``"area"`` (the hierarchical default) each pass moves faster by
the ratio (``pass_modifiers.area_speeds``, at most ``max_speed_m_s``), so that a cell receives the paint of its area.  Spacing and the passes'
geometry are unchanged.  The raster baseline keeps one constant speed
unless ``pass_speed = "area"`` is asked for.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.planning.path_stage import single_cell_segmentation
>>> s = Surface(*plane(1.0, 0.6, edge_length=0.05))
>>> seg = single_cell_segmentation(s, height=s.vertices[:, 1])     # passes along x
>>> r = plan(s, seg, PlanConfig(spacing_m=0.2, speed_m_s=1.0), path_config={"free_edges": False})
>>> len(r.passes), r.segmentation.stage_names, bool(r.trajectory.speed_m_s.max() <= 1.0 + 1e-9)
(3, ('topological', 'path'), True)
>>> r = plan(s, seg, PlanConfig(spacing_m=0.15, speed_m_s=1.0))    # painted past the free edges
>>> len(r.passes), sum(p.edge for p in r.passes), r.modifiers["free_edges"]["ends_extended"]
(6, 2, 8)
>>> PlanConfig(spacing_m=-1.0)
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [plan] spacing_m = -1.0: out of range; allowed: a number in (0, 5] m
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..config import ConfigTable
from ..errors import InputError
from ..geometry.surface import Surface
from ..segmentation.result import Segmentation
from ..trajectory import Trajectory
from .linking import AirMover, CellLinker, ClearanceChecker, LinkOptions, Waypoints, order_sequences, times_for
from .offset_passes import Pass, covered_faces

PLANNERS = ("hierarchical", "raster")
PASS_SPEEDS = ("film", "area", "constant")


@dataclass(frozen=True)
class PlanConfig(ConfigTable):
    """The ``[plan]`` table: the planner, the spacing and speed of the passes, and the moves between them.

    Lengths in metres, speeds in m/s, curvature in 1/m.

    The standoff is the spray model's (``[spray] standoff_m``) and the target film the
    ``[paint]`` table's: each quantity has one definition.  Every option is described in
    its field's ``doc`` (``autoseg-sim config --defaults`` prints them all).
    """

    section = "plan"

    planner: str = field(default="hierarchical", metadata={
        "choices": PLANNERS, "doc": "hierarchical (the paper's segmentation and offset passes) or raster "
                                   "(parallel plane slices over the whole body, the baseline)"})
    spacing_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 5.0, "unit": "m", "doc": "distance between neighbouring passes",
        "computed": "the spray model's uniform spacing: the widest spacing whose film on a plane is as "
                    "uniform as the profile allows (paint.uniform_spacing)"})
    speed_m_s: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 10.0, "unit": "m/s", "doc": "nominal speed along passes",
        "computed": "flow x solids / (spacing x target film): the speed that lays the [paint] target film"})
    speed_reference: str = field(default="surface", metadata={
        "choices": ("surface", "tool"),
        "doc": "surface: speed_m_s is the speed of the pattern centre on the surface (the bell moves faster "
               "over convex panels, so the film matches the plane's); tool: the bell moves at speed_m_s"})
    overshoot_m: float = field(default=0.1, metadata={
        "min": 0.0, "max": 2.0, "unit": "m",
        "doc": "extension of each pass beyond its cell, spray off, at pass speed (about the pattern radius, "
               "so the bell is past the edge when it turns)"})
    geodesic_curvature_limit_per_m: float = field(default=0.5, metadata={
        "gt": 0.0, "max": 1e6, "unit": "1/m",
        "doc": "largest |average geodesic curvature| of a pass before its cell is split (0.5: passes turn "
               "no tighter than a 2 m radius on average)"})
    sample_step_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 1.0, "unit": "m", "doc": "point spacing along passes", "computed": "spacing / 5"})
    min_pass_length_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 100.0, "unit": "m", "doc": "passes shorter than this never cause a split",
        "computed": "one spacing"})
    retract_m: float = field(default=0.15, metadata={
        "gt": 0.0, "max": 5.0, "unit": "m", "doc": "air moves first retract this far against the spray axis"})
    clearance_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 5.0, "unit": "m", "doc": "turns, overshoots and air moves keep this far from the "
                                                  "surface", "computed": "half the standoff"})
    air_speed_m_s: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 10.0, "unit": "m/s", "doc": "speed of air moves", "computed": "the pass speed"})
    turn_max_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 100.0, "unit": "m",
        "doc": "pass ends further apart than this are joined by an air move, not a turn",
        "computed": "2 x spacing + 2 x overshoot"})
    max_cells_per_cell: int = field(default=64, metadata={
        "min": 1, "max": 100000, "doc": "at most this many path cells per topological cell"})
    pass_speed: str | None = field(default=None, metadata={
        "choices": PASS_SPEEDS,
        "doc": "film: the speed along every pass is optimised against the film on the paint target (a sparse "
               "QP over a spline of the dwell, within the speed range and the acceleration limit; "
               "pass_modifiers.film_speeds), starting from the area speeds; area: each pass moves faster by "
               "the share of its cell it does not own, so a cell gets the paint of its area; constant: every "
               "pass at speed_m_s",
        "computed": "film for both planners"})
    pass_order: str = field(default="level", metadata={
        "choices": ("level", "strict_level", "shortest"),
        "doc": "the order of a cell's passes: level (by offset, back and forth, each gap-filling pass moved to "
               "where it adds the least link time: ideal cycle CGAL sheet 1229 -> 973 s, teapot 2007 -> "
               "1699 s, focus 658 -> 564 s against strict_level, the film the same), strict_level (every "
               "pass by offset) or shortest (the level order shortened by moving any pass or reversing a run "
               "where the links take less time, linking.shorter_pass_order). shortest cuts the ideal cycle "
               "(CGAL sheet 1338 -> 918 s, focus 670 -> 516 s) but the robots follow it worse (sphere_cap "
               "with the robots: cv 0.046 -> 0.113, waypoints reached 98.4 -> 93.9 %; focus cv 0.047 -> "
               "0.058), so level is the default"})
    max_speed_m_s: float = field(default=1.5, metadata={
        "gt": 0.0, "max": 10.0, "unit": "m/s",
        "doc": "fastest a pass may be painted (the top of the 0.6-1.5 m/s TCP speeds of robot bells)"})
    min_speed_m_s: float = field(default=0.6, metadata={
        "gt": 0.0, "max": 10.0, "unit": "m/s",
        "doc": "slowest the film speeds may paint a pass (the bottom of the 0.6-1.5 m/s TCP speeds of robot "
               "bells)"})
    max_tcp_acceleration_m_s2: float = field(default=2.0, metadata={
        "gt": 0.0, "max": 100.0, "unit": "m/s^2",
        "doc": "the film speeds change the bell's speed along a pass with at most this tangential "
               "acceleration (half the 4 m/s^2 of the booth's rail axis, the rest left for the path's "
               "curvature)"})
    speed_knot_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 5.0, "unit": "m", "doc": "knot spacing of the film speeds' dwell spline along passes",
        "computed": "one spacing"})
    film_min_flow_fraction: float = field(default=0.5, metadata={
        "gt": 0.0, "max": 1.0,
        "doc": "where even the top speed lays too much film (passes crowding at seams and fill passes), the film "
               "speeds lower the flow along the pass down to this fraction of the [spray] flow (brush changes "
               "along the path; 0.5 of 300 cm^3/min stays above the bell's 100 cm^3/min floor, [robot] "
               "bell_flow_min_cm3_min, with room for the replay's flow scaling); 1: speed only"})
    film_max_flow_fraction: float = field(default=1.0, metadata={
        "gt": 0.0, "max": 2.0,
        "doc": "where even the slowest speed lays too little film, the film speeds raise the flow along the pass "
               "up to this fraction of the [spray] flow, counting the flow the pass already has (the outermost "
               "passes along a free edge, whose flows the free-edge treatment lowered: 1 gives that flow back "
               "where the edge needs it, and never sprays above the [spray] flow)"})
    film_sample_m: float = field(default=0.02, metadata={
        "min": 0.005, "max": 0.1, "unit": "m",
        "doc": "the film speeds fit the film at samples of the paint target this far apart (the film varies "
               "on the scale of the spray pattern, so the cost does not grow with mesh resolution)"})
    path_smoothing_m: float = field(default=0.02, metadata={
        "min": 0.0, "max": 1.0, "unit": "m",
        "doc": "the tool path along each pass is smoothed with a Gaussian of this standard deviation over "
               "its arc length (0: off): iso-lines on a mesh carry mesh-scale kinks that slow a robot down"})
    axis_smoothing_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 1.0, "unit": "m",
        "doc": "the surface normals along each pass, which set the spray axis and the bell's offset from the "
               "surface, are smoothed with a Gaussian of this standard deviation (the standoff amplifies "
               "their noise into kinks of the bell path and turns of the wrist)",
        "computed": "6 x path_smoothing_m"})
    speed_smoothing_m: float = field(default=0.05, metadata={
        "min": 0.0, "max": 1.0, "unit": "m",
        "doc": "speed_reference surface: the bell's speed over the pattern centre's is the ratio of their path "
               "lengths within a Gaussian window of this standard deviation along the pass, each pass taking "
               "the time of its surface length at the nominal speed (0: segment by segment, which jitters "
               "with the normals)"})


@dataclass(frozen=True)
class PlanResult:
    """What ``plan`` returns.

    trajectory : the timed trajectory (``Trajectory``; cell ids are path-stage cells, or surface
        components for the raster planner; pass ids index ``passes``)
    segmentation : the final segmentation with the ``path`` stage (None for the raster planner)
    passes : every pass in painting order and direction (``Pass``: points, normals, cell,
        length_m, mean_geodesic_curvature_per_m, ...)
    cells : per-cell summaries (passes, turns, air moves, sprayed length and time, area, band
        coverage, ...), in painting order (cells too small for any pass last, with 0 passes)
    parameters : the resolved parameters (spacing, speed, standoff, overshoot, limit, ...)
    planner : "hierarchical" or "raster"
    start_curves : per path cell its start curve (hierarchical only)
    stats : totals (waypoints, duration, air moves, unclear air moves, shortened overshoots, ...)
    modifiers : what each pass modifier did, by name (``pass_modifiers``)
    timings : wall time of the planner and of each modifier, seconds (not in plan.json: a run's
        files do not depend on the machine's speed)
    """

    trajectory: Trajectory
    segmentation: Segmentation | None
    passes: tuple[Pass, ...]
    cells: tuple[dict, ...]
    parameters: Mapping[str, Any]
    planner: str
    start_curves: tuple[np.ndarray, ...] = ()
    stats: Mapping[str, Any] = field(default_factory=dict)
    modifiers: Mapping[str, Any] = field(default_factory=dict)
    timings: Mapping[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The content of ``plan.json``."""
        return {
            "planner": self.planner,
            "parameters": dict(self.parameters),
            "cells": [dict(c) for c in self.cells],
            "passes": [p.to_dict() for p in self.passes],
            "totals": dict(self.stats),
            "modifiers": dict(self.modifiers),
        }


def resolve_parameters(config: PlanConfig, spray_config=None, target_thickness_um: float | None = None,
                       path_config=None, tolerance_fraction: float | None = None) -> dict[str, Any]:
    """Spacing, speed and standoff with the spray model's defaults filled in (see module doc), and the
    ``[path]`` options with theirs (``path_config.resolve_path_options``).

    ``spray_config`` : ``SprayConfig`` (default ``SprayConfig()``): the standoff and, when the
    spacing or speed is not given, the spray model that sets them; ``target_thickness_um`` : the
    film the speed lays (default ``FilmTarget()``'s, 40 um); ``path_config`` : ``PathConfig`` or a
    ``[path]`` table (default ``PathConfig()``); ``tolerance_fraction`` : the ``[paint]`` tolerance
    the free-edge defaults aim within (default ``FilmTarget()``'s, 0.1).
    """
    from ..paint.film_target import FilmTarget
    from ..paint.spray_profiles import SprayConfig

    sc = spray_config if spray_config is not None else SprayConfig()
    spacing, speed, standoff = config.spacing_m, config.speed_m_s, float(sc.standoff_m)
    source = {"spacing_m": "config", "speed_m_s": "config", "standoff_m": "spray"}
    extra: dict[str, Any] = {}
    if spacing is None or speed is None:
        from ..paint.uniform_spacing import uniform_spacing

        target = float(target_thickness_um) if target_thickness_um is not None else FilmTarget().target_thickness_um
        u = uniform_spacing(sc, target)
        extra = {"target_thickness_um": target, "uniform_spacing_cv": float(u.cv),
                 "uniform_spacing_feasible": bool(u.feasible), "uniform_spacing_message": u.message}
        if spacing is None:
            spacing = float(u.spacing_m)
            source["spacing_m"] = "uniform_spacing"
        if speed is None:
            speed = float(u.speed_m_s)
            source["speed_m_s"] = "uniform_spacing"
    p = {
        "planner": config.planner,
        "spacing_m": float(spacing),
        "speed_m_s": float(speed),
        "standoff_m": float(standoff),
        "overshoot_m": float(config.overshoot_m),
        "geodesic_curvature_limit_per_m": float(config.geodesic_curvature_limit_per_m),
        "sample_step_m": float(config.sample_step_m if config.sample_step_m else spacing / 5.0),
        "min_pass_length_m": float(config.min_pass_length_m if config.min_pass_length_m is not None else spacing),
        "retract_m": float(config.retract_m),
        "clearance_m": float(config.clearance_m if config.clearance_m else 0.5 * standoff),
        "air_speed_m_s": float(config.air_speed_m_s if config.air_speed_m_s else speed),
        "speed_reference": config.speed_reference,
        "turn_max_m": float(config.turn_max_m if config.turn_max_m else 2 * spacing + 2 * config.overshoot_m),
        "max_cells_per_cell": int(config.max_cells_per_cell),
        "pass_speed": config.pass_speed or "film",
        "max_speed_m_s": float(config.max_speed_m_s),
        "pass_order": config.pass_order,
        "min_speed_m_s": float(config.min_speed_m_s),
        "max_tcp_acceleration_m_s2": float(config.max_tcp_acceleration_m_s2),
        "speed_knot_m": float(config.speed_knot_m if config.speed_knot_m else spacing),
        "film_sample_m": float(config.film_sample_m),
        "film_min_flow_fraction": float(config.film_min_flow_fraction),
        "film_max_flow_fraction": float(config.film_max_flow_fraction),
        "path_smoothing_m": float(config.path_smoothing_m),
        "axis_smoothing_m": float(config.axis_smoothing_m if config.axis_smoothing_m is not None
                                  else 6.0 * config.path_smoothing_m),
        "speed_smoothing_m": float(config.speed_smoothing_m),
        "source": source,
    }
    from .path_config import PathConfig, resolve_path_options

    pc = path_config if isinstance(path_config, PathConfig) else PathConfig.from_mapping(path_config)
    tol = float(tolerance_fraction) if tolerance_fraction is not None else FilmTarget().tolerance_fraction
    p.update(resolve_path_options(pc, sc, spacing_m=float(spacing), tolerance_fraction=tol))
    p["target_thickness_um"] = (float(target_thickness_um) if target_thickness_um is not None
                                else FilmTarget().target_thickness_um)
    p["tolerance_fraction"] = tol
    p.update(extra)
    return p


def _link(surface: Surface, passes: list[Pass], cell_ids: list[int], p: Mapping[str, Any]):
    """Link the passes of each cell, order the cells, join with air moves: waypoints and bookkeeping."""
    checker = ClearanceChecker(surface, p["clearance_m"])
    air = AirMover(checker, p["retract_m"], p["air_speed_m_s"])
    opts = LinkOptions(standoff_m=p["standoff_m"], speed_m_s=p["speed_m_s"], overshoot_m=p["overshoot_m"],
                       turn_max_m=p["turn_max_m"], clearance_m=p["clearance_m"],
                       speed_reference=p["speed_reference"], smoothing_m=p["path_smoothing_m"],
                       axis_smoothing_m=p["axis_smoothing_m"], speed_smoothing_m=p["speed_smoothing_m"],
                       pass_order=p.get("pass_order", "level"))
    linker = CellLinker(opts, checker, air)
    seqs: list[Waypoints] = []
    counts: list[dict] = []
    for c in cell_ids:
        ids = [i for i, ps in enumerate(passes) if ps.cell == c]
        if not ids:
            continue
        t0, a0 = linker.turns, air.count
        seq = linker.cell_sequence([passes[i] for i in ids], ids, c)
        seqs.append(seq)
        counts.append({"cell": int(c), "turns": linker.turns - t0, "air_moves_in_cell": air.count - a0})
    if not seqs:
        raise InputError("nothing to plan: no passes")
    entries = np.stack([s.W[0, :3, 3] for s in seqs])
    exits = np.stack([s.W[-1, :3, 3] for s in seqs])
    order, revs = order_sequences(entries, exits)
    runs, links = [], []
    for k, (i, r) in enumerate(zip(order, revs)):
        s = seqs[i].reversed() if r else seqs[i]
        if runs:
            mv = air.move(runs[-1].W[-1], s.W[0])
            runs.append(mv)
            links += [air.speed_m_s, air.speed_m_s]
        runs.append(s)
    wp = Waypoints.join(runs, links)
    cell_counts = {counts[i]["cell"]: counts[i] for i in range(len(counts))}
    painted_cells = [counts[i]["cell"] for i in order]
    stats = {"air_moves": air.count, "unclear_air_moves": air.unclear, "turns": linker.turns,
             "shortened_overshoots": linker.shortened_overshoots}
    return wp, painted_cells, cell_counts, stats


def _painting_order(wp: Waypoints, passes: list[Pass]) -> tuple[np.ndarray, list[Pass]]:
    """Renumber passes in painting order and orient each as painted; returns the new pass-id array."""
    pid = wp.pass_.copy()
    seen: list[int] = []
    first: dict[int, int] = {}
    for k, i in enumerate(pid.tolist()):
        if i >= 0 and i not in first:
            first[i] = k
            seen.append(i)
    new_id = -np.ones(len(passes), dtype=np.int64)
    out = []
    for n, i in enumerate(seen):
        new_id[i] = n
        idx = np.flatnonzero(pid == i)
        p = passes[i]
        if not p.closed and len(idx) >= 2:
            # painted forwards if the bell moves along the stored point order
            P = wp.W[idx, :3, 3]
            d = P[-1] - P[0]
            if float(d @ (p.points[-1] - p.points[0])) < 0:
                p = p.reversed()
        out.append(p)
    mapped = np.where(pid >= 0, new_id[np.maximum(pid, 0)], -1)
    return mapped, out


def plan(surface: Surface, segmentation: Segmentation | None = None, config: PlanConfig | Mapping | None = None, *,
         path_config=None, spray_config=None, target_thickness_um: float | None = None,
         tolerance_fraction: float | None = None, target_faces: np.ndarray | None = None) -> PlanResult:
    """Plan coverage passes and a timed trajectory for ``surface``.

    Parameters
    ----------
    surface : the input surface (the one ``segmentation`` was made from)
    segmentation : for the hierarchical planner, a segmentation with a topological stage (its
        cells and ``height`` fields); None runs ``segment(surface)`` with default settings.  Not
        used by the raster planner.
    config : ``PlanConfig`` or a ``[plan]`` table
    path_config : ``path_config.PathConfig`` or a ``[path]`` table: free edges and seams (default
        ``PathConfig()``)
    spray_config : ``paint.spray_profiles.SprayConfig``: the standoff, the default spacing and speed
        and the free-edge defaults
    target_thickness_um : target dry film for the default speed (default ``FilmTarget()``'s, 40 um)
    tolerance_fraction : the in-spec tolerance the free-edge defaults aim within (default
        ``FilmTarget()``'s, 0.1)
    target_faces : (m,) bool, the faces of ``surface`` to be painted (``paint.paint_target``;
        default None: every face); the other faces still occlude and are kept clear of.  The pass
        modifiers read it (``PassContext.target_faces``)

    Raises
    ------
    InputError on bad configuration or a segmentation of another surface.

    Example
    -------
    >>> from autoseg_sim.scenes.registry import scene
    >>> result = plan(scene("sphere_cap", resolution=0.1).surface, config={"planner": "raster"})
    >>> result.trajectory.duration_s > 0, len(result.passes) > 5
    (True, True)
    """
    if config is None:
        config = PlanConfig()
    elif not isinstance(config, PlanConfig):
        config = PlanConfig.from_mapping(config)
    if not isinstance(surface, Surface):
        raise InputError("plan needs a Surface")
    if target_faces is not None:
        target_faces = np.asarray(target_faces)
        if target_faces.shape != (surface.n_faces,) or target_faces.dtype != bool:
            raise InputError(f"target_faces must be a bool array of shape ({surface.n_faces},), "
                             f"got {target_faces.dtype} {target_faces.shape}")
    from ..paint.spray_profiles import SprayConfig
    from .pass_modifiers import PassContext, apply_modifiers, modifier_chain

    t_start = time.perf_counter()
    spray = spray_config if spray_config is not None else SprayConfig()
    p = resolve_parameters(config, spray, target_thickness_um, path_config, tolerance_fraction)
    start_curves: tuple[np.ndarray, ...] = ()
    extra_stats: dict[str, Any] = {}
    if config.planner == "raster":
        from .raster import raster_passes

        partial = target_faces is not None and not target_faces.all()
        rp = raster_passes(surface, p["spacing_m"], p["sample_step_m"], faces=target_faces if partial else None)
        passes = list(rp.passes)
        cell_ids = sorted({ps.cell for ps in passes})
        seg_out = None
        p["raster_axis"] = rp.axis.tolist()
        cover_surface, cover_labels = surface, surface.face_components
        if partial:  # the cells are the target faces of each component (their borders with hidden faces free)
            sub = surface.submesh(target_faces)
            cover_surface, cover_labels = sub.surface, np.asarray(surface.face_components)[sub.face_index]
            out_faces = ~target_faces
            extra_stats["not_paint_target"] = {"faces": int(out_faces.sum()),
                                               "area_m2": float(surface.face_areas[out_faces].sum())}
        cell_meta = {c: {"area_m2": float(cover_surface.face_areas[cover_labels == c].sum()), "parent": None}
                     for c in cell_ids}
    else:
        from .path_stage import PathDecomposer

        if segmentation is None:
            from ..segmentation.pipeline import segment

            segmentation = segment(surface)
        if not isinstance(segmentation, Segmentation):
            raise InputError("plan needs a Segmentation (or None)")
        if (segmentation.surface.n_vertices, segmentation.surface.n_faces) != (surface.n_vertices, surface.n_faces):
            raise InputError("the segmentation was made from another surface "
                             f"({segmentation.surface.n_faces} faces, the surface has {surface.n_faces})")
        # path cells smaller than the segmentation's smallest cell (the spray footprint) join a neighbour
        src_params = segmentation.stage("topological").parameters if "topological" in segmentation.stage_names else {}
        min_area = float(src_params.get("min_cell_area_m2_used") or 0.0)
        dec = PathDecomposer(p["spacing_m"], p["geodesic_curvature_limit_per_m"], sample_step_m=p["sample_step_m"],
                             min_pass_length_m=p["min_pass_length_m"],
                             max_cells_per_cell=p["max_cells_per_cell"], min_cell_area_m2=min_area,
                             align_seams=bool(p.get("align_seams", False))).decompose(
            segmentation, target_faces=target_faces)
        passes = list(dec.passes)
        seg_out = dec.segmentation
        start_curves = dec.start_curves
        st = dec.stage
        cell_ids = [c.id for c in st.cells]
        cover_surface, cover_labels = st.surface, st.face_labels
        if "not_paint_target" in st.parameters:
            nt = st.parameters["not_paint_target"]
            extra_stats["not_paint_target"] = {k: nt[k] for k in ("faces", "area_m2", "fragments", "fragment_area_m2")}
            extra_stats["not_paint_target"]["topological_cells"] = len(nt["cells"])
            extra_stats["not_paint_target"]["input_faces"] = int(surface.n_faces - len(np.unique(st.parent_face)))
        cell_meta = {c.id: {"area_m2": c.area_m2, "parent": c.parent, **{k: c.info.get(k) for k in (
            "generation", "split_low_m", "split_high_m", "curvature_weight", "start_curve_length_m",
            "fill_passes", "limit_reached", "seam_pinned")}, **{k: c.info[k] for k in (
            "absorbed_small_cells", "verified", "small") if k in c.info}} for c in st.cells}
    if not passes:
        raise InputError("the planner found no passes on this surface")
    ctx = PassContext(surface, cover_surface, cover_labels, p, spray, target_faces=target_faces)
    timings: dict[str, float] = {"planner": time.perf_counter() - t_start}
    passes = apply_modifiers(modifier_chain(p), passes, ctx, timings)
    t_link = time.perf_counter()
    wp, painted_cells, cell_counts, stats = _link(surface, passes, cell_ids, p)
    time_s = times_for(wp.W, wp.seg_speed, wp.seg_exact)
    pass_id, painted = _painting_order(wp, passes)
    traj = Trajectory(time_s, wp.W, wp.spray, wp.cell, pass_id, flow_scale=wp.flow_scale)
    summ = traj.summaries()
    cells_out = []
    # cells in painting order, then any cell that got no pass (too small for one) at the end
    # with ``align_seams`` a cell continues its neighbour's passes across a seam (``seam_levels``) and
    # the strip next to the seam is in the neighbour's band: the coverage counts every pass's band
    shared = bool(p.get("align_seams")) and config.planner != "raster"
    cov_all = covered_faces(cover_surface, painted, p["spacing_m"], p["sample_step_m"]) if shared else None
    for c in painted_cells + [c for c in cell_ids if c not in set(painted_cells)]:
        cp = [q for q in painted if q.cell == c]
        faces = np.flatnonzero(cover_labels == c)
        cov = cov_all[faces] if shared else covered_faces(cover_surface, cp, p["spacing_m"], p["sample_step_m"],
                                                         faces=faces)
        A = cover_surface.face_areas[faces]
        kap = [abs(q.mean_geodesic_curvature_per_m) for q in cp if q.length_m >= p["min_pass_length_m"]]
        s = summ.get(int(c), {"length_m": 0.0, "time_s": 0.0})
        cells_out.append({
            "cell": int(c),
            **{k: v for k, v in cell_meta.get(c, {}).items()},
            "passes": len(cp),
            "edge_passes": int(sum(q.edge for q in cp)),
            "turns": int(cell_counts.get(c, {}).get("turns", 0)),
            "air_moves_in_cell": int(cell_counts.get(c, {}).get("air_moves_in_cell", 0)),
            "length_m": float(s["length_m"]),
            "time_s": float(s["time_s"]),
            "pass_length_m": float(sum(q.length_m for q in cp)),
            "band_coverage": float(A[cov].sum() / max(A.sum(), 1e-300)),
            "max_abs_mean_geodesic_curvature_per_m": float(max(kap)) if kap else 0.0,
        })
    stats = dict(stats, **extra_stats, cells=len(cells_out), passes=len(painted),
                 edge_passes=int(sum(q.edge for q in painted)), waypoints=len(traj),
                 duration_s=traj.duration_s, spray_time_s=traj.spray_time_s, sprayed_length_m=traj.sprayed_length_m,
                 path_length_m=traj.path_length_m,
                 pass_length_m=float(sum(q.length_m for q in painted)))
    from .cycle_bound import cycle_bound

    painted_area = (surface.area if target_faces is None or target_faces.all()
                    else float(surface.face_areas[target_faces].sum()))
    stats.update(cycle_bound(painted_area, p["spacing_m"], p["speed_m_s"], traj.duration_s))
    return PlanResult(trajectory=traj, segmentation=seg_out, passes=tuple(painted), cells=tuple(cells_out),
                      parameters=p, planner=config.planner, start_curves=tuple(start_curves), stats=stats,
                      modifiers=ctx.report, timings=dict(timings, linking=time.perf_counter() - t_link))
