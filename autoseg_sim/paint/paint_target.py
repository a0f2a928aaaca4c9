"""The surface to be painted: every face, or the faces visible from outside the body.

A generated scene is paint target everywhere (``mode = "all"``).  A real
export also holds interior and hidden parts (cockpit, inner panels, parts
inside the body): with ``mode = "visible"`` (the default for mesh scenes) a
face counts when its centroid is seen from at least one of ``views``
viewpoints spread evenly (Fibonacci lattice) on a sphere around the body of
``distance_factor`` times the bounding-sphere radius: the face must face
the viewpoint within ``max_view_angle_deg`` (default 80 degrees) of its
normal -- a face glimpsed only edge-on, through a slit, cannot be painted --
and the segment viewpoint -> centroid must not cross the surface.  Hidden faces then neither count against the score nor take part
in the transfer efficiency.

With ``floor`` (the ``[paint_target]`` default) the body stands on a floor at
the height of its lowest point (z is up, as in the booth) and the viewpoints
below it are left out, so a face seen only from below (the underbody) is not
paint target: on a paint line the body rides on a skid, its underbody is
sealed rather than sprayed, and the exterior bells cannot get under it (the
robots' rails stand on that floor, see ``sim.booth``).  On the shared TORCS car
export this takes the flat car bottom (7.7 m^2, its ``CARBOTTOM`` part) out of
the 30.4 m^2 seen from all round, leaving 22.8 m^2.  Of the 10,295 sprayed
waypoints the robots could not reach on it before, 8,839 (86 %) lay at most
10 cm above the floor with the bell pointing up (measured 2026-12-25).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import sphere
>>> from autoseg_sim.geometry.surface import Surface
>>> Vo, Fo = sphere(1.0, 0.4); Vi, Fi = sphere(0.5, 0.4)
>>> s = Surface(np.r_[Vo, Vi], np.r_[Fo, Fi + len(Vo)])
>>> t = paint_target(s, "visible", views=16)
>>> bool(t.face_mask[:len(Fo)].all()), bool(t.face_mask[len(Fo):].any())
(True, False)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..config import ConfigTable
from ..errors import InputError
from ..geometry.surface import Surface
from .raycast import RayCaster

MODES = ("all", "visible")


@dataclass(frozen=True)
class PaintTargetConfig(ConfigTable):
    """The ``[paint_target]`` table: which faces of the surface are to be painted.

    mode : ``"visible"`` (faces seen from outside) or ``"all"`` (default ``"visible"``; generated
        scenes pass ``"all"``)
    views : number of viewpoints on the sphere (default 96: about 21 degrees between neighbours)
    distance_factor : sphere radius in bounding-sphere radii (default 2.0)
    two_sided : a face also counts when its back is seen (for exports with unreliable winding;
        default False)
    max_view_angle_deg : largest angle between a face normal and the view that counts (default 80)
    floor : the body stands on a floor at its lowest point, no view from below it (default True)
    """

    section = "paint_target"

    mode: str = field(default="visible", metadata={
        "choices": MODES, "doc": "visible: the faces seen from outside the body; all: every face (built-in "
                                 "generated scenes use all)"})
    views: int = field(default=96, metadata={
        "min": 1, "max": 100000, "doc": "viewpoints on the sphere around the body (96: about 21 degrees apart)"})
    distance_factor: float = field(default=2.0, metadata={
        "gt": 1.0, "max": 100.0, "doc": "radius of the viewpoint sphere in bounding-sphere radii"})
    two_sided: bool = field(default=False, metadata={
        "doc": "a face also counts when its back is seen (exports with unreliable winding)"})
    max_view_angle_deg: float = field(default=80.0, metadata={
        "gt": 0.0, "max": 90.0, "unit": "deg", "doc": "largest angle between a face normal and a view that "
                                                      "counts (a face seen edge-on cannot be painted)"})
    floor: bool = field(default=True, metadata={
        "doc": "the body stands on a floor at the height of its lowest point and no viewpoint lies below it, so "
               "the underbody, seen only from below, is not painted (on a paint line the body rides on a skid "
               "and the exterior bells cannot get under it)"})


@dataclass(frozen=True)
class PaintTarget:
    """face_mask (m,) bool: faces to paint; report: counts and areas for the surface report."""

    face_mask: np.ndarray
    report: dict[str, Any]


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def paint_target(surface: Surface, mode: str = "visible", *, views: int = 96, distance_factor: float = 2.0,
                 two_sided: bool = False, max_view_angle_deg: float = 80.0, floor: bool = False,
                 gap_m: float = 1e-4) -> PaintTarget:
    """Faces to be painted and a small report.

    Parameters
    ----------
    surface : the body
    mode : ``"all"`` or ``"visible"``
    views : viewpoints on the sphere (``visible`` only)
    distance_factor : sphere radius / bounding-sphere radius (> 1)
    two_sided : count a face seen from its back too
    max_view_angle_deg : a view counts when within this angle of the face normal, degrees
    floor : leave out the viewpoints below the body's lowest point (module doc; default False here, the
        ``[paint_target]`` table's default is True)
    gap_m : length before the centroid left untested (a face does not hide itself), m

    Returns
    -------
    PaintTarget with ``report`` keys: mode, faces, target_faces, area_m2, target_area_m2,
    painted_area_fraction, views (those looked from), floor.
    """
    if mode not in MODES:
        raise InputError(f"paint target mode must be one of {', '.join(MODES)}, got {mode!r}")
    m = surface.n_faces
    areas = surface.face_areas
    if mode == "all":
        mask = np.ones(m, bool)
        n_views = 0
    else:
        if int(views) < 1:
            raise InputError("paint target needs at least one view")
        if not distance_factor > 1.0:
            raise InputError("paint target distance_factor must be > 1")
        if not 0.0 < max_view_angle_deg <= 90.0:
            raise InputError("paint target max_view_angle_deg must be in (0, 90]")
        min_cos = max(math.cos(math.radians(max_view_angle_deg)), 0.0)
        n_views = int(views)
        center = 0.5 * (surface.bounds[0] + surface.bounds[1])
        radius = 0.5 * max(surface.diagonal, 1e-9) * distance_factor
        points = center + radius * fibonacci_sphere(n_views)
        if floor:  # none under the floor the body stands on
            points = points[points[:, 2] >= surface.bounds[0, 2]]
            n_views = len(points)
        caster = RayCaster(surface)
        C = np.asarray(surface.face_centroids)
        N = np.asarray(surface.face_normals)
        mask = np.zeros(m, bool)
        valid = areas > 0
        for vp in points:
            todo = np.flatnonzero(valid & ~mask)
            if len(todo) == 0:
                break
            to_view = vp - C[todo]
            cos_view = np.einsum("ij,ij->i", N[todo], to_view) / np.linalg.norm(to_view, axis=1)
            if two_sided:
                cos_view = np.abs(cos_view)
            todo = todo[(cos_view > 0) & (cos_view >= min_cos)]
            if len(todo) == 0:
                continue
            blocked = caster.segment_blocked(np.broadcast_to(vp, (len(todo), 3)), C[todo], gap_m)
            mask[todo[~blocked]] = True
    total = float(areas.sum())
    tgt = float(areas[mask].sum())
    report = {
        "mode": mode,
        "faces": int(m),
        "target_faces": int(mask.sum()),
        "area_m2": total,
        "target_area_m2": tgt,
        "painted_area_fraction": tgt / total if total > 0 else 0.0,
        "views": n_views,
        "floor": bool(floor and mode != "all"),
    }
    mask.setflags(write=False)
    return PaintTarget(face_mask=mask, report=report)


def paint_target_from_config(surface: Surface, config: PaintTargetConfig) -> PaintTarget:
    """``paint_target`` with the options of a ``[paint_target]`` table."""
    return paint_target(surface, config.mode, views=config.views, distance_factor=config.distance_factor,
                        two_sided=config.two_sided, max_view_angle_deg=config.max_view_angle_deg,
                        floor=config.floor)
