"""Signed geodesic distance from a curve on a surface, by fast marching.

``CurveDistanceSolver`` wraps potpourri3d's ``MeshFastMarchingDistanceSolver``
(geometry-central's fast marching from a curve: measured against the analytic
distance on a 2-core machine, Python 3.11, it is 0.02-0.06 % off on average and
takes about 0.4 s for 100k vertices, where the heat method's factorisation is
far slower on large meshes).

Curves are ``SurfaceCurve`` objects: polylines whose points are located on
the mesh (at a vertex, on an edge with a parameter, or inside a face with
barycentric coordinates), consecutive points sharing a face.
``locate_polyline`` builds one from a polyline traced across the mesh (e.g.
by ``potpourri3d.GeodesicTracer``).

The sign: geometry-central's signed fast marching expects closed curves and
mislabels vertices near open ends, so the distance is marched unsigned and
the sign is found from the mesh itself: removing the edges the curve crosses
(and the vertices it passes through) splits the vertex graph into the
curve's two sides; each side component takes the side the curve's local
orientation gives its vertices next to the curve (positive on the left of
the curve, seen from the side the normals point to).  Where the curve does
not separate a component (it ends inside the surface), each vertex of that
component takes the side of its nearest curve point.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 0.5, edge_length=0.05))
>>> on = np.flatnonzero(np.isclose(s.vertices[:, 0], 0.5))
>>> on = on[np.argsort(s.vertices[on, 1])]                # runs along +y
>>> curve = SurfaceCurve.from_vertices(s.vertices, on)
>>> d = CurveDistanceSolver(s).signed_distance(curve)
>>> bool(np.allclose(d, 0.5 - s.vertices[:, 0], atol=1e-9))  # left of +y is -x
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..arrayops import row_norms
from ..errors import InputError, StageError
from ..geometry.surface import Surface

VERTEX, EDGE, FACE = 0, 1, 2
#: A trace point this close to an edge's end (in edge parameter) is taken as the vertex.
VERTEX_SNAP = 1e-6


@dataclass(frozen=True)
class SurfaceCurve:
    """A polyline located on a mesh.

    points : (k, 3) positions, metres
    kind : (k,) int8, VERTEX (0), EDGE (1) or FACE (2)
    element : (k, 3) int64: VERTEX -> (v, -1, -1); EDGE -> (a, b, -1) with
        a < b; FACE -> (f, -1, -1)
    param : (k, 3) float: EDGE -> (t, 0, 0), the point is (1-t) V[a] + t V[b];
        FACE -> barycentric coordinates; VERTEX -> zeros
    """

    points: np.ndarray
    kind: np.ndarray
    element: np.ndarray
    param: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    @property
    def length_m(self) -> float:
        if len(self.points) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())

    @classmethod
    def from_vertices(cls, vertices, vertex_ids) -> "SurfaceCurve":
        """A curve through mesh vertices (consecutive vertices should share a face)."""
        v = np.asarray(vertex_ids, dtype=np.int64).reshape(-1)
        V = np.asarray(vertices, dtype=np.float64)
        el = np.full((len(v), 3), -1, dtype=np.int64)
        el[:, 0] = v
        return cls(V[v].copy(), np.zeros(len(v), np.int8), el, np.zeros((len(v), 3)))

    def reversed(self) -> "SurfaceCurve":
        return SurfaceCurve(self.points[::-1].copy(), self.kind[::-1].copy(), self.element[::-1].copy(),
                            self.param[::-1].copy())

    def tangents(self) -> np.ndarray:
        """(k, 3) unit tangents by central differences (one-sided at the ends)."""
        P = self.points
        if len(P) < 2:
            return np.zeros_like(P)
        d = np.gradient(P, axis=0)
        n = np.linalg.norm(d, axis=1, keepdims=True)
        return np.divide(d, n, out=np.zeros_like(d), where=n > 0)


def _polyline_distance(X: np.ndarray, P: np.ndarray, chunk: int = 256) -> np.ndarray:
    """(k,) straight-line distance of points X (k, 3) to the polyline P (j, 3)."""
    A, B = P[:-1], P[1:]
    AB = B - A
    L2 = np.maximum(np.einsum("ij,ij->i", AB, AB), 1e-300)
    out = np.empty(len(X))
    for i in range(0, len(X), chunk):
        Xi = X[i:i + chunk]
        t = np.clip(np.einsum("kij,ij->ki", Xi[:, None, :] - A[None], AB) / L2[None], 0.0, 1.0)
        Q = A[None] + t[..., None] * AB[None]
        out[i:i + chunk] = np.linalg.norm(Xi[:, None, :] - Q, axis=-1).min(axis=1)
    return out


def refine_distance(vertices, faces, distance, fixed, *, max_updates_per_vertex: int = 500, tol: float = 1e-9,
                    ) -> tuple[np.ndarray, int]:
    """Lower a distance field to the fixed point of the planar-front eikonal update.

    Each vertex takes the smallest value any incident triangle gives it from
    its two other vertices: the planar front through them (``d(x) = n.x + k``,
    ``|n| = 1``) when its characteristic through the vertex crosses the
    opposite edge, else the value through one edge.  Fast marching makes the
    same updates but only from triangles whose other vertices were accepted
    first, and falls back to edge updates (over-estimates) when the front
    meets a vertex from outside those triangles; the fixed point of all
    updates is exact for a linear field on a flat mesh.  Values never
    increase; ``fixed`` vertices (sources) keep theirs.

    The fixed point is reached by label correction in order of distance (a
    heap, compiled with numba): vertices are popped in increasing order of
    their value, and each popped vertex re-evaluates the corners it is an
    input of; a corner's vertex lowered by more than ``tol`` (relative to the
    largest finite value) is queued again.  Every corner is so evaluated
    after the last change of both its inputs.  When the start field is
    already close (fast marching), most vertices are popped once or twice
    (2.4 times on average on focus's cells), so the cost is O(n log n).

    Parameters
    ----------
    vertices (n, 3), faces (m, 3), distance (n,) an upper bound (e.g. fast marching), metres;
    fixed (n,) bool; max_updates_per_vertex : a guard: at most this many heap pops per vertex
    on average (never reached in practice; the field is then returned as it is).

    Returns
    -------
    (refined distance (n,), heap pops used)

    Example
    -------
    >>> import numpy as np
    >>> from autoseg_sim.geometry.primitives import plane
    >>> V, F = plane(1.0, 1.0, edge_length=0.05)
    >>> fixed = np.isclose(V[:, 0], V[:, 0].min())           # the edge x = min
    >>> rough = 1.2 * (V[:, 0] - V[:, 0].min())               # an over-estimate
    >>> d, _ = refine_distance(V, F, rough, fixed)
    >>> bool(np.allclose(d, V[:, 0] - V[:, 0].min(), atol=1e-9))
    True
    """
    V = np.asarray(vertices, dtype=np.float64)
    F = np.asarray(faces, dtype=np.int64)
    d = np.array(distance, dtype=np.float64, copy=True)
    fixed = np.asarray(fixed, dtype=bool)
    n = len(d)
    if V.shape != (n, 3) or fixed.shape != (n,):
        raise InputError("refine_distance needs vertices (n, 3), distance (n,) and fixed (n,)")
    d[np.isnan(d)] = np.inf
    # per (face, corner): c the updated vertex, a and b the others
    c = F.reshape(-1)
    a = np.roll(F, -1, axis=1).reshape(-1)
    b = np.roll(F, -2, axis=1).reshape(-1)
    keep = ~fixed[c]
    c, a, b = c[keep], a[keep], b[keep]
    if len(c) == 0:
        return d, 0
    A, B, C = V[a], V[b], V[c]
    e = B - A
    L = row_norms(e)
    u = e / np.maximum(L, 1e-300)[:, None]
    w = C - A
    cx = np.einsum("ij,ij->i", w, u)
    cy = row_norms(w - cx[:, None] * u)
    lac = row_norms(w)
    lbc = row_norms(C - B)
    good = (L > 0) & (cy > 1e-12 * np.maximum(L, 1e-300))
    finite = np.isfinite(d)
    scale = float(np.abs(d[finite]).max()) if finite.any() else 1.0
    pops = _settle(d, a, b, c, L, cx, cy, lac, lbc, good, float(tol) * max(scale, 1e-300),
                   int(max_updates_per_vertex) * max(n, 1))
    return d, int(pops)


def _corner_update(d, a, b, L, cx, cy, lac, lbc, good):
    """Value one corner's triangle gives its vertex from the other two (planar front or one edge)."""
    da = d[a]
    db = d[b]
    edge = min(da + lac, db + lbc)
    if good and abs(db - da) <= L:
        nx = (db - da) / L
        nx = min(max(nx, -1.0), 1.0)
        ny = math.sqrt(max(1.0 - nx * nx, 0.0))
        if ny > 1e-12:
            xs = cx - cy * nx / ny
            plane = da + nx * cx + ny * cy
            if 0.0 <= xs <= L and math.isfinite(plane):
                return min(plane, edge)
    return edge


def _settle(d, a, b, c, L, cx, cy, lac, lbc, good, tol, max_pops):
    """Label correction in distance order (binary heap with lazy deletion); returns heap pops.

    When a vertex is popped, the corners it is an ``a`` or ``b`` of are re-evaluated: each
    corner is thus evaluated after the last change of both of its inputs.
    """
    n = len(d)
    m = len(c)
    # corners by input vertex (CSR)
    ptr = np.zeros(n + 1, np.int64)
    for k in range(m):
        ptr[a[k] + 1] += 1
        ptr[b[k] + 1] += 1
    for v in range(n):
        ptr[v + 1] += ptr[v]
    fill = ptr[:-1].copy()
    corners = np.empty(2 * m, np.int64)
    for k in range(m):
        corners[fill[a[k]]] = k
        fill[a[k]] += 1
        corners[fill[b[k]]] = k
        fill[b[k]] += 1
    cap = 2 * n + 16
    hv = np.empty(cap)
    hi = np.empty(cap, np.int64)
    size = 0
    for v in range(n):
        if math.isfinite(d[v]):
            hv[size] = d[v]
            hi[size] = v
            size += 1
    for k in range(size // 2 - 1, -1, -1):
        _sift_down(hv, hi, k, size)
    pops = 0
    while size > 0 and pops < max_pops:
        val = hv[0]
        u = hi[0]
        size -= 1
        if size > 0:
            hv[0] = hv[size]
            hi[0] = hi[size]
            _sift_down(hv, hi, 0, size)
        pops += 1
        if val > d[u]:
            continue  # stale entry
        for j in range(ptr[u], ptr[u + 1]):
            k = corners[j]
            v = c[k]
            x = _corner_update(d, a[k], b[k], L[k], cx[k], cy[k], lac[k], lbc[k], good[k])
            if x < d[v] - tol:
                d[v] = x
                if size == cap:
                    cap *= 2
                    hv2 = np.empty(cap)
                    hi2 = np.empty(cap, np.int64)
                    hv2[:size] = hv[:size]
                    hi2[:size] = hi[:size]
                    hv, hi = hv2, hi2
                hv[size] = x
                hi[size] = v
                size += 1
                _sift_up(hv, hi, size - 1)
    return pops


def _sift_up(hv, hi, k):
    """Move heap entry k up to its place (min-heap on ``hv``, payload ``hi``)."""
    val = hv[k]
    idx = hi[k]
    while k > 0:
        p = (k - 1) // 2
        if hv[p] <= val:
            break
        hv[k] = hv[p]
        hi[k] = hi[p]
        k = p
    hv[k] = val
    hi[k] = idx


def _sift_down(hv, hi, k, size):
    """Move heap entry k down to its place among the first ``size`` entries."""
    val = hv[k]
    idx = hi[k]
    while True:
        m = 2 * k + 1
        if m >= size:
            break
        if m + 1 < size and hv[m + 1] < hv[m]:
            m += 1
        if hv[m] >= val:
            break
        hv[k] = hv[m]
        hi[k] = hi[m]
        k = m
    hv[k] = val
    hi[k] = idx


_corner_update = numba.njit(cache=True, inline="always")(_corner_update)
_sift_down = numba.njit(cache=True)(_sift_down)
_sift_up = numba.njit(cache=True)(_sift_up)
_settle = numba.njit(cache=True)(_settle)


def concatenate_curves(parts: list[SurfaceCurve]) -> SurfaceCurve:
    """Join located curves end to end, dropping a repeated joint point."""
    parts = [p for p in parts if len(p)]
    if not parts:
        raise InputError("no curve points to join")
    P, K, E, T = [parts[0].points], [parts[0].kind], [parts[0].element], [parts[0].param]
    for p in parts[1:]:
        start = 1 if np.linalg.norm(p.points[0] - P[-1][-1]) < 1e-12 else 0
        P.append(p.points[start:])
        K.append(p.kind[start:])
        E.append(p.element[start:])
        T.append(p.param[start:])
    return SurfaceCurve(np.concatenate(P), np.concatenate(K), np.concatenate(E), np.concatenate(T))


def _bary(P: np.ndarray, tri: np.ndarray) -> tuple[np.ndarray, float]:
    """Barycentric coordinates of P projected on triangle tri (3, 3), and the distance to its plane."""
    a, b, c = tri
    v0, v1, v2 = b - a, c - a, P - a
    d00, d01, d11 = v0 @ v0, v0 @ v1, v1 @ v1
    d20, d21 = v2 @ v0, v2 @ v1
    den = d00 * d11 - d01 * d01
    if den <= 0:
        return np.array([1.0, 0.0, 0.0]), float("inf")
    y = (d11 * d20 - d01 * d21) / den
    z = (d00 * d21 - d01 * d20) / den
    bc = np.array([1 - y - z, y, z])
    proj = bc @ tri
    return bc, float(np.linalg.norm(P - proj))


def _score(P: np.ndarray, tri: np.ndarray) -> float:
    bc, dist = _bary(P, tri)
    scale = max(np.linalg.norm(tri[1] - tri[0]), np.linalg.norm(tri[2] - tri[0]), 1e-300)
    return dist / scale + max(0.0, -bc.min())


def locate_polyline(surface: Surface, start_face: int, points, tol: float = 1e-6) -> SurfaceCurve:
    """Locate a polyline that starts inside ``start_face`` and walks across the mesh.

    Each following point must lie on an edge (or at a vertex) of the face the
    walk is in, as the points of ``potpourri3d.GeodesicTracer`` do; the last
    point may lie inside a face.  ``tol`` is relative to the local edge
    length, with a floor of 1e-7 of the surface's bounding-box diagonal (the
    tracer's round-off on the tiny faces of real exports).

    Raises
    ------
    StageError when a point is not on the face the walk reached.
    """
    P = np.asarray(points, dtype=np.float64)
    V, F = surface.vertices, surface.faces
    E = surface.edges
    FE = surface.face_edges
    EF = surface.edge_faces
    VF = surface.vertex_faces
    f = int(start_face)
    kinds, elems, params, pts = [], [], [], []
    lo_b, hi_b = surface.bounds
    floor = 1e-7 * float(np.linalg.norm(np.asarray(hi_b) - np.asarray(lo_b)))

    def add(kind, el, par, p):
        kinds.append(kind)
        elems.append(el)
        params.append(par)
        pts.append(p)

    bc, _ = _bary(P[0], V[F[f]])
    bc = np.clip(bc, 0.0, None)
    bc = bc / bc.sum()
    add(*_face_point_element(F, f, bc), bc @ V[F[f]])
    i = 1
    n = len(P)
    while i < n:
        q = P[i]
        tri = V[F[f]]
        h = max(float(np.linalg.norm(tri[1] - tri[0])), float(np.linalg.norm(tri[2] - tri[1])), floor / tol, 1e-300)
        best = None
        for k in range(3):
            a, b = tri[k], tri[(k + 1) % 3]
            ab = b - a
            t = float(np.clip((q - a) @ ab / max(ab @ ab, 1e-300), 0.0, 1.0))
            d = float(np.linalg.norm(a + t * ab - q))
            if best is None or d < best[0]:
                best = (d, k, t)
        d, k, t = best
        if d > tol * h:
            bc, dist = _bary(q, tri)
            if bc.min() >= -tol and dist <= tol * h:  # inside the face: the end of the trace
                bc = np.clip(bc, 0.0, None)
                bc = bc / bc.sum()
                add(*_face_point_element(F, f, bc), bc @ tri)
                i += 1
                continue
            raise StageError("path", f"geodesic trace point {i} is not on face {f} (off by {d:.3g} m)")
        va, vb = int(F[f, k]), int(F[f, (k + 1) % 3])
        e = int(FE[f, k])
        end = t <= VERTEX_SNAP or t >= 1 - VERTEX_SNAP
        if end:
            v = va if t <= VERTEX_SNAP else vb
            add(VERTEX, (v, -1, -1), (0.0, 0.0, 0.0), V[v].copy())
            if i + 1 >= n:
                break
            cand = VF.indices[VF.indptr[v]:VF.indptr[v + 1]]
            cand = [int(c) for c in cand if c != f] or [f]
            nxt = P[i + 1]
            f = min(cand, key=lambda c: _score(nxt, V[F[c]]))
        else:
            lo, hi = (va, vb) if va < vb else (vb, va)
            tt = t if va < vb else 1.0 - t
            add(EDGE, (lo, hi, -1), (tt, 0.0, 0.0), q.copy())
            other = EF[e, 1] if EF[e, 0] == f else EF[e, 0]
            if other < 0:
                break  # left the surface
            f = int(other)
        i += 1
    return _simplify(SurfaceCurve(np.asarray(pts), np.asarray(kinds, np.int8), np.asarray(elems, np.int64),
                                  np.asarray(params, np.float64)))


def _face_point_element(F: np.ndarray, f: int, bc: np.ndarray):
    """A face point with (nearly) zero barycentric coordinates as the edge or vertex it lies on."""
    small = bc <= VERTEX_SNAP
    if small.sum() >= 2:
        v = int(F[f, int(np.argmax(bc))])
        return VERTEX, (v, -1, -1), (0.0, 0.0, 0.0)
    if small.sum() == 1:
        i = int(np.flatnonzero(small)[0])
        a, b = int(F[f, (i + 1) % 3]), int(F[f, (i + 2) % 3])
        wa, wb = bc[(i + 1) % 3], bc[(i + 2) % 3]
        t = wb / (wa + wb)
        if a > b:
            a, b, t = b, a, 1.0 - t
        return EDGE, (a, b, -1), (float(t), 0.0, 0.0)
    return FACE, (f, -1, -1), tuple(float(x) for x in bc)


def _simplify(c: SurfaceCurve) -> SurfaceCurve:
    """Drop repeated points, repeated vertices, and edge points between the two vertices of their
    own edge (a curve running along a mesh edge is given by its vertices)."""
    k = len(c)
    keep = np.ones(k, dtype=bool)
    for i in range(1, k):
        if c.kind[i] == VERTEX and c.kind[i - 1] == VERTEX and c.element[i, 0] == c.element[i - 1, 0]:
            keep[i] = False
    idx = np.flatnonzero(keep)
    c = SurfaceCurve(c.points[idx], c.kind[idx], c.element[idx], c.param[idx])
    k = len(c)
    keep = np.ones(k, dtype=bool)
    for i in range(1, k - 1):
        if c.kind[i] != EDGE:
            continue
        a, b = c.element[i, 0], c.element[i, 1]
        nb = [c.element[j, 0] for j in (i - 1, i + 1) if c.kind[j] == VERTEX]
        if len(nb) == 2 and set(nb) <= {a, b}:
            keep[i] = False
    idx = np.flatnonzero(keep)
    P = c.points[idx]
    keep2 = np.ones(len(idx), dtype=bool)
    keep2[1:] = np.linalg.norm(np.diff(P, axis=0), axis=1) > 1e-14
    idx = idx[keep2]
    return SurfaceCurve(c.points[idx], c.kind[idx], c.element[idx], c.param[idx])


def _curve_neighbours(curve: SurfaceCurve, adjacency) -> tuple[np.ndarray, np.ndarray]:
    """(curve point, vertex) pairs, (k,) int64 each: the two ends of an edge point's edge and the
    neighbours (``adjacency``, CSR) of a vertex point (face points have none).

    >>> import scipy.sparse as sp
    >>> adj = sp.csr_matrix(np.array([[0, 1, 1], [1, 0, 1], [1, 1, 0]]))
    >>> c = SurfaceCurve(np.zeros((2, 3)), np.array([VERTEX, EDGE], np.int8),
    ...                  np.array([[0, -1, -1], [1, 2, -1]]), np.zeros((2, 3)))
    >>> [a.tolist() for a in _curve_neighbours(c, adj)]
    [[1, 1, 0, 0], [1, 2, 1, 2]]
    """
    idx = np.flatnonzero(curve.kind != FACE)
    edge = curve.kind[idx] == EDGE
    el = curve.element[idx]
    on_v = el[~edge, 0]
    ptr = adjacency.indptr
    cnt = (ptr[on_v + 1] - ptr[on_v]).astype(np.int64)
    first = np.repeat(ptr[on_v].astype(np.int64) - (np.cumsum(cnt) - cnt), cnt)
    nbr = np.asarray(adjacency.indices, dtype=np.int64)[first + np.arange(int(cnt.sum()))]
    pts = np.concatenate([np.repeat(idx[edge], 2), np.repeat(idx[~edge], cnt)])
    cand = np.concatenate([el[edge, :2].reshape(-1), nbr])
    return pts, cand


def _dot_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(k,) row dot products of (k, 3) arrays, summed as ``np.dot`` sums two 3-vectors."""
    return (a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]) + a[:, 2] * b[:, 2]


class CurveDistanceSolver:
    """Geodesic distance from curves on one surface (fast marching; set up once, query many times).

    Parameters
    ----------
    surface : Surface (manifold triangle mesh)
    refine : lower the fast-marching result to the fixed point of the planar-front updates
        (``refine_distance``; default True)
    max_updates_per_vertex : guard of the refinement (heap pops per vertex on average)
    """

    def __init__(self, surface: Surface, refine: bool = True, max_updates_per_vertex: int = 500):
        import potpourri3d as pp3d

        self.refine = bool(refine)
        self.max_updates_per_vertex = int(max_updates_per_vertex)
        self.last_pops = 0

        if not surface.is_edge_manifold:
            raise InputError("geodesic distance needs an edge-manifold surface")
        self.surface = surface
        V = np.ascontiguousarray(surface.vertices)
        F = np.ascontiguousarray(surface.faces)
        self._fmm = pp3d.MeshFastMarchingDistanceSolver(V, F)
        self._gc_edges = None

    def _gc_edge(self, a: int, b: int) -> tuple[int, bool]:
        """geometry-central's id of the edge (a, b), a < b, and whether it runs from a.

        Its edge table (``potpourri3d.edges``) is built on the first call: only a curve given to
        fast marching as is (no near-field vertices, see ``unsigned_distance``) needs it, and the
        table costs as much as the solver itself (planning focus at 1.15M faces, cProfile: 3.2 s
        for the tables of 80 solvers, 2.9 s for the solvers)."""
        if self._gc_edges is None:
            import potpourri3d as pp3d

            V = np.ascontiguousarray(self.surface.vertices)
            F = np.ascontiguousarray(self.surface.faces)
            gc = np.asarray(pp3d.edges(V, F), dtype=np.int64)
            n = np.int64(self.surface.n_vertices)
            key = np.minimum(gc[:, 0], gc[:, 1]) * n + np.maximum(gc[:, 0], gc[:, 1])
            order = np.argsort(key)
            self._gc_edges = (key[order], order, gc[order, 0])
        gc_key, gc_id, gc_first = self._gc_edges
        key = np.int64(a) * np.int64(self.surface.n_vertices) + np.int64(b)
        j = int(np.searchsorted(gc_key, key))
        if j >= len(gc_key) or gc_key[j] != key:
            raise StageError("path", f"curve edge ({a}, {b}) is not an edge of the surface")
        return int(gc_id[j]), bool(gc_first[j] == a)

    def _points(self, curve: SurfaceCurve) -> list[tuple[int, list[float]]]:
        out = []
        for kind, el, par in zip(curve.kind.tolist(), curve.element.tolist(), curve.param.tolist()):
            if kind == VERTEX:
                out.append((int(el[0]), []))
            elif kind == EDGE:
                e, forward = self._gc_edge(el[0], el[1])
                out.append((e, [float(par[0] if forward else 1.0 - par[0])]))
            else:
                out.append((int(el[0]), [float(par[0]), float(par[1]), float(par[2])]))
        return out

    def end_extension_sources(self, curve: SurfaceCurve, reach_m: float | None = None):
        """Boundary vertices beyond the curve's ends and their distances to its extensions.

        Where the curve ends on the boundary, it is continued (virtually, off
        the surface) along its end tangent ``t``.  Each boundary vertex ``b``
        ahead of an end ``e`` (``(b - e) . t > 0``) within ``reach_m`` of it
        (default: half the surface's bounding diagonal) gets the distance
        ``|b - e| sin(theta) g(phi)``: the chord's component across the
        extension, with ``theta`` the angle between ``b - e`` and ``t``,
        turned from chord into arc by ``g(phi) = (phi / 2) / sin(phi / 2)``
        for the angle ``phi`` between the vertex normals at ``b`` and ``e``
        (exact in a plane and on a cylinder continued along a ruling).  A
        vertex ahead of both ends keeps the smaller distance.  Returns
        (vertex ids, distances).
        """
        s = self.surface
        if len(curve) < 2 or not len(s.boundary_edges):
            return np.zeros(0, np.int64), np.zeros(0)
        reach = float(reach_m) if reach_m is not None else 0.5 * s.diagonal
        bv = np.flatnonzero(s.boundary_vertices)
        Vb = s.vertices[bv]
        ids, sines = [], []
        P = curve.points
        for last in (True, False):
            if not self._on_boundary(curve, last):
                continue
            Q = P[::-1] if last else P  # Q[0] is the end, Q[1:] runs back into the curve
            end = Q[0]
            L = np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))
            j = int(min(np.searchsorted(L, 3.0 * s.mean_edge_length), len(L) - 1)) + 1
            t = end - Q[j]
            nt = np.linalg.norm(t)
            if nt <= 0:
                continue
            t = t / nt
            r = Vb - end
            rn = np.linalg.norm(r, axis=1)
            along = r @ t
            m = (along > 1e-9 * max(s.diagonal, 1e-300)) & (rn <= reach) & (rn > 0)
            sin = np.sqrt(np.maximum(1.0 - (along[m] / rn[m]) ** 2, 0.0))
            ne = self._normal_at(curve, last)
            phi = np.arccos(np.clip(s.vertex_normals[bv[m]] @ ne, -1.0, 1.0))
            half = 0.5 * phi
            g = np.divide(half, np.sin(half), out=np.ones_like(half), where=half > 1e-8)
            ids.append(bv[m])
            sines.append(rn[m] * sin * g)
        if not ids or sum(len(i) for i in ids) == 0:
            return np.zeros(0, np.int64), np.zeros(0)
        ids_a = np.concatenate(ids)
        s_a = np.concatenate(sines)
        order = np.lexsort((s_a, ids_a))
        ids_a, s_a = ids_a[order], s_a[order]
        first = np.r_[True, ids_a[1:] != ids_a[:-1]]
        return ids_a[first], s_a[first]

    def _normal_at(self, curve: SurfaceCurve, last: bool) -> np.ndarray:
        """Unit surface normal at the first or last curve point (interpolated)."""
        i = len(curve) - 1 if last else 0
        N = self.surface.vertex_normals
        k, el, par = curve.kind[i], curve.element[i], curve.param[i]
        if k == VERTEX:
            n = N[el[0]]
        elif k == EDGE:
            n = (1 - par[0]) * N[el[0]] + par[0] * N[el[1]]
        else:
            n = par @ N[self.surface.faces[el[0]]]
        return n / max(np.linalg.norm(n), 1e-300)

    def _near_vertices(self, curve: SurfaceCurve) -> np.ndarray:
        """Vertices of the faces incident to the curve's points."""
        s = self.surface
        VF = s.vertex_faces
        faces = []
        for kind, el in zip(curve.kind.tolist(), curve.element.tolist()):
            if kind == FACE:
                faces.append(np.array([el[0]]))
            elif kind == VERTEX:
                faces.append(VF.indices[VF.indptr[el[0]]:VF.indptr[el[0] + 1]])
            else:
                fa = VF.indices[VF.indptr[el[0]]:VF.indptr[el[0] + 1]]
                fb = VF.indices[VF.indptr[el[1]]:VF.indptr[el[1] + 1]]
                faces.append(np.intersect1d(fa, fb))
        if not faces:
            return np.zeros(0, np.int64)
        f = np.unique(np.concatenate(faces))
        return np.unique(s.faces[f].ravel())

    def _on_boundary(self, curve: SurfaceCurve, last: bool) -> bool:
        i = len(curve) - 1 if last else 0
        s = self.surface
        k, el = curve.kind[i], curve.element[i]
        if k == VERTEX:
            return bool(s.boundary_vertices[el[0]])
        if k == EDGE:
            return bool(s.boundary_vertices[el[0]] and s.boundary_vertices[el[1]])
        return False

    def unsigned_distance(self, curve: SurfaceCurve, extend_ends: bool = False) -> np.ndarray:
        """(n,) geodesic distance of every vertex from the curve, metres.

        ``extend_ends``: distance to the curve continued beyond its ends on
        the boundary (``end_extension_sources``).  With ``refine`` off and
        ``extend_ends`` on, only the extension is refined.
        """
        if len(curve) == 0:
            raise InputError("distance from an empty curve")
        # near field: the vertices of the faces the curve touches start at their exact (straight
        # line) distance to the polyline.  geometry-central's own initialisation from a curve is
        # off by up to a tenth of an edge length near it, in both directions, and fast marching
        # carries that error outwards; from these point sources fast marching only over-estimates,
        # which ``refine_distance`` then removes.
        near = self._near_vertices(curve)
        curves, dists = [], []
        if len(near) and len(curve) >= 2:
            dn = _polyline_distance(self.surface.vertices[near], curve.points)
            for v, x in zip(near.tolist(), dn.tolist()):
                curves.append([(int(v), [])])
                dists.append([float(x)])
        else:
            curves.append(self._points(curve))
            dists.append([0.0] * len(curves[0]))
        d = np.asarray(self._fmm.compute_distance(curves, dists, False), dtype=np.float64)
        d = np.where(np.isfinite(d), d, np.inf)
        fixed = np.zeros(self.surface.n_vertices, dtype=bool)
        fixed[near] = True
        fixed[curve.element[curve.kind == VERTEX, 0]] = True
        self.last_pops = 0
        ids = np.zeros(0, np.int64)
        if extend_ends:
            # boundary vertices ahead of an end take their distance to the extension and act as
            # fixed sources of the refinement (not of fast marching: geometry-central's fast
            # marching under-estimates next to boundary sources whose start values vary)
            ids, dd = self.end_extension_sources(curve)
            nearer = dd < d[ids]  # where the curve itself is nearer, the refinement decides
            ids, dd = ids[nearer], dd[nearer]
            d[ids] = dd
            fixed[ids] = True
        if self.refine or (extend_ends and len(ids)):
            d, self.last_pops = refine_distance(self.surface.vertices, self.surface.faces, d, fixed,
                                                      max_updates_per_vertex=self.max_updates_per_vertex)
        if not np.all(np.isfinite(d)):
            # vertices the front never reached (other components) are infinitely far
            d = np.where(np.isfinite(d), d, np.inf)
        return d

    def curve_sides(self, curve: SurfaceCurve) -> np.ndarray:
        """(n,) +1 left of the curve, -1 right, 0 on it (see the module docstring)."""
        s = self.surface
        V = s.vertices
        N = s.vertex_normals
        nV = s.n_vertices
        tang = curve.tangents()
        on_curve = np.zeros(nV, dtype=bool)
        on_curve[curve.element[curve.kind == VERTEX, 0]] = True
        E = s.edges
        # crossed edges
        ekey = E[:, 0] * np.int64(nV) + E[:, 1]
        em = curve.kind == EDGE
        ce = curve.element[em, :2]
        ckey = ce[:, 0] * np.int64(nV) + ce[:, 1]
        cut = np.isin(ekey, ckey) | on_curve[E[:, 0]] | on_curve[E[:, 1]]
        keep = ~cut
        A = sp.csr_matrix((np.ones(int(keep.sum())), (E[keep, 0], E[keep, 1])), shape=(nV, nV))
        ncomp, comp = connected_components(A, directed=False)
        # local votes from vertices next to the curve: both ends of an edge point's edge, the
        # neighbours of a vertex point; each votes for the side of the curve it lies on
        pts, cand = _curve_neighbours(curve, s.vertex_adjacency)
        off = ~on_curve[cand]
        pts, cand = pts[off], cand[off]
        side = _dot_rows(V[cand] - curve.points[pts], np.cross(N[cand], tang[pts]))
        votes_v, votes_s = cand[side != 0], side[side != 0]
        plus = np.bincount(comp[votes_v], weights=(votes_s > 0).astype(float), minlength=ncomp)
        minus = np.bincount(comp[votes_v], weights=(votes_s < 0).astype(float), minlength=ncomp)
        comp_sign = np.zeros(ncomp)
        clear = (plus + minus > 0) & (np.abs(plus - minus) >= 0.8 * (plus + minus))
        comp_sign[clear] = np.sign(plus - minus)[clear]
        sign = comp_sign[comp]
        sign[on_curve] = 0.0
        todo = (sign == 0) & ~on_curve
        if todo.any():
            sign[todo] = self._nearest_side(curve, np.flatnonzero(todo))
        return sign

    def _nearest_side(self, curve: SurfaceCurve, verts: np.ndarray) -> np.ndarray:
        s = self.surface
        P = curve.points
        if len(P) < 2:
            return np.ones(len(verts))
        # densify so the nearest sample is close to the nearest curve point
        h = max(s.mean_edge_length * 0.25, 1e-9)
        seg = np.diff(P, axis=0)
        L = np.linalg.norm(seg, axis=1)
        reps = np.maximum(1, np.ceil(L / h).astype(int))
        idx = np.repeat(np.arange(len(seg)), reps)
        frac = np.concatenate([np.arange(r) / r for r in reps])
        S = P[idx] + frac[:, None] * seg[idx]
        T = seg[idx] / np.maximum(L[idx], 1e-300)[:, None]
        _, j = cKDTree(S).query(s.vertices[verts])
        side = np.einsum("ij,ij->i", s.vertices[verts] - S[j], np.cross(s.vertex_normals[verts], T[j]))
        return np.where(side >= 0, 1.0, -1.0)

    def boundary_distance(self) -> np.ndarray:
        """(n,) geodesic distance of every vertex from the surface's boundary, metres (inf without one)."""
        s = self.surface
        bv = np.flatnonzero(s.boundary_vertices)
        if len(bv) == 0:
            return np.full(s.n_vertices, np.inf)
        d = np.asarray(self._fmm.compute_distance([[(int(v), [])] for v in bv], [], False), dtype=np.float64)
        d = np.where(np.isfinite(d), d, np.inf)
        fixed = s.boundary_vertices.copy()
        d[fixed] = 0.0
        d, self.last_pops = refine_distance(s.vertices, s.faces, d, fixed, max_updates_per_vertex=self.max_updates_per_vertex)
        return d

    def signed_distance(self, curve: SurfaceCurve, extend_ends: bool = False) -> np.ndarray:
        """(n,) signed geodesic distance, metres: positive left of the curve (normal side up).

        ``extend_ends``: see ``unsigned_distance``.
        """
        d = self.unsigned_distance(curve, extend_ends)
        sgn = self.curve_sides(curve)
        out = d * sgn
        out[sgn == 0] = 0.0
        return out


def signed_geodesic_distance(surface: Surface, curve: SurfaceCurve) -> np.ndarray:
    """One-off ``CurveDistanceSolver(surface).signed_distance(curve)``."""
    return CurveDistanceSolver(surface).signed_distance(curve)
