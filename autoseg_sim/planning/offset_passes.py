"""Passes: offsets of a start curve, i.e. level sets of the signed geodesic distance from it.

A pass is a polyline on the surface with a unit surface normal at each
point (interpolated linearly from the vertex normals along the mesh edge
each iso-line point lies on, then along the segment when resampled), its
level (the signed distance of the offset, metres), its length and its
*average geodesic curvature* (integral of the geodesic curvature divided by
the length, signed, 1/m; see ``geodesic_curvature``).

Pass levels.  ``centred_levels(lo, hi, spacing)`` gives the fewest levels
at exactly ``spacing`` whose half-spacing bands cover ``[lo, hi]``, centred
in it: ``n = ceil((hi - lo) / spacing)`` levels, the outer ones at most half
a spacing inside the ends.  Centring keeps the spacing exact everywhere
(no closer last pass) and puts the outer passes inside the cell.

Orientation.  Passes are stored in the iso-line orientation (higher
distance on the left, seen from the normal side): this is the *reference*
direction the tool frame is built from, whichever way a pass is painted.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 0.5, edge_length=0.05))
>>> centred_levels(0.0, 1.0, 0.3).round(3).tolist()
[0.05, 0.35, 0.65, 0.95]
>>> ps = PassExtractor(s, sample_step_m=0.02).passes(s.vertices[:, 0], [0.25, 0.5])
>>> [(round(p.level_m, 2), round(p.length_m, 6), abs(p.mean_geodesic_curvature_per_m) < 1e-9) for p in ps]
[(0.25, 0.5, True), (0.5, 0.5, True)]
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from .geodesic_curvature import mean_geodesic_curvature, polyline_length, resample_polyline
from .isolines import IsolineExtractor


@dataclass(frozen=True)
class Pass:
    """One pass.

    points : (k, 3) on the surface, metres (in painting order once planned)
    normals : (k, 3) unit surface normals at the points
    level_m : signed geodesic distance of the pass from its cell's start curve
        (raster: the slicing plane's coordinate), metres
    closed : a loop (first point not repeated)
    length_m : length, metres
    mean_geodesic_curvature_per_m : average geodesic curvature, 1/m, signed
        (positive turning left, seen from the normal side, in point order)
    cell : cell id (path stage, or surface component for the raster planner)
    fill : a gap-filling pass (a piece of level set covering a region the
        regular offsets leave outside their bands, see ``path_stage``) rather
        than a regular offset
    speed_factor : the pass is painted at this multiple of the planned speed
        (>= 1; see ``area_speed_factors``)
    reference_tangents : (k, 3) unit tangents in the reference orientation
        (for the tool frame; see the module docstring)
    flow : (k,) paint flow at each point relative to the nominal flow (None: 1 everywhere); the
        segment from point i to i + 1 sprays at the mean of its two ends (set along free edges,
        ``pass_modifiers.free_edges``)
    edge : a pass added beyond a free edge (``pass_modifiers.free_edges``), not a level set of the cell
    extension_m : (start, end) length by which the pass was extended past its cell's border at each
        end, spray on, metres
    speed_scale : (k,) the pass's speed at each point relative to its planned speed (the nominal
        speed times ``speed_factor``; None: 1 everywhere); the dwell (1 / speed) is linear between
        points, so segment i runs at the harmonic mean of its two ends (set by
        ``pass_modifiers.film_speeds``)
    """

    points: np.ndarray
    normals: np.ndarray
    level_m: float
    closed: bool
    length_m: float
    mean_geodesic_curvature_per_m: float
    cell: int = -1
    fill: bool = False
    reference_tangents: np.ndarray = field(default=None, repr=False)
    speed_factor: float = 1.0
    flow: np.ndarray | None = field(default=None, repr=False)
    edge: bool = False
    extension_m: tuple[float, float] = (0.0, 0.0)
    speed_scale: np.ndarray | None = field(default=None, repr=False)

    def with_cell(self, cell: int) -> "Pass":
        return replace(self, cell=int(cell))

    def reversed(self) -> "Pass":
        """The same pass painted the other way (curvature changes sign, reference tangents do not)."""
        def rev(a):
            return None if a is None else a[::-1].copy()

        return replace(self, points=self.points[::-1].copy(), normals=self.normals[::-1].copy(),
                       mean_geodesic_curvature_per_m=-self.mean_geodesic_curvature_per_m,
                       reference_tangents=rev(self.reference_tangents), flow=rev(self.flow),
                       extension_m=(self.extension_m[1], self.extension_m[0]), speed_scale=rev(self.speed_scale))

    def segment_flow(self) -> np.ndarray:
        """(k - 1,) relative flow of each segment (the mean of its ends; ones without ``flow``)."""
        k = len(self.points)
        if self.flow is None:
            return np.ones(max(k - 1, 0))
        f = np.asarray(self.flow, dtype=np.float64)
        return 0.5 * (f[:-1] + f[1:])

    def segment_speed_scale(self) -> np.ndarray:
        """(k - 1,) speed of each segment relative to the planned speed: the harmonic mean of its ends
        (the dwell is linear along the segment; ones without ``speed_scale``)."""
        k = len(self.points)
        if self.speed_scale is None:
            return np.ones(max(k - 1, 0))
        d = 1.0 / np.asarray(self.speed_scale, dtype=np.float64)
        return 2.0 / (d[:-1] + d[1:])

    def to_dict(self) -> dict:
        out = {"cell": self.cell, "length_m": self.length_m, "level_m": self.level_m, "closed": self.closed,
               "fill": self.fill, "edge": self.edge, "points": len(self.points), "speed_factor": self.speed_factor,
               "mean_geodesic_curvature_per_m": self.mean_geodesic_curvature_per_m,
               "extension_m": [float(self.extension_m[0]), float(self.extension_m[1])]}
        if self.flow is not None:
            out["flow_min"] = float(np.min(self.flow))
        if self.speed_scale is not None:
            out["speed_scale_min"] = float(np.min(self.speed_scale))
            out["speed_scale_max"] = float(np.max(self.speed_scale))
        return out


def centred_levels(lo: float, hi: float, spacing: float) -> np.ndarray:
    """The fewest levels at exactly ``spacing`` whose half-spacing bands cover ``[lo, hi]``, centred."""
    if not spacing > 0:
        raise InputError(f"pass spacing must be > 0, got {spacing!r}")
    lo, hi = float(lo), float(hi)
    if hi < lo:
        lo, hi = hi, lo
    n = max(1, int(math.ceil((hi - lo) / spacing - 1e-9)))
    c = 0.5 * (lo + hi)
    return c + (np.arange(n) - 0.5 * (n - 1)) * spacing


def reference_tangents(points: np.ndarray, normals: np.ndarray, closed: bool) -> np.ndarray:
    """(k, 3) unit tangents (central differences) projected onto each point's tangent plane."""
    P = np.asarray(points, dtype=np.float64)
    if len(P) < 2:
        return np.zeros_like(P)
    if closed:
        d = np.roll(P, -1, axis=0) - np.roll(P, 1, axis=0)
    else:
        d = np.gradient(P, axis=0)
    n = normals
    d = d - np.einsum("ij,ij->i", d, n)[:, None] * n
    ln = np.linalg.norm(d, axis=1, keepdims=True)
    return np.divide(d, ln, out=np.zeros_like(d), where=ln > 0)


