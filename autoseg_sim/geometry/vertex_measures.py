"""Per-vertex and per-corner measures of a triangle mesh, the one implementation of each: corner
angles summed per vertex, angle-weighted vertex normals, mixed Voronoi vertex and corner areas
(Meyer, Desbrun, Schroeder and Barr 2003, "Discrete differential-geometry operators for triangulated
2-manifolds") and the local edge length, in one blocked pass over the faces; and the vertex
adjacency, boundary-edge counts and Euler characteristic straight from the faces.

``Surface`` caches these (``vertex_areas``, ``vertex_normals``) and ``curvature`` uses them; this
module imports neither, so the geometry package has no import circle.

Kernels are pure functions of ``V (n, 3) float64`` (metres) and ``F (m, 3) int64``.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .soa import aos, cross, dot, soa, sub, take, unit

#: Faces per block of ``vertex_measures`` (temporaries of 512 kB stay in cache; speed only).
BLOCK = 1 << 16


def corner_areas_from(l2, area):
    """Mixed-Voronoi corner areas from squared opposite edge lengths l2[i] and face areas (lists of 1-D arrays)."""
    bc = [l2[i] * (l2[(i + 1) % 3] + l2[(i + 2) % 3] - l2[i]) for i in range(3)]
    obt = [b <= 0.0 for b in bc]  # corner i is obtuse (or right) when its circumcentre weight is <= 0
    any_obt = obt[0] | obt[1] | obt[2]
    s = bc[0] + bc[1] + bc[2]
    ok = (area > 0) & ~any_obt
    scale = np.divide(0.5 * area, s, out=np.zeros_like(area), where=ok & (s > 0))
    out = []
    for i in range(3):
        voronoi = scale * (bc[(i + 1) % 3] + bc[(i + 2) % 3])
        mixed = np.where(obt[i], 0.5 * area, 0.25 * area)
        out.append(np.where(any_obt & (area > 0), mixed, voronoi))
    return out


def corner_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Mixed-Voronoi area of each face corner (Meyer et al. 2003), m^2.

    The per-corner parts of ``Surface.vertex_areas``: summed over the faces
    around a vertex they give its mixed Voronoi area, and the three corners of
    a face add up to its area.

    Parameters
    ----------
    V : (n, 3) float64, metres;  F : (m, 3) int64

    Returns
    -------
    (m, 3) float64, m^2 (zero for degenerate faces).

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    >>> corner_areas(V, np.array([[0, 1, 2]])).tolist()
    [[0.25, 0.125, 0.125]]
    """
    Vs = soa(np.asarray(V, dtype=np.float64))
    F = np.asarray(F, dtype=np.int64)
    P = [take(Vs, F[:, i]) for i in range(3)]
    E = [sub(P[(i + 2) % 3], P[(i + 1) % 3]) for i in range(3)]
    l2 = [dot(e, e) for e in E]
    c = cross(E[0], E[1])
    area = 0.5 * np.sqrt(dot(c, c))
    return np.stack(corner_areas_from(l2, area), axis=1)


# --------------------------------------------------------------------------- normals by quadric fit
def _scatter_add(acc, idx, w):
    """acc[idx] += w for one block, summed over the block's index range only (cheap on coherent meshes)."""
    lo = int(idx.min())
    hi = int(idx.max()) + 1
    acc[lo:hi] += np.bincount(idx - lo, weights=w, minlength=hi - lo)


