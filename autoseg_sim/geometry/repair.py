"""Repair a messy triangle mesh into a clean, manifold, consistently oriented ``Surface``.

Real exports (CAD tessellations, game models, scans) come with duplicated
vertices, slivers, doubled faces, several parts glued along an edge, mixed
winding and huge triangles.  ``repair_mesh`` fixes these in a fixed order and
says what it did in a ``RepairReport``:

1. merge vertices closer than ``merge_tolerance`` x bounding-box diagonal
   (exact duplicates by hashing, near ones with a ``scipy.spatial.cKDTree``);
2. drop degenerate faces (a repeated vertex index, or numerically zero area:
   twice the area below ``DEGENERATE_RELATIVE_AREA`` x the squared longest
   edge), then duplicate faces (same vertex set in any order or winding; the
   first one is kept), then unreferenced vertices;
3. make every edge manifold: on an edge with more than two faces the pairs
   of faces that continue each other best (opposite winding first, then the
   flattest continuation or the two walls of one solid) are kept glued, as
   long as the glued surface stays orientable, and every other face is cut
   loose from that edge; then every vertex whose faces form more than one
   edge-connected fan is duplicated, one copy per fan (this splits both the
   cut edges and bowtie vertices);
4. orient the faces of every edge-connected component consistently (parity
   propagated along a breadth-first spanning tree, keeping the winding of
   the larger part by area); a non-orientable component (a Moebius strip)
   is left as it is and reported;
5. turn every closed orientable component outward (positive signed volume);
6. drop components whose area is below ``min_component_area_fraction`` of
   the total (the largest component is always kept) and list their areas;
7. refine: split every edge longer than the target edge length by conforming
   longest-edge bisection (``refine_long_edges``) until no edge is longer or
   the face cap is reached.  Bisection at edge midpoints keeps every new
   triangle in the plane of its parent, so the area does not change.

Everything is vectorised with numpy/scipy: a million faces take seconds.

Example
-------
>>> import numpy as np
>>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0]], float)
>>> F = np.array([[0, 1, 2], [2, 4, 3], [0, 1, 2]])   # vertex 3 doubles 1, face 2 doubles 0
>>> surface, report = repair_mesh(V, F, RepairConfig(refine=False))
>>> surface.n_vertices, surface.n_faces, report.merged_vertices, report.duplicate_faces_dropped
(4, 2, 1, 1)
>>> report.faces_flipped                               # face 1 was wound against face 0
1
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import breadth_first_order, connected_components
from scipy.spatial import cKDTree

from ..errors import InputError
from .surface import Surface
from ..arrayops import sorted_unique
from ..config import ConfigTable

#: A face is degenerate when twice its area is at most this times its longest edge squared
#: (its height is below 1e-12 of its longest edge: collinear to rounding error).
DEGENERATE_RELATIVE_AREA = 1e-12

#: Default refinement target when ``RepairConfig.target_edge_length_m`` is None:
#: this fraction of the bounding-box diagonal of the repaired surface
#: (about 50 mm on a 4.3 m car body: the panels of a low-polygon export get sampled densely
#: enough for curvature while a finely tessellated body is left as it is).
DEFAULT_TARGET_DIAGONAL_FRACTION = 1.0 / 100.0

#: Upper bound on refinement rounds (each round splits at least one edge; typical meshes need < 30).
MAX_REFINE_ROUNDS = 2000


# ---------------------------------------------------------------- configuration
@dataclass(frozen=True)
class RepairConfig(ConfigTable):
    """Options of ``repair_mesh`` (a ``ConfigTable``: every field is checked).

    Attributes
    ----------
    merge_tolerance : float, default 1e-6
        Vertices closer than this fraction of the bounding-box diagonal are merged (0 merges exact duplicates only).
    min_component_area_fraction : float, default 1e-4
        Edge-connected components with less than this fraction of the total area are dropped
        (0 keeps everything; the largest component is always kept).
    target_edge_length_m : float or None, default None
        Edges longer than this are split.  None: ``DEFAULT_TARGET_DIAGONAL_FRACTION`` (1/100) of the
        bounding-box diagonal of the surface after clean-up.
    refine : bool, default True
        Split long edges at all.
    max_refined_faces : int, default 4_000_000
        Refinement stops (and the report says ``refinement_capped``) before the face count would exceed this.
    orient_outward : bool, default True
        Turn closed orientable components so that their signed volume is positive.
    """

    section = "repair"

    merge_tolerance: float = field(default=1e-6, metadata={
        "min": 0.0, "max": 1e-2, "doc": "vertices closer than this fraction of the bounding-box diagonal merge"})
    min_component_area_fraction: float = field(default=1e-4, metadata={
        "min": 0.0, "max": 0.5, "doc": "components with less than this share of the area are dropped"})
    target_edge_length_m: float | None = field(default=None, metadata={
        "gt": 0.0, "unit": "m", "doc": "edges longer than this are split",
        "computed": "1/100 of the bounding-box diagonal"})
    refine: bool = field(default=True, metadata={"doc": "split long edges at all"})
    max_refined_faces: int = field(default=4_000_000, metadata={
        "min": 1, "doc": "refinement stops before the face count would exceed this"})
    orient_outward: bool = field(default=True, metadata={
        "doc": "turn closed orientable components so that their signed volume is positive"})


# ----------------------------------------------------------------------- report
@dataclass(frozen=True)
class RepairReport:
    """What ``repair_mesh`` did, with sizes before and after.

    Counts satisfy (checked by ``counts_consistent``)::

        vertices_after = vertices_before - merged_vertices - unreferenced_vertices_dropped
                         + vertices_added_by_splitting - vertices_dropped_with_components
                         + edges_split_by_refinement
        faces_after    = faces_before - degenerate_faces_dropped - duplicate_faces_dropped
                         - faces_dropped_with_components + faces_added_by_refinement

    The area changes only by the dropped faces (up to the sub-tolerance moves of merged vertices)::

        area_after_m2 ~= area_before_m2 - degenerate_faces_area_m2 - duplicate_faces_area_m2
                         - sum(dropped_component_areas_m2)

    ``non_manifold_vertices_split`` counts the vertices that were duplicated because their
    faces formed several fans once the non-manifold edges were cut (this includes the two
    ends of every cut edge and every bowtie vertex).  ``faces_flipped`` counts faces re-wound
    to agree with their component; ``components_flipped_outward`` counts closed components
    turned over whole.  ``components_closed`` and ``components_orientable`` have one entry
    per component of the result, in the order of ``Surface.face_components`` (largest first).
    """

    vertices_before: int
    faces_before: int
    area_before_m2: float
    merged_vertices: int
    degenerate_faces_dropped: int
    degenerate_faces_area_m2: float
    duplicate_faces_dropped: int
    duplicate_faces_area_m2: float
    unreferenced_vertices_dropped: int
    non_manifold_edges_split: int
    non_manifold_vertices_split: int
    vertices_added_by_splitting: int
    faces_flipped: int
    components_flipped_outward: int
    non_orientable_components: int
    components_dropped: int
    dropped_component_areas_m2: tuple[float, ...]
    faces_dropped_with_components: int
    vertices_dropped_with_components: int
    target_edge_length_m: float
    edges_split_by_refinement: int
    faces_added_by_refinement: int
    refinement_capped: bool
    vertices_after: int
    faces_after: int
    area_after_m2: float
    n_components: int
    components_closed: tuple[bool, ...]
    components_orientable: tuple[bool, ...]
    #: (faces_after,) int64, read-only: the input face each output face lies in (to carry
    #: per-face labels over); not part of ``to_dict``.
    face_origin: np.ndarray = field(default=None, repr=False, compare=False)

    @property
    def counts_consistent(self) -> bool:
        """True if the fix counts add up to the before/after sizes (see the class docstring)."""
        v = (self.vertices_before - self.merged_vertices - self.unreferenced_vertices_dropped
             + self.vertices_added_by_splitting - self.vertices_dropped_with_components
             + self.edges_split_by_refinement)
        f = (self.faces_before - self.degenerate_faces_dropped - self.duplicate_faces_dropped
             - self.faces_dropped_with_components + self.faces_added_by_refinement)
        return (v == self.vertices_after and f == self.faces_after
                and len(self.components_closed) == self.n_components == len(self.components_orientable)
                and len(self.dropped_component_areas_m2) == self.components_dropped)

    def to_dict(self) -> dict:
        """Plain JSON-ready dict (tuples become lists)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "face_origin":
                continue
            v = getattr(self, f.name)
            out[f.name] = list(v) if isinstance(v, tuple) else v
        return out


