"""Monotone disk decomposition of a cell for a height function: one cell per arc of the Reeb graph.

:func:`reeb_decomposition` takes a cell mesh, a piecewise-linear height
``h`` and the critical values, and:

1. cuts the mesh along the iso-lines ``h = c`` of every critical value
   (:func:`autoseg_sim.geometry.isocut.cut_along_levels`: vertices inserted
   on crossed edges, so boundaries follow the level sets exactly);
2. splits the faces into *slab pieces*: connected components of faces lying
   between the same two consecutive levels (no critical value inside, so
   each piece is a product ``level curve x interval``);
3. merges pieces across every *regular* level-set component: the level-set
   components at a cut level are the connected sets of mesh edges lying on
   that level (cut edges, and boundary edges lying on the level, such as the
   straight top of a hole); a component with exactly one piece just below it
   and exactly one just above it is not an event of the Reeb graph (the
   level-set component continues unchanged through it), so the two pieces
   are one arc and are merged.  A component where pieces split or merge (two
   on one side) or begin or end is a node and stays a cell boundary.  The
   rule needs no knowledge of which vertex was critical: extra cut levels
   are merged away again, so the critical values only have to include all
   true ones;
4. optionally (``prune_height > 0``) prunes Reeb-graph branches lower than
   ``prune_height`` that begin or end at a boundary extremum (boundary
   wiggles) into the cell they join, and (``level_tolerance > 0``) cuts
   critical values chained closer than ``2 level_tolerance`` as one level,
   snapping the vertices within their span onto it;
5. verifies every final cell (:func:`check_cells`): it must be a topological
   disk (connected, Euler characteristic 1, one boundary loop) and monotone
   (every level set is one connected curve).  Monotone is checked as: no
   interior critical vertex (vertices on merged regular nodes excepted: ties
   there change no level set but the node's own, which is connected), and
   ``h`` along the boundary loop has exactly one minimum run and one maximum
   run (runs of equal values count once; wiggles lower than ``prune_height``
   ignored), with boundary vertices away from plateaus having a regular link
   when nothing was pruned; or, for a cap, a constant boundary with a single
   interior extremum.  Then for every regular value the level set has exactly
   two boundary crossings and no closed component, hence is one arc (up to
   stubs inside pruned wiggles);
6. with ``coarsen``, cuts the input mesh again along only the levels that carry a boundary
   between two cells (:func:`coarsen_cut`) and carries the cells over: the
   same cells with the same boundaries, without the extra vertices and thin
   faces of the hundreds of critical levels that run through the middle of
   the cells (on focus at 200k faces the full cut had 3.3 times the input's
   faces, the coarse one 1.04 times).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry import primitives as P
>>> V, F = P.plane(1.0, 1.0, 0.05)
>>> c = V[:, :2].mean(axis=0)
>>> keep = np.abs(V[F][:, :, :2] - [0.5, 0.5]).max(axis=(1, 2)) > 0.2   # a square hole
>>> F = F[keep]
>>> h = V[:, 1] + 0.1 * V[:, 0]
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.segmentation.critical_points import critical_points
>>> d = reeb_decomposition(V, F, h, critical_points(Surface(V, F), h).levels)
>>> d.n_cells, bool(d.checks.ok.all())
(4, True)
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph

from ..geometry.isocut import LevelCut, cut_along_levels, split_by_labels
from ..geometry.surface import Surface
from .critical_points import link_sign_changes
from .morse_height import simplify_loop_values

__all__ = ["ReebDecomposition", "CellChecks", "reeb_decomposition", "relabelled", "check_cells", "slab_pieces",
           "merge_regular_pieces", "cluster_levels", "snap_to_levels"]


@dataclass(frozen=True)
class CellChecks:
    """Per-cell verification results (arrays of length ``n_cells``)."""

    euler: np.ndarray          # Euler characteristic
    loops: np.ndarray          # number of boundary loops
    components: np.ndarray     # number of edge-connected components
    interior_critical: np.ndarray  # interior critical vertices
    boundary_minima: np.ndarray    # minimum runs along the boundary loop
    boundary_maxima: np.ndarray    # maximum runs along the boundary loop
    irregular_boundary: np.ndarray  # boundary vertices (off plateaus) with a non-regular link
    disk: np.ndarray           # bool
    monotone: np.ndarray       # bool
    height: np.ndarray         # max h - min h per cell

    @property
    def ok(self) -> np.ndarray:
        return self.disk & self.monotone

    def problems(self) -> list[str]:
        out = []
        for c in np.flatnonzero(~self.ok):
            why = []
            if not self.disk[c]:
                why.append(f"not a disk (chi {int(self.euler[c])}, {int(self.loops[c])} boundary loops, "
                           f"{int(self.components[c])} components)")
            if not self.monotone[c]:
                why.append(f"not monotone ({int(self.interior_critical[c])} interior critical vertices, "
                           f"{int(self.boundary_minima[c])} boundary minima, {int(self.boundary_maxima[c])} maxima, "
                           f"{int(self.irregular_boundary[c])} irregular boundary vertices)")
            out.append(f"cell {int(c)}: " + "; ".join(why))
        return out


@dataclass(frozen=True)
class ReebDecomposition:
    """Result of :func:`reeb_decomposition`.

    cut : the LevelCut of the input mesh (its ``faces`` are what ``labels`` refer to)
    labels : (m2,) int64 final cell per face of ``cut.faces``, 0..n_cells-1
    split_vertices, split_faces, split_parent : the cut mesh with the cells made vertex-disjoint
        (``split_by_labels``; same faces in the same order as ``cut.faces``; ``split_parent`` the
        index in ``cut.vertices`` of each split vertex)
    pieces : (m2,) int64 slab piece per face
    n_cells, n_pieces : counts
    checks : CellChecks of the final cells
    exempt : (n2,) bool over ``cut.vertices``: vertices on regular nodes that were merged (not
        counted as interior critical points by the checks), or None
    """

    cut: LevelCut
    labels: np.ndarray
    pieces: np.ndarray
    n_cells: int
    n_pieces: int
    checks: CellChecks
    split_vertices: np.ndarray
    split_faces: np.ndarray
    split_parent: np.ndarray
    exempt: np.ndarray | None = None


def slab_pieces(surface: Surface, band: np.ndarray) -> tuple[int, np.ndarray]:
    """Connected components of faces with equal ``band`` (edge adjacency): ``(count, piece per face)``."""
    fa = surface.face_adjacency
    same = band[fa[:, 0]] == band[fa[:, 1]]
    a = fa[same]
    m = surface.n_faces
    G = sp.csr_matrix((np.ones(len(a)), (a[:, 0], a[:, 1])), shape=(m, m))
    return csgraph.connected_components(G, directed=False)


def _union(cell: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Relabel ``cell`` (per piece, current cell ids) so that the cells in each pair are one (ids compacted)."""
    k = int(cell.max()) + 1
    G = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(k, k))
    _, lab = csgraph.connected_components(G, directed=False)
    return lab[cell]