def make_pass(points, normals, level_m: float, closed: bool, sample_step_m: float, curvature_step_m: float,
              fill: bool = False) -> Pass | None:
    """A ``Pass`` from a polyline on the surface with unit normals (None when it has no length)."""
    P = np.asarray(points, dtype=np.float64)
    N = np.asarray(normals, dtype=np.float64)
    keep = np.ones(len(P), dtype=bool)
    keep[1:] = np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-12
    P, N = P[keep], N[keep]
    if closed and len(P) > 2 and np.linalg.norm(P[0] - P[-1]) <= 1e-12:
        P, N = P[:-1], N[:-1]
    if len(P) < 2:
        return None
    kappa = mean_geodesic_curvature(P, N, closed=closed, step_m=curvature_step_m)
    Pr, Nr, _ = resample_polyline(P, N, sample_step_m, closed=closed)
    if len(Pr) < 2:
        return None
    return Pass(points=Pr, normals=Nr, level_m=float(level_m), closed=closed,
                length_m=polyline_length(P, closed), mean_geodesic_curvature_per_m=kappa, fill=fill,
                reference_tangents=reference_tangents(Pr, Nr, closed))


def surface_normals(surface: Surface) -> np.ndarray:
    """(n, 3) unit vertex normals for tool poses: the quadric-fit normals of
    ``geometry.curvature.fitted_vertex_normals`` (second-order accurate, also at boundary
    vertices, where angle-weighted normals lean by about half the edge angle)."""
    from ..geometry.curvature import fitted_vertex_normals

    return fitted_vertex_normals(surface.vertices, surface.faces, surface.vertex_normals)


