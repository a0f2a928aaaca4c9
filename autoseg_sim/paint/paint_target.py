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

With ``bell_room_m`` (the ``[paint_target]`` default 0.1 m) a face is paint
target only where the bell fits in front of it (``bell_room``): the spray
axis along the face normal, from the standoff to ``bell_length_m`` (0.25 m)
behind it, keeps at least ``bell_room_m`` from every part of the surface.
The bell of ``robots/painter7.urdf`` is a housing of 8 cm radius reaching
24 cm behind its cup; with the robots' 2 cm collision margin that is 0.1 m
of air around the axis.  A face without that room -- the inside of a grille,
the underside of a rear wing a hand's width above the deck, the wheels in
their arches -- cannot be sprayed by a bell held square to it: painting it
would put the bell into the body.  With ``floor`` the floor is an obstacle
too: the bell and its housing do not go below the body's lowest point, so a
face that looks down so steeply, so low, that the bell would stand under the
floor is left out as well (the lowest 10-20 cm of the shared CGAL sheet,
whose lower edge curves down to its floor, 0.53 m^2; the rim of the TORCS
car's bottom; the teapot's lower belly).  Such faces are reported
(``no_room_faces``, ``no_room_area_m2``; the surface report and score.json
name the parts) and left to a smaller applicator or a touch-up, not planned.
On the shared TORCS car export the body leaves out 5.0 of the 22.8 m^2 seen
from above the floor (the largest, by the artist's parts: main body beside
the wing and in the arches 0.86 m^2, wheel inner plates 0.57, rear-wing
underside 0.56, wheel rims 0.52, diffuser 0.31, grille inside 0.28), and the
floor a further 0.6 m^2 (the car bottom's rim); before, 4,510 of its 35,468
sprayed waypoints put the bell within 5 cm of the surface, most of them
there, and with the body's room alone 1,080 of the 1,389 sprayed waypoints
the robots still missed had the bell below the floor, pointing up (measured
2026-12-25).  No face of the built-in scenes lacks the room (their target is
every face, with no floor); the Utah teapot loses 6.7 % of its target to the
body (inside the handle, under the spout) and 7.0 m^2 of 44.9 in all.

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
    bell_room_m : air the bell needs around the spray axis in front of a face, m (default 0.1; 0: no test)
    bell_length_m : how far behind the standoff point that air is needed, m (default 0.25)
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
    bell_room_m: float = field(default=0.1, metadata={
        "min": 0.0, "max": 1.0, "unit": "m", "doc": "a face is painted only where the spray axis in front of it, "
                                                    "from the standoff to bell_length_m behind it, keeps this far "
                                                    "from the surface (the bell's 8 cm housing and a 2 cm margin); "
                                                    "0: no test"})
    bell_length_m: float = field(default=0.25, metadata={
        "min": 0.0, "max": 5.0, "unit": "m", "doc": "how far behind the standoff point the bell needs "
                                                    "bell_room_m of air (the bell's housing is 0.24 m long)"})


@dataclass(frozen=True)
class PaintTarget:
    """face_mask (m,) bool: faces to paint; no_room (m,) bool: faces seen but without room for the
    bell (``bell_room``), not in ``face_mask``; report: counts and areas for the surface report."""

    face_mask: np.ndarray
    report: dict[str, Any]
    no_room: np.ndarray | None = None

    def no_room_by_panel(self, labels, areas) -> dict[str, float]:
        """Area (m^2) of the faces without room for the bell, by panel label (largest first)."""
        if self.no_room is None or not self.no_room.any():
            return {}
        names, inv = np.unique(np.asarray(labels)[self.no_room], return_inverse=True)
        w = np.bincount(inv.reshape(-1), weights=np.asarray(areas)[self.no_room], minlength=len(names))
        order = np.argsort(-w, kind="stable")
        return {str(names[i]): float(w[i]) for i in order}


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) unit vectors spread evenly over the sphere (Fibonacci lattice)."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=1)


