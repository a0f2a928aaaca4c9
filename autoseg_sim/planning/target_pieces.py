"""The part of one cell that is paint target: the pieces of a cell the path stage plans.

A real export's cell (a part, or a piece of one) may lie partly out of
sight: a door skin whose inner flange is hidden, a panel glimpsed through an
opening.  Only its paint target (``paint.paint_target``) gets passes; the
hidden faces stay part of the body (they occlude in the film and are kept
clear of by the tool), but no pass lies on them.

:func:`paint_target_pieces` cuts a cell to its target faces:

* a hidden region of the cell (an edge-connected set of non-target faces)
  smaller than ``hole_area_m2`` stays with the target: specks of faces the
  viewpoints miss, slits seen only edge-on.  The spray cannot leave them out,
  and leaving them out would cut the visible panel into fragments;
* what remains is split into its edge-connected pieces; each piece is
  planned as a cell of its own (a visible fragment is never joined to
  another across hidden faces), except pieces smaller than ``min_area_m2``
  (a speck of an interior part seen through an opening), which are left out
  and reported, unless the piece is the whole cell.

A cell with no target face gives no piece.  A cell wholly target gives
itself (unchanged: a generated scene, paint target everywhere, plans as
before).

Example
-------
A 1 x 1 m plane as one cell whose strip y > 0.8 m is hidden, and a 4 cm
hidden square at its centre: the strip is left out, the square is painted.

>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 1.0, edge_length=0.02))
>>> C = s.face_centroids
>>> hole = (np.abs(C[:, 0] - 0.5) < 0.02) & (np.abs(C[:, 1] - 0.4) < 0.02)
>>> target = (C[:, 1] < 0.8) & ~hole
>>> parts, rep = paint_target_pieces(s, np.ones(s.n_faces, bool), target, hole_area_m2=0.01, min_area_m2=0.01)
>>> len(parts), round(float(s.face_areas[parts[0]].sum()), 6), rep["hidden_faces_painted"] == int(hole.sum())
(1, 0.8, True)
>>> round(rep["area_left_out_m2"], 6)
0.2
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..geometry.surface import Surface

__all__ = ["paint_target_pieces"]


def paint_target_pieces(surface: Surface, cell_mask: np.ndarray, target: np.ndarray, *, hole_area_m2: float,
                        min_area_m2: float) -> tuple[list[np.ndarray], dict[str, Any]]:
    """The target pieces of one cell (module doc).

    Parameters
    ----------
    surface : the stage surface the cell is faces of (m faces)
    cell_mask : (m,) bool, the cell's faces
    target : (m,) bool, the paint target
    hole_area_m2 : hidden regions of the cell smaller than this (m^2) are painted with the target
    min_area_m2 : target pieces smaller than this (m^2) are left out, unless the piece is the whole cell

    Returns
    -------
    ``(pieces, report)``: ``pieces`` a list of (m,) bool masks, largest first; ``report`` with
    ``faces_left_out``, ``area_left_out_m2``, ``hidden_faces_painted``, ``hidden_area_painted_m2``,
    ``fragments_left_out`` (target pieces too small, left out) and ``fragment_area_m2``.
    """
    cell_mask = np.asarray(cell_mask, dtype=bool)
    target = np.asarray(target, dtype=bool)
    idx = np.flatnonzero(cell_mask)
    A_all = surface.face_areas
    rep: dict[str, Any] = {"faces_left_out": 0, "area_left_out_m2": 0.0, "hidden_faces_painted": 0,
                           "hidden_area_painted_m2": 0.0, "fragments_left_out": 0, "fragment_area_m2": 0.0}
    t = target[idx]
    if t.all():
        return [cell_mask.copy()], rep
    if not t.any():
        rep["faces_left_out"] = int(len(idx))
        rep["area_left_out_m2"] = float(A_all[idx].sum())
        return [], rep
    sub = surface.submesh(idx).surface
    A = sub.face_areas
    keep = t.copy()
    hid = np.flatnonzero(~t)
    hsub = sub.submesh(hid).surface
    hc = hsub.face_components
    h_area = np.bincount(hc, weights=A[hid])
    small_hole = h_area[hc] < hole_area_m2
    keep[hid[small_hole]] = True
    rep["hidden_faces_painted"] = int(small_hole.sum())
    rep["hidden_area_painted_m2"] = float(A[hid[small_hole]].sum())
    if keep.all():  # only specks hidden: the whole cell
        return [cell_mask.copy()], rep
    kid = np.flatnonzero(keep)
    kc = sub.submesh(kid).surface.face_components  # largest area first
    k_area = np.bincount(kc, weights=A[kid])
    pieces = []
    for k in range(len(k_area)):
        if k_area[k] < min_area_m2:
            rep["fragments_left_out"] += 1
            rep["fragment_area_m2"] += float(k_area[k])
            keep[kid[kc == k]] = False
            continue
        m = np.zeros(len(cell_mask), dtype=bool)
        m[idx[kid[kc == k]]] = True
        pieces.append(m)
    out = ~keep
    rep["faces_left_out"] = int(out.sum())
    rep["area_left_out_m2"] = float(A[out].sum())
    return pieces, rep