def vertex_measures(V: np.ndarray, F: np.ndarray, *, block: int = BLOCK):
    """Per-vertex sums over the face corners: angles, angle-weighted normal, mixed Voronoi area, edge length.

    One blocked pass over the faces.  The corner angle is
    ``arctan2(2 * face area, a . b)`` for the two edges ``a, b`` leaving the
    corner, so the three angles of a face sum to pi up to rounding (which is
    what makes the discrete Gauss-Bonnet theorem exact).  The results equal
    ``Surface.corner_angles`` summed per vertex, ``Surface.vertex_normals``
    and ``Surface.vertex_areas`` up to rounding, computed several times faster.

    Parameters
    ----------
    V : (n, 3) float64, metres;  F : (m, 3) int64
    block : int, faces per block (speed only)

    Returns
    -------
    angle_sum : (n,) radians, sum of the corner angles at each vertex
    normals : (n, 3) unit angle-weighted normals (zero where no face has area)
    area : (n,) m^2, mixed Voronoi area (Meyer et al. 2003)
    edge_length : (n,) metres, mean length of the edges of the faces around
        each vertex (an edge counted once per face; 0 at unreferenced vertices)

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], float)
    >>> a, n, A, h = vertex_measures(V, np.array([[0, 1, 2]]))
    >>> np.degrees(a).round(6).tolist(), n[0].tolist(), A.tolist()
    ([90.0, 45.0, 45.0], [0.0, 0.0, 1.0], [0.25, 0.125, 0.125])
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    nv, m = len(V), len(F)
    Vs = soa(V)
    ang_sum = np.zeros(nv)
    nacc = [np.zeros(nv) for _ in range(3)]
    area = np.zeros(nv)
    lsum = np.zeros(nv)
    lcnt = np.zeros(nv)
    for s0 in range(0, m, block):
        s1 = min(m, s0 + block)
        idx = [np.ascontiguousarray(F[s0:s1, i]) for i in range(3)]
        P = [take(Vs, i) for i in idx]
        E = [sub(P[2], P[1]), sub(P[0], P[2]), sub(P[1], P[0])]  # E[i] is opposite corner i
        nf, dbl = unit(cross(E[0], E[1]))
        l2 = [dot(e, e) for e in E]
        ln = [np.sqrt(x) for x in l2]
        # corner i: edges to the other corners are E[i+2] and -E[i+1]
        dots = [-dot(E[2], E[1]), -dot(E[0], E[2]), -dot(E[1], E[0])]
        ca = corner_areas_from(l2, 0.5 * dbl)
        for i in range(3):
            vi = idx[i]
            ang = np.arctan2(dbl, dots[i])
            _scatter_add(ang_sum, vi, ang)
            for c in range(3):
                _scatter_add(nacc[c], vi, ang * nf[c])
            _scatter_add(area, vi, ca[i])
            _scatter_add(lsum, vi, ln[(i + 1) % 3] + ln[(i + 2) % 3])
            _scatter_add(lcnt, vi, np.full(len(vi), 2.0))
    normals, _ = unit(tuple(nacc))
    edge_length = np.divide(lsum, lcnt, out=np.zeros(nv), where=lcnt > 0)
    return ang_sum, aos(normals), area, edge_length


def topology_from_faces(F: np.ndarray, nv: int):
    """Vertex adjacency (CSR 0/1, int32), boundary-edge count per vertex and V - E + F from the faces.

    Equal to ``Surface.vertex_adjacency``, the per-vertex count of
    ``Surface.boundary_edges`` and ``Surface.euler_characteristic`` (an edge
    with one face is a boundary edge; a face with a repeated index gives a
    self-edge, counted as Surface counts it), without a global sort.
    """
    m = len(F)
    i = F.ravel()
    j = np.roll(F, -1, axis=1).ravel()
    H = sp.csr_matrix((np.ones(3 * m, dtype=np.int32), (i, j)), shape=(nv, nv))
    S = (H + H.T).tocsr()
    S.sum_duplicates()
    rows = np.repeat(np.arange(nv), np.diff(S.indptr))
    diag = rows == S.indices
    # faces per edge: S_ij for i != j; a self-edge (a, a) of k faces has S_aa = 2 k
    faces_on_edge = np.where(diag, S.data // 2, S.data)
    bnd = faces_on_edge == 1
    nb = np.bincount(rows[bnd], minlength=nv) + np.bincount(rows[bnd & diag], minlength=nv)
    n_edges = int((S.nnz - diag.sum()) // 2 + diag.sum())
    used = np.zeros(nv, dtype=bool)
    used[i] = True
    chi = int(used.sum()) - n_edges + m
    A = S.copy()
    A.data[:] = 1
    return A, nb.astype(np.int64), chi
