"""Differential geometry of a triangle surface: principal curvatures, Gaussian curvature, Gauss-Bonnet.

``curvature(surface)`` returns a frozen :class:`Curvature` with per-vertex
principal curvatures and directions, Gaussian, mean and RMS curvature (the
paper's eq. 2), an umbilic/flat flag and the discrete Gauss-Bonnet terms.

Method
------
1. Vertex normals.  Angle-weighted normals (``Surface.vertex_normals``) are
   only first-order accurate on irregular meshes, and their error dominates
   a normal-variation curvature estimate (3.7 % RMS on a jittered torus,
   whatever the resolution).  They are refined by a least-squares
   quadric (degree-2 jet) fit ``z = a x + b y + c x^2 + d xy + e y^2`` of the
   2-ring of each vertex, in the tangent frame of the initial normal; the
   normal of the fitted graph at the vertex is second-order accurate (0.4 %
   on the same torus at 10k vertices, converging with resolution).  Where the
   fit is under-determined, badly conditioned, or leaves an RMS residual
   above ``max_fit_residual`` times the local edge length (a crease, a
   corner, a fillet narrower than the 2-ring), the angle-weighted normal is
   kept.  Pass ``normals=`` to use your own and skip this step.
2. Curvature tensor.  Rusinkiewicz (2004), "Estimating curvatures and their
   derivatives on triangle meshes": per face, the second fundamental form
   that best maps the three edge vectors to the differences of the vertex
   normals along them (least squares, 6 equations, 3 unknowns); each face
   tensor is re-expressed in the tangent frame of each of its corners
   (rotating the frame into the face plane) and averaged with weights equal
   to the corner's mixed-Voronoi area.  The 2x2 tensor per vertex is
   diagonalised in closed form.
3. Gaussian curvature from the angle defect, which satisfies Gauss-Bonnet
   exactly: ``sum(angle_defect) + sum(boundary_turning) = 2 pi chi``.

Everything is vectorised numpy on contiguous component arrays, processed in
blocks of 65 536 elements so that temporaries stay in cache (about 5 s of CPU
for a 1M-vertex surface; ``scripts/bench_geometry.py`` measures it).  The
per-vertex float sums (angles, angle-weighted normals, mixed Voronoi areas,
edge lengths) come from one pass of ``vertex_measures`` rather than from the
``Surface`` caches, which are several times slower to build and would make
the result depend on which caches already exist; the integer topology
(adjacency, boundary edges, Euler characteristic) is read from the
``Surface`` caches when present and otherwise built from the faces with
sparse matrices.

Sign convention
---------------
Principal curvatures are the eigenvalues of the Weingarten map ``dN`` (the
differential of the unit normal field, Rusinkiewicz's convention), where
``N`` is the vertex normal used (``normals``: the surface's vertex normal,
outward on a closed, outward-oriented surface).  A surface that bends away
from its normal (convex seen from the side the normal points to) has
positive curvature: a sphere with outward normals has ``k_max = k_min =
+1/r``; the inner equator of a torus has ``k_min < 0``.  Flipping the face
winding flips every sign and swaps ``k_max`` and ``k_min``.

Boundary vertices
-----------------
At a boundary vertex the tensor is averaged over a one-sided fan and the
normal fit is one-sided, so the estimate is less accurate; accuracy targets
are asserted on interior vertices.  The angle defect is not defined there;
its place in Gauss-Bonnet is taken by ``boundary_turning`` (the discrete
geodesic curvature of the boundary), and ``gaussian`` at boundary vertices
is ``k_max * k_min`` from the tensor instead of the angle defect.

Example
-------
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> c = curvature(Surface(*P.sphere(2.0, 0.2)))
>>> bool(np.allclose(c.k_max, 0.5, rtol=1e-3) and np.allclose(c.k_min, 0.5, rtol=1e-3))
True
>>> bool(abs(c.gauss_bonnet_residual) < 1e-9), bool(c.umbilic.all())
(True, True)
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from .soa import aos, cross, dot, scale, soa, sub, take, unit
from .vertex_measures import BLOCK as _BLOCK, _scatter_add, corner_areas, corner_areas_from, topology_from_faces, vertex_measures

# documented defaults of curvature()
UMBILIC_RTOL = 0.1
FLAT_TOL = 1e-4
MAX_FIT_RESIDUAL = 0.02
_PIVOT_TOL = 1e-6  # smallest LDL^T pivot of the Jacobi-scaled 5x5 fit matrix
_MIN_POINTS = 7  # least number of neighbours for the 5-parameter fit
_PI_LO = 1.2246467991473532e-16  # pi - math.pi


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _frames(N):
    """Orthonormal tangent frames (t1, t2) of unit normals N (SoA); t1 x t2 = N; x, y where N = 0."""
    ax = np.abs(N[0]), np.abs(N[1]), np.abs(N[2])
    # helper axis: the coordinate axis least aligned with n; t1 = normalize(helper x n)
    use_x = (ax[0] <= ax[1]) & (ax[0] <= ax[2])
    use_y = ~use_x & (ax[1] <= ax[2])
    use_z = ~use_x & ~use_y
    zero = np.zeros_like(N[0])
    # e_x x n = (0, -nz, ny); e_y x n = (nz, 0, -nx); e_z x n = (-ny, nx, 0)
    c = (np.where(use_y, N[2], np.where(use_z, -N[1], zero)),
         np.where(use_x, -N[2], np.where(use_z, N[0], zero)),
         np.where(use_x, N[1], np.where(use_y, -N[0], zero)))
    t1, ln = unit(c)
    t2 = cross(N, t1)
    bad = ln == 0
    if bad.any():
        t1[0][bad], t1[1][bad], t1[2][bad] = 1.0, 0.0, 0.0
        t2[0][bad], t2[1][bad], t2[2][bad] = 0.0, 1.0, 0.0
    return t1, t2


def tangent_frames(normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic orthonormal tangent frames ``(t1, t2)`` with ``t1 x t2 = n``.

    Parameters
    ----------
    normals : (n, 3) float64 unit vectors (a zero row gets the frame x, y).

    Returns
    -------
    t1, t2 : (n, 3) float64 unit vectors orthogonal to ``normals`` and each other.

    Example
    -------
    >>> t1, t2 = tangent_frames(np.array([[0.0, 0.0, 1.0]]))
    >>> np.cross(t1, t2).round(12).tolist()
    [[0.0, 0.0, 1.0]]
    """
    t1, t2 = _frames(soa(np.asarray(normals, dtype=np.float64).reshape(-1, 3)))
    return aos(t1), aos(t2)


