"""The borders of the painted cells, sampled and classified: free edges, seams and open borders.

Passes end where their cell ends, and what a pass should do there depends
on what lies beyond:

``FREE``  a border of the body (a mesh boundary edge of the input surface:
          window openings, wheel arches, panel ends, or where parts of an
          export meet without sharing edges).  Nothing beyond it gets paint
          from another cell: the passes must paint past it
          (``pass_modifiers.free_edges``).
``SEAM``  a border shared with another cell that has passes: both cells'
          films add up there (``pass_modifiers.seams`` blends them).
``OPEN``  a border shared with a cell that has no passes (a cell too small for
          any): the surface goes on, but nobody paints it, so the passes go on
          across it as across a free edge (onto the surface).

The cells are the faces of ``surface`` carrying the same label; on a surface
cut into vertex-disjoint cells (the path stage) a border is a boundary edge
of ``surface`` whose position matches a boundary edge of another cell, on
an uncut surface an edge between faces of two labels.  A boundary edge of
``surface`` that lies on the boundary of ``body`` (the uncut input; default
``surface``) is free; one matching no other cell is free too -- unless the
surface goes on just beyond it (``probe_m``): cuts whose two sides were
triangulated differently, and parts of an export that meet without sharing
edges, are seams to the cell found there.

Every border edge is sampled at most ``step_m`` apart (midpoints of equal
pieces); each sample carries its cell, the unit edge tangent, the unit
outward *conormal* (in the plane of the cell's face, perpendicular to the
edge, pointing away from the cell), the face normal, its kind and the
neighbouring cell (-1 beyond a free edge).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 0.5, edge_length=0.1))
>>> labels = (s.face_centroids[:, 0] > 0.5).astype(np.int64)      # two cells side by side
>>> b = cell_boundaries(s, labels, painted_cells=[0, 1], step_m=0.05)
>>> sorted(set(b.kind.tolist())) == [FREE, SEAM], round(float(b.length_m[b.kind == SEAM].sum()), 6)
(True, 1.0)
>>> i = np.flatnonzero((b.kind == SEAM) & (b.cell == 0))[0]
>>> b.conormal[i].round(6).tolist()                                # cell 0 lies at x < 0.5
[1.0, 0.0, 0.0]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from .offset_passes import free_boundary_edges

FREE, SEAM, OPEN = 0, 1, 2
KIND_NAMES = {FREE: "free", SEAM: "seam", OPEN: "open"}


@dataclass(frozen=True)
class CellBoundaries:
    """Samples of the cell borders (module doc).

    points (q, 3) m; tangent, conormal, normal (q, 3) unit; cell (q,) int64; kind (q,) int8
    (``FREE``, ``SEAM``, ``OPEN``); neighbour (q,) int64 (-1 beyond a free edge); length_m (q,) the
    border length each sample stands for, m.
    """

    points: np.ndarray
    tangent: np.ndarray
    conormal: np.ndarray
    normal: np.ndarray
    cell: np.ndarray
    kind: np.ndarray
    neighbour: np.ndarray
    length_m: np.ndarray

    def __len__(self) -> int:
        return len(self.points)

    def select(self, cell: int | None = None, kinds=(FREE, SEAM, OPEN)) -> np.ndarray:
        """Indices of the samples of ``cell`` (all cells when None) of the given kinds."""
        m = np.isin(self.kind, np.asarray(kinds, dtype=np.int8))
        if cell is not None:
            m &= self.cell == int(cell)
        return np.flatnonzero(m)

    def lengths(self) -> dict[str, float]:
        """Border length per kind, m (each border between two cells counts once per cell)."""
        return {KIND_NAMES[k]: float(self.length_m[self.kind == k].sum()) for k in (FREE, SEAM, OPEN)}


def _edge_frames(surface: Surface, e: np.ndarray, f: np.ndarray):
    """For edges ``e`` (k, 2) of faces ``f`` (k,): unit tangent, outward conormal and face normal."""
    V = surface.vertices
    A, B = V[e[:, 0]], V[e[:, 1]]
    third = V[surface.faces[f]].sum(axis=1) - A - B
    t = B - A
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
    n = surface.face_normals[f]
    u = np.cross(t, n)
    u /= np.maximum(np.linalg.norm(u, axis=1, keepdims=True), 1e-300)
    u *= np.where(np.einsum("ij,ij->i", u, third - A) > 0, -1.0, 1.0)[:, None]
    return A, B, t, u, n


def cell_boundaries(surface: Surface, cell_labels, *, body: Surface | None = None, painted_cells=None,
                    step_m: float = 0.01, probe_m: float | None = 0.005) -> CellBoundaries:
    """Sample and classify the borders of the cells ``cell_labels`` (m,) of ``surface`` (module doc).

    Parameters
    ----------
    surface : the surface the labels refer to (a cut stage surface or the input itself)
    cell_labels : (m,) int cell of each face (-1: no cell; such faces are ignored)
    body : the uncut input surface (default ``surface``): boundary edges on its boundary are free
    painted_cells : ids of the cells that have passes (default every cell); a border to any other
        cell is ``OPEN``
    step_m : largest distance between samples along a border, m (> 0)
    probe_m : a border sample that would be free is probed this far beyond it along its conormal
        (default 5 mm; None or 0: no probe): where ``surface`` lies within half that of the probe
        point, the surface goes on, and the sample is a seam (or open border) to the cell found
        there, or no border at all when that is its own cell
    """
    lab = np.asarray(cell_labels, dtype=np.int64)
    if lab.shape != (surface.n_faces,):
        raise InputError(f"cell_labels must have one entry per face ({surface.n_faces})")
    if not step_m > 0:
        raise InputError(f"border sample step must be > 0, got {step_m!r}")
    painted = np.unique(lab[lab >= 0]) if painted_cells is None else np.asarray(list(painted_cells), np.int64)
    V = surface.vertices
    e_all, ef = surface.edges, surface.edge_faces
    # 1) boundary edges of the surface (cuts between vertex-disjoint cells, and the body's borders)
    bnd = np.flatnonzero(ef[:, 1] < 0)
    bnd = bnd[lab[ef[bnd, 0]] >= 0]
    free = np.zeros(len(e_all), dtype=bool)
    free[free_boundary_edges(surface, body)] = True
    rows_e, rows_f, rows_nb, rows_free = [], [], [], []
    if len(bnd):
        mid = 0.5 * (V[e_all[bnd, 0]] + V[e_all[bnd, 1]])
        cand = bnd[~free[bnd]]
        nb = -np.ones(len(bnd), np.int64)
        if len(cand):
            from scipy.spatial import cKDTree

            cm = 0.5 * (V[e_all[cand, 0]] + V[e_all[cand, 1]])
            tol = 1e-6 * max(surface.diagonal, 1e-12) + 1e-9
            tree = cKDTree(mid)
            k = min(6, len(bnd))
            d, j = tree.query(cm, k=k)
            d, j = np.asarray(d).reshape(len(cand), k), np.asarray(j).reshape(len(cand), k)
            own = lab[ef[cand, 0]]
            other = lab[ef[bnd[np.minimum(j, len(bnd) - 1)], 0]]
            ok = (d <= tol) & (other != own[:, None]) & (j < len(bnd))
            has = ok.any(axis=1)
            first = np.argmax(ok, axis=1)
            pos = np.searchsorted(bnd, cand)
            nb[pos[has]] = other[has, first[has]]
        rows_e.append(bnd)
        rows_f.append(ef[bnd, 0])
        rows_nb.append(nb)
        rows_free.append(free[bnd] | (nb < 0))
    # 2) interior edges between two labelled cells (an uncut surface)
    inner = np.flatnonzero(ef[:, 1] >= 0)
    la, lb = lab[ef[inner, 0]], lab[ef[inner, 1]]
    diff = (la != lb) & (la >= 0) & (lb >= 0)
    if diff.any():
        ie = inner[diff]
        for side, nb_side in ((0, 1), (1, 0)):
            rows_e.append(ie)
            rows_f.append(ef[ie, side])
            rows_nb.append(lab[ef[ie, nb_side]])
            rows_free.append(np.zeros(len(ie), dtype=bool))
    if not rows_e:
        z = np.zeros((0, 3))
        return CellBoundaries(z, z.copy(), z.copy(), z.copy(), np.zeros(0, np.int64), np.zeros(0, np.int8),
                              np.zeros(0, np.int64), np.zeros(0))
    E = np.concatenate(rows_e)
    Fc = np.concatenate(rows_f)
    NB = np.concatenate(rows_nb)
    FR = np.concatenate(rows_free)
    A, B, t, u, n = _edge_frames(surface, e_all[E], Fc)
    kind = np.where(FR, FREE, np.where(np.isin(NB, painted), SEAM, OPEN)).astype(np.int8)
    NB = np.where(FR, -1, NB)
    L = np.linalg.norm(B - A, axis=1)
    cnt = np.maximum(1, np.ceil(L / step_m - 1e-9)).astype(np.int64)
    rep = np.repeat(np.arange(len(E)), cnt)
    k = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    w = ((k + 0.5) / cnt[rep])[:, None]
    P = A[rep] * (1 - w) + B[rep] * w
    cell, kind, NB, u = lab[Fc][rep], kind[rep], NB[rep], u[rep]
    keep = np.ones(len(P), dtype=bool)
    if probe_m and probe_m > 0 and np.any(kind == FREE):
        # a border with surface just beyond it is no free edge: a cut whose two sides do not match
        # edge for edge, or parts of an export that meet without sharing edges
        from .closest_points import ClosestPoints

        i = np.flatnonzero(kind == FREE)
        _, _, f, d = ClosestPoints(surface).query(P[i] + probe_m * u[i])
        beyond = d <= 0.5 * probe_m
        other = lab[f]
        j = i[beyond]
        nb = other[beyond]
        keep[j[(nb == cell[j]) | (nb < 0)]] = False       # the same cell goes on: no border at all
        NB[j] = nb
        kind[j] = np.where(np.isin(nb, painted), SEAM, OPEN).astype(np.int8)
    return CellBoundaries(points=P[keep], tangent=t[rep][keep], conormal=u[keep], normal=n[rep][keep],
                          cell=cell[keep], kind=kind[keep], neighbour=NB[keep], length_m=(L / cnt)[rep][keep])