# ---------------------------------------------------------------- array helpers
def _check_arrays(V, F) -> tuple[np.ndarray, np.ndarray]:
    V = np.array(V, dtype=np.float64, copy=True)
    F = np.array(F, copy=True)
    if V.ndim != 2 or V.shape[1] != 3 or V.shape[0] == 0:
        raise InputError(f"mesh has no vertices or vertices are not (n, 3) (got shape {V.shape})")
    if F.size == 0:
        raise InputError(f"mesh has {len(V)} vertices but no faces")
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError(f"faces must be triangles (m, 3) (got shape {F.shape})")
    if not np.issubdtype(F.dtype, np.integer):
        if not np.all(np.isfinite(F)) or not np.all(F == np.round(F)):
            raise InputError("face indices must be integers")
    F = F.astype(np.int64)
    bad = ~np.isfinite(V).all(axis=1)
    if bad.any():
        k = int(bad.sum())
        raise InputError(f"mesh has {k} {'vertex' if k == 1 else 'vertices'} with NaN or inf coordinates")
    if F.min() < 0 or F.max() >= len(V):
        raise InputError(f"face indices out of range [0, {len(V) - 1}]")
    return V, F


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (k, 3) arrays (several times faster than ``np.cross`` here)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _face_cross(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    V0 = V[F[:, 0]]
    return _cross(V[F[:, 1]] - V0, V[F[:, 2]] - V0)


def _face_areas(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    return 0.5 * np.linalg.norm(_face_cross(V, F), axis=1)


def _compact(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Drop unreferenced vertices, keeping the order of the others."""
    used = np.zeros(len(V), dtype=bool)
    used[F.ravel()] = True
    n_drop = int(len(V) - used.sum())
    if n_drop == 0:
        return V, F, 0
    new = np.cumsum(used) - 1
    return V[used], new[F], n_drop


def _group(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sort-based ``np.unique`` of int64 keys (much faster than numpy's own when the inverse is wanted).

    Returns ``perm`` (stable order grouping equal keys, earlier items first), the unique keys, the
    inverse (index of each item's key), the count of each key and the start of each group in ``perm``.
    """
    perm = np.argsort(keys, kind="stable")
    sk = keys[perm]
    flag = np.empty(len(sk), dtype=bool)
    flag[:1] = True
    np.not_equal(sk[1:], sk[:-1], out=flag[1:])
    starts = np.flatnonzero(flag)
    inv = np.empty(len(sk), dtype=np.int64)
    inv[perm] = np.cumsum(flag) - 1
    counts = np.diff(np.append(starts, len(sk)))
    return perm, sk[starts], inv, counts, starts


class _Edges:
    """Undirected edge table of ``F``: half-edge h = 3 f + i goes from F[f, i] to F[f, (i + 1) % 3]."""

    def __init__(self, F: np.ndarray, n: int):
        self.he_from = F.ravel()
        self.he_to = F[:, [1, 2, 0]].ravel()
        n = np.int64(max(n, 1))
        key = np.minimum(self.he_from, self.he_to) * n + np.maximum(self.he_from, self.he_to)
        #: half-edges grouped by edge (in face order within an edge), start of each edge's group
        self.order, ukey, self.he_edge, self.counts, self.starts = _group(key)
        self.lo = ukey // n
        self.hi = ukey % n

    def half_edges_of(self, edge_ids: np.ndarray, k: int) -> np.ndarray:
        """(len(edge_ids), k) half-edges of edges that all have exactly k faces."""
        return self.order[self.starts[edge_ids][:, None] + np.arange(k)]

    def manifold_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """The two half-edges of every edge with exactly two faces."""
        s = self.starts[self.counts == 2]
        return self.order[s], self.order[s + 1]


def _mix64(x: np.ndarray) -> np.ndarray:
    """The splitmix64 finaliser: every input bit affects every output bit (uint64 in, uint64 out)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def _corner_end(h: np.ndarray) -> np.ndarray:
    """Corner (3 f + i) at the end vertex of half-edge h."""
    return h + np.where(h % 3 == 2, -2, 1)


# --------------------------------------------------------------- 1. merge
def merge_duplicate_vertices(V: np.ndarray, F: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray, int]:
    """Merge vertices closer than ``tolerance`` (metres, absolute).

    Exact duplicates are found by hashing the coordinates, the rest with a
    ``cKDTree`` pair query; clusters are the connected components of the
    "closer than tolerance" relation.  Each cluster keeps the position of its
    lowest-index vertex; vertex order is otherwise kept.

    Parameters
    ----------
    V : (n, 3) float64, metres
    F : (m, 3) int64
    tolerance : float, metres (>= 0)

    Returns
    -------
    V2 (n2, 3), F2 (m, 3) re-indexed, number of vertices merged away (n - n2).

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 0, 1e-9]], float)
    >>> V2, F2, k = merge_duplicate_vertices(V, np.array([[0, 1, 2], [3, 2, 1]]), 1e-6)
    >>> len(V2), F2.tolist(), k
    (3, [[0, 1, 2], [1, 2, 1]], 1)
    """
    n = len(V)
    Vz = V + 0.0  # turns -0.0 into 0.0 so that equal coordinates hash equally
    b = np.ascontiguousarray(Vz).view(np.uint64).reshape(n, 3)
    h = _mix64(b[:, 0])
    h = _mix64(h ^ b[:, 1])
    h = _mix64(h ^ b[:, 2])
    perm, _, inv, _, starts = _group(h.view(np.int64))
    first = perm[starts]  # lowest index of each group (stable sort)
    if not np.array_equal(Vz[first[inv]], Vz):  # a hash collision (p ~ n^2 / 2^65): exact sort instead
        perm = np.lexsort((Vz[:, 2], Vz[:, 1], Vz[:, 0]))  # stable: lowest index first in a group
        Vs = Vz[perm]
        flag = np.ones(n, dtype=bool)
        flag[1:] = np.any(Vs[1:] != Vs[:-1], axis=1)
        first = perm[flag]
        inv = np.empty(n, dtype=np.int64)
        inv[perm] = np.cumsum(flag) - 1
    # rep[i]: lowest original index with the same coordinates
    rep_u = first.astype(np.int64)  # per unique point
    if tolerance > 0 and len(first) > 1:
        tree = cKDTree(Vz[first], balanced_tree=False, compact_nodes=False)  # builds twice as fast
        pairs = tree.query_pairs(tolerance, output_type="ndarray")
        if len(pairs):
            k = len(first)
            G = sp.coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
            _, lab = connected_components(G, directed=False)
            cluster_min = np.full(lab.max() + 1, np.iinfo(np.int64).max)
            np.minimum.at(cluster_min, lab, rep_u)
            rep_u = cluster_min[lab]
    rep = rep_u[inv]
    keep = rep == np.arange(n)
    new = np.cumsum(keep) - 1
    return V[keep], new[rep][F], int(n - keep.sum())


# ------------------------------------------------------ 2. degenerate/duplicate faces
def _degenerate_faces(V: np.ndarray, F: np.ndarray, cross: np.ndarray | None = None) -> np.ndarray:
    """(m,) bool: a repeated vertex index, or twice the area <= DEGENERATE_RELATIVE_AREA x longest edge^2."""
    rep = (F[:, 0] == F[:, 1]) | (F[:, 1] == F[:, 2]) | (F[:, 2] == F[:, 0])
    c = _face_cross(V, F) if cross is None else cross
    c2 = np.einsum("ij,ij->i", c, c)
    lmax2 = np.max([np.einsum("ij,ij->i", d := V[F[:, (i + 1) % 3]] - V[F[:, i]], d) for i in range(3)], axis=0)
    return rep | (c2 <= (DEGENERATE_RELATIVE_AREA * lmax2) ** 2)


def _duplicate_faces(F: np.ndarray) -> np.ndarray:
    """(m,) bool: faces whose vertex set already occurred in an earlier face."""
    S = np.sort(F, axis=1)
    if len(F) == 0 or S.max() < (1 << 21):  # three 21-bit indices fit in one int64 key
        key = (S[:, 0] << 42) | (S[:, 1] << 21) | S[:, 2]
        if not (np.diff(np.sort(key)) == 0).any():
            return np.zeros(len(F), dtype=bool)
        o = np.argsort(key, kind="stable")  # earlier faces first within a group
        ks = key[o]
        dup_sorted = np.zeros(len(F), dtype=bool)
        dup_sorted[1:] = ks[1:] == ks[:-1]
    else:
        o = np.lexsort((S[:, 2], S[:, 1], S[:, 0]))  # stable: earlier faces first within a group
        Ss = S[o]
        dup_sorted = np.zeros(len(F), dtype=bool)
        dup_sorted[1:] = np.all(Ss[1:] == Ss[:-1], axis=1)
    dup = np.zeros(len(F), dtype=bool)
    dup[o] = dup_sorted
    return dup


# ------------------------------------------------------------ 3. manifold
def _same_direction(Fa: np.ndarray, Fb: np.ndarray) -> np.ndarray:
    """(k,) True where faces Fa[i] and Fb[i] traverse a shared edge in the same direction."""
    out = np.zeros(len(Fa), dtype=bool)
    for i in range(3):
        for j in range(3):
            out |= (Fa[:, i] == Fb[:, j]) & (Fa[:, (i + 1) % 3] == Fb[:, (j + 1) % 3])
    return out


def _parity(F: np.ndarray, nc: int, lab: np.ndarray, pairs: np.ndarray, same: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Flip parity of every face relative to its component's first face, and orientability per component.

    ``pairs (k, 2)`` are faces sharing a manifold edge, ``same (k,)`` True where the edge has the
    same direction in both (so exactly one of them must be flipped).  The parity is propagated along
    a breadth-first spanning forest by pointer jumping (vectorised); a component is orientable when
    every edge then agrees.
    """
    m = len(F)
    firsts = np.full(nc, m, dtype=np.int64)
    np.minimum.at(firsts, lab, np.arange(m))
    a = np.concatenate([pairs[:, 0], np.full(nc, m)])
    b = np.concatenate([pairs[:, 1], firsts])
    G = sp.coo_matrix((np.ones(len(a), np.int8), (a, b)), shape=(m + 1, m + 1)).tocsr()
    _, pred = breadth_first_order(G, m, directed=False, return_predecessors=True)
    P = pred.astype(np.int64)
    P[m] = m
    P[P < 0] = m
    r = np.zeros(m + 1, dtype=bool)  # r[x]: x must be flipped relative to its parent P[x]
    child = np.flatnonzero(P[:m] != m)
    r[child] = _same_direction(F[child], F[P[child]])
    while (P != m).any():  # pointer jumping: parity of the whole path to the virtual root
        r = r ^ r[P]
        P = P[P]
    s = r[:m]
    bad_edge = (s[pairs[:, 0]] ^ s[pairs[:, 1]]) != same
    orientable = np.ones(nc, dtype=bool)
    orientable[lab[pairs[bad_edge, 0]]] = False
    return s, orientable