def _ldl_solve5(M, r, cnt):
    """Solve batches of 5x5 normal equations ``M x = r`` (lists M[i][j], r[i] of 1-D arrays) by LDL^T.

    The system is Jacobi-scaled (unit diagonal) first; a system is ``ok`` when
    it has at least ``_MIN_POINTS`` points and every pivot exceeds
    ``_PIVOT_TOL``.  Returns (x as 5 arrays, 0 where not ok; ok (k,); x . r,
    which subtracted from sum z^2 gives the residual sum of squares).
    """
    d = [np.sqrt(np.maximum(M[i][i], 1e-300)) for i in range(5)]
    S = [[M[i][j] / (d[i] * d[j]) for j in range(5)] for i in range(5)]
    rs = [r[i] / d[i] for i in range(5)]
    L = [[None] * 5 for _ in range(5)]
    D = [None] * 5
    ok = (cnt >= _MIN_POINTS) & (M[0][0] > 0) & (M[1][1] > 0)
    for j in range(5):
        dj = S[j][j].copy()
        for p in range(j):
            dj -= L[j][p] * L[j][p] * D[p]
        ok &= dj > _PIVOT_TOL
        D[j] = np.where(ok, dj, 1.0)
        for i in range(j + 1, 5):
            lij = S[i][j].copy()
            for p in range(j):
                lij -= L[i][p] * L[j][p] * D[p]
            L[i][j] = lij / D[j]
    y = [None] * 5
    for i in range(5):
        yi = rs[i].copy()
        for p in range(i):
            yi -= L[i][p] * y[p]
        y[i] = yi
    x = [None] * 5
    for i in range(4, -1, -1):
        xi = y[i] / D[i]
        for p in range(i + 1, 5):
            xi -= L[p][i] * x[p]
        x[i] = xi
    xr = x[0] * rs[0] + x[1] * rs[1] + x[2] * rs[2] + x[3] * rs[3] + x[4] * rs[4]
    sol = [np.where(ok, x[i] / d[i], 0.0) for i in range(5)]
    return sol, ok, xr


