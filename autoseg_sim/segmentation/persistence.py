"""Topological persistence of a height on a mesh, and its simplification (noise is not topology).

A height ``h`` on the vertices of a triangle mesh, read as the piecewise-linear
function with ties broken by vertex index (the symbolic perturbation of
:mod:`autoseg_sim.segmentation.critical_points`), has a minimum wherever a
component of the sublevel set ``{h <= t}`` is born and a merge wherever two
such components join.  The *lower-star pairing* sweeps the vertices in
increasing order and, at a vertex joining several components, pairs the
younger minimum (the higher one) with that vertex: its *persistence* is the
height difference between the two, in the unit of ``h`` (metres for the
topological stage's heights).  Maxima are paired the same way on ``-h``.
This is the 0-dimensional persistence of the lower-star filtration
(Edelsbrunner, Letscher and Zomorodian 2002), computed by union-find in
``O(E alpha(n))``; on a surface with boundary it pairs boundary extrema with
boundary saddles too (a staircase boundary along mesh edges gives many such
pairs, each as high as a stair).  The lowest minimum and the highest maximum
of every connected component are never paired (essential); holes are not
extremum-saddle pairs and are untouched.

:func:`simplify_height` removes every extremum of persistence below a
threshold ``tau`` (but above zero: a pair of zero persistence is a tie on a
flat run, which the symbolic perturbation already resolves) and no other one: the returned ``g`` has exactly the kept
minima as local minima and the kept maxima as local maxima (interior and
boundary alike), agrees with ``h`` outside the flattened basins and differs
from it by less than ``tau`` (plus the spacing of raised values, below) anywhere.  It follows Tierny and Pascucci,
"Generalized topological simplification of scalar fields on surfaces" (IEEE
TVCG 18(12), 2012): a sweep up from the kept minima in order of height gives
every other vertex a value just above the vertex it was reached from (so it
has a lower neighbour and is no minimum), a sweep down from the kept maxima
does the same for maxima, and the two alternate until neither changes
anything.  Values raised by a sweep are spaced ``STEP_FRACTION`` of the
range apart in sweep order, so no tie is left for the index order to break
and no level cut snaps a flattened vertex onto a kept extremum's level (the
change can exceed the persistence by that spacing times the vertices of a
flattened basin).

Example
-------
A strip of six vertices with a shallow dip (persistence 0.1) and a deep one:

>>> import numpy as np, scipy.sparse as sp
>>> A = sp.diags([1.0, 1.0], [-1, 1], shape=(6, 6), format="csr")
>>> h = np.array([0.0, 1.0, 0.9, 1.0, 2.0, 0.5])
>>> p = persistence_pairs(A, h)
>>> p.minima.tolist(), p.min_saddles.tolist(), [round(float(x), 9) for x in p.min_persistence]
([2, 5], [1, 4], [0.1, 1.5])
>>> g, report = simplify_height(A, h, 0.2)
>>> report.cancelled_minima, report.minima_kept, bool(np.abs(g - h).max() <= 0.1 + 1e-6)
(1, 2, True)
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

import numba
import numpy as np
import scipy.sparse as sp

from ..errors import InputError

__all__ = ["PersistencePairs", "SimplifyReport", "persistence_pairs", "simplify_height", "local_extrema"]

#: Up-and-down sweeps of :func:`simplify_height` before it gives up (Tierny and Pascucci report
#: convergence in a few; a run that needs more is reported as not converged).
MAX_SWEEPS = 20

#: The spacing of the values a sweep gives, as a fraction of the range of the height.
STEP_FRACTION = 1e-7


@dataclass(frozen=True)
class PersistencePairs:
    """Extremum-saddle pairs of a height (see the module docstring); persistence in the unit of ``h``.

    minima, min_saddles, min_persistence : (p,) the paired minima, the vertices where their
        sublevel components died, and ``h[saddle] - h[minimum]``
    maxima, max_saddles, max_persistence : the same for maxima (``h[maximum] - h[saddle]``)
    essential_minima, essential_maxima : (c,) the unpaired extrema (one of each per component)
    """

    minima: np.ndarray
    min_saddles: np.ndarray
    min_persistence: np.ndarray
    maxima: np.ndarray
    max_saddles: np.ndarray
    max_persistence: np.ndarray
    essential_minima: np.ndarray
    essential_maxima: np.ndarray


@dataclass(frozen=True)
class SimplifyReport:
    """What :func:`simplify_height` did (plain numbers, for ``segmentation.json``).

    threshold : pairs of persistence strictly below this were cancelled (unit of ``h``)
    cancelled_minima, cancelled_maxima : how many extrema were removed (paired ones, and with a
        boundary given, inside essential ones replaced by a boundary vertex)
    minima_kept, maxima_kept : local minima and maxima of the result
    max_cancelled_persistence : the largest persistence cancelled (0 when none)
    max_change : ``max |g - h|``
    changed_vertices : vertices whose value changed
    sweeps : up-and-down sweeps run;  converged : the result has only the kept extrema
    """

    threshold: float
    cancelled_minima: int
    cancelled_maxima: int
    minima_kept: int
    maxima_kept: int
    max_cancelled_persistence: float
    max_change: float
    changed_vertices: int
    sweeps: int
    converged: bool

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def _csr(adjacency, n: int) -> tuple[np.ndarray, np.ndarray]:
    if not sp.issparse(adjacency):
        raise InputError(f"adjacency must be a scipy sparse matrix, got {type(adjacency).__name__}")
    if adjacency.shape != (n, n):
        raise InputError(f"adjacency has shape {adjacency.shape}, expected ({n}, {n}) for {n} heights")
    A = sp.csr_matrix(adjacency, copy=True)
    A = (A + A.T).tocsr()
    A.setdiag(0)
    A.eliminate_zeros()
    A.sort_indices()
    return A.indptr.astype(np.int64), A.indices.astype(np.int64)


def _check_h(h) -> np.ndarray:
    h = np.asarray(h, dtype=np.float64)
    if h.ndim != 1 or h.size == 0:
        raise InputError(f"height must be a non-empty (n,) array (got shape {h.shape})")
    if not np.all(np.isfinite(h)):
        raise InputError("height contains NaN or inf")
    return h


@numba.njit(cache=True)
def _find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        nxt = parent[x]
        parent[x] = root
        x = nxt
    return root


@numba.njit(cache=True)
def _lower_star_pairs(indptr, indices, order, rank):
    """0-dim persistence by union-find: (minimum, saddle) pairs and the essential minima (vertex ids).

    ``order`` lists the vertices in increasing (h, index) order, ``rank`` is its inverse.  Every
    component is represented by its oldest (lowest-rank) minimum.
    """
    n = len(order)
    parent = np.arange(n)
    oldest = np.arange(n)  # per root: the lowest-rank vertex of the component
    done = np.zeros(n, np.bool_)
    pm = np.empty(n, np.int64)
    ps = np.empty(n, np.int64)
    k = 0
    roots = np.empty(64, np.int64)
    for i in range(n):
        v = order[i]
        nr = 0
        for j in range(indptr[v], indptr[v + 1]):
            w = indices[j]
            if not done[w]:
                continue
            r = _find(parent, w)
            seen = False
            for q in range(nr):
                if roots[q] == r:
                    seen = True
                    break
            if not seen:
                if nr == len(roots):
                    bigger = np.empty(2 * nr, np.int64)
                    bigger[:nr] = roots
                    roots = bigger
                roots[nr] = r
                nr += 1
        done[v] = True
        if nr == 0:
            continue  # v is a minimum: a new component, its own root
        # the component with the oldest minimum survives; every other one dies at v
        best = roots[0]
        for q in range(1, nr):
            if rank[oldest[roots[q]]] < rank[oldest[best]]:
                best = roots[q]
        for q in range(nr):
            r = roots[q]
            if r != best:
                pm[k] = oldest[r]
                ps[k] = v
                k += 1
                parent[r] = best
        parent[v] = best
    ess = []
    for v in range(n):
        if parent[v] == v:
            ess.append(oldest[v])
    return pm[:k].copy(), ps[:k].copy(), np.array(ess, dtype=np.int64)


def _order(h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((np.arange(len(h)), h)).astype(np.int64)
    rank = np.empty(len(h), dtype=np.int64)
    rank[order] = np.arange(len(h), dtype=np.int64)
    return order, rank


def persistence_pairs(adjacency, height) -> PersistencePairs:
    """Extremum-saddle pairs of ``height (n,)`` on the vertex graph ``adjacency (n, n)`` (any symmetric
    sparse matrix, e.g. ``Surface.vertex_adjacency``): see the module docstring.

    Isolated vertices (no edge) count as components of their own, with an essential minimum and
    maximum each.
    """
    h = _check_h(height)
    indptr, indices = _csr(adjacency, len(h))
    order, rank = _order(h)
    mn, ms, emin = _lower_star_pairs(indptr, indices, order, rank)
    # maxima: the same sweep on -h, ties in the reversed index order so that "higher" means the same
    order_r = np.lexsort((-np.arange(len(h)), -h)).astype(np.int64)
    rank_r = np.empty(len(h), dtype=np.int64)
    rank_r[order_r] = np.arange(len(h), dtype=np.int64)
    mx, xs, emax = _lower_star_pairs(indptr, indices, order_r, rank_r)
    return PersistencePairs(minima=mn, min_saddles=ms, min_persistence=h[ms] - h[mn],
                            maxima=mx, max_saddles=xs, max_persistence=h[mx] - h[xs],
                            essential_minima=np.sort(emin), essential_maxima=np.sort(emax))


def local_extrema(indptr: np.ndarray, indices: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) bool masks of the local minima and maxima of ``g`` on a CSR graph (ties by index)."""
    n = len(g)
    rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(indptr))
    gw, gv = g[indices], g[rows]
    higher = (gw > gv) | ((gw == gv) & (indices > rows))
    has_lower = np.zeros(n, dtype=bool)
    has_higher = np.zeros(n, dtype=bool)
    has_lower[rows[~higher]] = True
    has_higher[rows[higher]] = True
    deg = np.diff(indptr) > 0
    return deg & ~has_lower, deg & ~has_higher


