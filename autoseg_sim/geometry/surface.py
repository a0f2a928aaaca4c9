"""The immutable triangle surface that every stage works on.

``Surface`` holds vertices ``V (n, 3) float64`` in metres and faces
``F (m, 3) int64``; both arrays are read-only.  Derived quantities are cached
properties computed on first use (in the manner of trimesh), so passing a
surface around costs nothing and nothing is computed twice.

A ``Surface`` does not repair anything: ``autoseg_sim.load_surface`` and
``autoseg_sim.geometry.repair`` make a clean one from a messy export.

Example
-------
>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
>>> F = np.array([[0, 1, 2], [0, 2, 3]])
>>> s = Surface(V, F)
>>> float(s.area), s.euler_characteristic, len(s.boundary_loops)
(1.0, 1, 1)
>>> sub = s.submesh(np.array([True, False]))
>>> sub.surface.n_faces, sub.vertex_index.tolist()
(1, [0, 1, 2])
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from .vertex_measures import vertex_measures


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class Submesh:
    """A part of a surface: the new ``surface`` and maps back to the parent.

    ``face_index (m_sub,)``: parent face of each face; ``vertex_index (n_sub,)``:
    parent vertex of each vertex.
    """

    surface: "Surface"
    face_index: np.ndarray
    vertex_index: np.ndarray


class Surface:
    """Immutable triangle mesh in metres with cached derived quantities.

    Parameters
    ----------
    vertices : (n, 3) array_like of float, metres
    faces : (m, 3) array_like of int, indices into ``vertices``
    name : str, optional
        Free text used in reports.

    Raises
    ------
    InputError
        Empty input, wrong shapes, NaN/inf coordinates or out-of-range indices.
    """

    def __init__(self, vertices, faces, name: str = ""):
        V = np.array(vertices, dtype=np.float64, copy=True)
        F = np.array(faces, copy=True)
        if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] == 0:
            raise InputError(f"surface has no vertices or vertices are not (n, 3) (got shape {V.shape})")
        if F.size == 0:
            raise InputError("surface has no faces")
        if F.ndim != 2 or F.shape[1] != 3:
            raise InputError(f"faces must be triangles (m, 3) (got shape {F.shape})")
        if not np.issubdtype(F.dtype, np.integer):
            if not np.all(np.isfinite(F)) or not np.all(F == np.round(F)):
                raise InputError("face indices must be integers")
        F = F.astype(np.int64)
        if not np.all(np.isfinite(V)):
            raise InputError(f"surface has {int((~np.isfinite(V)).any(axis=1).sum())} vertices with NaN or inf coordinates")
        if F.min() < 0 or F.max() >= len(V):
            raise InputError(f"face indices out of range [0, {len(V) - 1}]")
        object.__setattr__(self, "_V", _readonly(V))
        object.__setattr__(self, "_F", _readonly(F))
        object.__setattr__(self, "name", str(name))

    def __setattr__(self, key, value):
        raise AttributeError("Surface is immutable")

    def __repr__(self) -> str:
        return f"Surface(name={self.name!r}, vertices={self.n_vertices}, faces={self.n_faces})"

    # ------------------------------------------------------------------ basics
    @property
    def vertices(self) -> np.ndarray:
        """(n, 3) float64, metres, read-only."""
        return self._V

    @property
    def faces(self) -> np.ndarray:
        """(m, 3) int64, read-only."""
        return self._F

    @property
    def n_vertices(self) -> int:
        return int(self._V.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self._F.shape[0])

    @cached_property
    def bounds(self) -> np.ndarray:
        """(2, 3) min and max corner of the referenced vertices, metres."""
        used = self._V[self.referenced]
        return _readonly(np.stack([used.min(axis=0), used.max(axis=0)]))

    @cached_property
    def extents(self) -> np.ndarray:
        """(3,) size of the bounding box, metres."""
        return _readonly(self.bounds[1] - self.bounds[0])

    @cached_property
    def diagonal(self) -> float:
        """Length of the bounding-box diagonal, metres."""
        return float(np.linalg.norm(self.extents))

    # ------------------------------------------------------------ per face
    @cached_property
    def face_cross(self) -> np.ndarray:
        """(m, 3) un-normalised face normals (twice the area vector)."""
        V, F = self._V, self._F
        return _readonly(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]))

    @cached_property
    def face_areas(self) -> np.ndarray:
        """(m,) face areas, m^2."""
        return _readonly(0.5 * np.linalg.norm(self.face_cross, axis=1))

    @cached_property
    def area(self) -> float:
        """Total area, m^2."""
        return float(self.face_areas.sum())

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(m, 3) unit face normals following the face winding (zero for degenerate faces)."""
        c = self.face_cross
        n = np.linalg.norm(c, axis=1, keepdims=True)
        out = np.divide(c, n, out=np.zeros_like(c), where=n > 0)
        return _readonly(out)

    @cached_property
    def face_centroids(self) -> np.ndarray:
        """(m, 3) face centroids, metres."""
        return _readonly(self._V[self._F].mean(axis=1))

    @cached_property
    def corner_angles(self) -> np.ndarray:
        """(m, 3) interior angle at each face corner, radians."""
        V, F = self._V, self._F
        out = np.empty(F.shape, dtype=np.float64)
        for i in range(3):
            a = V[F[:, (i + 1) % 3]] - V[F[:, i]]
            b = V[F[:, (i + 2) % 3]] - V[F[:, i]]
            out[:, i] = np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.einsum("ij,ij->i", a, b))
        return _readonly(out)

    @cached_property
    def edge_lengths(self) -> np.ndarray:
        """(m, 3) length of the edge opposite each corner (edge i joins corners i+1 and i+2), metres."""
        V, F = self._V, self._F
        out = np.empty(F.shape, dtype=np.float64)
        for i in range(3):
            out[:, i] = np.linalg.norm(V[F[:, (i + 2) % 3]] - V[F[:, (i + 1) % 3]], axis=1)
        return _readonly(out)

    # ---------------------------------------------------------- per vertex
    @cached_property
    def referenced(self) -> np.ndarray:
        """(n,) bool, vertices used by at least one face."""
        r = np.zeros(self.n_vertices, dtype=bool)
        r[self._F.ravel()] = True
        return _readonly(r)

    @cached_property
    def _vertex_measures(self):
        return vertex_measures(self._V, self._F)

    @cached_property
    def vertex_normals(self) -> np.ndarray:
        """(n, 3) unit vertex normals, face normals weighted by corner angle (``vertex_measures``)."""
        return _readonly(self._vertex_measures[1])

    @cached_property
    def vertex_areas(self) -> np.ndarray:
        """(n,) mixed Voronoi area of each vertex (Meyer et al. 2003, ``vertex_measures``), m^2; sums
        to ``area``."""
        return _readonly(self._vertex_measures[2])

    @cached_property
    def vertex_faces(self) -> sp.csr_matrix:
        """(n, m) sparse incidence: row v lists the faces around vertex v."""
        m = self.n_faces
        rows = self._F.ravel()
        cols = np.repeat(np.arange(m), 3)
        return sp.csr_matrix((np.ones(3 * m, dtype=np.int8), (rows, cols)), shape=(self.n_vertices, m))

    @cached_property
    def vertex_adjacency(self) -> sp.csr_matrix:
        """(n, n) symmetric sparse 0/1 matrix of mesh edges (CSR; row v lists the neighbours of v)."""
        e = self.edges
        n = self.n_vertices
        data = np.ones(2 * len(e), dtype=np.int8)
        A = sp.csr_matrix((data, (np.r_[e[:, 0], e[:, 1]], np.r_[e[:, 1], e[:, 0]])), shape=(n, n))
        A.sum_duplicates()
        A.data[:] = 1
        return A

    # ---------------------------------------------------------------- edges
    @cached_property
    def _edge_data(self):
        F = self._F
        m = len(F)
        # half-edge h = 3 f + i goes from F[f, i] to F[f, (i+1)%3]
        he = np.stack([F, np.roll(F, -1, axis=1)], axis=2).reshape(-1, 2)
        lo = np.minimum(he[:, 0], he[:, 1])
        hi = np.maximum(he[:, 0], he[:, 1])
        n = np.int64(self.n_vertices)
        key = lo * n + hi
        order = np.argsort(key, kind="stable")
        ks = key[order]
        first = np.r_[True, ks[1:] != ks[:-1]]
        ukey = ks[first]
        inverse = np.empty(len(key), dtype=np.int64)
        inverse[order] = np.cumsum(first) - 1
        counts = np.diff(np.r_[np.flatnonzero(first), len(ks)])
        edges = np.stack([ukey // n, ukey % n], axis=1)
        return edges.astype(np.int64), inverse.reshape(m, 3).astype(np.int64), counts.astype(np.int64), he

    @cached_property
    def edges(self) -> np.ndarray:
        """(e, 2) unique undirected edges, each sorted (v0 < v1), lexicographically ordered."""
        return _readonly(self._edge_data[0])

    @cached_property
    def face_edges(self) -> np.ndarray:
        """(m, 3) index into ``edges`` of the edge from corner i to corner i+1 of each face."""
        return _readonly(self._edge_data[1])

    @cached_property
    def edge_face_counts(self) -> np.ndarray:
        """(e,) number of faces on each edge (1 boundary, 2 interior, >2 non-manifold)."""
        return _readonly(self._edge_data[2])

    @cached_property
    def is_edge_manifold(self) -> bool:
        """True if no edge has more than two faces."""
        return bool(self.edge_face_counts.max(initial=0) <= 2)

    @cached_property
    def edge_faces(self) -> np.ndarray:
        """(e, 2) the faces on each edge, -1 where there is none (boundary).

        For a non-manifold edge only two of its faces are listed; check
        ``is_edge_manifold`` first where it matters.
        """
        fe = self.face_edges.ravel()
        faces = np.repeat(np.arange(self.n_faces), 3)
        order = np.argsort(fe, kind="stable")
        fe_s, f_s = fe[order], faces[order]
        starts = np.searchsorted(fe_s, np.arange(len(self.edges)))
        out = -np.ones((len(self.edges), 2), dtype=np.int64)
        out[:, 0] = f_s[starts]
        has2 = self.edge_face_counts >= 2
        out[has2, 1] = f_s[starts[has2] + 1]
        return _readonly(out)

    @cached_property
    def face_adjacency(self) -> np.ndarray:
        """(k, 2) pairs of faces that share a manifold edge."""
        ef = self.edge_faces
        interior = (ef[:, 1] >= 0) & (self.edge_face_counts == 2)
        return _readonly(ef[interior])

    @cached_property
    def face_adjacency_matrix(self) -> sp.csr_matrix:
        """(m, m) symmetric sparse 0/1 matrix of faces sharing a manifold edge."""
        a = self.face_adjacency
        m = self.n_faces
        data = np.ones(2 * len(a), dtype=np.int8)
        return sp.csr_matrix((data, (np.r_[a[:, 0], a[:, 1]], np.r_[a[:, 1], a[:, 0]])), shape=(m, m))

    @cached_property
    def boundary_edges(self) -> np.ndarray:
        """(b, 2) directed boundary half-edges (v_from, v_to) following the face winding."""
        he = self._edge_data[3]
        counts = self.edge_face_counts[self.face_edges.ravel()]
        return _readonly(he[counts == 1])

    @cached_property
    def boundary_loops(self) -> list[np.ndarray]:
        """Ordered boundary loops, each an int64 array of vertex indices (not repeated at the end).

        Loops follow the face winding.  Where a vertex has several outgoing
        boundary edges (a non-manifold vertex), loops are still formed by
        consuming every edge once.
        """
        be = self.boundary_edges
        if len(be) == 0:
            return []
        order = np.argsort(be[:, 0], kind="stable")
        src = be[order, 0]
        dst = be[order, 1]
        starts = np.searchsorted(src, np.arange(self.n_vertices))
        ends = np.searchsorted(src, np.arange(self.n_vertices), side="right")
        used = np.zeros(len(src), dtype=bool)
        ptr = starts.copy()
        loops: list[np.ndarray] = []
        for e0 in range(len(src)):
            if used[e0]:
                continue
            loop = []
            e = e0
            while not used[e]:
                used[e] = True
                loop.append(src[e])
                v = dst[e]
                # next unused edge leaving v
                nxt = -1
                while ptr[v] < ends[v]:
                    if not used[ptr[v]]:
                        nxt = ptr[v]
                        break
                    ptr[v] += 1
                if nxt < 0:
                    break
                e = nxt
            loops.append(_readonly(np.asarray(loop, dtype=np.int64)))
        return loops

    @cached_property
    def boundary_vertices(self) -> np.ndarray:
        """(n,) bool, vertices on a boundary edge."""
        b = np.zeros(self.n_vertices, dtype=bool)
        b[self.boundary_edges.ravel()] = True
        return _readonly(b)

    # ------------------------------------------------------------ topology
    @cached_property
    def face_components(self) -> np.ndarray:
        """(m,) label of the edge-connected component of each face (0..c-1, largest area first)."""
        from scipy.sparse.csgraph import connected_components

        n, lab = connected_components(self.face_adjacency_matrix, directed=False)
        areas = np.bincount(lab, weights=self.face_areas, minlength=n)
        rank = np.empty(n, dtype=np.int64)
        rank[np.argsort(-areas, kind="stable")] = np.arange(n)
        return _readonly(rank[lab])

    @cached_property
    def n_components(self) -> int:
        """Number of edge-connected components."""
        return int(self.face_components.max()) + 1

    @cached_property
    def euler_characteristic(self) -> int:
        """V - E + F over referenced vertices."""
        return int(self.referenced.sum()) - len(self.edges) + self.n_faces

    # ----------------------------------------------------------- operators
    @cached_property
    def cotan_laplacian(self) -> sp.csr_matrix:
        """(n, n) positive semi-definite cotangent Laplacian L (L @ x = sum_j w_ij (x_i - x_j))."""
        F = self._F
        ang = self.corner_angles
        with np.errstate(divide="ignore", invalid="ignore"):
            cot = np.nan_to_num(np.cos(ang) / np.sin(ang), nan=0.0, posinf=0.0, neginf=0.0)
        rows, cols, vals = [], [], []
        for k in range(3):
            i, j = F[:, (k + 1) % 3], F[:, (k + 2) % 3]
            w = 0.5 * cot[:, k]
            rows += [i, j]
            cols += [j, i]
            vals += [-w, -w]
        rows = np.concatenate(rows)
        cols = np.concatenate(cols)
        vals = np.concatenate(vals)
        n = self.n_vertices
        W = sp.csr_matrix((vals, (rows, cols)), shape=(n, n))
        d = -np.asarray(W.sum(axis=1)).ravel()
        return (W + sp.diags(d)).tocsr()

    @cached_property
    def mass_matrix(self) -> sp.dia_matrix:
        """(n, n) diagonal mass matrix of mixed Voronoi vertex areas, m^2."""
        return sp.diags(self.vertex_areas)

    @cached_property
    def mean_edge_length(self) -> float:
        """Mean length of the unique edges, metres."""
        e = self.edges
        return float(np.linalg.norm(self._V[e[:, 0]] - self._V[e[:, 1]], axis=1).mean())

    @cached_property
    def curvature(self):
        """``autoseg_sim.geometry.curvature.curvature(self)`` with default options (a ``Curvature``)."""
        from .curvature import curvature

        return curvature(self)

    # -------------------------------------------------------------- derived
    def submesh(self, faces) -> Submesh:
        """The part of this surface made of the given faces.

        Parameters
        ----------
        faces : (m,) bool mask or int array of face indices

        Returns
        -------
        Submesh with the compacted surface, ``face_index`` and ``vertex_index``
        mapping back to this surface.
        """
        faces = np.asarray(faces)
        if faces.dtype == bool:
            if faces.shape != (self.n_faces,):
                raise InputError(f"face mask has shape {faces.shape}, expected ({self.n_faces},)")
            idx = np.flatnonzero(faces)
        else:
            idx = faces.astype(np.int64).ravel()
        if len(idx) == 0:
            raise InputError("submesh has no faces")
        Fs = self._F[idx]
        vidx, inv = np.unique(Fs.ravel(), return_inverse=True)
        sub = Surface(self._V[vidx], inv.reshape(-1, 3), name=self.name)
        return Submesh(surface=sub, face_index=_readonly(idx.copy()), vertex_index=_readonly(vidx))

    def transformed(self, world_from_local: np.ndarray) -> "Surface":
        """A new surface with vertices mapped by the 4x4 rigid/affine transform."""
        T = np.asarray(world_from_local, dtype=np.float64)
        if T.shape != (4, 4):
            raise InputError(f"transform must be 4x4, got {T.shape}")
        V = self._V @ T[:3, :3].T + T[:3, 3]
        F = self._F if np.linalg.det(T[:3, :3]) > 0 else self._F[:, ::-1]
        return Surface(V, F, name=self.name)

    def to_trimesh(self):
        """A ``trimesh.Trimesh`` view (process=False, so nothing is merged)."""
        import trimesh

        return trimesh.Trimesh(np.array(self._V), np.array(self._F), process=False)
