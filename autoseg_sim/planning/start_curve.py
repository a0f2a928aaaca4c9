"""The start curve of a cell: a geodesic halving the cell's integral of Gaussian curvature.

Paper, section V (after its reference [2]): the start curve is the geodesic
that splits the cell into two parts with equal integrals of Gaussian
curvature ``K``, so that the geodesic curvature of its offsets (which, by
Gauss-Bonnet, equals the integral of ``K`` between the curve and the offset)
grows as slowly as possible on both sides.  It runs along the cell's pass
direction, the direction of the level sets of its height function ``h``:

1. ``halving_level``: the level ``L`` of ``h`` with half of the cell's
   integral of ``K`` below it.  Each face contributes its integral of ``K``
   spread uniformly over its range of ``h``, so the split is resolved below
   the face size.  Which integral is halved (``curvature_weight``):
   ``"gaussian"`` (signed K, the paper's rule) when the cell's signed
   total is at least ``developable_tol_rad`` and at least a third of the
   total of ``|K|`` (star-smoothed to remove mesh-scale noise);
   ``"abs_gaussian"`` when positive and negative curvature nearly cancel;
   ``"area"`` on (nearly) developable cells, where any geodesic start curve
   gives straight offsets and halving the area centres it.
2. The middle (by arc length) of the longest piece of the level set
   ``h = L``, and the level set's tangent there.
3. A geodesic traced both ways from that point along that tangent until it
   leaves the cell (``potpourri3d.GeodesicTracer``), located on the mesh
   (``locate_polyline``) so that fast marching can start from it.

``face_integral_gaussian_curvature`` gives the integral of ``K`` per face
from angle defects (the discrete Gaussian curvature that satisfies
Gauss-Bonnet exactly).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import hemisphere
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*hemisphere(1.0, 0.08))
>>> K = face_gaussian_curvature(s)
>>> round(float((K * s.face_areas).sum() / (2 * np.pi)), 2)      # integral of K over a hemisphere
1.0
>>> sc = start_curve(s, s.vertices[:, 0], K)                      # pass direction: level sets of x
>>> sc.curvature_weight, abs(sc.level) < 0.01, round(sc.length_m / np.pi, 2)   # the meridian x = 0
('gaussian', True, 1.0)
>>> bool(np.abs(sc.curve.points[:, 0]).max() < 0.01)
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, StageError
from ..geometry.surface import Surface
from .geodesic_distance import SurfaceCurve, concatenate_curves, locate_polyline
from .isolines import IsolineExtractor

#: A cell whose total |integral of K| is below this (radians) counts as developable.
DEVELOPABLE_TOL_RAD = 0.01


def face_integral_gaussian_curvature(surface: Surface) -> np.ndarray:
    """(m,) integral of Gaussian curvature over each face, radians, from angle defects.

    The angle defect ``2 pi - sum of corner angles`` of an interior vertex
    (its integrated Gaussian curvature) is shared among its faces in
    proportion to their areas, so the face values sum exactly to the total
    angle defect (Gauss-Bonnet) and no division by a small vertex area
    amplifies mesh noise.  At a boundary vertex the angle defect is the
    boundary's turning, not curvature; its faces get the curvature density
    of the nearby interior instead (sum of interior defects over sum of
    interior areas, spreading inwards-out ring by ring).
    """
    F = surface.faces
    ang = surface.corner_angles
    A = surface.face_areas
    nV = surface.n_vertices
    total = np.zeros(nV)
    star = np.zeros(nV)  # sum of incident face areas
    for i in range(3):
        np.add.at(total, F[:, i], ang[:, i])
        np.add.at(star, F[:, i], A)
    interior = surface.referenced & ~surface.boundary_vertices & (star > 0)
    defect = np.where(interior, 2 * np.pi - total, 0.0)
    # curvature density for boundary vertices from interior neighbours (ratio of sums)
    adj = surface.vertex_adjacency.astype(np.float64)
    num = np.where(interior, defect, 0.0)
    den = np.where(interior, star / 3.0, 0.0)
    known = interior.copy()
    dens = np.zeros(nV)
    dens[interior] = num[interior] / np.maximum(den[interior], 1e-300)
    for _ in range(64):
        todo = surface.referenced & ~known
        if not todo.any():
            break
        sn, sd = adj @ num, adj @ den
        fill = todo & (sd > 0)
        if not fill.any():
            break
        dens[fill] = sn[fill] / sd[fill]
        num = np.where(fill, dens * star / 3.0, num)
        den = np.where(fill, star / 3.0, den)
        known = known | fill
    out = np.zeros(len(F))
    for i in range(3):
        v = F[:, i]
        share = np.divide(A, star[v], out=np.zeros_like(A), where=star[v] > 0)
        out += np.where(interior[v], defect[v] * share, dens[v] * A / 3.0)
    return out


def face_gaussian_curvature(surface: Surface) -> np.ndarray:
    """(m,) mean Gaussian curvature of each face, 1/m^2 (``face_integral_gaussian_curvature / face_areas``)."""
    A = surface.face_areas
    I = face_integral_gaussian_curvature(surface)
    return np.divide(I, A, out=np.zeros_like(I), where=A > 0)


def smoothed_face_density(surface: Surface, face_integral, rounds: int = 2) -> np.ndarray:
    """(m,) density (integral / area) averaged over vertex stars ``rounds`` times.

    Angle defects of an irregular mesh carry large mesh-scale noise of both
    signs that cancels over any patch (Gauss-Bonnet); averaging over stars
    removes it before absolute values are taken.
    """
    F = surface.faces
    A = surface.face_areas
    I = np.asarray(face_integral, dtype=np.float64)
    nV = surface.n_vertices
    for _ in range(max(0, int(rounds))):
        num = np.zeros(nV)
        den = np.zeros(nV)
        for i in range(3):
            np.add.at(num, F[:, i], I)
            np.add.at(den, F[:, i], A)
        dv = np.divide(num, den, out=np.zeros(nV), where=den > 0)
        I = dv[F].mean(axis=1) * A
    return np.divide(I, A, out=np.zeros_like(I), where=A > 0)


def choose_weights(surface: Surface, face_integral_K,
                   developable_tol_rad: float = DEVELOPABLE_TOL_RAD) -> tuple[np.ndarray, str]:
    """The per-face weights whose integral the start curve halves, and their name (module doc).

    Signed ``K`` when its total is at least ``developable_tol_rad`` (or at
    least a third of the total of the star-smoothed ``|K|``); the smoothed
    ``|K|`` when positive and negative curvature cancel; the face areas on
    (nearly) developable cells.
    """
    w = np.asarray(face_integral_K, dtype=np.float64)
    A = surface.face_areas
    tot = abs(float(w.sum()))
    tot_abs = float((np.abs(smoothed_face_density(surface, w)) * A).sum())
    if tot_abs < developable_tol_rad and tot < developable_tol_rad:
        return np.asarray(A, dtype=np.float64), "area"
    if tot >= max(developable_tol_rad, tot_abs / 3.0):
        return w, "gaussian"
    return np.abs(smoothed_face_density(surface, w)) * A, "abs_gaussian"


def halving_level(face_values_min, face_values_max, weights, iterations: int = 60) -> float:
    """The level ``L`` with half the total weight below it.

    Each face ``f`` spreads ``weights[f]`` uniformly over
    ``[face_values_min[f], face_values_max[f]]``.  Solved by bisection, so
    signed weights work too (some crossing of one half is returned).
    """
    lo_f = np.asarray(face_values_min, dtype=np.float64)
    hi_f = np.asarray(face_values_max, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    if len(w) == 0:
        raise InputError("halving level of an empty cell")
    half = 0.5 * float(w.sum())
    span = np.maximum(hi_f - lo_f, 1e-300)

    def below(L):
        return float((w * np.clip((L - lo_f) / span, 0.0, 1.0)).sum())

    a, b = float(lo_f.min()), float(hi_f.max())
    sa = below(a) - half
    if sa == 0:
        return a
    for _ in range(iterations):
        m = 0.5 * (a + b)
        sm = below(m) - half
        if sm == 0:
            return m
        if (sm > 0) == (sa > 0):
            a, sa = m, sm
        else:
            b = m
    return 0.5 * (a + b)


@dataclass(frozen=True)
class StartCurve:
    """A start curve and how it was found.

    curve : the geodesic, located on the cell mesh
    level : level of the height function it starts on
    origin : (3,) start point (middle of the level set), metres
    direction : (3,) unit tangent of the level set there
    curvature_weight : "gaussian", "abs_gaussian" or "area" (module doc)
    integral_K : integral of K over the cell, radians
    kind : "geodesic"; or "level_set" when the geodesic could not be followed across the mesh (the
        tracer left the faces it was walking on, as on the tiny or folded faces of real exports) and
        the halving level set itself is the start curve
    """

    curve: SurfaceCurve
    level: float
    origin: np.ndarray
    direction: np.ndarray
    curvature_weight: str
    integral_K: float
    kind: str = "geodesic"

    @property
    def length_m(self) -> float:
        return self.curve.length_m


def _trace(surface: Surface, tracer, face: int, bary: np.ndarray, direction: np.ndarray, length: float):
    pts = np.asarray(tracer.trace_geodesic_from_face(int(face), bary, direction * length), dtype=np.float64)
    if pts.ndim != 2 or len(pts) == 0:
        pts = (bary @ surface.vertices[surface.faces[face]])[None, :]
    return locate_polyline(surface, face, pts)


def start_curve(surface: Surface, height, face_K, *, tracer=None, extractor: IsolineExtractor | None = None,
                developable_tol_rad: float = DEVELOPABLE_TOL_RAD) -> StartCurve:
    """The geodesic start curve of a disk-like cell (module docstring).

    Parameters
    ----------
    surface : the cell, a Surface
    height : (n,) its height function (the pass direction is along its level sets)
    face_K : (m,) Gaussian curvature per face, 1/m^2
    tracer : a ``potpourri3d.GeodesicTracer`` of ``surface`` (built if None)
    extractor : an ``IsolineExtractor`` of ``surface`` (built if None)

    Raises
    ------
    InputError for a constant or badly sized height; StageError when no
    level set or geodesic can be found.
    """
    import potpourri3d as pp3d

    h = np.asarray(height, dtype=np.float64).reshape(-1)
    if h.shape != (surface.n_vertices,) or not np.all(np.isfinite(h)):
        raise InputError(f"height must be finite with one value per vertex ({surface.n_vertices})")
    K = np.asarray(face_K, dtype=np.float64).reshape(-1)
    if K.shape != (surface.n_faces,):
        raise InputError(f"face_K must have one value per face ({surface.n_faces})")
    hf = h[surface.faces]
    if float(hf.max() - hf.min()) <= 0:
        raise InputError("height function is constant on the cell: no pass direction")
    w, kind = choose_weights(surface, K * surface.face_areas, developable_tol_rad)
    L = halving_level(hf.min(axis=1), hf.max(axis=1), w)
    ex = extractor or IsolineExtractor(surface.vertices, surface.faces)
    lines = ex.extract(h, L)
    if not lines:
        raise StageError("path", f"no level set of the height at its curvature-halving level {L:.6g}")
    line = lines[0]
    P = line.points
    if line.closed:
        P = np.concatenate([P, P[:1]])
        faces = np.r_[line.faces, line.closing_face]
    else:
        faces = line.faces
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    if len(seg) == 0 or seg.sum() <= 0:
        raise StageError("path", "the level set of the start curve has zero length")
    s = np.concatenate([[0.0], np.cumsum(seg)])
    mid = 0.5 * s[-1]
    j = int(np.clip(np.searchsorted(s, mid, side="right") - 1, 0, len(seg) - 1))
    while seg[j] <= 0:
        j = (j + 1) % len(seg)
    a = (mid - s[j]) / seg[j] if seg[j] > 0 else 0.5
    a = float(np.clip(a, 0.05, 0.95))  # stay strictly inside the face
    origin = (1 - a) * P[j] + a * P[j + 1]
    d = (P[j + 1] - P[j]) / seg[j]
    f = int(faces[j])
    tri = surface.vertices[surface.faces[f]]
    M = np.stack([tri[1] - tri[0], tri[2] - tri[0]], axis=1)
    yz, *_ = np.linalg.lstsq(M, origin - tri[0], rcond=None)
    bary = np.array([1 - yz.sum(), yz[0], yz[1]])
    bary = np.clip(bary, 1e-9, None)
    bary = bary / bary.sum()
    tr = tracer if tracer is not None else pp3d.GeodesicTracer(np.ascontiguousarray(surface.vertices),
                                                                 np.ascontiguousarray(surface.faces))
    length = 4.0 * max(surface.diagonal, 1e-9)
    how = "geodesic"
    try:
        fwd = _trace(surface, tr, f, bary, d, length)
        bwd = _trace(surface, tr, f, bary, -d, length)
        curve = concatenate_curves([bwd.reversed(), fwd])
    except StageError as exc:
        # the geodesic could not be located on the mesh: the halving level set (already on the
        # mesh, along the pass direction) is the start curve instead
        try:
            curve = locate_polyline(surface, int(faces[0]), P)
        except StageError:
            raise exc from None
        how = "level_set"
    if len(curve) < 2:
        raise StageError("path", "the start curve geodesic has no length")
    return StartCurve(curve=curve, level=float(L), origin=origin, direction=d, curvature_weight=kind,
                      integral_K=float((K * surface.face_areas).sum()), kind=how)