def _sweep(indptr, indices, g: np.ndarray, seeds: np.ndarray, tie: int, step: float) -> np.ndarray:
    """One upward sweep from ``seeds``: every vertex reached, in the order ``(g, tie * index)``,
    keeps its value when that is above the last value given, else gets the last value plus
    ``step``; a vertex reached from no seed keeps its value.  ``tie = +1`` for ``h`` (ties go to the
    higher index, as in ``critical_points``), ``-1`` for ``-h`` (the same order reversed)."""
    out = g.copy()
    inq = np.zeros(len(g), dtype=bool)
    heap = [(float(g[s]), tie * int(s)) for s in seeds.tolist()]
    heapq.heapify(heap)
    inq[seeds] = True
    last_v, last_k = -np.inf, -len(g) - 1
    ip, ix = indptr.tolist(), indices.tolist()
    gl = g.tolist()
    while heap:
        val, key = heapq.heappop(heap)
        v = tie * key
        if val > last_v or (val == last_v and key > last_k):
            nv = val
        else:
            nv = max(last_v + step, float(np.nextafter(last_v, np.inf)))
        out[v] = nv
        last_v, last_k = nv, key
        for j in range(ip[v], ip[v + 1]):
            w = ix[j]
            if not inq[w]:
                inq[w] = True
                heapq.heappush(heap, (gl[w], tie * w))
    return out