def _fit_rows(Vs, N0, T1, T2, inv_h, start, stop, indptr, indices):
    """Quadric fit for the vertices start..stop-1 (their 2-ring in CSR ``indptr``/``indices``).

    Local coordinates are in units of the local length ``h`` (``inv_h = 1/h``).
    Returns (normals SoA, ok (k,), RMS residual (k,) in units of h, inf where not ok).
    """
    k = stop - start
    lo, hi = indptr[start], indptr[stop]
    cnt = np.diff(indptr[start:stop + 1])
    sl = slice(start, stop)
    dst = indices[lo:hi]
    p = hi - lo

    ih = inv_h[sl]
    vi = (Vs[0][sl], Vs[1][sl], Vs[2][sl])
    vj = take(Vs, dst)

    def local(X):
        # (V_j - V_i) . X_i / h_i, computed as V_j . (X_i / h_i) - V_i . (X_i / h_i)
        # (the vertices are centred on the surface, so the cancellation costs few digits)
        xs = (X[0][sl] * ih, X[1][sl] * ih, X[2][sl] * ih)
        return dot(vj, (np.repeat(xs[0], cnt), np.repeat(xs[1], cnt), np.repeat(xs[2], cnt))) \
            - np.repeat(dot(vi, xs), cnt)

    x, y, z = local(T1), local(T2), local(N0)
    W = np.empty((18, p))
    xx, xy, yy = np.multiply(x, x, out=W[0]), np.multiply(x, y, out=W[1]), np.multiply(y, y, out=W[2])
    np.multiply(xx, x, out=W[3])
    np.multiply(xx, y, out=W[4])
    np.multiply(yy, x, out=W[5])
    np.multiply(yy, y, out=W[6])
    np.multiply(xx, xx, out=W[7])
    np.multiply(xx, xy, out=W[8])
    np.multiply(xx, yy, out=W[9])
    np.multiply(xy, yy, out=W[10])
    np.multiply(yy, yy, out=W[11])
    np.multiply(x, z, out=W[12])
    np.multiply(y, z, out=W[13])
    np.multiply(xx, z, out=W[14])
    np.multiply(xy, z, out=W[15])
    np.multiply(yy, z, out=W[16])
    np.multiply(z, z, out=W[17])
    S = np.zeros((18, k))
    nonempty = cnt > 0
    if p:
        S[:, nonempty] = np.add.reduceat(W, (indptr[start:stop] - lo)[nonempty], axis=1)
    (s_xx, s_xy, s_yy, s_xxx, s_xxy, s_xyy, s_yyy,
     s_x4, s_x3y, s_x2y2, s_xy3, s_y4) = S[:12]
    r = list(S[12:17])
    zz = S[17]
    M = [
        [s_xx, s_xy, s_xxx, s_xxy, s_xyy],
        [s_xy, s_yy, s_xxy, s_xyy, s_yyy],
        [s_xxx, s_xxy, s_x4, s_x3y, s_x2y2],
        [s_xxy, s_xyy, s_x3y, s_x2y2, s_xy3],
        [s_xyy, s_yyy, s_x2y2, s_xy3, s_y4],
    ]
    sol, ok, xr = _ldl_solve5(M, r, cnt)
    resid = np.sqrt(np.maximum(zz - xr, 0.0) / np.maximum(cnt, 1))
    # the slopes (a, b) = sol[:2] are dimensionless: the graph's normal is n0 - a t1 - b t2
    a, b = sol[0], sol[1]
    n = (N0[0][sl] - a * T1[0][sl] - b * T2[0][sl],
         N0[1][sl] - a * T1[1][sl] - b * T2[1][sl],
         N0[2][sl] - a * T1[2][sl] - b * T2[2][sl])
    n, _ = unit(n)
    return n, ok, np.where(ok, resid, np.inf)


def _fit_normals(V, N0, A, h, max_residual, block_pairs=_BLOCK):
    nv = len(V)
    Vs = soa(V - 0.5 * (V.min(axis=0) + V.max(axis=0)))
    N0s = soa(N0)
    T1, T2 = _frames(N0s)
    inv_h = 1.0 / np.where(h > 0, h, 1.0)
    A = sp.csr_matrix(A, dtype=np.int32, copy=True)
    A.data[:] = 1
    A2 = (A @ A).tocsr()  # on a triangle mesh every 1-ring neighbour is also 2 steps away
    A2.setdiag(0)
    A2.eliminate_zeros()
    ip = A2.indptr.astype(np.int64)
    out = [np.empty(nv) for _ in range(3)]
    resid = np.empty(nv)
    okv = np.empty(nv, dtype=bool)
    start = 0
    while start < nv:
        stop = int(np.searchsorted(ip, ip[start] + block_pairs, side="right")) - 1
        stop = min(nv, max(stop, start + 1))
        n, ok, res = _fit_rows(Vs, N0s, T1, T2, inv_h, start, stop, ip, A2.indices)
        for c in range(3):
            out[c][start:stop] = n[c]
        okv[start:stop] = ok
        resid[start:stop] = res
        start = stop
    good0 = dot(N0s, N0s) > 0.25
    accept = okv & good0 & (resid <= max_residual)
    N = np.array(N0, dtype=np.float64, copy=True)
    N[accept] = aos(out)[accept]
    return N, resid