def _choose_glued_pairs(V: np.ndarray, F: np.ndarray, E: _Edges) -> tuple[np.ndarray, np.ndarray]:
    """Half-edge pairs that stay glued on edges with more than two faces.

    Candidate pairs of faces on each such edge are scored: +2 for opposite winding (a
    consistent fan), plus the agreement of the normals once the winding is made consistent
    (1 for a flat continuation), plus 0.5 when the two faces are angular neighbours around
    the edge enclosing the wedge their normals point away from (two walls of one solid).
    Best candidates are glued first.  A candidate is refused when one of its faces is
    already glued on that edge, when it is a second pair on its edge without opposite
    winding, or when it would make the glued surface non-orientable: the patches joined
    by manifold edges are oriented first and a union-find with parity over the patches
    keeps every gluing consistent with the ones accepted before.
    """
    m = len(F)
    nc, plab, ppairs, psame = _components(F, E)
    ps, _ = _parity(F, nc, plab, ppairs, psame)
    cand = []  # (score, ha, hb, rel, edge)
    for k in np.unique(E.counts[E.counts > 2]):
        k = int(k)
        eids = np.flatnonzero(E.counts == k)
        H = E.half_edges_of(eids, k)  # (q, k)
        lo, hi = E.lo[eids], E.hi[eids]
        fwd = E.he_from[H] == lo[:, None]
        cross = _face_cross(V, F[(H // 3).ravel()])
        N = (cross / np.maximum(np.linalg.norm(cross, axis=1, keepdims=True), 1e-300)).reshape(len(eids), k, 3)
        d = V[hi] - V[lo]
        d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-300)
        third = F[H // 3].sum(axis=2) - lo[:, None] - hi[:, None]
        r = V[third] - V[lo][:, None, :]
        r -= np.einsum("qkj,qj->qk", r, d)[:, :, None] * d[:, None, :]
        e1 = r[:, 0, :] / np.maximum(np.linalg.norm(r[:, 0, :], axis=1, keepdims=True), 1e-300)
        e2 = _cross(d, e1)
        ang = np.arctan2(np.einsum("qkj,qj->qk", r, e2), np.einsum("qkj,qj->qk", r, e1)) % (2 * np.pi)
        rank = np.argsort(np.argsort(ang, axis=1), axis=1)
        opp = fwd[:, :, None] != fwd[:, None, :]
        dot = np.einsum("qaj,qbj->qab", N, N)
        score = 2.0 * opp + np.where(opp, dot, -dot)
        # forward faces' normals turn counter-clockwise about lo->hi: a backward face followed
        # counter-clockwise by a forward one bounds a wedge both normals point away from
        nxt = (rank[:, :, None] + 1) % k == rank[:, None, :]
        wedge = nxt & ~fwd[:, :, None] & fwd[:, None, :]
        score = score + 0.5 * (wedge | np.swapaxes(wedge, 1, 2))
        eff = fwd ^ ps[H // 3]  # direction after orienting the patches
        ia, ib = np.triu_indices(k, 1)
        cand.append((score[:, ia, ib].ravel(), H[:, ia].ravel(), H[:, ib].ravel(),
                     (eff[:, ia] == eff[:, ib]).ravel(), np.repeat(eids, len(ia))))
    if not cand:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    score, ha, hb, rel, edge = (np.concatenate(c) for c in zip(*cand))
    order = np.lexsort((edge, -score))
    parent = np.arange(nc)
    par = np.zeros(nc, dtype=bool)  # parity to parent

    def find(x):
        p = False
        path = []
        while parent[x] != x:
            path.append(x)
            p ^= par[x]
            x = parent[x]
        root, acc = x, p
        for y in path:  # path compression, keeping parities to the root
            nxt_p = acc ^ par[y]
            parent[y], par[y], acc = root, acc, nxt_p
        return root, p

    used = np.zeros(3 * m, dtype=bool)
    n_glued = {}
    out1, out2 = [], []
    pa_of = plab[ha // 3]
    pb_of = plab[hb // 3]
    for c in order.tolist():
        a, b, e = int(ha[c]), int(hb[c]), int(edge[c])
        if used[a] or used[b]:
            continue
        if n_glued.get(e, 0) and score[c] < 2.0:
            continue
        ra, pa = find(int(pa_of[c]))
        rb, pb = find(int(pb_of[c]))
        if ra == rb:
            if (pa ^ pb) != bool(rel[c]):
                continue
        else:
            parent[ra], par[ra] = rb, pa ^ pb ^ bool(rel[c])
        used[a] = used[b] = True
        n_glued[e] = n_glued.get(e, 0) + 1
        out1.append(a)
        out2.append(b)
    return np.asarray(out1, dtype=np.int64), np.asarray(out2, dtype=np.int64)


def _split_fans(F: np.ndarray, n: int, h1: np.ndarray, h2: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Give every fan of faces around a vertex its own copy of the vertex.

    Two corners at the same vertex are in one fan when their faces are glued
    along an edge through that vertex (the half-edge pairs ``h1``, ``h2``).

    Returns the new faces, the parent vertex of every new vertex (indices n, n+1, ...)
    and the number of vertices that were split.
    """
    m = len(F)
    Fr = F.ravel()
    same = Fr[h1] == Fr[h2]
    e1, e2 = _corner_end(h1), _corner_end(h2)
    rows = np.concatenate([h1, e1])
    cols = np.concatenate([np.where(same, h2, e2), np.where(same, e2, h2)])
    G = sp.coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(3 * m, 3 * m))
    nc, lab = connected_components(G, directed=False)
    # first corner of each fan, and its vertex
    first = np.full(nc, 3 * m, dtype=np.int64)  # lowest corner of each fan
    np.minimum.at(first, lab, np.arange(3 * m))
    fan_vertex = Fr[first]
    o = np.lexsort((first, fan_vertex))
    is_first = np.ones(nc, dtype=bool)
    is_first[o[1:]] = fan_vertex[o[1:]] != fan_vertex[o[:-1]]
    extra = ~is_first
    new_index = fan_vertex.copy()
    extra_fans = np.flatnonzero(extra)
    new_index[extra_fans] = n + np.arange(len(extra_fans))
    n_split = int(len(np.unique(fan_vertex[extra_fans])))
    return new_index[lab].reshape(m, 3), fan_vertex[extra_fans], n_split


def make_manifold(V: np.ndarray, F: np.ndarray, return_origin: bool = False):
    """Split non-manifold edges and vertices (see the module docstring, step 3).

    Parameters
    ----------
    V : (n, 3) float64, metres
    F : (m, 3) int64 without degenerate or duplicate faces

    Returns
    -------
    V2 (n2, 3) (old vertices first, copies appended), F2 (m, 3) and a dict with
    ``non_manifold_edges`` (edges that had more than two faces), ``vertices_split``
    (input vertices that now have several copies) and ``vertices_added`` (n2 - n); with
    ``return_origin`` also ``origin (n2,)``, the input vertex each output vertex copies.

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    >>> V2, F2, info = make_manifold(V, np.array([[0, 1, 2], [0, 3, 4]]))  # bowtie at vertex 0
    >>> len(V2), info["vertices_split"], info["vertices_added"]
    (6, 1, 1)
    """
    V2, F2, info, _, origin = _make_manifold(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64))
    return (V2, F2, info, origin) if return_origin else (V2, F2, info)


def _make_manifold(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, np.ndarray, dict, _Edges, np.ndarray]:
    """``make_manifold`` that also returns the edge table of the result and the origin of each
    vertex (faces keep their order)."""
    n0 = len(V)
    origin = np.arange(n0)
    E = _Edges(F, n0)
    n_nm = int((E.counts > 2).sum())
    empty = np.zeros(0, np.int64)
    g1, g2 = _choose_glued_pairs(V, F, E) if n_nm else (empty, empty)
    m1, m2 = E.manifold_pairs()
    F2, parents, _ = _split_fans(F, n0, np.concatenate([m1, g1]), np.concatenate([m2, g2]))
    origin = np.concatenate([origin, origin[parents]])
    if len(parents) == 0:
        F2 = F  # nothing split: same faces
    E_of = F if len(parents) == 0 else None  # the faces E describes (None: stale)
    # Rare: a cut face is still in the same fans as the glued pair at both ends of the edge.
    # Give such faces private copies of the edge's ends and split fans again (the last round
    # cuts every face of a remaining bad edge loose, so the loop always ends manifold).
    rounds = 8
    for it in range(rounds + 1):
        if n_nm == 0:  # splitting bowtie vertices alone cannot make an edge non-manifold
            break
        E, E_of = _Edges(F2, len(origin)), F2
        bad = np.flatnonzero(E.counts > 2)
        if len(bad) == 0:
            break
        keep = np.zeros(3 * len(F2), dtype=bool)
        if it < rounds:
            g1, g2 = _choose_glued_pairs(V[origin], F2, E)
            keep[g1] = keep[g2] = True
        H = np.concatenate([E.half_edges_of(bad[E.counts[bad] == k], int(k)).ravel()
                            for k in np.unique(E.counts[bad])])
        loose = H[~keep[H]]
        corners = sorted_unique(np.concatenate([loose, _corner_end(loose)]))
        Fr = F2.ravel().copy()
        origin = np.concatenate([origin, origin[Fr[corners]]])
        Fr[corners] = len(origin) - len(corners) + np.arange(len(corners))
        F2 = Fr.reshape(-1, 3)
        E = _Edges(F2, len(origin))
        m1, m2 = E.manifold_pairs()
        F2, parents, _ = _split_fans(F2, len(origin), m1, m2)
        origin = np.concatenate([origin, origin[parents]])
        E_of = None
    used = np.zeros(len(origin), dtype=bool)
    used[F2.ravel()] = True
    if not used.all():
        new = np.cumsum(used) - 1
        F2, origin = new[F2], origin[used]
        E_of = None
    copies = np.bincount(origin, minlength=n0)
    info = {"non_manifold_edges": n_nm, "vertices_split": int((copies > 1).sum()),
            "vertices_added": len(origin) - n0}
    if E_of is not F2:
        E = _Edges(F2, len(origin))
    return V[origin], F2, info, E, origin


def non_manifold_vertices(F: np.ndarray, n_vertices: int | None = None) -> np.ndarray:
    """Indices of vertices whose faces form more than one edge-connected fan.

    Parameters
    ----------
    F : (m, 3) int64 faces of an edge-manifold mesh (edges with more than two faces do not connect fans)
    n_vertices : int, optional

    Returns
    -------
    (k,) int64 sorted vertex indices.

    Example
    -------
    >>> non_manifold_vertices(np.array([[0, 1, 2], [0, 3, 4]])).tolist()
    [0]
    """
    F = np.asarray(F, dtype=np.int64)
    n = int(F.max()) + 1 if n_vertices is None else int(n_vertices)
    E = _Edges(F, n)
    m1, m2 = E.manifold_pairs()
    _, parents, _ = _split_fans(F, n, m1, m2)
    return sorted_unique(parents)


# ------------------------------------------------------------ 4. orientation
def _components(F: np.ndarray, E: _Edges) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    m = len(F)
    h1, h2 = E.manifold_pairs()
    fa, fb = h1 // 3, h2 // 3
    G = sp.coo_matrix((np.ones(len(fa), np.int8), (fa, fb)), shape=(m, m)).tocsr()
    nc, lab = connected_components(G, directed=False)
    return nc, lab, np.stack([fa, fb], 1), E.he_from[h1] == E.he_from[h2]


def orient_consistently(V: np.ndarray, F: np.ndarray) -> tuple[np.ndarray, dict]:
    """Re-wind faces so that every manifold edge is traversed in opposite directions by its two faces.

    Per edge-connected component the flip parity is propagated along a
    breadth-first spanning tree (pointer jumping, fully vectorised); the winding
    of the larger part by area is kept.  Components where the parity cannot be
    satisfied on every edge (non-orientable) are left unchanged.

    Parameters
    ----------
    V : (n, 3) float64, metres
    F : (m, 3) int64, edge-manifold

    Returns
    -------
    F2 (m, 3) and a dict with ``faces_flipped``, ``labels`` (m,) component of each
    face, ``orientable`` (c,) and ``closed`` (c,) bool per component, ``n_components``.

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    >>> F2, info = orient_consistently(V, np.array([[0, 1, 2], [1, 2, 3]]))
    >>> F2.tolist(), info["faces_flipped"]
    ([[0, 1, 2], [3, 2, 1]], 1)
    """
    return _orient(np.asarray(V, dtype=np.float64), np.asarray(F, dtype=np.int64))


def _orient(V: np.ndarray, F: np.ndarray, E: _Edges | None = None, area: np.ndarray | None = None):
    E = _Edges(F, len(V)) if E is None else E
    nc, lab, pairs, same = _components(F, E)
    s, orientable = _parity(F, nc, lab, pairs, same)
    area = _face_areas(V, F) if area is None else area
    boundary_faces = E.order[E.starts[E.counts == 1]] // 3
    closed = np.bincount(lab[boundary_faces], minlength=nc) == 0
    flipped_area = np.bincount(lab, weights=area * s, minlength=nc)
    total_area = np.bincount(lab, weights=area, minlength=nc)
    invert = flipped_area > 0.5 * total_area
    s = s ^ invert[lab]
    s &= orientable[lab]
    F2 = F.copy()
    F2[s] = F2[s][:, ::-1]
    return F2, {"faces_flipped": int(s.sum()), "labels": lab, "orientable": orientable, "closed": closed,
                "n_components": nc}


# --------------------------------------------------------------- 7. refine
def refine_long_edges(V: np.ndarray, F: np.ndarray, target_edge_length: float,
                      max_faces: int = 4_000_000) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, bool]:
    """Split every edge longer than ``target_edge_length`` by conforming longest-edge bisection.

    Each round bisects, at its midpoint, every edge that is longer than the
    target and is the longest edge of every face on it ("terminal" edges in
    Rivara's sense; ties are broken by a fixed edge order, so the longest-edge
    propagation path always ends and every round makes progress).  Both faces
    on a split edge are split, so the mesh stays conforming and manifold; the
    new triangles lie in their parent's plane, so the area is unchanged and
    the winding is kept.

    Parameters
    ----------
    V : (n, 3) float64, metres
    F : (m, 3) int64
    target_edge_length : float, metres (> 0)
    max_faces : int
        Stop before a round would make more faces than this.

    Returns
    -------
    V2 (n2, 3), F2 (m2, 3) (old vertices first, midpoints appended), ``parent (m2,)`` the
    input face each new face lies in, number of edges split, and whether the cap stopped it.

    Example
    -------
    >>> V = np.array([[0, 0, 0], [4, 0, 0], [4, 1, 0], [0, 1, 0]], float)
    >>> V2, F2, parent, n_split, capped = refine_long_edges(V, np.array([[0, 1, 2], [0, 2, 3]]), 1.0)
    >>> bool(np.linalg.norm(V2[F2] - V2[np.roll(F2, 1, axis=1)], axis=2).max() <= 1.0), capped
    (True, False)
    """
    if not target_edge_length > 0:
        raise InputError(f"target edge length must be > 0 (got {target_edge_length})")
    V = np.asarray(V, dtype=np.float64)
    F_in = F = np.asarray(F, dtype=np.int64)
    parent = np.arange(len(F))
    total_split = 0
    capped = False
    def lengths(Fs):  # squared: the order of edges and the comparison with the target are the same
        out = np.empty(Fs.shape)
        for i in range(3):
            d = V[Fs[:, (i + 1) % 3]] - V[Fs[:, i]]
            out[:, i] = np.einsum("ij,ij->i", d, d)
        return out

    t2 = float(target_edge_length) ** 2
    L = lengths(F)  # (m, 3) squared length of the edge from corner i to i + 1, kept up to date
    for _ in range(MAX_REFINE_ROUNDS):
        # only faces with a long edge can take part: both faces of a long edge have it
        act = np.flatnonzero(L.max(axis=1) > t2)
        if len(act) == 0:
            break
        Fa = F[act]
        n_key = np.int64(len(V))
        he_from, he_to = Fa.ravel(), Fa[:, [1, 2, 0]].ravel()
        key = np.minimum(he_from, he_to) * n_key + np.maximum(he_from, he_to)
        _, ukey, inv, counts, _ = _group(key)
        inv = inv.reshape(-1, 3)
        length = np.zeros(len(ukey))
        length[inv.ravel()] = L[act].ravel()
        # global strict order of edges: by length, then by vertex key
        rank = np.empty(len(ukey), dtype=np.int64)
        rank[np.lexsort((ukey, length))] = np.arange(len(ukey))
        i_long = np.argmax(rank[inv], axis=1)
        e_long = inv[np.arange(len(act)), i_long]
        chosen = np.bincount(e_long, minlength=len(ukey))
        split = (chosen == counts) & (length > t2)
        sel = np.flatnonzero(split[e_long])
        if len(sel) == 0:
            break
        if len(F) + len(sel) > max_faces:
            capped = True
            break
        split_ids = np.flatnonzero(split)
        mid_index = np.full(len(ukey), -1, dtype=np.int64)
        mid_index[split_ids] = len(V) + np.arange(len(split_ids))
        lo, hi = ukey[split_ids] // n_key, ukey[split_ids] % n_key
        V = np.concatenate([V, 0.5 * (V[lo] + V[hi])])
        faces = act[sel]
        if F is F_in:
            F = F.copy()  # never modify the caller's array
        i = i_long[sel]
        a = F[faces, i]
        b = F[faces, (i + 1) % 3]
        c = F[faces, (i + 2) % 3]
        mid = mid_index[e_long[sel]]
        F[faces] = np.stack([a, mid, c], 1)
        F_new = np.stack([mid, b, c], 1)
        F = np.concatenate([F, F_new])
        L[faces] = lengths(F[faces])
        L = np.concatenate([L, lengths(F_new)])
        parent = np.concatenate([parent, parent[faces]])
        total_split += len(split_ids)
    return V, F, parent, total_split, capped


# ---------------------------------------------------------------- pipeline
def repair_mesh(V, F, config: RepairConfig | None = None, name: str = "") -> tuple[Surface, RepairReport]:
    """Repair a triangle mesh (see the module docstring for the steps, in order).

    Parameters
    ----------
    V : (n, 3) array_like of float, metres
    F : (m, 3) array_like of int
    config : RepairConfig, optional (defaults: ``RepairConfig()``)
    name : str, optional, given to the returned ``Surface``

    Returns
    -------
    (Surface, RepairReport).  The surface is edge-manifold, has no non-manifold vertex,
    and every orientable component is consistently oriented (outward when closed).

    Raises
    ------
    InputError
        No vertices, no faces, bad shapes or indices, NaN/inf coordinates, or only zero-area faces.

    Example
    -------
    >>> from autoseg_sim.geometry.primitives import sphere
    >>> V, F = sphere(1.0, 0.3)
    >>> s, rep = repair_mesh(V, F[:, ::-1], RepairConfig(refine=False))   # inward-facing sphere
    >>> rep.components_flipped_outward, rep.components_closed
    (1, (True,))
    """
    cfg = RepairConfig() if config is None else config
    V, F = _check_arrays(V, F)
    vertices_before, faces_before = len(V), len(F)
    area_before = float(_face_areas(V, F).sum())

    # 1. merge duplicate vertices, relative to the bounding box of the referenced vertices
    referenced = np.zeros(len(V), dtype=bool)
    referenced[F.ravel()] = True
    used = V[referenced]
    diag = float(np.linalg.norm(used.max(axis=0) - used.min(axis=0)))
    V, F, n_merged = merge_duplicate_vertices(V, F, cfg.merge_tolerance * diag)

    # 2. degenerate and duplicate faces, unreferenced vertices
    cross = _face_cross(V, F)
    degenerate = _degenerate_faces(V, F, cross)
    area = 0.5 * np.linalg.norm(cross, axis=1)  # face areas; faces keep their order until step 7
    del cross
    n_degenerate = int(degenerate.sum())
    if n_degenerate == len(F):
        raise InputError(f"mesh has only zero-area faces ({len(F)} faces)")
    degenerate_area = float(area[degenerate].sum())
    origin = np.flatnonzero(~degenerate)  # input face of each face
    F, area = F[~degenerate], area[~degenerate]
    dup = _duplicate_faces(F)
    n_dup = int(dup.sum())
    duplicate_area = float(area[dup].sum())
    F, area, origin = F[~dup], area[~dup], origin[~dup]
    V, F, n_unref = _compact(V, F)

    # 3. manifold edges and vertices
    V, F, info, E, _ = _make_manifold(V, F)

    # 4. consistent orientation per component
    F, oinfo = _orient(V, F, E, area)
    lab, orientable, closed, nc = oinfo["labels"], oinfo["orientable"], oinfo["closed"], oinfo["n_components"]

    # 5. closed components outward
    n_outward = 0
    if cfg.orient_outward and (closed & orientable).any():
        cnt = np.bincount(lab, minlength=nc).astype(np.float64)
        cen = V[F].mean(axis=1)
        centre = np.stack([np.bincount(lab, weights=cen[:, j], minlength=nc) / cnt for j in range(3)], 1)
        P0 = V[F[:, 0]] - centre[lab]
        P1 = V[F[:, 1]] - centre[lab]
        P2 = V[F[:, 2]] - centre[lab]
        vol = np.bincount(lab, weights=np.einsum("ij,ij->i", P0, _cross(P1, P2)) / 6.0, minlength=nc)
        turn = closed & orientable & (vol < 0)
        n_outward = int(turn.sum())
        t = turn[lab]
        F[t] = F[t][:, ::-1]

    # 6. drop small components (always keep the largest)
    comp_area = np.bincount(lab, weights=area, minlength=nc)
    drop = comp_area < cfg.min_component_area_fraction * comp_area.sum()
    drop[np.argmax(comp_area)] = False
    dropped_areas = tuple(float(a) for a in np.sort(comp_area[drop])[::-1])
    n_faces_dropped = 0
    n_v_dropped = 0
    if drop.any():
        keep_face = ~drop[lab]
        n_faces_dropped = int((~keep_face).sum())
        F, lab, origin = F[keep_face], lab[keep_face], origin[keep_face]
        V, F, n_v_dropped = _compact(V, F)

    # 7. refine long edges
    target = cfg.target_edge_length_m
    if target is None:
        target = DEFAULT_TARGET_DIAGONAL_FRACTION * float(np.linalg.norm(V.max(axis=0) - V.min(axis=0)))
    n_edge_split, capped, faces_pre = 0, False, len(F)
    if cfg.refine and target > 0:
        V, F, parent, n_edge_split, capped = refine_long_edges(V, F, target, cfg.max_refined_faces)
        lab, origin = lab[parent], origin[parent]

    surface = Surface(V, F, name=name)
    # components in the order of Surface.face_components: connected_components numbers them by
    # their lowest face, and Surface ranks them by area (largest first, stable)
    kept = np.flatnonzero(~drop)
    lowest = np.full(nc, len(F), dtype=np.int64)
    np.minimum.at(lowest, lab, np.arange(len(F)))
    kept = kept[np.argsort(lowest[kept], kind="stable")]
    final_area = np.bincount(lab, weights=surface.face_areas, minlength=nc)[kept]
    kept = kept[np.argsort(-final_area, kind="stable")]
    comp_closed, comp_orientable = closed[kept], orientable[kept]
    ncomp = len(kept)

    report = RepairReport(
        vertices_before=vertices_before,
        faces_before=faces_before,
        area_before_m2=area_before,
        merged_vertices=n_merged,
        degenerate_faces_dropped=n_degenerate,
        degenerate_faces_area_m2=degenerate_area,
        duplicate_faces_dropped=n_dup,
        duplicate_faces_area_m2=duplicate_area,
        unreferenced_vertices_dropped=n_unref,
        non_manifold_edges_split=info["non_manifold_edges"],
        non_manifold_vertices_split=info["vertices_split"],
        vertices_added_by_splitting=info["vertices_added"],
        faces_flipped=oinfo["faces_flipped"],
        components_flipped_outward=n_outward,
        non_orientable_components=int((~comp_orientable).sum()),
        components_dropped=int(drop.sum()),
        dropped_component_areas_m2=dropped_areas,
        faces_dropped_with_components=n_faces_dropped,
        vertices_dropped_with_components=n_v_dropped,
        target_edge_length_m=float(target),
        edges_split_by_refinement=int(n_edge_split),
        faces_added_by_refinement=int(len(F) - faces_pre),
        refinement_capped=bool(capped),
        vertices_after=surface.n_vertices,
        faces_after=surface.n_faces,
        area_after_m2=surface.area,
        n_components=ncomp,
        components_closed=tuple(bool(x) for x in comp_closed),
        components_orientable=tuple(bool(x) for x in comp_orientable),
        face_origin=_readonly(origin.astype(np.int64)),
    )
    return surface, report


#: ``autoseg_sim.repair`` (the package's lazy export) is this function.
repair = repair_mesh
