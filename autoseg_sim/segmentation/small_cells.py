"""Cells too small or too narrow for the spray join a neighbour (no cell the spray cannot paint on its own).

:func:`merge_small_cells` takes a mesh whose faces carry cell labels (cells
may share vertices, as on a level cut before the cells are split apart), a
height per vertex (metres across the passes) and the integral of Gaussian
curvature per face, and merges, smallest first, every cell that is

* smaller than ``min_area_m2`` (about the pattern's footprint: its passes would
  be shorter than the pattern and repaint its neighbours anyway), or
* narrower than ``min_width_m`` (about one pass spacing: at most one pass of
  its own); the width of a cell is its *mean width* ``2 A / P`` (area over half
  the perimeter: the width of a long strip, the radius of a disk),

into one of the cells it shares boundary with.  The neighbour is chosen so
that the merged cell's passes stay within the geodesic-curvature limit where
possible.  Passes are geodesic offsets of a start curve that halves the
cell's integral of ``K`` (``planning.start_curve``), so by Gauss-Bonnet the
outermost pass of a cell of extent ``H`` across the passes and area ``A``
(passes about ``A / H`` long) bends on average by about

    kappa = |integral of K| / 2 / (A / H) = |integral K| H / (2 A)     (1/m);

the neighbours whose union passes the caller's ``accept`` test (the
topological stage: a monotone disk for the cell's height) come first, then
those whose union is a disk (Euler characteristic 1: the union of two disks
along one boundary arc; along two arcs it is an annulus); of those, the
ones the ones whose union keeps ``kappa`` within
``curvature_limit_per_m``, and of those the one sharing the longest
boundary (the most compact union, whose passes continue across the shared
edge); when no union keeps the limit, the one with the smallest ``kappa``.
A cell without a neighbour (a whole connected piece) stays, and is reported.

A cell whose every union would not be a disk (it would close a ring around a
hole) stays too, and is reported.  Otherwise the merge only relabels faces:
a small cell joins a neighbour even when ``accept`` refuses every union, and
the caller flags what its checks find (merging across an event of the Reeb
graph may make the cell non-monotone).

Example
-------
A 1 x 1 m square in four horizontal slabs, the top one 4 cm tall: the slab
is narrower than a 7.5 cm spacing and joins the slab below it.

>>> import numpy as np
>>> from autoseg_sim.geometry import primitives as P
>>> V, F = P.plane(1.0, 1.0, 0.02)
>>> y = V[F][:, :, 1].mean(axis=1)
>>> labels = np.digitize(y, [0.3, 0.6, 0.96])
>>> out = merge_small_cells(V, F, V[:, 1], labels, np.zeros(len(F)), min_area_m2=0.01, min_width_m=0.075)
>>> sorted(set(out.labels.tolist())), [(m["cell"], m["into"]) for m in out.merges]
([0, 1, 2], [(3, 2)])
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface

__all__ = ["SmallCellMerge", "merge_small_cells", "face_gaussian_integral"]


@dataclass(frozen=True)
class SmallCellMerge:
    """What :func:`merge_small_cells` did.

    labels : (m,) int64 new cell per face, ``0..k-1`` numbered by their lowest face
    merges : one dict per merge, in order: ``cell`` and ``into`` (input labels; ``into`` is the
        cell as it stood, named by its input label), ``area_m2``, ``width_m``, ``reason``,
        ``shared_boundary_m``, ``merged_curvature_per_m`` (the ``kappa`` of the union) and ``disk``
        (whether the union is a disk), ``accepted`` (whether ``accept`` passed it)
    kept_small : dicts ``{cell, area_m2, width_m, reason}`` for small cells that could not merge
    """

    labels: np.ndarray
    merges: list = field(default_factory=list)
    kept_small: list = field(default_factory=list)


def face_gaussian_integral(surface: Surface) -> np.ndarray:
    """(m,) integral of Gaussian curvature over each face (radians): every interior vertex's angle
    defect shared among its faces by area; boundary vertices (whose defect is the boundary's
    turning) contribute nothing.  Sums to the total interior angle defect."""
    F = surface.faces
    ang = surface.corner_angles
    A = surface.face_areas
    n = surface.n_vertices
    total = np.zeros(n)
    star = np.zeros(n)
    for i in range(3):
        np.add.at(total, F[:, i], ang[:, i])
        np.add.at(star, F[:, i], A)
    defect = 2.0 * math.pi - total
    defect[surface.boundary_vertices] = 0.0
    density = np.divide(defect, star, out=np.zeros(n), where=star > 0)
    return A * density[F].sum(axis=1)


def _cell_tables(S: Surface, h: np.ndarray, labels: np.ndarray, k: int):
    area = np.bincount(labels, weights=S.face_areas, minlength=k)
    E = S.edges
    length = np.linalg.norm(S.vertices[E[:, 1]] - S.vertices[E[:, 0]], axis=1)
    ef = S.edge_faces
    l0 = labels[ef[:, 0]]
    has1 = ef[:, 1] >= 0
    l1 = np.where(has1, labels[np.where(has1, ef[:, 1], 0)], -1)
    between = has1 & (l1 != l0)
    outer = ~has1
    perim = np.bincount(l0[outer | between], weights=length[outer | between], minlength=k)
    perim += np.bincount(l1[between], weights=length[between], minlength=k)
    a, b = np.minimum(l0[between], l1[between]), np.maximum(l0[between], l1[between])
    shared: list[dict[int, float]] = [dict() for _ in range(k)]
    if len(a):
        key = a * np.int64(k) + b
        uk, inv = np.unique(key, return_inverse=True)
        tot = np.bincount(inv.reshape(-1), weights=length[between])
        for kk, t in zip(uk.tolist(), tot.tolist()):
            x, y = divmod(kk, k)
            shared[x][y] = t
            shared[y][x] = t
    fh = h[S.faces]
    hmin = np.full(k, np.inf)
    hmax = np.full(k, -np.inf)
    np.minimum.at(hmin, labels, fh.min(axis=1))
    np.maximum.at(hmax, labels, fh.max(axis=1))
    return area, perim, shared, hmin, hmax


def _kappa(K: float, H: float, A: float) -> float:
    return abs(K) * H / (2.0 * A) if A > 0 else math.inf


def merge_small_cells(V, F, h, labels, face_curvature, *, min_area_m2: float, min_width_m: float,
                      curvature_limit_per_m: float = math.inf,
                      accept: Callable[[np.ndarray], bool] | None = None) -> SmallCellMerge:
    """Merge cells smaller than ``min_area_m2`` or narrower than ``min_width_m`` into neighbours
    (see the module docstring).

    Parameters
    ----------
    V : (n, 3) float64 metres;  F : (m, 3) int64 (cells meet along shared edges)
    h : (n,) float64 height across the passes, metres (gives each cell's extent ``H``)
    labels : (m,) int cell per face, ``0..k-1``
    face_curvature : (m,) integral of Gaussian curvature per face, radians
    min_area_m2, min_width_m : thresholds (0 disables each)
    curvature_limit_per_m : the pass geodesic-curvature limit the choice of neighbour respects
    accept : optional test of a union, given the (f,) indices into ``F`` of its faces; unions it
        accepts are preferred (see the module docstring)

    Returns
    -------
    SmallCellMerge (inputs are not modified)
    """
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    h = np.asarray(h, dtype=np.float64)
    lab = np.asarray(labels, dtype=np.int64)
    Kf = np.asarray(face_curvature, dtype=np.float64)
    if lab.shape != (len(F),) or Kf.shape != (len(F),) or h.shape != (len(V),):
        raise InputError("labels and face_curvature need one value per face, h one per vertex")
    if not (min_area_m2 >= 0 and min_width_m >= 0 and curvature_limit_per_m > 0):
        raise InputError("min_area_m2 and min_width_m must be >= 0, curvature_limit_per_m > 0")
    k = int(lab.max()) + 1 if len(lab) else 0
    S = Surface(V, F)
    area, perim, shared, hmin, hmax = _cell_tables(S, h, lab, k)
    K = np.bincount(lab, weights=Kf, minlength=k)
    area, perim, hmin, hmax, K = (x.tolist() for x in (area, perim, hmin, hmax, K))
    parent = list(range(k))

    def width(c: int) -> float:
        return 2.0 * area[c] / perim[c] if perim[c] > 0 else math.inf

    def why(c: int) -> str | None:
        if area[c] < min_area_m2:
            return f"area {area[c]:.4f} m^2 < {min_area_m2:.4f} m^2"
        if width(c) < min_width_m:
            return f"mean width {width(c):.4f} m < {min_width_m:.4f} m"
        return None

    members = [list() for _ in range(k)]  # face index arrays of each cell (merged lists)
    if k:
        order = np.argsort(lab, kind="stable")
        for c, faces in enumerate(np.split(order, np.cumsum(np.bincount(lab, minlength=k))[:-1])):
            members[c] = [faces]
    face_edges = S.face_edges

    def euler(c: int, d: int) -> int:
        f = np.concatenate(members[c] + members[d])
        return int(len(np.unique(F[f]))) - int(len(np.unique(face_edges[f]))) + int(len(f))

    heap = [(area[c], c) for c in range(k) if why(c) is not None]
    heapq.heapify(heap)
    merges, kept = [], []
    while heap:
        a, c = heapq.heappop(heap)
        if parent[c] != c or a != area[c]:
            continue
        reason = why(c)
        if reason is None:
            continue
        if not shared[c]:
            kept.append({"cell": c, "area_m2": area[c], "width_m": width(c),
                         "reason": reason + "; no neighbouring cell to join"})
            continue
        best = None
        for d, L in shared[c].items():
            A = area[c] + area[d]
            H = max(hmax[c], hmax[d]) - min(hmin[c], hmin[d])
            kap = _kappa(K[c] + K[d], H, A)
            ok = kap <= curvature_limit_per_m
            disk = euler(c, d) == 1
            good = disk and (accept is None or bool(accept(np.concatenate(members[c] + members[d]))))
            key = (0 if good else 1 if disk else 2, 0 if ok else 1, -L if ok else kap, -L, d)
            if best is None or key < best[0]:
                best = (key, d, L, kap, disk, good)
        _, d, L, kap, disk, good = best
        if not disk:  # every union would wrap around a hole (an annulus): no pass layout of one disk
            kept.append({"cell": c, "area_m2": area[c], "width_m": width(c),
                         "reason": reason + "; joined to any neighbour it would not be a disk"})
            continue
        merges.append({"cell": c, "into": d, "area_m2": area[c], "width_m": width(c), "reason": reason,
                       "shared_boundary_m": L, "merged_curvature_per_m": kap, "disk": disk,
                       "accepted": good})
        # d absorbs c
        parent[c] = d
        area[d] += area[c]
        perim[d] += perim[c] - 2.0 * L
        hmin[d] = min(hmin[d], hmin[c])
        hmax[d] = max(hmax[d], hmax[c])
        K[d] += K[c]
        members[d] = members[d] + members[c]
        members[c] = []
        del shared[d][c]
        for e, Le in shared[c].items():
            if e == d:
                continue
            shared[e].pop(c)
            shared[d][e] = shared[d].get(e, 0.0) + Le
            shared[e][d] = shared[d][e]
        shared[c] = {}
        if why(d) is not None:
            heapq.heappush(heap, (area[d], d))

    def root(x: int) -> int:
        while parent[x] != x:
            x = parent[x]
        return x

    roots = np.array([root(c) for c in range(k)], dtype=np.int64)
    raw = roots[lab] if k else lab
    first = np.full(k, len(raw), dtype=np.int64)
    np.minimum.at(first, raw, np.arange(len(raw)))
    present = np.flatnonzero(first < len(raw))
    new = np.full(k, -1, dtype=np.int64)
    new[present[np.argsort(first[present], kind="stable")]] = np.arange(len(present))
    return SmallCellMerge(labels=new[raw], merges=merges, kept_small=kept)