def bell_room(surface: Surface, faces, standoff_m: float, room_m: float, length_m: float = 0.25, *,
              caster: RayCaster | None = None, back: bool = False, floor_z: float | None = None) -> np.ndarray:
    """Is there room for the bell in front of each of ``faces``?

    The spray axis of a bell held square to a face runs along its normal; the
    bell stands ``standoff_m`` out and its housing reaches ``length_m``
    further back.  A face has room when every point of that stretch (sampled
    at most ``room_m / 2`` apart) is at least ``room_m`` from the surface
    (and, with ``floor_z``, not below that floor: the bell cannot go under
    the floor the body stands on).

    Parameters
    ----------
    surface : the body (every face counts as an obstacle)
    faces : (k,) int64 face indices
    standoff_m : bell-to-surface distance, m (> room_m, or the face itself would be too close)
    room_m : the air needed around the axis, m (> 0)
    length_m : the stretch behind the standoff point, m (>= 0)
    caster : a ``RayCaster`` of ``surface`` to reuse
    back : along the back of each face instead (``-normal``)
    floor_z : height of a floor (z up) that is an obstacle too, m; None: no floor

    Returns
    -------
    (k,) bool

    Example
    -------
    >>> from autoseg_sim.geometry.primitives import plane
    >>> V, F = plane(1.0, 1.0, 0.1)                            # a 1 m plate at z = 0
    >>> V2 = V + [0.0, 0.0, 0.25]                              # a second plate 0.25 m above it
    >>> s = Surface(np.r_[V, V2], np.r_[F, F + len(V)])
    >>> ok = bell_room(s, np.arange(len(F)), 0.2, 0.1)        # the lower plate's faces, bell upwards
    >>> bool(ok.any())                                         # 0.05 m of air at the standoff: none
    False
    """
    faces = np.asarray(faces, dtype=np.int64).reshape(-1)
    if not 0.0 < room_m < standoff_m:
        raise InputError(f"bell room must be in (0, standoff {standoff_m:g} m), got {room_m:g} m")
    if not length_m >= 0.0:
        raise InputError(f"bell length must be >= 0 m, got {length_m:g} m")
    if len(faces) == 0:
        return np.zeros(0, dtype=bool)
    caster = RayCaster(surface) if caster is None else caster
    C = np.asarray(surface.face_centroids)[faces]
    N = np.asarray(surface.face_normals)[faces] * (-1.0 if back else 1.0)
    n_steps = max(1, int(math.ceil(length_m / (0.5 * room_m)))) if length_m > 0 else 0
    ok = np.ones(len(faces), dtype=bool)
    for t in standoff_m + np.linspace(0.0, length_m, n_steps + 1):
        todo = np.flatnonzero(ok)
        if len(todo) == 0:
            break
        X = C[todo] + t * N[todo]
        tight = caster.distance(X) < room_m
        if floor_z is not None:
            tight |= X[:, 2] < floor_z
        ok[todo[tight]] = False
    return ok


def paint_target(surface: Surface, mode: str = "visible", *, views: int = 96, distance_factor: float = 2.0,
                 two_sided: bool = False, max_view_angle_deg: float = 80.0, floor: bool = False,
                 gap_m: float = 1e-4, standoff_m: float | None = None, bell_room_m: float = 0.0,
                 bell_length_m: float = 0.25) -> PaintTarget:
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
    standoff_m : the bell's standoff, m (needed with ``bell_room_m``)
    bell_room_m : leave out the faces without this much room for the bell (``bell_room``; with ``floor``
        the floor is an obstacle too), m; 0 (the default here; the ``[paint_target]`` table's is 0.1): no test
    bell_length_m : see ``bell_room``

    Returns
    -------
    PaintTarget with ``report`` keys: mode, faces, target_faces, area_m2, target_area_m2,
    painted_area_fraction, views (those looked from), floor, bell_room_m, no_room_faces,
    no_room_area_m2.
    """
    if mode not in MODES:
        raise InputError(f"paint target mode must be one of {', '.join(MODES)}, got {mode!r}")
    if bell_room_m > 0 and standoff_m is None:
        raise InputError("paint target bell_room_m needs the standoff")
    m = surface.n_faces
    caster = None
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
    no_room = np.zeros(m, bool)
    if bell_room_m > 0:
        seen = np.flatnonzero(mask & (areas > 0))
        floor_z = float(surface.bounds[0, 2]) if floor and mode != "all" else None
        ok = bell_room(surface, seen, float(standoff_m), float(bell_room_m), float(bell_length_m), caster=caster,
                       floor_z=floor_z)
        if two_sided:  # the back may be the painted side
            ok[~ok] = bell_room(surface, seen[~ok], float(standoff_m), float(bell_room_m), float(bell_length_m),
                                caster=caster, back=True, floor_z=floor_z)
        no_room[seen[~ok]] = True
        mask &= ~no_room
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
        "bell_room_m": float(bell_room_m),
        "no_room_faces": int(no_room.sum()),
        "no_room_area_m2": float(areas[no_room].sum()),
    }
    mask.setflags(write=False)
    no_room.setflags(write=False)
    return PaintTarget(face_mask=mask, report=report, no_room=no_room)


def paint_target_from_config(surface: Surface, config: PaintTargetConfig, standoff_m: float) -> PaintTarget:
    """``paint_target`` with the options of a ``[paint_target]`` table and the bell's standoff (m,
    ``[spray] standoff_m``)."""
    if config.bell_room_m > 0 and not config.bell_room_m < standoff_m:
        raise InputError(f"[paint_target] bell_room_m must be smaller than [spray] standoff_m ({standoff_m:g} m), "
                         f"got {config.bell_room_m:g}")
    return paint_target(surface, config.mode, views=config.views, distance_factor=config.distance_factor,
                        two_sided=config.two_sided, max_view_angle_deg=config.max_view_angle_deg,
                        floor=config.floor, standoff_m=standoff_m, bell_room_m=config.bell_room_m,
                        bell_length_m=config.bell_length_m)