def transfer_normals(points: np.ndarray, faces_of_points: np.ndarray, surface: Surface,
                     normals: np.ndarray) -> np.ndarray:
    """(k, 3) normals at ``points`` lying in faces ``faces_of_points`` of ``surface``, interpolated
    barycentrically from its vertex ``normals``."""
    F = surface.faces[np.asarray(faces_of_points, dtype=np.int64)]
    V = surface.vertices
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    v0, v1, v2 = b - a, c - a, np.asarray(points, dtype=np.float64) - a
    d00 = np.einsum("ij,ij->i", v0, v0)
    d01 = np.einsum("ij,ij->i", v0, v1)
    d11 = np.einsum("ij,ij->i", v1, v1)
    d20 = np.einsum("ij,ij->i", v2, v0)
    d21 = np.einsum("ij,ij->i", v2, v1)
    den = np.where(np.abs(d00 * d11 - d01 * d01) > 0, d00 * d11 - d01 * d01, 1.0)
    y = (d11 * d20 - d01 * d21) / den
    z = (d00 * d21 - d01 * d20) / den
    B = np.clip(np.stack([1 - y - z, y, z], axis=1), 0.0, None)
    B /= np.maximum(B.sum(axis=1, keepdims=True), 1e-300)
    N = np.einsum("ki,kij->kj", B, normals[F])
    return N / np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)


def band_radius(spacing_m: float, point_step_m: float) -> float:
    """Distance from a pass *point* within which a surface point is inside the pass's half-spacing band.

    Points along a pass are at most ``point_step_m`` apart, so a surface
    point within ``spacing / 2`` of the polyline is within
    ``sqrt((spacing / 2)^2 + (step / 2)^2)`` of one of its points.
    """
    return float(math.hypot(0.5 * spacing_m, 0.5 * point_step_m))


def covered_faces(surface: Surface, passes, spacing_m: float, point_step_m: float,
                  faces: np.ndarray | None = None) -> np.ndarray:
    """(m,) bool (or (len(faces),) for the given faces): face centroids inside the passes' half-spacing band.

    Straight-line distance to the nearest pass point, compared with
    ``band_radius``; on a curved surface the straight-line distance is
    slightly shorter than the geodesic one (relative error about
    ``(spacing k / 2)^2 / 6`` for normal curvature ``k``).
    """
    from scipy.spatial import cKDTree

    C = surface.face_centroids if faces is None else surface.face_centroids[np.asarray(faces)]
    pts = [p.points for p in passes if len(p.points)]
    if not pts:
        return np.zeros(len(C), dtype=bool)
    d, _ = cKDTree(np.concatenate(pts)).query(C)
    return d <= band_radius(spacing_m, point_step_m)


def area_speed_factors(surface: Surface, passes, spacing_m: float, max_factor: float,
                       faces: np.ndarray | None = None, outside_points: np.ndarray | None = None,
                       outside_areas: np.ndarray | None = None) -> np.ndarray:
    """(k,) speed factors that make each pass lay the paint of the area it is responsible for.

    At speed ``v`` a pass of length ``L`` lays the film of the plane raster
    over ``L x spacing``; the area it is responsible for is its share ``A``
    of the faces (``faces`` of ``surface``, default all) whose centroid is
    nearer to one of its points than to any other pass's (a discrete
    Voronoi split, straight-line distance).  Inside a raster of passes at
    the spacing ``A = L x spacing``; a pass closer than a spacing to its
    neighbour, to a cell edge or to another cell's outer pass (fill passes
    among regular ones, the outer pass of a cell whose width is no
    multiple of the spacing, a single pass along a strip narrower than a
    spacing) owns less, and painting it at ``L x spacing / A`` times the
    speed lays just that area's paint: the paint a cell receives then equals
    its area times the film, where a constant speed would lay up to twice
    it along those passes.  Factors are clipped to ``[1, max_factor]``
    (``max_factor`` = the robot's top speed over the planned speed).

    Beyond an opening of the body no other pass paints: a pass along it must
    keep its paint for the film to reach the edge.  ``outside_points`` (q, 3)
    with ``outside_areas`` (q,) m^2 sample the half-spacing strip beyond such
    edges (``free_edge_strip``); they count in the shares like faces, so a
    pass there is not sped up for the part of its band that falls off the
    body.

    Example
    -------
    >>> import numpy as np
    >>> from autoseg_sim.geometry.primitives import plane
    >>> from autoseg_sim.geometry.surface import Surface
    >>> s = Surface(*plane(1.0, 0.25, edge_length=0.01))   # 0.25 m wide: 3 passes 0.1 m apart
    >>> ps = PassExtractor(s, sample_step_m=0.02).passes(s.vertices[:, 1], [0.025, 0.125, 0.225])
    >>> area_speed_factors(s, ps, 0.1, max_factor=3.0).round(2).tolist()   # outer ones own 0.075 m
    [1.33, 1.0, 1.33]
    """
    from scipy.spatial import cKDTree

    if not spacing_m > 0:
        raise InputError(f"pass spacing must be > 0, got {spacing_m!r}")
    passes = list(passes)
    k = len(passes)
    if k == 0:
        return np.zeros(0)
    idx = np.arange(surface.n_faces) if faces is None else np.asarray(faces, dtype=np.int64)
    owner = np.concatenate([np.full(len(p.points), i, np.int64) for i, p in enumerate(passes)])
    tree = cKDTree(np.concatenate([p.points for p in passes]))
    _, j = tree.query(surface.face_centroids[idx])
    share = np.bincount(owner[j], weights=surface.face_areas[idx], minlength=k)
    if outside_points is not None and len(outside_points):
        # only beside a pass: a point nearest to an open pass's end lies beyond the end, outside
        # the band of length x spacing
        _, j = tree.query(np.asarray(outside_points, dtype=np.float64).reshape(-1, 3))
        ends = np.concatenate([beyond_cell_points(p) for p in passes])
        ok = ~ends[j]
        share += np.bincount(owner[j[ok]], weights=np.asarray(outside_areas, dtype=np.float64).reshape(-1)[ok],
                             minlength=k)
    # the length inside the cell: extensions past free edges (Pass.extension_m) own no area
    L = np.array([max(p.length_m - sum(p.extension_m), 0.0) for p in passes], dtype=np.float64)
    f = np.divide(L * spacing_m, share, out=np.full(k, np.inf), where=share > 0)
    return np.clip(f, 1.0, max(float(max_factor), 1.0))