def _topology(surface):
    """(adjacency, boundary-edge count per vertex, chi), from the Surface's caches when they exist."""
    d = surface.__dict__
    if "vertex_adjacency" in d and "boundary_edges" in d and "euler_characteristic" in d:
        be = surface.boundary_edges
        nb = np.bincount(be.ravel(), minlength=surface.n_vertices) if len(be) else \
            np.zeros(surface.n_vertices, dtype=np.int64)
        return surface.vertex_adjacency, nb, int(surface.euler_characteristic)
    return topology_from_faces(surface.faces, surface.n_vertices)


def fitted_vertex_normals(V: np.ndarray, F: np.ndarray, normals: np.ndarray, *,
                          max_residual: float = MAX_FIT_RESIDUAL, adjacency=None,
                          return_residual: bool = False):
    """Vertex normals refined by a least-squares quadric fit of the 2-ring.

    In the tangent frame ``(t1, t2, n0)`` of the initial normal, ``z = a x +
    b y + c x^2 + d xy + e y^2`` is fitted to the vertex's 2-ring neighbours
    (coordinates relative to the vertex, scaled by the local edge length
    ``h`` of ``vertex_measures``); the fitted graph's normal at the vertex, ``n0 - a t1 - b
    t2`` normalised, is second-order accurate in the edge length where
    angle-weighted normals are only first-order on irregular meshes.

    The initial normal is kept where the fit is not trusted: fewer than 7
    neighbours, a badly conditioned system (an LDL^T pivot of the
    Jacobi-scaled normal matrix below 1e-6), or an RMS fit residual above
    ``max_residual * h`` (the neighbourhood is not a smooth height field over
    the initial tangent plane: a crease, a corner, a fillet narrower than the
    2-ring).

    Parameters
    ----------
    V : (n, 3) float64, metres;  F : (m, 3) int64
    normals : (n, 3) float64 initial unit normals (e.g. angle-weighted), which
        also fix the orientation.
    max_residual : float, default 0.02, fraction of the local edge length.
    adjacency : (n, n) scipy sparse 0/1 vertex adjacency, optional (built from
        ``F`` when not given; pass ``Surface.vertex_adjacency`` to reuse it).
    return_residual : bool, also return the (n,) relative RMS fit residual
        (``inf`` where no fit was possible).

    Returns
    -------
    (n, 3) float64 unit normals (new array; inputs untouched)
    [, (n,) float64 relative residual].

    Example
    -------
    >>> from autoseg_sim.geometry import primitives as P
    >>> from autoseg_sim.geometry.surface import Surface
    >>> s = Surface(*P.torus(2.0, 0.5, 0.1, jitter=0.2))
    >>> n = fitted_vertex_normals(s.vertices, s.faces, s.vertex_normals)
    >>> bool(np.all(np.einsum("ij,ij->i", n, s.vertex_normals) > 0.99))
    True
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    N0 = np.asarray(normals, dtype=np.float64)
    nv = len(V)
    if N0.shape != V.shape:
        raise InputError(f"normals have shape {N0.shape}, expected {V.shape}")
    A = topology_from_faces(F, nv)[0] if adjacency is None else adjacency
    h = vertex_measures(V, F)[3]
    N, resid = _fit_normals(V, N0, A, h, max_residual)
    return (N, resid) if return_residual else N


# --------------------------------------------------------------------------- curvature tensor
def curvature_tensor(V: np.ndarray, F: np.ndarray, normals: np.ndarray, *, weights: np.ndarray | None = None,
                     block: int = _BLOCK):
    """Per-vertex second fundamental form by Rusinkiewicz's per-face fit averaged to vertices.

    Parameters
    ----------
    V : (n, 3) float64, metres;  F : (m, 3) int64
    normals : (n, 3) float64 unit vertex normals (they fix the sign: the
        result is the Weingarten map dN, positive where the surface bends away
        from the normal).
    weights : (m, 3) float64, optional corner weights (default: mixed-Voronoi
        corner areas, as Rusinkiewicz).
    block : int, faces processed at once (speed only).

    Returns
    -------
    k_max, k_min : (n,) 1/m;  dir_max, dir_min : (n, 3) unit tangent vectors
    with ``dir_max x dir_min = normal``;  weight : (n,) summed corner weight
    (the mixed Voronoi vertex area by default; 0 where no valid face touches
    the vertex, and there the curvatures are 0).

    Example
    -------
    >>> from autoseg_sim.geometry import primitives as P
    >>> from autoseg_sim.geometry.surface import Surface
    >>> s = Surface(*P.cylinder(0.5, 1.0, 0.05))
    >>> k1, k2, d1, d2, w = curvature_tensor(s.vertices, s.faces, s.vertex_normals)
    >>> bool(abs(np.median(k1) - 2.0) < 0.05 and abs(np.median(k2)) < 0.05)
    True
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    N = np.asarray(normals, dtype=np.float64)
    nv, m = len(V), len(F)
    if weights is not None:
        weights = np.asarray(weights, dtype=np.float64)
        if weights.shape != F.shape:
            raise InputError(f"corner weights have shape {weights.shape}, expected {F.shape}")
    Vs, Ns = soa(V), soa(N)
    PU, PV = _frames(Ns)
    acc_u = np.zeros(nv)
    acc_uv = np.zeros(nv)
    acc_v = np.zeros(nv)
    wsum = np.zeros(nv)
    for s0 in range(0, m, block):
        s1 = min(m, s0 + block)
        idx = [np.ascontiguousarray(F[s0:s1, i]) for i in range(3)]
        P = [take(Vs, i) for i in idx]
        NV = [take(Ns, i) for i in idx]
        E = [sub(P[2], P[1]), sub(P[0], P[2]), sub(P[1], P[0])]  # E[j] = P[prev j] - P[next j]
        t, le = unit(E[0])
        nf, lnf = unit(cross(E[0], E[1]))
        b = cross(nf, t)
        w00 = w01 = w22 = m0 = m1 = m2 = 0.0
        l2 = []
        for j in range(3):
            u = dot(E[j], t)
            v = dot(E[j], b)
            l2.append(u * u + v * v)
            w00 = w00 + u * u
            w01 = w01 + u * v
            w22 = w22 + v * v
            dn = sub(NV[(j + 2) % 3], NV[(j + 1) % 3])
            dnu = dot(dn, t)
            dnv = dot(dn, b)
            m0 = m0 + dnu * u
            m1 = m1 + dnu * v + dnv * u
            m2 = m2 + dnv * v
        w11 = w00 + w22
        # symmetric 3x3 system [[w00, w01, 0], [w01, w11, w01], [0, w01, w22]] (ku, kuv, kv) = (m0, m1, m2)
        c00 = w11 * w22 - w01 * w01
        c01 = -(w01 * w22)
        c02 = w01 * w01
        c11 = w00 * w22
        c12 = -(w00 * w01)
        c22 = w00 * w11 - w01 * w01
        det = w00 * c00 + w01 * c01
        valid = (le > 0) & (lnf > 0) & (np.abs(det) > 1e-12 * (w00 + w22) ** 3)
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=valid)
        ku = (c00 * m0 + c01 * m1 + c02 * m2) * inv
        kuv = (c01 * m0 + c11 * m1 + c12 * m2) * inv
        kv = (c02 * m0 + c12 * m1 + c22 * m2) * inv
        if weights is None:
            W = corner_areas_from(l2, 0.5 * lnf)
        else:
            W = [weights[s0:s1, j] for j in range(3)]
        for j in range(3):
            vj = idx[j]
            pu, pv, pn = take(PU, vj), take(PV, vj), NV[j]
            # rotate the vertex frame (pu, pv) about pu x pv -> nf into the face plane
            # (Rusinkiewicz's rot_coord_sys), then take its coordinates in (t, b)
            ndot = dot(pn, nf)
            flip = ndot <= -1.0 + 1e-12
            q = np.divide(1.0, 1.0 + ndot, out=np.zeros_like(ndot), where=~flip)
            nt, nb = dot(pn, t) * q, dot(pn, b) * q
            un, vn = dot(pu, nf), dot(pv, nf)
            u1 = dot(pu, t) - nt * un
            v1 = dot(pu, b) - nb * un
            u2 = dot(pv, t) - nt * vn
            v2 = dot(pv, b) - nb * vn
            if flip.any():
                u1[flip], v1[flip] = -dot(pu, t)[flip], -dot(pu, b)[flip]
                u2[flip], v2[flip] = -dot(pv, t)[flip], -dot(pv, b)[flip]
            c1 = ku * u1 * u1 + 2.0 * kuv * u1 * v1 + kv * v1 * v1
            c12 = ku * u1 * u2 + kuv * (u1 * v2 + u2 * v1) + kv * v1 * v2
            c2 = ku * u2 * u2 + 2.0 * kuv * u2 * v2 + kv * v2 * v2
            wj = np.where(valid, W[j], 0.0)
            _scatter_add(acc_u, vj, wj * c1)
            _scatter_add(acc_uv, vj, wj * c12)
            _scatter_add(acc_v, vj, wj * c2)
            _scatter_add(wsum, vj, wj)
    has = wsum > 0
    a = np.divide(acc_u, wsum, out=np.zeros(nv), where=has)
    bb = np.divide(acc_uv, wsum, out=np.zeros(nv), where=has)
    c = np.divide(acc_v, wsum, out=np.zeros(nv), where=has)
    # closed-form eigen-decomposition of [[a, bb], [bb, c]]
    half = 0.5 * (a - c)
    rad = np.hypot(half, bb)
    mid = 0.5 * (a + c)
    k_max = mid + rad
    k_min = mid - rad
    theta = 0.5 * np.arctan2(bb, half)
    ct, st = np.cos(theta), np.sin(theta)
    dir_max = aos((ct * PU[0] + st * PV[0], ct * PU[1] + st * PV[1], ct * PU[2] + st * PV[2]))
    dir_min = aos((ct * PV[0] - st * PU[0], ct * PV[1] - st * PU[1], ct * PV[2] - st * PU[2]))
    return k_max, k_min, dir_max, dir_min, wsum


