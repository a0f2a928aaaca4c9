"""The raster baseline: parallel plane slices at the pass spacing, in the manner of ROS-Industrial noether.

No segmentation: the whole surface is cut by parallel planes perpendicular
to its longest bounding-box axis ``a`` (a plane slicer; the plane
normal is ``a``), spaced ``spacing_m`` apart along ``a`` and centred over the
surface's extent (``centred_levels``), and every connected piece of every
slice at least a quarter spacing long is a pass (polyline with interpolated vertex normals, its level the
plane's coordinate along ``a``).  Each connected component of the surface is
one "cell" for linking and reporting.  Plane sections of a curved surface
are not geodesics and their spacing *along the surface* grows where the
surface slopes away from the planes; that is what the baseline is there to
show next to the hierarchical planner.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 0.4, edge_length=0.05))        # longest axis: x
>>> r = raster_passes(s, spacing_m=0.3, sample_step_m=0.05)
>>> r.axis.tolist(), [round(p.level_m, 3) for p in r.passes]   # 4 planes x = const, centred
([1.0, 0.0, 0.0], [0.05, 0.35, 0.65, 0.95])
>>> [round(p.length_m, 6) for p in r.passes]
[0.4, 0.4, 0.4, 0.4]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from ..errors import InputError
from ..geometry.surface import Surface
from .offset_passes import Pass, PassExtractor, centred_levels, surface_normals


@dataclass(frozen=True)
class RasterPasses:
    """Passes of the plane slicer.

    passes : the slices' pieces, ``Pass.cell`` = surface component
    axis : (3,) unit plane normal (the longest bounding-box axis)
    levels : (k,) plane positions along ``axis``, metres
    component_of_vertex : (n,) surface component of each vertex
    """

    passes: tuple[Pass, ...]
    axis: np.ndarray
    levels: np.ndarray
    component_of_vertex: np.ndarray


def longest_axis(surface: Surface) -> np.ndarray:
    """(3,) unit vector of the longest bounding-box axis (x, y or z; ties go to the first)."""
    a = np.zeros(3)
    a[int(np.argmax(surface.extents))] = 1.0
    return a


def raster_passes(surface: Surface, spacing_m: float, sample_step_m: float, axis=None,
                  faces: np.ndarray | None = None) -> RasterPasses:
    """Slice ``surface`` by planes normal to ``axis`` (default: the longest bounding-box axis).

    ``faces`` : (m,) bool, the faces to slice (the paint target; None: every face).  The planes are
    centred over those faces' extent along the axis (still the whole body's longest axis), pieces
    of the slices lie on those faces only, and each pass's cell is the component of the whole
    surface it lies on.  The tool normals are the whole surface's fitted normals.
    """
    if faces is not None:
        faces = np.asarray(faces, dtype=bool)
        if faces.shape != (surface.n_faces,):
            raise InputError(f"faces must be a bool mask of the {surface.n_faces} faces, got {faces.shape}")
        if not faces.any():
            raise InputError("no face to slice")
        if faces.all():
            faces = None
    if not (spacing_m and spacing_m > 0):
        raise InputError(f"pass spacing must be > 0 m, got {spacing_m!r}")
    a = longest_axis(surface) if axis is None else np.asarray(axis, dtype=np.float64)
    if a.shape != (3,) or not np.linalg.norm(a) > 0:
        raise InputError("raster axis must be a non-zero 3-vector")
    a = a / np.linalg.norm(a)
    if faces is not None:
        return _target_raster(surface, spacing_m, sample_step_m, a, faces)
    g = surface.vertices @ a
    used = surface.referenced
    levels = centred_levels(float(g[used].min()), float(g[used].max()), spacing_m)
    ex = PassExtractor(surface, sample_step_m, min_length_m=0.25 * spacing_m, normals=surface_normals(surface))
    comp_v = np.zeros(surface.n_vertices, dtype=np.int64)
    for i in range(3):
        comp_v[surface.faces[:, i]] = surface.face_components
    tree = cKDTree(surface.vertices[used])
    used_idx = np.flatnonzero(used)
    out = []
    for L in levels:
        for p in ex.passes_at(g, float(L)):
            _, j = tree.query(p.points[len(p.points) // 2])
            out.append(p.with_cell(int(comp_v[used_idx[j]])))
    return RasterPasses(passes=tuple(out), axis=a, levels=levels, component_of_vertex=comp_v)


def _target_raster(surface: Surface, spacing_m: float, sample_step_m: float, a: np.ndarray,
                   faces: np.ndarray) -> RasterPasses:
    """``raster_passes`` restricted to ``faces`` (bool (m,)): the slices of their submesh."""
    sub = surface.submesh(faces)
    ts, vi = sub.surface, np.asarray(sub.vertex_index)
    g = ts.vertices @ a
    levels = centred_levels(float(g.min()), float(g.max()), spacing_m)
    ex = PassExtractor(ts, sample_step_m, min_length_m=0.25 * spacing_m, normals=surface_normals(surface)[vi])
    comp_v = np.zeros(surface.n_vertices, dtype=np.int64)
    for i in range(3):
        comp_v[surface.faces[:, i]] = surface.face_components
    comp_t = comp_v[vi]
    tree = cKDTree(ts.vertices)
    out = []
    for L in levels:
        for p in ex.passes_at(g, float(L)):
            _, j = tree.query(p.points[len(p.points) // 2])
            out.append(p.with_cell(int(comp_t[j])))
    return RasterPasses(passes=tuple(out), axis=a, levels=levels, component_of_vertex=comp_v)