def beyond_cell_points(p: Pass) -> np.ndarray:
    """(k,) bool: the points of an open pass that lie on its extensions past its cell's border
    (``Pass.extension_m``) or are its end points; all False for a closed pass.  A strip beyond a free
    edge is only beside a pass where its nearest pass point is none of these.

    >>> P = np.c_[np.linspace(-0.1, 1.0, 12), np.zeros(12), np.zeros(12)]
    >>> q = Pass(P, np.tile([0.0, 0, 1], (12, 1)), 0.0, False, 1.1, 0.0, extension_m=(0.1, 0.0))
    >>> np.flatnonzero(beyond_cell_points(q)).tolist()
    [0, 1, 11]
    """
    k = len(p.points)
    out = np.zeros(k, dtype=bool)
    if p.closed or k == 0:
        return out
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p.points, axis=0), axis=1))]
    e0, e1 = p.extension_m
    out |= s <= e0 + 1e-9
    out |= s >= s[-1] - e1 - 1e-9
    out[[0, k - 1]] = True
    return out


def free_boundary_edges(surface: Surface, body: Surface | None = None) -> np.ndarray:
    """Indices into ``surface.edges`` of its boundary edges lying on the boundary of ``body`` (the
    uncut surface ``surface`` is a piece of; default ``surface``: all its boundary edges), to within
    1e-6 of ``body``'s diagonal: the openings of the body, not the cuts between cells."""
    from scipy.spatial import cKDTree

    V = surface.vertices
    e = surface.edges
    free = np.flatnonzero(surface.edge_faces[:, 1] < 0)
    if body is None or len(free) == 0:
        return free
    bb = body.boundary_edges
    if len(bb) == 0:
        return free[:0]
    Q0, Q1 = body.vertices[bb[:, 0]], body.vertices[bb[:, 1]]
    mid = 0.5 * (V[e[free, 0]] + V[e[free, 1]])
    k = min(8, len(bb))
    _, j = cKDTree(0.5 * (Q0 + Q1)).query(mid, k=k)
    j = np.asarray(j).reshape(len(mid), k)
    a0, a1 = Q0[j], Q1[j]
    t = a1 - a0
    u = np.einsum("ikj,ikj->ik", mid[:, None, :] - a0, t) / np.maximum(np.einsum("ikj,ikj->ik", t, t), 1e-300)
    near = a0 + np.clip(u, 0.0, 1.0)[..., None] * t
    dist = np.linalg.norm(near - mid[:, None, :], axis=2).min(axis=1)
    return free[dist <= 1e-6 * max(body.diagonal, 1e-12)]