@dataclass(frozen=True)
class Curvature:
    """Per-vertex differential geometry of a surface (all arrays read-only).

    Fields
    ------
    k_max, k_min : (n,) 1/m, principal curvatures, ``k_max >= k_min``, signed
        with respect to ``normals`` (eigenvalues of dN: a sphere with outward
        normals has +1/r).
    dir_max, dir_min : (n, 3) unit principal directions, tangent (orthogonal
        to ``normals``) and orthogonal to each other; ``dir_max x dir_min =
        normals``.  Arbitrary (but orthonormal) where the vertex is umbilic;
        x and y at unreferenced vertices.
    normals : (n, 3) the unit vertex normals used (zero at unreferenced vertices).
    gaussian : (n,) 1/m^2, ``angle_defect / vertex_area`` at interior vertices
        (mixed Voronoi area); ``k_max * k_min`` at boundary vertices, where the
        angle defect is undefined; 0 at unreferenced vertices.  Its integral is
        exact (Gauss-Bonnet) but pointwise it is noisy on irregular meshes
        (22 % RMS on a jittered torus, against 1.8 % for ``gaussian_tensor``).
    angle_defect : (n,) radians, ``2 pi - sum of corner angles`` at interior
        vertices, 0 at boundary vertices.
    boundary_turning : (n,) radians, ``pi - sum of corner angles`` at a
        boundary vertex, 0 inside: the discrete geodesic curvature of the
        boundary.  In general ``(2 - b / 2) pi - sum`` at a vertex with ``b``
        boundary edges, so that a pinch vertex where two boundary loops touch
        (``b = 4``) still satisfies Gauss-Bonnet with ``chi = V - E + F``.
    mean : (n,) 1/m, ``(k_max + k_min) / 2``.
    rms : (n,) 1/m, ``sqrt((k_max^2 + k_min^2) / 2)`` (the paper's eq. 2).
    flat : (n,) bool, ``rms * local_edge_length <= flat_tol`` (radius of
        curvature beyond ``1 / flat_tol`` edge lengths).
    umbilic : (n,) bool, ``k_max - k_min <= umbilic_rtol * rms`` or ``flat``.
    boundary : (n,) bool, vertices on a boundary edge.
    local_edge_length : (n,) metres, mean length of the edges of the faces
        around each vertex (see ``vertex_measures``).
    faces : (m, 3) int64, the surface's faces (for the per-face helpers).
    euler_characteristic : int, V - E + F of the surface.
    gauss_bonnet_residual : float, radians,
        ``sum(angle_defect) + sum(boundary_turning) - 2 pi chi``.
    umbilic_rtol, flat_tol : float, the tolerances used.
    """

    k_max: np.ndarray
    k_min: np.ndarray
    dir_max: np.ndarray
    dir_min: np.ndarray
    normals: np.ndarray
    gaussian: np.ndarray
    angle_defect: np.ndarray
    boundary_turning: np.ndarray
    mean: np.ndarray
    rms: np.ndarray
    flat: np.ndarray
    umbilic: np.ndarray
    boundary: np.ndarray
    local_edge_length: np.ndarray
    faces: np.ndarray
    euler_characteristic: int
    gauss_bonnet_residual: float
    umbilic_rtol: float
    flat_tol: float

    @property
    def n_vertices(self) -> int:
        return int(self.k_max.shape[0])

    @property
    def gaussian_tensor(self) -> np.ndarray:
        """(n,) 1/m^2, ``k_max * k_min``: the pointwise-accurate Gaussian curvature (not exact in the integral)."""
        return self.k_max * self.k_min

    def face_mean(self, values) -> np.ndarray:
        """Per-face mean of a per-vertex field over the three corners.

        ``values`` (n,) or (n, k) -> (m,) or (m, k).

        Example
        -------
        >>> from autoseg_sim.geometry import primitives as P
        >>> from autoseg_sim.geometry.surface import Surface
        >>> c = curvature(Surface(*P.plane(1, 1, 0.5)))
        >>> c.face_mean(np.arange(9.0)).shape
        (8,)
        """
        x = np.asarray(values, dtype=np.float64)
        if x.shape[:1] != (self.n_vertices,):
            raise InputError(f"per-vertex values have shape {x.shape}, expected ({self.n_vertices}, ...)")
        return x[self.faces].mean(axis=1)

    def face_rms(self) -> np.ndarray:
        """(m,) 1/m, RMS curvature per face (mean of its corners' ``rms``)."""
        return self.face_mean(self.rms)

    def summary(self) -> dict:
        """Statistics for the surface report (plain floats and ints, JSON-ready).

        Percentiles are over referenced vertices; ``integral_gaussian`` is
        ``sum(angle_defect)`` (interior), ``total_curvature`` adds the boundary
        turning (equals ``2 pi chi``).
        """
        used = np.zeros(self.n_vertices, dtype=bool)
        used[self.faces.ravel()] = True

        def stats(a):
            a = a[used]
            if len(a) == 0:
                return {}
            q = np.percentile(a, [1, 5, 50, 95, 99])
            return {"min": float(a.min()), "p1": float(q[0]), "p5": float(q[1]), "median": float(q[2]),
                    "p95": float(q[3]), "p99": float(q[4]), "max": float(a.max()), "mean": float(a.mean())}

        ad = float(self.angle_defect.sum())
        bt = float(self.boundary_turning.sum())
        return {
            "n_vertices": int(used.sum()),
            "k_max": stats(self.k_max),
            "k_min": stats(self.k_min),
            "mean": stats(self.mean),
            "gaussian": stats(self.gaussian),
            "rms": stats(self.rms),
            "integral_gaussian": ad,
            "boundary_turning": bt,
            "total_curvature": ad + bt,
            "euler_characteristic": int(self.euler_characteristic),
            "gauss_bonnet_expected": 2 * math.pi * self.euler_characteristic,
            "gauss_bonnet_residual": float(self.gauss_bonnet_residual),
            "umbilic_fraction": float(self.umbilic[used].mean()) if used.any() else 0.0,
            "flat_fraction": float(self.flat[used].mean()) if used.any() else 0.0,
            "umbilic_rtol": float(self.umbilic_rtol),
            "flat_tol": float(self.flat_tol),
        }


