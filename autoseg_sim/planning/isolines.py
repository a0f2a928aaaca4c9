"""Iso-lines of a piecewise-linear vertex field, as chained and oriented polylines.

Every pass of the planner is an iso-line: of the signed geodesic distance
from a start curve (hierarchical planner) or of a coordinate (raster
planner).  ``IsolineExtractor`` precomputes the mesh's edges once, then
extracts any number of levels.  Each polyline point lies on a mesh edge
(``edge_vertices (k, 2)``, parameter ``t``: the point is
``(1 - t) V[a] + t V[b]``), so per-vertex attributes such as normals
interpolate exactly along it, and consecutive points lie in one face
(``faces (k - 1,)``).

Orientation: each polyline runs with the *higher* values on its left when
seen from the side the face normals point to (left of travel direction
``d`` is ``n x d``).  A vertex within ``SNAP`` (relative to the field's
range) of the level is put on it and counts as above, so every crossing is
well defined and a line through vertices chains across them.

Example
-------
>>> from autoseg_sim.geometry.primitives import plane
>>> V, F = plane(1.0, 0.5, edge_length=0.1)
>>> lines = isolines(V, F, V[:, 0], 0.35)
>>> len(lines), lines[0].closed, round(float(lines[0].length_m), 6)
(1, False, 0.5)
>>> bool(lines[0].points[-1, 1] < lines[0].points[0, 1])  # x grows to the left: runs towards -y
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Values this close to the level (relative to the field's range) count as on it.
SNAP = 1e-9


@dataclass(frozen=True)
class Isoline:
    """One connected piece of an iso-line.

    points : (k, 3) positions, metres
    edge_vertices : (k, 2) int64 mesh vertices (a, b) of the edge each point lies on
    t : (k,) parameter along each edge from a to b
    faces : (k - 1,) int64 face holding each segment (for a closed line the
        segment from the last point back to the first is ``closing_face``)
    closed : True for a loop (the first point is not repeated)
    closing_face : face of the closing segment of a loop, -1 otherwise
    """

    points: np.ndarray
    edge_vertices: np.ndarray
    t: np.ndarray
    faces: np.ndarray
    closed: bool
    closing_face: int = -1

    @property
    def length_m(self) -> float:
        """Length of the polyline (including the closing segment of a loop), metres."""
        p = self.points
        if len(p) < 2:
            return 0.0
        L = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        if self.closed:
            L += float(np.linalg.norm(p[0] - p[-1]))
        return L

    def interpolate(self, vertex_values: np.ndarray) -> np.ndarray:
        """Per-vertex values ``(n, ...)`` linearly interpolated at the points, ``(k, ...)``."""
        a, b = self.edge_vertices[:, 0], self.edge_vertices[:, 1]
        w = self.t.reshape((-1,) + (1,) * (np.ndim(vertex_values) - 1))
        return (1.0 - w) * vertex_values[a] + w * vertex_values[b]


class IsolineExtractor:
    """Extract iso-lines of vertex fields on one fixed triangle mesh.

    Parameters
    ----------
    vertices : (n, 3) float, metres
    faces : (m, 3) int

    The set-up (unique edges, face-to-edge map) is done once; ``extract`` is
    then linear in the number of faces.
    """

    def __init__(self, vertices, faces):
        V = np.asarray(vertices, dtype=np.float64)
        F = np.asarray(faces, dtype=np.int64)
        if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
            raise InputError("isolines need vertices (n, 3) and triangle faces (m, 3)")
        if len(F) and (F.min() < 0 or F.max() >= len(V)):
            raise InputError("isolines: face indices out of range")
        self._V = V
        self._F = F
        self._F0, self._F1, self._F2 = (np.ascontiguousarray(F[:, k]) for k in range(3))
        n = np.int64(max(len(V), 1))
        he = np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2)
        lo = np.minimum(he[:, 0], he[:, 1])
        hi = np.maximum(he[:, 0], he[:, 1])
        key, inv = np.unique(lo * n + hi, return_inverse=True)
        self._edges = np.stack([key // n, key % n], axis=1)
        self._face_edges = inv.reshape(-1, 3)  # local edge k joins corners k, k+1

    @property
    def n_vertices(self) -> int:
        return len(self._V)

    def extract(self, values, level: float) -> list[Isoline]:
        """Iso-lines of ``values (n,)`` at ``level``, longest first.

        Returns a list of ``Isoline``; empty when the level is not crossed.
        """
        u = np.asarray(values, dtype=np.float64).reshape(-1)
        if u.shape != (len(self._V),):
            raise InputError(f"isolines: values must have one entry per vertex ({len(self._V)}), got {u.shape}")
        if not np.all(np.isfinite(u)):
            raise InputError("isolines: values contain NaN or inf")
        V, F, E = self._V, self._F, self._edges
        level = float(level)
        # values within SNAP of the range from the level are on it (no needle crossings next to
        # a vertex that is on the level up to round-off)
        tol = SNAP * max(float(u.max() - u.min()), 1e-300)
        u = np.where(np.abs(u - level) <= tol, level, u)
        above = u >= level
        # faces with corners on both sides, from three column gathers (``any & ~all`` along the rows
        # of ``above[F]`` took 1.9 s of this function's 4.0 s planning focus at 1.15M faces, cProfile)
        a0, a1, a2 = above[self._F0], above[self._F1], above[self._F2]
        mixed = np.flatnonzero((a0 != a1) | (a1 != a2))
        if len(mixed) == 0:
            return []
        Fm = F[mixed]
        fam = above[Fm]
        crossed = fam != np.roll(fam, -1, axis=1)  # local edge k (k -> k+1) crossed
        # each mixed face crosses exactly two local edges
        loc = np.argsort(~crossed, axis=1, kind="stable")[:, :2]
        ge = self._face_edges[mixed[:, None], loc]  # (q, 2) global edge ids
        ea, eb = E[:, 0], E[:, 1]

        def point(e):
            ua, ub = u[ea[e]], u[eb[e]]
            t = (level - ua) / (ub - ua)
            return np.clip(t, 0.0, 1.0)

        uniq_e = np.unique(ge)
        t_u = point(uniq_e)
        nE = len(E)
        # a crossing exactly at a vertex (t = 0 or 1) is the vertex itself: one node per vertex,
        # so that iso-lines running through vertices chain across them
        node_of_e = np.zeros(nE, dtype=np.int64)
        node_of_e[uniq_e] = np.where(t_u <= 0.0, nE + ea[uniq_e], np.where(t_u >= 1.0, nE + eb[uniq_e], uniq_e))
        n_nodes = nE + len(V)
        t_n = np.zeros(n_nodes)
        ev_n = np.zeros((n_nodes, 2), dtype=np.int64)
        P_n = np.zeros((n_nodes, 3))
        at_edge = (t_u > 0.0) & (t_u < 1.0)
        e_in = uniq_e[at_edge]
        t_n[e_in] = t_u[at_edge]
        ev_n[e_in] = E[e_in]
        P_n[e_in] = (1 - t_u[at_edge, None]) * V[ea[e_in]] + t_u[at_edge, None] * V[eb[e_in]]
        vnodes = np.unique(node_of_e[uniq_e[~at_edge]])
        vv = vnodes - nE
        ev_n[vnodes] = np.stack([vv, vv], axis=1)
        P_n[vnodes] = V[vv]
        gn = node_of_e[ge]
        ok = gn[:, 0] != gn[:, 1]  # a face touching the level only at one vertex has no segment
        gn, Fm, mixed = gn[ok], Fm[ok], mixed[ok]
        if len(gn) == 0:
            return []
        # orient: higher values on the left of travel (n x d points to the above side)
        P, Q = P_n[gn[:, 0]], P_n[gn[:, 1]]
        nrm = np.cross(V[Fm[:, 1]] - V[Fm[:, 0]], V[Fm[:, 2]] - V[Fm[:, 0]])
        # gradient of the linear interpolant (up to a positive factor): sum_i u_i (N x e_i),
        # e_i the edge opposite corner i, counter-clockwise
        grad = np.zeros_like(nrm)
        for i in range(3):
            e_i = V[Fm[:, (i + 2) % 3]] - V[Fm[:, (i + 1) % 3]]
            grad += (u[Fm[:, i]] - level)[:, None] * np.cross(nrm, e_i)
        left = np.einsum("ij,ij->i", np.cross(nrm, Q - P), grad)
        swap = left < 0
        src = np.where(swap, gn[:, 1], gn[:, 0])
        dst = np.where(swap, gn[:, 0], gn[:, 1])
        return self._chain(src, dst, mixed, t_n, P_n, ev_n)

    def _chain(self, src, dst, faces, t_e, P_e, ev) -> list[Isoline]:
        succ: dict[int, tuple[int, int]] = {}
        has_pred: set[int] = set()
        extra: list[tuple[int, int, int]] = []
        for s, d, f in zip(src.tolist(), dst.tolist(), faces.tolist()):
            if s in succ:  # non-manifold edge: keep the segment as its own piece
                extra.append((s, d, f))
                continue
            succ[s] = (d, f)
            has_pred.add(d)
        nodes = list(succ.keys()) + [d for d in has_pred if d not in succ]
        visited: set[int] = set()
        out: list[Isoline] = []

        def emit(seq, fseq, closed, closing):
            seq = np.asarray(seq, dtype=np.int64)
            out.append(Isoline(points=P_e[seq].copy(), edge_vertices=ev[seq].copy(), t=t_e[seq].copy(),
                               faces=np.asarray(fseq, dtype=np.int64), closed=closed, closing_face=closing))

        starts = [n for n in succ if n not in has_pred]
        for s0 in starts:
            seq, fseq = [s0], []
            visited.add(s0)
            cur = s0
            while cur in succ:
                nxt, f = succ[cur]
                if nxt in visited:
                    break
                fseq.append(f)
                seq.append(nxt)
                visited.add(nxt)
                cur = nxt
            emit(seq, fseq, False, -1)
        for s0 in nodes:
            if s0 in visited or s0 not in succ:
                continue
            seq, fseq = [s0], []
            visited.add(s0)
            cur = s0
            closing = -1
            while True:
                nxt, f = succ[cur]
                if nxt == s0:
                    closing = f
                    break
                if nxt in visited:
                    fseq.append(f)
                    seq.append(nxt)
                    break
                fseq.append(f)
                seq.append(nxt)
                visited.add(nxt)
                cur = nxt
                if cur not in succ:
                    break
            emit(seq, fseq, closing >= 0, closing)
        for s, d, f in extra:
            emit([s, d], [f], False, -1)
        out = [ln for ln in out if len(ln.points) >= 2]
        out.sort(key=lambda ln: -ln.length_m)
        return out


def isolines(vertices, faces, values, level: float) -> list[Isoline]:
    """One-off ``IsolineExtractor(vertices, faces).extract(values, level)``."""
    return IsolineExtractor(vertices, faces).extract(values, level)