def merge_regular_pieces(surface: Surface, values: np.ndarray, on_level: np.ndarray, levels: np.ndarray,
                         band: np.ndarray, pieces: np.ndarray, n_pieces: int,
                         prune_height: float = 0.0) -> tuple[int, np.ndarray, np.ndarray]:
    """Merge slab pieces into Reeb-graph arcs, then prune short boundary branches.

    The *nodes* are the level-set components at the cut levels: connected sets of mesh edges lying on
    one level (cut edges and boundary edges on the level).  Each node has the cells just below it and
    the cells just above it (through the faces on its edges).

    1. A node with exactly one cell below and one above is regular (the level-set component goes
       through unchanged): the two cells are one arc and are merged.
    2. With ``prune_height > 0``: a *leaf* cell (at one end it meets no node that has other cells:
       a level-set component is born or dies at a boundary extremum there, which is checked) lower
       than ``prune_height`` is merged into the cell it shares most node edges with at its other end,
       and removed from that node (persistence simplification of the Reeb graph: boundary wiggles,
       such as a staircase boundary along mesh edges, make no cells of their own).  Leaves are pruned
       lowest first, one per node and target per round.

    Both are repeated until nothing changes.  Returns ``(n_cells, cell per piece, merged)`` with
    ``merged (n,)`` bool: vertices on a node that was merged as regular, or where a leaf was pruned
    into its target (they end up inside a cell; for every level other than the node's own they are
    regular points, and on a pruning node the level set has a stub lower than ``prune_height``).
    """
    cell = np.arange(n_pieces)
    e = surface.edges
    merged_v = np.zeros(surface.n_vertices, dtype=bool)
    on = on_level[e[:, 0]] & on_level[e[:, 1]] & (values[e[:, 0]] == values[e[:, 1]])
    idx = np.flatnonzero(on)
    if len(idx) == 0 or n_pieces <= 1:
        return n_pieces, cell, merged_v
    n = surface.n_vertices
    le = e[idx]
    ef = surface.edge_faces[idx]
    Gv = sp.csr_matrix((np.ones(len(le)), (le[:, 0], le[:, 1])), shape=(n, n))
    _, vcomp = csgraph.connected_components(Gv, directed=False)
    node = vcomp[le[:, 0]]
    k = np.searchsorted(levels, values[le[:, 0]])
    sides = np.full(ef.shape, -1, dtype=np.int64)
    for col in (0, 1):
        f = ef[:, col]
        ok = f >= 0
        b = np.where(ok, band[np.where(ok, f, 0)], -10)
        sides[:, col] = np.where(ok & (b == k), 0, np.where(ok & (b == k + 1), 1, -1))
    fp = np.where(ef >= 0, pieces[np.where(ef >= 0, ef, 0)], -1)
    # incidence records (node, side, piece)
    rn = np.concatenate([node, node])
    rs = np.concatenate([sides[:, 0], sides[:, 1]])
    rp = np.concatenate([fp[:, 0], fp[:, 1]])
    ok = rs >= 0
    rk = np.unique((rn[ok] * 2 + rs[ok]) * np.int64(n_pieces) + rp[ok])
    rec = np.stack([(rk // n_pieces) // 2, (rk // n_pieces) % 2, rk % n_pieces], axis=1)
    active = np.ones(len(rec), dtype=bool)
    # edges with a face on each side: node, piece below/above (for shared-edge counts)
    two = (sides[:, 0] >= 0) & (sides[:, 1] >= 0) & (sides[:, 0] != sides[:, 1])
    pe = np.stack([node[two], fp[two, 0], fp[two, 1]], axis=1)
    # per piece: value range and its range over boundary vertices (a leaf's free end must be there)
    F = surface.faces
    fvals = values[F]
    pmin = np.full(n_pieces, np.inf)
    pmax = np.full(n_pieces, -np.inf)
    np.minimum.at(pmin, pieces, fvals.min(axis=1))
    np.maximum.at(pmax, pieces, fvals.max(axis=1))
    bnd = surface.boundary_vertices[F]
    pbmin = np.full(n_pieces, np.inf)
    pbmax = np.full(n_pieces, -np.inf)
    np.minimum.at(pbmin, pieces, np.where(bnd, fvals, np.inf).min(axis=1))
    np.maximum.at(pbmax, pieces, np.where(bnd, fvals, -np.inf).max(axis=1))
    ncomp = int(vcomp.max()) + 1
    merged_nodes = np.zeros(ncomp, dtype=bool)
    pruned_nodes = np.zeros(ncomp, dtype=bool)
    for _ in range(4 * n_pieces + 10):
        ra = rec[active]
        tk = np.unique((ra[:, 0] * 2 + ra[:, 1]) * np.int64(n_pieces) + cell[ra[:, 2]])
        t = np.stack([(tk // n_pieces) // 2, (tk // n_pieces) % 2, tk % n_pieces], axis=1)
        if len(t) == 0:
            break
        cnt = np.zeros((ncomp, 2), dtype=np.int64)
        np.add.at(cnt, (t[:, 0], t[:, 1]), 1)
        regular = (cnt[:, 0] == 1) & (cnt[:, 1] == 1)
        tr = t[regular[t[:, 0]]]
        tr = tr[np.lexsort((tr[:, 1], tr[:, 0]))]
        pairs = np.stack([tr[0::2, 2], tr[1::2, 2]], axis=1)
        keep_pair = pairs[:, 0] != pairs[:, 1]
        regular_nodes = tr[0::2, 0][keep_pair]
        pairs = pairs[keep_pair]
        if len(pairs):
            merged_nodes[regular_nodes] = True
            cell = _union(cell, pairs)
            continue
        if prune_height <= 0:
            break
        nc = int(cell.max()) + 1
        cmin = np.full(nc, np.inf)
        cmax = np.full(nc, -np.inf)
        cbmin = np.full(nc, np.inf)
        cbmax = np.full(nc, -np.inf)
        np.minimum.at(cmin, cell, pmin)
        np.maximum.at(cmax, cell, pmax)
        np.minimum.at(cbmin, cell, pbmin)
        np.maximum.at(cbmax, cell, pbmax)
        # an incidence is an interface when its node has another cell on the opposite side
        key = (t[:, 0] * 2 + t[:, 1]) * nc + t[:, 2]
        flipped = (t[:, 0] * 2 + (1 - t[:, 1])) * nc + t[:, 2]
        same_opp = np.isin(flipped, key)
        opp = (cnt[t[:, 0], 1 - t[:, 1]] - same_opp) > 0
        has_bottom = np.zeros(nc, dtype=bool)
        has_top = np.zeros(nc, dtype=bool)
        has_bottom[t[opp & (t[:, 1] == 1), 2]] = True
        has_top[t[opp & (t[:, 1] == 0), 2]] = True
        height = cmax - cmin
        leaf_bottom = ~has_bottom & has_top & (cbmin <= cmin)
        leaf_top = ~has_top & has_bottom & (cbmax >= cmax)
        leaf = (leaf_bottom | leaf_top) & (height < prune_height)
        if not leaf.any():
            break
        # candidate targets: across node edges, counted per (leaf, other cell), on active records only
        pe_c = np.stack([pe[:, 0], cell[pe[:, 1]], cell[pe[:, 2]]], axis=1)
        src = np.concatenate([pe_c[:, 1], pe_c[:, 2]])
        dst = np.concatenate([pe_c[:, 2], pe_c[:, 1]])
        sel = leaf[src] & (src != dst)
        if not sel.any():
            break
        pk, pc = np.unique(np.stack([src[sel], dst[sel]], axis=1), axis=0, return_counts=True)
        order = np.lexsort((pk[:, 1], -pc, pk[:, 0]))
        pk = pk[order]
        best = pk[np.r_[True, pk[1:, 0] != pk[:-1, 0]]]
        # lowest leaves first; a cell takes part in one prune per round
        best = best[np.argsort(height[best[:, 0]], kind="stable")]
        used: set[int] = set()
        chosen = []
        for x, d in best.tolist():
            if x in used or d in used:
                continue
            used.add(x)
            used.add(d)
            chosen.append((x, d))
        chosen = np.asarray(chosen, dtype=np.int64)
        # the nodes where a leaf meets its target: their vertices end up inside the merged cell, a
        # level-set stub lower than the prune height (a noise saddle there is no event of the cell)
        lo_c, hi_c = np.minimum(pe_c[:, 1], pe_c[:, 2]), np.maximum(pe_c[:, 1], pe_c[:, 2])
        ck = np.minimum(chosen[:, 0], chosen[:, 1]) * np.int64(nc) + np.maximum(chosen[:, 0], chosen[:, 1])
        pruned_nodes[pe_c[np.isin(lo_c * np.int64(nc) + hi_c, ck), 0]] = True
        leaf_cells = np.zeros(nc, dtype=bool)
        leaf_cells[chosen[:, 0]] = True
        active &= ~leaf_cells[cell[rec[:, 2]]]
        cell = _union(cell, chosen)
    nc = int(cell.max()) + 1
    mv = merged_nodes[node] | pruned_nodes[node]
    merged_v[le[mv].ravel()] = True
    return nc, cell, merged_v


def _run_extrema(g: np.ndarray) -> tuple[int, int]:
    """Minimum and maximum runs of a circular sequence (runs of equal values count once)."""
    if len(g) == 0:
        return 0, 0
    keep = g != np.roll(g, 1)
    r = g[keep]
    if len(r) <= 1:
        return 0, 0
    prev, nxt = np.roll(r, 1), np.roll(r, -1)
    return int(np.sum((r < prev) & (r < nxt))), int(np.sum((r > prev) & (r > nxt)))


def check_cells(V: np.ndarray, F: np.ndarray, h: np.ndarray, labels: np.ndarray, tolerance: float = 0.0,
                exempt: np.ndarray | None = None) -> CellChecks:
    """Verify that each labelled cell is a disk and monotone for ``h`` (see the module docstring).

    ``V (n, 3), F (m, 3), h (n,), labels (m,)`` with labels 0..k-1; cells need not be vertex-disjoint
    (they are split here).  ``tolerance`` (unit of ``h``): boundary wiggles lower than this are
    ignored (the boundary values are simplified by ``simplify_loop_values`` before counting their
    extrema, and the per-vertex link test of boundary vertices is skipped); 0 checks the exact
    piecewise-linear function.  ``exempt (n,)`` bool: vertices not to count as interior critical
    points (those on regular nodes that were merged: degenerate ties there, e.g. on snapped
    plateaus, do not change any level set but the node's own, which is connected).
    """
    labels = np.asarray(labels, dtype=np.int64)
    _, F2, vp = split_by_labels(V, F, labels)
    return _check_split(Surface(V, F), F2, vp, np.asarray(h, dtype=np.float64)[vp], labels, tolerance, exempt)


def _check_split(S: Surface, F2: np.ndarray, vp: np.ndarray, h2: np.ndarray, labels: np.ndarray,
                 tolerance: float, exempt: np.ndarray | None) -> CellChecks:
    """``check_cells`` on the unsplit surface ``S`` (its edge tables serve) and the split faces ``F2``
    (same faces, vertices duplicated per cell: vertex ``i`` of ``F2`` is ``vp[i]`` of ``S``), ``h2``
    the height on the split vertices."""
    k = int(labels.max()) + 1 if len(labels) else 0
    n2 = len(vp)
    vlab = np.zeros(n2, dtype=np.int64)
    vlab[F2.ravel()] = np.repeat(labels, 3)
    nv = np.bincount(vlab, minlength=k)
    nf = np.bincount(labels, minlength=k)
    ef = S.edge_faces
    l0 = labels[ef[:, 0]]
    has1 = ef[:, 1] >= 0
    l1 = np.where(has1, labels[np.where(has1, ef[:, 1], 0)], -1)
    two_cells = has1 & (l1 != l0)
    ne = np.bincount(l0, minlength=k) + np.bincount(l1[two_cells], minlength=k)
    euler = nv - ne + nf
    fa = S.face_adjacency
    same = labels[fa[:, 0]] == labels[fa[:, 1]]
    fa = fa[same]
    m = len(labels)
    G = sp.csr_matrix((np.ones(len(fa)), (fa[:, 0], fa[:, 1])), shape=(m, m))
    ncomp, fcomp = csgraph.connected_components(G, directed=False)
    comps = np.bincount(np.unique(labels * np.int64(ncomp) + fcomp) // ncomp, minlength=k)
    # boundary half-edges of every cell, in split vertex ids, following the face winding
    cell_boundary = ~has1 | two_cells
    fe = S.face_edges
    hb = cell_boundary[fe]
    src = F2[hb]
    dst = np.roll(F2, -1, axis=1)[hb]
    nb = np.bincount(np.r_[src, dst], minlength=n2)
    out_deg = np.bincount(src, minlength=n2)
    pinched = np.bincount(vlab[out_deg > 1], minlength=k) > 0  # a cell touching itself at a vertex
    succ = np.full(n2, -1, dtype=np.int64)
    succ[src] = dst
    loops = np.zeros(k, dtype=np.int64)
    bmin = np.zeros(k, dtype=np.int64)
    bmax = np.zeros(k, dtype=np.int64)
    irregular = np.zeros(k, dtype=np.int64)
    const_boundary = np.zeros(k, dtype=bool)
    ch = link_sign_changes(F2, h2, n2)
    seen = np.zeros(n2, dtype=bool)
    for v0 in np.flatnonzero(out_deg == 1):
        if seen[v0] or pinched[vlab[v0]]:
            continue
        loop = [v0]
        seen[v0] = True
        v = succ[v0]
        while v >= 0 and v != v0 and not seen[v]:
            seen[v] = True
            loop.append(v)
            v = succ[v]
        loop = np.asarray(loop, dtype=np.int64)
        c = vlab[v0]
        loops[c] += 1
        g = h2[loop]
        mn, mx = _run_extrema(simplify_loop_values(g, tolerance) if tolerance > 0 else g)
        bmin[c] += mn
        bmax[c] += mx
        if np.all(g == g[0]):
            const_boundary[c] = True
        if tolerance <= 0:
            # off-plateau vertices (both loop neighbours differ) must have a regular link
            prev, nxt = np.roll(g, 1), np.roll(g, -1)
            off = (prev != g) & (nxt != g)
            strict_ext = off & (((g < prev) & (g < nxt)) | ((g > prev) & (g > nxt)))
            want = np.where(strict_ext, 0, 1)
            irregular[c] += int((off & (ch[loop] != want)).sum())
    interior = nb == 0
    icrit = interior & (ch != 2)
    if exempt is not None:
        icrit &= ~np.asarray(exempt, dtype=bool)[vp]
    interior_critical = np.bincount(vlab[icrit], minlength=k)
    interior_extrema = np.bincount(vlab[interior & (ch == 0)], minlength=k)
    disk = (euler == 1) & (loops == 1) & (comps == 1) & ~pinched
    regular_sweep = (interior_critical == 0) & (bmin == 1) & (bmax == 1) & (irregular == 0)
    cap = const_boundary & (interior_critical == 1) & (interior_extrema == 1)
    monotone = regular_sweep | cap
    hmin = np.full(k, np.inf)
    hmax = np.full(k, -np.inf)
    np.minimum.at(hmin, vlab, h2)
    np.maximum.at(hmax, vlab, h2)
    return CellChecks(euler=euler, loops=loops, components=comps, interior_critical=interior_critical,
                      boundary_minima=bmin, boundary_maxima=bmax, irregular_boundary=irregular, disk=disk,
                      monotone=monotone, height=hmax - hmin)


def cluster_levels(values, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Cut levels for the critical ``values``: ``(levels, radii)``.

    Sorted values closer than ``2 tol`` are chained into one group (single linkage); each group is
    cut once, at the midpoint of its span, with the snap radius ``span / 2`` (just enough to reach
    every value of the group, so an isolated critical value snaps nothing and creates no flat
    faces).  Groups are more than ``2 tol`` apart, so the radii of consecutive levels never overlap
    and no vertex is within reach of two levels.  ``tol = 0`` gives the distinct values.

    >>> lv, r = cluster_levels([0.0, 0.001, 0.5, 0.5004, 1.0], 0.001)
    >>> lv.tolist(), [round(float(x), 6) for x in r]
    ([0.0005, 0.5002, 1.0], [0.0005, 0.0002, 0.0])
    """
    v = np.unique(np.asarray(values, dtype=np.float64))
    if tol <= 0 or len(v) <= 1:
        return v, np.zeros(len(v))
    brk = np.flatnonzero(np.diff(v) > 2 * tol) + 1
    starts = np.r_[0, brk]
    ends = np.r_[brk, len(v)] - 1
    lo, hi = v[starts], v[ends]
    mid = 0.5 * (lo + hi)
    # a few ulps more than half the span, so the group's own extreme values are inside after rounding
    slack = 8 * np.finfo(np.float64).eps * np.maximum(np.abs(lo), np.abs(hi))
    return mid, 0.5 * (hi - lo) + slack


def snap_to_levels(h: np.ndarray, levels: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """``h`` with every value within ``radii[k]`` of ``levels[k]`` replaced by ``levels[k]`` exactly.

    With non-overlapping radii a snapped vertex keeps its order against every vertex that is not
    snapped (a vertex between it and its level would be within the radius too), so the snapped
    field's critical points are the original ones off the levels and degenerate ones on them.
    """
    h = np.asarray(h, dtype=np.float64)
    out = h.copy()
    if len(levels) == 0:
        return out
    j = np.searchsorted(levels, h)
    for cand in (np.maximum(j - 1, 0), np.minimum(j, len(levels) - 1)):
        near = np.abs(h - levels[cand]) <= radii[cand]
        out[near] = levels[cand][near]
    return out


def reeb_decomposition(V, F, h, critical_levels, *, snap: float = 1e-9, prune_height: float = 0.0,
                       level_tolerance: float = 0.0, coarsen: bool = False) -> ReebDecomposition:
    """Cut ``(V, F)`` along the level sets of ``h`` through ``critical_levels`` and keep one cell per
    Reeb-graph arc (see the module docstring).  Cells are verified but not required to pass: check
    ``result.checks.ok``.

    Parameters
    ----------
    V : (n, 3) float64, metres;  F : (m, 3) int64;  h : (n,) float64
    critical_levels : (k,) values of ``h`` at (at least) every critical vertex
    snap : relative snap tolerance of the cut (see ``cut_along_levels``)
    prune_height : leaf cells lower than this (unit of ``h``) are merged into their neighbour (see
        :func:`merge_regular_pieces`) and the verification ignores boundary wiggles lower than it;
        0 (default) gives the exact Reeb graph of the piecewise-linear ``h``
    level_tolerance : critical values closer than twice this (unit of ``h``) are cut as one level
        (:func:`cluster_levels`) and vertices within the level's radius are snapped onto it
        (:func:`snap_to_levels`).  Snapping never changes how a vertex compares with a neighbour
        that is not snapped, so every critical point of the snapped field lies on a cut level
        (degenerate ones on plateaus where a noisy boundary ran along a level set) and the
        decomposition is exact for it; ``cut.values`` is the snapped field.
    coarsen : after the cells are found and verified on the full cut, cut the input again along
        only the levels that carry a cell boundary (:func:`coarsened`; default False): same
        cells, far fewer faces.
    """
    h = np.asarray(h, dtype=np.float64)
    levels, radii = cluster_levels(critical_levels, level_tolerance)
    if level_tolerance > 0:
        h = snap_to_levels(h, levels, radii)
    cut = cut_along_levels(V, F, h, levels, snap=snap)
    s = Surface(cut.vertices, cut.faces)
    n_pieces, pieces = slab_pieces(s, cut.band)
    n_cells, cell_of_piece, merged_v = merge_regular_pieces(s, cut.values, cut.on_level, cut.levels, cut.band,
                                                            pieces, n_pieces, prune_height)
    raw = cell_of_piece[pieces]
    # number cells by their lowest face index (deterministic)
    first = np.full(n_cells, len(raw))
    np.minimum.at(first, raw, np.arange(len(raw)))
    rank = np.empty(n_cells, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(n_cells)
    labels = rank[raw].astype(np.int64)
    V2, F2, vp = split_by_labels(cut.vertices, cut.faces, labels)
    checks = _check_split(s, F2, vp, cut.values[vp], labels, prune_height, merged_v)
    dec = ReebDecomposition(cut=cut, labels=labels, pieces=pieces.astype(np.int64), n_cells=int(n_cells),
                            n_pieces=int(n_pieces), checks=checks, split_vertices=V2, split_faces=F2,
                            split_parent=vp, exempt=merged_v)
    return coarsened(V, F, dec, snap=snap) if coarsen else dec


def relabelled(dec: ReebDecomposition, labels: np.ndarray, prune_height: float = 0.0) -> ReebDecomposition:
    """``dec`` with other cells on the same cut (``labels (m2,)`` over ``dec.cut.faces``, ``0..k-1``),
    e.g. after small cells were merged: split arrays and checks recomputed (``prune_height`` as
    given to :func:`reeb_decomposition`)."""
    labels = np.asarray(labels, dtype=np.int64)
    cut = dec.cut
    s = Surface(cut.vertices, cut.faces)
    V2, F2, vp = split_by_labels(cut.vertices, cut.faces, labels)
    checks = _check_split(s, F2, vp, cut.values[vp], labels, prune_height, dec.exempt)
    return replace(dec, labels=labels, n_cells=int(labels.max()) + 1 if len(labels) else 0, checks=checks,
                   split_vertices=V2, split_faces=F2, split_parent=vp)


def coarsened(V, F, dec: ReebDecomposition, *, snap: float = 1e-9) -> ReebDecomposition:
    """``dec`` (a decomposition of ``(V, F)``) with its cut redone along only the levels that bound
    a cell (:func:`coarsen_cut`), or ``dec`` itself when that changes nothing or is not consistent.

    The cells, their number and their checks stay those found on the full cut; ``pieces`` then
    gives each coarse face the slab piece of one of the full cut's faces it covers (``n_pieces``
    still counts the full cut's).  The field is the one that was cut (``dec.cut.values`` on the
    input vertices, snapping included).
    """
    V = np.asarray(V, dtype=np.float64)
    coarse = coarsen_cut(V, F, dec.cut.values[:len(V)], dec.cut, dec.labels, dec.pieces, snap=snap)
    if coarse is None:
        return dec
    cut, labels, pieces = coarse
    V2, F2, vp = split_by_labels(cut.vertices, cut.faces, labels)
    return replace(dec, cut=cut, labels=labels, pieces=pieces, split_vertices=V2, split_faces=F2, split_parent=vp)


def boundary_levels(surface: Surface, cut: LevelCut, labels: np.ndarray) -> np.ndarray:
    """(k,) bool over ``cut.levels``: does the level carry an edge between two different cells?

    ``surface`` is the cut mesh (``cut.vertices``, ``cut.faces``), ``labels`` a cell per face.
    Cells are unions of slab pieces, so every edge between two cells lies on a cut level.
    """
    ef = surface.edge_faces
    inner = ef[:, 1] >= 0
    e = np.flatnonzero(inner)
    two = labels[ef[e, 0]] != labels[ef[e, 1]]
    E = surface.edges[e[two]]
    used = np.zeros(len(cut.levels), dtype=bool)
    if len(E) == 0 or len(cut.levels) == 0:
        return used
    on = cut.on_level[E].all(axis=1)
    val = cut.values[E[on, 0]]
    k = np.clip(np.searchsorted(cut.levels, val), 0, len(cut.levels) - 1)
    left = np.clip(k - 1, 0, len(cut.levels) - 1)
    k = np.where(np.abs(cut.levels[left] - val) < np.abs(cut.levels[k] - val), left, k)
    used[k] = True
    return used


def coarsen_cut(V, F, h, cut: LevelCut, labels: np.ndarray, pieces: np.ndarray, *, snap: float = 1e-9):
    """Cut ``(V, F)`` again along only the levels that carry a cell boundary, and carry the cells over.

    Every critical value is cut first (so that the Reeb graph can be read off the slab pieces),
    but after merging most levels run through the middle of a cell; each of their crossings
    leaves extra vertices and thin faces in the cell meshes (on a 1.15M-face body the cut mesh
    had 2.75 times the faces).  Within one input face, the faces of the full cut lying between
    two consecutive kept levels form a convex polygon crossed only by levels that separate no
    cells, so they all belong to one cell: that cell is the label of the coarse faces of that
    input face and band.  The cells are the same regions with the same boundaries (cut points
    on the input edges are the same).

    Returns ``(coarse cut, labels (m3,), pieces (m3,))``, each coarse face taking the label and
    slab piece of the first full-cut face of its (input face, band), or None when every level is
    kept or the transfer is not consistent (then the full cut stands).
    """
    s = Surface(cut.vertices, cut.faces)
    used = boundary_levels(s, cut, labels)
    if used.all():
        return None
    coarse = cut_along_levels(V, F, h, cut.levels[used], snap=snap)
    if len(coarse.levels) != int(used.sum()):
        return None  # kept levels closer than the snap tolerance: keep the full cut
    # band of every fine face counted in kept levels only (levels at or below the face)
    kept_below = np.r_[0, np.cumsum(used)]
    fine_band = kept_below[cut.band]
    nb = len(coarse.levels) + 1
    fine_key = cut.parent_face * nb + fine_band
    coarse_key = coarse.parent_face * nb + coarse.band
    order = np.argsort(fine_key, kind="stable")
    fk = fine_key[order]
    first = np.r_[True, fk[1:] != fk[:-1]]
    keys = fk[first]
    lab_first = labels[order][first]
    piece_first = pieces[order][first]
    # every fine face of a (input face, band) must share the cell, and every coarse face must find one
    grp = np.cumsum(first) - 1
    if np.any(labels[order] != lab_first[grp]):
        return None
    j = np.searchsorted(keys, coarse_key)
    if np.any(j >= len(keys)) or np.any(keys[np.minimum(j, len(keys) - 1)] != coarse_key):
        return None
    return coarse, lab_first[j].astype(np.int64), piece_first[j].astype(np.int64)
