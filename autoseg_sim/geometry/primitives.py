"""Analytic test surfaces (sphere, hemisphere, cylinder, torus, plane) as ``(V, F)`` arrays, and a bump.

Pure functions: each returns new arrays ``V (n, 3) float64`` (metres) and
``F (m, 3) int64`` with outward (or +z) facing winding, sized by a target
``edge_length`` in metres.  Used by the tests (analytic ground truth) and by
the scene generators.  :func:`bump` displaces the vertices of a flat face of
any of them (or of a scene's mesh) by a smooth cosine-squared bump.

Example
-------
>>> V, F = plane(1.0, 0.5, edge_length=0.1)
>>> V.shape, F.shape
((66, 3), (100, 3))
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np


def parametric_grid(
    func: Callable[[np.ndarray, np.ndarray], np.ndarray],
    nu: int,
    nv: int,
    u_range: tuple[float, float] = (0.0, 1.0),
    v_range: tuple[float, float] = (0.0, 1.0),
    periodic_u: bool = False,
    periodic_v: bool = False,
    jitter: float = 0.0,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """Triangulate ``func(u, v) -> (k, 3)`` on an ``nu x nv`` grid of cells.

    ``jitter`` moves each interior parameter sample by up to that fraction of
    a cell (seeded), so that meshes are not perfectly regular.  Diagonals
    alternate to avoid a directional bias.  Winding: counter-clockwise in
    (u, v), so the normal is along d/du x d/dv.
    """
    nu_p = nu if periodic_u else nu + 1
    nv_p = nv if periodic_v else nv + 1
    du = (u_range[1] - u_range[0]) / nu
    dv = (v_range[1] - v_range[0]) / nv
    iu, iv = np.meshgrid(np.arange(nu_p), np.arange(nv_p), indexing="ij")
    u = u_range[0] + iu * du
    v = v_range[0] + iv * dv
    if jitter > 0:
        rng = np.random.default_rng(seed)
        ju = rng.uniform(-jitter, jitter, u.shape) * du
        jv = rng.uniform(-jitter, jitter, v.shape) * dv
        if not periodic_u:
            ju[[0, -1], :] = 0.0
        if not periodic_v:
            jv[:, [0, -1]] = 0.0
        u = u + ju
        v = v + jv
    V = np.asarray(func(u.ravel(), v.ravel()), dtype=np.float64).reshape(-1, 3)

    def idx(i, j):
        return (i % nu_p) * nv_p + (j % nv_p)

    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    i, j = i.ravel(), j.ravel()
    a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
    flip = ((i + j) % 2) == 0
    t1 = np.where(flip[:, None], np.stack([a, b, c], 1), np.stack([a, b, d], 1))
    t2 = np.where(flip[:, None], np.stack([a, c, d], 1), np.stack([b, c, d], 1))
    F = np.concatenate([t1, t2]).astype(np.int64)
    return V, F


def _count(length: float, edge_length: float, minimum: int = 1) -> int:
    if not edge_length > 0:
        raise ValueError("edge_length must be > 0")
    return max(minimum, int(math.ceil(length / edge_length)))


def plane(width: float, height: float, edge_length: float, jitter: float = 0.0, seed: int = 0):
    """Rectangle ``[0, width] x [0, height]`` in z = 0, normal +z."""
    nu, nv = _count(width, edge_length), _count(height, edge_length)
    return parametric_grid(lambda u, v: np.stack([u, v, np.zeros_like(u)], 1), nu, nv,
                           (0, width), (0, height), jitter=jitter, seed=seed)


def cylinder(radius: float, length: float, edge_length: float, angle: float = 2 * math.pi,
             jitter: float = 0.0, seed: int = 0):
    """Open cylinder (or a panel of it when ``angle < 2 pi``) about the z axis, from z = 0 to ``length``; normal outward."""
    periodic = angle >= 2 * math.pi - 1e-12
    nu = _count(radius * angle, edge_length, 3)
    nv = _count(length, edge_length)
    f = lambda u, v: np.stack([radius * np.cos(u), radius * np.sin(u), v], 1)  # noqa: E731
    return parametric_grid(f, nu, nv, (0, angle), (0, length), periodic_u=periodic, jitter=jitter, seed=seed)


def torus(R: float, r: float, edge_length: float, jitter: float = 0.0, seed: int = 0):
    """Torus about the z axis with tube radius ``r``: x = (R + r cos v) cos u, ...; normal outward.

    Principal curvatures: 1/r across the tube and cos v / (R + r cos v) around it.
    """
    nu = _count(2 * math.pi * (R + r), edge_length, 3)
    nv = _count(2 * math.pi * r, edge_length, 3)

    def f(u, v):
        return np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], 1)

    return parametric_grid(f, nu, nv, (0, 2 * math.pi), (0, 2 * math.pi), True, True, jitter, seed)


def sphere(radius: float, edge_length: float):
    """Closed sphere centred at the origin (subdivided icosahedron), normal outward."""
    import trimesh

    # icosphere edge length ~ 1.05 * radius / 2^s
    s = max(0, int(math.ceil(math.log2(max(1.0, 1.05 * radius / edge_length)))))
    m = trimesh.creation.icosphere(subdivisions=min(s, 9), radius=radius)
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces, dtype=np.int64)


def hemisphere(radius: float, edge_length: float, jitter: float = 0.0, seed: int = 0):
    """Upper hemisphere z >= 0 of a sphere centred at the origin, normal outward.

    Built from rings of constant polar angle, each with as many vertices as
    its circumference needs, stitched into strips and closed by a fan at
    the pole, so triangles stay close to equilateral up to the rim.
    """
    n = _count(math.pi * radius / 2, edge_length, 2)  # rings from pole to rim
    verts = [np.array([[0.0, 0.0, radius]])]
    faces = []
    count = 1
    rings = []
    for k in range(1, n + 1):
        theta = (math.pi / 2) * k / n
        m = max(6, int(round(2 * math.pi * radius * math.sin(theta) / edge_length)))
        phi = np.arange(m) * 2 * math.pi / m + (0.5 * 2 * math.pi / m if k % 2 else 0.0)
        ring = np.stack([radius * math.sin(theta) * np.cos(phi), radius * math.sin(theta) * np.sin(phi),
                         np.full(m, radius * math.cos(theta))], 1)
        verts.append(ring)
        rings.append((count, m, phi))
        count += m
    # pole fan
    s0, m0, _ = rings[0]
    for i in range(m0):
        faces.append([0, s0 + i, s0 + (i + 1) % m0])
    # stitch consecutive rings by merging their angles
    for (sa, ma, pa), (sb, mb, pb) in zip(rings[:-1], rings[1:]):
        ia = ib = 0
        while ia < ma or ib < mb:
            a0, a1 = sa + ia % ma, sa + (ia + 1) % ma
            b0, b1 = sb + ib % mb, sb + (ib + 1) % mb
            ang_a = pa[0] + (ia + 1) * 2 * math.pi / ma
            ang_b = pb[0] + (ib + 1) * 2 * math.pi / mb
            if ib >= mb or (ia < ma and ang_a <= ang_b):
                faces.append([a0, b0, a1])
                ia += 1
            else:
                faces.append([a0, b0, b1])
                ib += 1
    V = np.concatenate(verts)
    F = np.asarray(faces, dtype=np.int64)
    # orient outward
    c = V[F].mean(axis=1)
    nrm = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    flip = np.einsum("ij,ij->i", nrm, c) < 0
    F[flip] = F[flip][:, ::-1]
    if jitter > 0:
        rng = np.random.default_rng(seed)
        interior = np.ones(len(V), bool)
        interior[rings[-1][0]:] = False
        d = rng.normal(size=V.shape) * jitter * edge_length
        V = V + d * interior[:, None]
        V = V / np.linalg.norm(V, axis=1, keepdims=True) * radius
    return V, F


def bump(V: np.ndarray, centre, normal, height: float, diameter: float, plane_tol: float = 1e-9) -> np.ndarray:
    """New vertices with a cosine-squared bump raised on the plane through ``centre`` normal to ``normal``.

    A vertex on that plane (within ``plane_tol`` metres of it) at distance ``r < diameter / 2`` from
    ``centre`` moves by ``height * cos^2(pi r / diameter)`` along the unit ``normal``; every other
    vertex stays.  The profile has zero slope at the top and at the rim (C1), its top curvature is
    ``2 height (pi / diameter)^2`` (39.5 1/m for 2 cm over 10 cm), and the rim is the circle of
    ``diameter``, so the bump's footprint is exact.

    Parameters
    ----------
    V : (n, 3) float64 vertices, metres (not modified)
    centre : (3,) a point on the flat face, metres;  normal : (3,) its normal (normalised here)
    height : metres along ``normal`` (negative: a dent);  diameter : metres, > 0
    plane_tol : metres: how far from the plane a vertex may be and still count as on it

    Returns
    -------
    (n, 3) float64, the displaced vertices

    Example
    -------
    >>> V, F = plane(0.4, 0.4, edge_length=0.01)
    >>> W = bump(V, [0.2, 0.2, 0.0], [0, 0, 1], height=0.02, diameter=0.1)
    >>> round(float(W[:, 2].max()), 6), int((W[:, 2] > 0).sum()) > 50, float(V[:, 2].max())
    (0.02, True, 0.0)
    """
    V = np.asarray(V, dtype=np.float64)
    c = np.asarray(centre, dtype=np.float64).reshape(3)
    n = np.asarray(normal, dtype=np.float64).reshape(3)
    if not (np.all(np.isfinite(n)) and np.linalg.norm(n) > 0):
        raise ValueError("normal must be a finite non-zero vector")
    if not diameter > 0:
        raise ValueError("diameter must be > 0")
    n = n / np.linalg.norm(n)
    d = V - c
    along = d @ n
    r = np.linalg.norm(d - along[:, None] * n, axis=1)
    on = (np.abs(along) <= plane_tol) & (r < diameter / 2)
    out = V.copy()
    out[on] += (height * np.cos(math.pi * r[on] / diameter) ** 2)[:, None] * n
    return out