def _boundary_essential(indptr, indices, h: np.ndarray, ess: np.ndarray, boundary: np.ndarray, tau: float,
                        sign: int) -> tuple[np.ndarray, int]:
    """Essential extrema (one per component; ``sign`` +1 minima, -1 maxima) that lie inside a
    component with a boundary, less than ``tau`` beyond its lowest (highest) boundary vertex, replaced
    by that boundary vertex; returns the extrema to keep and how many were replaced."""
    from scipy.sparse.csgraph import connected_components

    n = len(h)
    A = sp.csr_matrix((np.ones(len(indices)), indices, indptr), shape=(n, n))
    _, comp = connected_components(A, directed=False)
    out = ess.copy()
    moved = 0
    for i, v in enumerate(ess.tolist()):
        if boundary[v]:
            continue
        on = np.flatnonzero(boundary & (comp == comp[v]))
        if len(on) == 0:
            continue
        key = sign * h[on]
        # the lowest boundary vertex in the (h, index) order for minima, the highest for maxima
        b = int(on[np.lexsort((sign * on, key))[0]])
        if sign * (h[b] - h[v]) < tau:
            out[i] = b
            moved += 1
    return out, moved


def simplify_height(adjacency, height, threshold: float, boundary=None) -> tuple[np.ndarray, SimplifyReport]:
    """``(g, report)``: ``height`` with every extremum of persistence below ``threshold`` removed.

    Parameters
    ----------
    adjacency : (n, n) scipy sparse vertex adjacency (e.g. ``Surface.vertex_adjacency``)
    height : (n,) float64, e.g. metres
    threshold : float >= 0, same unit; 0 returns ``height`` unchanged
    boundary : optional (n,) bool, the vertices on the boundary of the surface.  The lowest and the
        highest point of a component are never paired; given the boundary, one that lies inside and
        less than ``threshold`` below (above) the component's lowest (highest) boundary vertex is
        cancelled too, that boundary vertex kept instead: noise that lifts an inside vertex a hair
        above the boundary makes no extremum of the body (a monotone cell has its extrema on its
        boundary)

    Returns
    -------
    g : (n,) float64 new array (the input is not modified); ``|g - h| < threshold``, and ``g``
        equals ``h`` wherever no cancelled basin was flattened
    report : SimplifyReport
    """
    h = _check_h(height)
    try:
        tau = float(threshold)
    except (TypeError, ValueError):
        raise InputError(f"persistence threshold must be a number (got {threshold!r})") from None
    if not tau >= 0:
        raise InputError(f"persistence threshold must be >= 0 (got {threshold!r})")
    indptr, indices = _csr(adjacency, len(h))
    pairs = persistence_pairs(adjacency, h)
    # pairs of zero persistence are ties (a flat run of equal values, split by the index order):
    # the symbolic perturbation is already exact there, flattening would only move the values
    cut_min = (pairs.min_persistence > 0) & (pairs.min_persistence < tau)
    cut_max = (pairs.max_persistence > 0) & (pairs.max_persistence < tau)
    ess_min, ess_max, moved_min, moved_max = pairs.essential_minima, pairs.essential_maxima, 0, 0
    if boundary is not None and tau > 0:
        b = np.asarray(boundary, dtype=bool)
        if b.shape != h.shape:
            raise InputError(f"boundary must be one bool per vertex ({len(h)}), got shape {b.shape}")
        ess_min, moved_min = _boundary_essential(indptr, indices, h, ess_min, b, tau, 1)
        ess_max, moved_max = _boundary_essential(indptr, indices, h, ess_max, b, tau, -1)
    keep_min = np.unique(np.r_[ess_min, pairs.minima[~cut_min]]).astype(np.int64)
    keep_max = np.unique(np.r_[ess_max, pairs.maxima[~cut_max]]).astype(np.int64)
    g = h.copy()
    # raised values are spaced a little more than a level cut snaps (``isocut``: 1e-9 of the range),
    # so a flattened vertex is never snapped onto the level of the extremum it was flattened against
    step = STEP_FRACTION * float(np.ptp(h))
    sweeps = 0
    converged = True
    if cut_min.any() or cut_max.any() or moved_min or moved_max:
        converged = False
        for sweeps in range(1, MAX_SWEEPS + 1):
            g = _sweep(indptr, indices, g, keep_min, 1, step)
            g = -_sweep(indptr, indices, -g, keep_max, -1, step)
            is_min, is_max = local_extrema(indptr, indices, g)
            if int(is_min.sum()) == len(keep_min) and int(is_max.sum()) == len(keep_max):
                converged = bool(is_min[keep_min].all() and is_max[keep_max].all())
                if converged:
                    break
    is_min, is_max = local_extrema(indptr, indices, g)
    cancelled = np.r_[pairs.min_persistence[cut_min], pairs.max_persistence[cut_max]]
    report = SimplifyReport(
        threshold=tau, cancelled_minima=int(cut_min.sum()) + moved_min,
        cancelled_maxima=int(cut_max.sum()) + moved_max,
        minima_kept=int(is_min.sum()), maxima_kept=int(is_max.sum()),
        max_cancelled_persistence=float(cancelled.max()) if len(cancelled) else 0.0,
        max_change=float(np.abs(g - h).max()), changed_vertices=int(np.count_nonzero(g != h)),
        sweeps=int(sweeps), converged=bool(converged))
    return g, report
