"""Each pass faster by its area share (``[plan] pass_speed = "area"``), within its cell or across seams.

At the planned speed a pass lays the film of a plane raster over its length
times the spacing.  Passes whose nearest-area share is smaller (fill passes
among the offsets, the outer pass of a cell whose width is no multiple of
the spacing, a single pass along a strip narrower than a spacing, two
cells' outer passes close together at their seam) would lay more paint
than their area needs; each moves faster by the ratio (at most
``max_factor``, the top speed over the planned speed), so that the paint
matches the area.  Spacing and geometry are unchanged.

The share of a pass is the area of the faces nearer to one of its points
than to any other pass's (a discrete Voronoi split, straight-line
distance), plus the half-spacing strip beyond the free edges of the body
(``offset_passes.free_edge_strip``: beyond an opening no other pass paints,
so a pass along it keeps its paint for the film to reach the edge):

* per cell (``joint = False``, ``[path] seams = false``): over the faces of
  the pass's own cell (``offset_passes.area_speed_factors``), as each cell
  were an island;
* across cells (``joint = True``, ``[path] seams = true``): over every face,
  among the passes of every cell, so that at a seam the two cells' outer
  passes share the strip between them by distance and the paint laid across
  the seam is that of its area whatever the two layouts (passes parallel to
  the seam at any distance from it, fill passes, passes ending on it).  A
  face only goes to a pass whose surface normal is within 70 degrees of its
  own, so a panel and a flange behind it do not share.

The length of a pass counts without its extensions past free edges
(``Pass.extension_m``), and the strip beyond a free edge only where it is
beside a pass, not where its nearest pass point is on an extension
(``offset_passes.beyond_cell_points``); passes added beyond free edges (``Pass.edge``) keep
their speed and take no share.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.planning.offset_passes import PassExtractor
>>> from autoseg_sim.planning.pass_modifiers import PassContext
>>> s = Surface(*plane(1.0, 0.25, edge_length=0.01))
>>> ps = [p.with_cell(0) for p in PassExtractor(s, 0.02).passes(s.vertices[:, 1], [0.025, 0.125, 0.225])]
>>> ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {})
>>> out = AreaSpeeds(spacing_m=0.1, max_factor=3.0).modify(ps, ctx)
>>> [round(p.speed_factor, 2) for p in out]        # the strip beyond the free edges counts too
[1.0, 1.0, 1.0]
>>> lab = (s.face_centroids[:, 0] > 0.5).astype(np.int64)      # a seam across the passes at x = 0.5
>>> two = [p.with_cell(0) for p in PassExtractor(s.submesh(lab == 0).surface, 0.02).passes(
...     s.submesh(lab == 0).surface.vertices[:, 1], [0.125])]
>>> two += [p.with_cell(1) for p in PassExtractor(s.submesh(lab == 1).surface, 0.02).passes(
...     s.submesh(lab == 1).surface.vertices[:, 1], [0.115])]     # 1 cm off: both run to the seam
>>> [round(p.speed_factor, 2) for p in AreaSpeeds(0.25, 3.0, joint=True).modify(two, PassContext(s, s, lab, {}))]
[1.0, 1.0]
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence

import numpy as np

from ..offset_passes import Pass, area_speed_factors, beyond_cell_points, free_edge_strip

#: A face goes only to a pass whose normal there is within this cosine of its own (70 degrees).
MIN_NORMAL_COSINE = 0.34


def joint_area_speed_factors(surface, labels: np.ndarray, passes: Sequence[Pass], spacing_m: float,
                             max_factor: float, outside_points=None, outside_areas=None,
                             candidates: int = 8) -> np.ndarray:
    """(k,) speed factors of ``passes`` from their shares of every labelled face of ``surface``
    among all passes (module doc), the points ``outside_points`` (q, 3) with ``outside_areas`` (q,)
    m^2 counting like faces except where nearest to an open pass's end."""
    from scipy.spatial import cKDTree

    passes = list(passes)
    k = len(passes)
    if k == 0:
        return np.zeros(0)
    P = np.concatenate([p.points for p in passes])
    N = np.concatenate([p.normals for p in passes])
    owner = np.concatenate([np.full(len(p.points), i, np.int64) for i, p in enumerate(passes)])
    tree = cKDTree(P)
    idx = np.flatnonzero(np.asarray(labels) >= 0)
    m = min(int(candidates), len(P))
    _, j = tree.query(surface.face_centroids[idx], k=m)
    j = np.asarray(j).reshape(len(idx), m)
    ok = np.einsum("qkc,qc->qk", N[j], surface.face_normals[idx]) >= MIN_NORMAL_COSINE
    first = np.where(ok.any(axis=1), np.argmax(ok, axis=1), 0)
    pick = j[np.arange(len(idx)), first]
    share = np.bincount(owner[pick], weights=surface.face_areas[idx], minlength=k)
    if outside_points is not None and len(outside_points):
        _, jo = tree.query(np.asarray(outside_points, dtype=np.float64).reshape(-1, 3))
        ends = np.concatenate([beyond_cell_points(p) for p in passes])
        keep = ~ends[jo]
        share += np.bincount(owner[jo[keep]], weights=np.asarray(outside_areas, dtype=np.float64)[keep],
                             minlength=k)
    L = np.array([max(p.length_m - sum(p.extension_m), 0.0) for p in passes])
    f = np.divide(L * spacing_m, share, out=np.full(k, np.inf), where=share > 0)
    return np.clip(f, 1.0, max(float(max_factor), 1.0))


@dataclass(frozen=True)
class AreaSpeeds:
    """spacing_m : pass spacing, m;  max_factor : the largest speed factor (top speed / planned speed);
    joint : shares across cells (module doc)."""

    spacing_m: float
    max_factor: float
    joint: bool = False
    name: str = "area_speeds"

    @classmethod
    def from_parameters(cls, p: Mapping[str, Any]) -> "AreaSpeeds":
        return cls(spacing_m=float(p["spacing_m"]), max_factor=float(p["max_speed_m_s"]) / float(p["speed_m_s"]),
                   joint=bool(p.get("seams", False)))

    def modify(self, passes: Sequence[Pass], context) -> list[Pass]:
        surface, labels = context.cover_surface, np.asarray(context.cover_labels)
        P_out, a_out, c_out = free_edge_strip(surface, labels, 0.5 * self.spacing_m, body=context.surface)
        out = list(passes)
        ids = [i for i, q in enumerate(passes) if not q.edge]
        if self.joint:
            groups = [ids]
        else:
            groups = [[i for i in ids if passes[i].cell == c] for c in sorted({passes[i].cell for i in ids})]
        for g in groups:
            if not g:
                continue
            if self.joint:
                f = joint_area_speed_factors(surface, labels, [passes[i] for i in g], self.spacing_m,
                                             self.max_factor, P_out, a_out)
            else:
                c = passes[g[0]].cell
                f = area_speed_factors(surface, [passes[i] for i in g], self.spacing_m, self.max_factor,
                                       faces=np.flatnonzero(labels == c), outside_points=P_out[c_out == c],
                                       outside_areas=a_out[c_out == c])
            for i, fi in zip(g, f.tolist()):
                out[i] = replace(passes[i], speed_factor=float(fi))
        context.report[self.name] = {"joint": self.joint,
                                     "faster_passes": int(sum(q.speed_factor > 1.0 + 1e-9 for q in out)),
                                     "max_speed_factor": float(max((q.speed_factor for q in out), default=1.0))}
        return out