def free_edge_strip(surface: Surface, cell_labels: np.ndarray, width_m: float, body: Surface | None = None,
                    samples: int = 3):
    """Sample points of the strip of ``width_m`` beyond the free edges of a surface cut into cells.

    Free edges are the boundary edges of ``surface`` that lie on the
    boundary of ``body`` (the uncut surface the cells were cut from; default
    ``surface`` itself, all of whose boundary edges are then free): the
    openings of the body, not the cuts between cells.  Beyond each,
    ``samples`` points at ``(k + 1/2) width / samples`` along the outward
    conormal (in the plane of the edge's face).

    Returns ``(points (q, 3), areas (q,) m^2, cell (q,))``: each point stands
    for ``edge length x width / samples`` and belongs to the cell of the
    edge's face.

    Example
    -------
    >>> from autoseg_sim.geometry.primitives import plane
    >>> s = Surface(*plane(1.0, 0.5, edge_length=0.1))
    >>> P, a, c = free_edge_strip(s, np.zeros(s.n_faces, np.int64), 0.06)
    >>> round(float(a.sum()), 6), bool(P[:, 0].min() < 0 < 1 < P[:, 0].max())   # perimeter x width
    (0.18, True)
    """
    V = surface.vertices
    lab = np.asarray(cell_labels, dtype=np.int64)
    e = surface.edges
    ef = surface.edge_faces
    free = free_boundary_edges(surface, body)
    if len(free) == 0 or not width_m > 0:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64)
    f = ef[free, 0]
    A, B = V[e[free, 0]], V[e[free, 1]]
    F = surface.faces[f]
    third = V[F].sum(axis=1) - A - B  # the face's vertex off the edge
    t = B - A
    L = np.linalg.norm(t, axis=1)
    u = np.cross(t, surface.face_normals[f])
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    u *= np.where(np.einsum("ij,ij->i", u, third - A) > 0, -1.0, 1.0)[:, None]
    m = max(int(samples), 1)
    off = (np.arange(m) + 0.5) / m * float(width_m)
    mid = 0.5 * (A + B)
    P = (mid[:, None, :] + off[None, :, None] * u[:, None, :]).reshape(-1, 3)
    areas = np.repeat(L * float(width_m) / m, m)
    return P, areas, np.repeat(lab[f], m)


class PassExtractor:
    """Extract passes (level sets with normals and curvature) from fields on one surface.

    Parameters
    ----------
    surface : Surface the fields live on
    sample_step_m : spacing of the points along a pass, metres (> 0)
    curvature_step_m : resampling step for the average geodesic curvature;
        default ``max(sample_step_m, 3 x mean edge length)`` (filters
        mesh-scale zig-zag of iso-lines, see ``geodesic_curvature``)
    normals : (n, 3) vertex normals to use (default ``surface.vertex_normals``)
    min_length_m : level-set pieces shorter than this are not passes (default 0)
    """

    def __init__(self, surface: Surface, sample_step_m: float, curvature_step_m: float | None = None,
                 normals: np.ndarray | None = None, min_length_m: float = 0.0):
        if not sample_step_m > 0:
            raise InputError(f"sample step must be > 0, got {sample_step_m!r}")
        self.surface = surface
        self.sample_step_m = float(sample_step_m)
        self.curvature_step_m = float(curvature_step_m) if curvature_step_m else \
            max(self.sample_step_m, 3.0 * surface.mean_edge_length)
        self.normals = surface.vertex_normals if normals is None else np.asarray(normals, dtype=np.float64)
        self.extractor = IsolineExtractor(surface.vertices, surface.faces)
        self.min_length_m = float(min_length_m)

    def passes(self, values, levels) -> list[Pass]:
        """All passes of ``values`` at each level (several per level where the level set has pieces)."""
        out: list[Pass] = []
        for L in np.atleast_1d(np.asarray(levels, dtype=np.float64)):
            out.extend(self.passes_at(values, float(L)))
        return out

    def lines_at(self, values, level: float):
        """The iso-lines at ``level`` with their interpolated unit normals: list of (Isoline, (k, 3))."""
        out = []
        for line in self.extractor.extract(values, level):
            N = line.interpolate(self.normals)
            ln = np.linalg.norm(N, axis=1, keepdims=True)
            out.append((line, np.divide(N, ln, out=np.zeros_like(N), where=ln > 0)))
        return out

    def passes_at(self, values, level: float) -> list[Pass]:
        """The passes (one per iso-line piece) of ``values`` at ``level``."""
        out = []
        for line, N in self.lines_at(values, level):
            p = make_pass(line.points, N, level, bool(line.closed), self.sample_step_m, self.curvature_step_m)
            if p is not None and p.length_m >= self.min_length_m:
                out.append(p)
        return out