def curvature(surface, *, normals=None, umbilic_rtol: float = UMBILIC_RTOL, flat_tol: float = FLAT_TOL,
              max_fit_residual: float = MAX_FIT_RESIDUAL) -> Curvature:
    """Principal curvatures, Gaussian curvature and Gauss-Bonnet terms of a surface.

    Parameters
    ----------
    surface : Surface
    normals : (n, 3) array_like, optional
        Vertex normals to use (normalised here; they fix the sign).  Default:
        the angle-weighted vertex normals (``Surface.vertex_normals``) refined by a quadric fit (see
        ``fitted_vertex_normals``).
    umbilic_rtol : float, default 0.1
        A vertex is umbilic where ``k_max - k_min <= umbilic_rtol * rms``.
    flat_tol : float, default 1e-4
        A vertex is flat (and so umbilic) where ``rms * local_edge_length <=
        flat_tol``, i.e. its radius of curvature exceeds 10 000 edge lengths.
    max_fit_residual : float, default 0.02
        Largest RMS residual of the normal-refining quadric fit, as a fraction
        of the local edge length, before the angle-weighted normal is kept
        instead.  Ignored with ``normals=``.

    Returns
    -------
    Curvature (see the class for fields, units and conventions).

    Raises
    ------
    InputError
        ``surface`` is not a Surface, or ``normals`` or a tolerance is invalid.

    Example
    -------
    >>> from autoseg_sim.geometry import primitives as P
    >>> from autoseg_sim.geometry.surface import Surface
    >>> c = curvature(Surface(*P.cylinder(0.25, 1.0, 0.05)))
    >>> inner = ~c.boundary
    >>> bool(np.allclose(c.k_max[inner], 4.0, rtol=1e-3)), bool(np.allclose(c.k_min[inner], 0.0, atol=0.03))
    (True, True)
    """
    if not all(hasattr(surface, a) for a in ("vertices", "faces", "referenced", "n_vertices")):
        raise InputError(f"curvature needs a Surface, got {type(surface).__name__}")
    for name, val in (("umbilic_rtol", umbilic_rtol), ("flat_tol", flat_tol), ("max_fit_residual", max_fit_residual)):
        if isinstance(val, bool) or not isinstance(val, numbers.Real) or not math.isfinite(val) or val < 0:
            raise InputError(f"{name} must be a finite number >= 0 (got {val!r})")

    V, F = surface.vertices, surface.faces
    n = surface.n_vertices
    used = surface.referenced
    # the float quantities are always computed here (one fast pass), so that the result does not
    # depend on which Surface caches happen to exist; integer topology is taken from the caches
    ang_sum, N0, area, h = vertex_measures(V, F)
    A, nb, chi = _topology(surface)
    if normals is None:
        N, _ = _fit_normals(V, N0, A, h, max_fit_residual)
    else:
        N = np.array(normals, dtype=np.float64, copy=True)
        if N.shape != (n, 3):
            raise InputError(f"normals have shape {N.shape}, expected ({n}, 3)")
        if not np.all(np.isfinite(N)):
            raise InputError("normals contain NaN or inf")
        ln = np.linalg.norm(N, axis=1)
        if np.any(ln[used] < 1e-12):
            raise InputError(f"{int((ln[used] < 1e-12).sum())} normals of referenced vertices are zero")
        N /= np.where(ln > 0, ln, 1.0)[:, None]
    N[~used] = 0.0

    k_max, k_min, dir_max, dir_min, _ = curvature_tensor(V, F, N)

    # Gauss-Bonnet terms
    boundary = nb > 0
    interior = used & ~boundary
    # math.pi is 1.2e-16 short of pi: add the remainder, or the residual drifts by -1.2e-16 per face
    angle_defect = np.where(interior, (2 * math.pi - ang_sum) + 2 * _PI_LO, 0.0)
    c_b = 2.0 - 0.5 * nb
    boundary_turning = np.where(boundary, (c_b * math.pi - ang_sum) + c_b * _PI_LO, 0.0)
    residual = float(angle_defect.sum() + boundary_turning.sum() - (2 * math.pi * chi + 2 * _PI_LO * chi))
    gaussian = np.divide(angle_defect, area, out=np.zeros(n), where=interior & (area > 0))
    gaussian = np.where(boundary, k_max * k_min, gaussian)

    mean = 0.5 * (k_max + k_min)
    rms = np.sqrt(0.5 * (k_max * k_max + k_min * k_min))
    flat = used & (rms * h <= flat_tol)
    umbilic = used & (((k_max - k_min) <= umbilic_rtol * rms) | flat)

    return Curvature(
        k_max=_ro(k_max), k_min=_ro(k_min), dir_max=_ro(dir_max), dir_min=_ro(dir_min), normals=_ro(N),
        gaussian=_ro(gaussian), angle_defect=_ro(angle_defect), boundary_turning=_ro(boundary_turning),
        mean=_ro(mean), rms=_ro(rms), flat=_ro(flat), umbilic=_ro(umbilic), boundary=_ro(boundary),
        local_edge_length=_ro(h), faces=surface.faces, euler_characteristic=int(chi),
        gauss_bonnet_residual=residual, umbilic_rtol=float(umbilic_rtol), flat_tol=float(flat_tol),
    )
