"""Paint past the free edges of the body: extend the passes that cross an edge, add one beyond an edge they follow.

A pass that stops spraying at a free edge (window opening, wheel arch,
panel end) leaves half the film there, and the outermost of a raster of
passes running along an edge leaves 50-70 % at the edge (1D collapse of the
default ring profile at spacing 75.5 mm, ``paint.edge_film``).  Either fix
costs paint that lands past the edge.  This modifier does both, on any
cell layout:

* **crossing**: an open pass whose end lies on a ``FREE`` or ``OPEN`` border of
  its own cell (``cell_boundaries``) is extended along its end tangent (in
  the tangent plane there) until its pattern centre is ``cross_m`` past the
  edge measured across it: ``cross_m / cos(angle to the edge's outward
  conormal)``, at most ``max_cross_factor x cross_m`` (a grazing crossing
  is covered by the added passes instead), and past a free edge no further
  than where it would come back over the surface (a grazing end in a curved
  opening).  ``[path] free_edge_cross_m``
  defaults to the spray model's distance for 95 % of the target at the edge
  (``edge_film.crossing_distance_m``, 8.8 cm for the default ring);
* **along**: where a pass runs along a free edge (tangents within
  ``along_deg``) no more than ``0.6 x spacing`` inside it, with no pass
  between it and the edge, the stretch is copied outwards in its tangent
  plane past the edge, as far as the film next to the edge needs: the
  smallest offset at which the 1D optimum of the copy's flow and that of
  the copied stretch keeps the strip within 0.9 x tolerance of the target,
  for the pass's distance ``delta`` inside the edge
  (``edge_film.along_placement``: 4.75 cm past with flows 0.62 and 0.88
  for a pass on the edge, 3 cm past with 1.0 and 0.95 half a spacing
  inside; the single 2.7 cm offset left the edge 9-16 % under); copies of
  stretches that reach the pass's extended end go on through the
  extension.  The copies are ``Pass.edge`` passes of the same cell.

The record (``plan.json`` ``modifiers.free_edges``) gives the lengths added
and ``added_paint_m2``: the paint the added spray lays, as the area it would
cover at the target film (added spray length x flow x spacing).  Most of it
lands past the edges (a flat plate: 70 %), the rest on the strip next to
them; what is lost shows in the transfer efficiency.

Beyond a free edge the points stay in the tangent plane; across an ``OPEN``
border (to a cell nobody paints) or where another part of an export goes
on just beyond a mesh border, a point closer to the surface than a quarter of
its distance past the border is put on it (``closest_points``) with the surface
normal there.  Seams are left to the area shares (``area_speeds``).

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.planning.offset_passes import PassExtractor
>>> from autoseg_sim.planning.pass_modifiers import PassContext
>>> s = Surface(*plane(0.6, 0.3, edge_length=0.02))
>>> ps = [p.with_cell(0) for p in PassExtractor(s, 0.015).passes(s.vertices[:, 1], [0.0377, 0.1132, 0.1887, 0.2642])]
>>> ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {"sample_step_m": 0.015})
>>> out = FreeEdgeExtension(spacing_m=0.0755, step_m=0.015).modify(ps, ctx)
>>> [round(float(p.points[:, 0].min()), 3) for p in out[:1]], len(out), sum(p.edge for p in out)
([-0.088], 6, 2)
>>> sorted(round(float(p.points[:, 1].mean()), 3) for p in out if p.edge)   # about 3 cm past both long edges
[-0.03, 0.331]
>>> e = [p for p in out if p.edge][0]; o = out[0]           # the outermost pass is 3.77 cm inside
>>> round(float(np.median(e.flow)), 2), round(float(np.median(o.flow)), 2)
(1.0, 0.95)
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Any, Mapping, Sequence

import numpy as np

from ..cell_boundaries import FREE, OPEN
from ..offset_passes import Pass, make_pass, reference_tangents

#: Points made past a border closer to the surface than this share of their distance past the border
#: are put on the surface (it goes on there; past a free edge in the tangent plane a point is as far
#: from the surface as past the edge).
SNAP_RATIO = 0.25


def _unit(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)


def end_tangent(P: np.ndarray, N: np.ndarray, at_end: bool, reach_m: float) -> np.ndarray:
    """Unit direction leaving the polyline ``P`` (k, 3) at its end (or start), from the chord over
    ``reach_m``, in the tangent plane of the end normal."""
    if not at_end:
        P, N = P[::-1], N[::-1]
    s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P[::-1], axis=0), axis=1))]
    j = int(min(np.searchsorted(s, reach_m), len(P) - 1))
    d = P[-1] - P[len(P) - 1 - max(j, 1)]
    n = N[-1]
    return _unit(d - (d @ n) * n)


@dataclass(frozen=True)
class FreeEdgeExtension:
    """The free-edge modifier (module doc).

    spacing_m : pass spacing, m;  step_m : point step along passes, m
    cross_m : how far past a free edge, across it, a crossing pass keeps spraying (default 0.088 m,
        ``[path] free_edge_cross_m`` for the default spray model)
    along_m : how far past an edge the pass added along it lies (``[path] free_edge_along_m``); None
        (the default): for each distance of the pass it copies inside the edge, the smallest offset at
        which the 1D film next to the edge stays within ``along_deviation`` of the target
        (``edge_film.along_placement``)
    along_deviation : that bound, a fraction of the target (default 0.09: 0.9 x the +-10 % tolerance)
    max_cross_factor : the extension along a pass is at most this x ``cross_m`` (default 2)
    along_deg : a pass runs along an edge when its tangent is within this angle of it (default 35)
    end_tol_m : a pass end this close to a border lies on it (default 1.5 x step)
    """

    spacing_m: float
    step_m: float
    cross_m: float = 0.088
    along_m: float | None = None
    along_deviation: float = 0.09
    max_cross_factor: float = 2.0
    along_deg: float = 35.0
    end_tol_m: float | None = None
    name: str = "free_edges"

    @classmethod
    def from_parameters(cls, p: Mapping[str, Any]) -> "FreeEdgeExtension":
        along = p.get("free_edge_along_m")
        return cls(spacing_m=float(p["spacing_m"]), step_m=float(p["sample_step_m"]),
                   cross_m=float(p["free_edge_cross_m"]), along_m=None if along is None else float(along),
                   along_deviation=float(p.get("free_edge_along_deviation", 0.09)))

    # ------------------------------------------------------------------ API
    def modify(self, passes: Sequence[Pass], context) -> list[Pass]:
        from scipy.spatial import cKDTree

        B = context.boundaries(passes)
        tol = self.end_tol_m if self.end_tol_m is not None else 1.5 * self.step_m
        out: list[Pass] = []
        rec = {"ends_extended": 0, "extension_m": 0.0, "extensions_cut": 0, "edge_passes": 0,
               "edge_pass_length_m": 0.0, "edge_pass_paint_m": 0.0}
        cells = sorted({p.cell for p in passes})
        by_cell: dict[int, list[int]] = {}
        for i, p in enumerate(passes):
            by_cell.setdefault(p.cell, []).append(i)
        all_tree = cKDTree(B.points) if len(B) else None
        for c in cells:
            idx = B.select(c, (FREE, OPEN))
            tree = cKDTree(B.points[idx]) if len(idx) else None
            cell_passes = []
            for i in by_cell[c]:
                p = passes[i]
                if tree is not None and not p.closed and all_tree is not None:
                    p = self._extend_ends(p, B, all_tree, c, tol, context, rec)
                cell_passes.append(p)
            if tree is not None:
                others = [q.points for q in passes if q.cell != c]
                other_tree = cKDTree(np.concatenate(others)) if others else None
                cell_passes += self._along(cell_passes, B, idx, tree, context, rec, other_tree)
            out.extend(cell_passes)
        rec["added_paint_m2"] = self.spacing_m * (rec["extension_m"] + rec["edge_pass_paint_m"])
        table = self._flow_table(context)
        context.report[self.name] = dict(rec, cross_m=self.cross_m, along_m=self.along_m,
                                         along_offsets_m=[float(table[1].min()), float(table[1].max())],
                                         along_worst_deviation_1d=float(table[3].max()),
                                         free_edge_length_m=B.lengths()["free"],
                                         open_border_length_m=B.lengths()["open"])
        return out

    # --------------------------------------------------------------- crossing
    def _extend_ends(self, p: Pass, B, tree, cell: int, tol: float, context, rec) -> Pass:
        P, N = p.points, p.normals
        reach = min(max(2.0 * self.step_m, 0.02), max(p.length_m, 1e-9))
        adds = {}
        for at_end in (False, True):
            e = P[-1] if at_end else P[0]
            near = tree.query_ball_point(e, tol)
            near = [j for j in near if B.cell[j] == cell]
            if not near:
                continue
            j = near[int(np.argmin(np.linalg.norm(B.points[near] - e, axis=1)))]
            if B.kind[j] not in (FREE, OPEN):
                continue
            t = end_tangent(P, N, at_end, reach)
            cosang = float(t @ B.conormal[j])
            if cosang <= 0.05:
                continue
            L = min(self.cross_m / cosang, self.max_cross_factor * self.cross_m)
            n = max(1, int(math.ceil(L / self.step_m - 1e-9)))
            s = L * np.arange(1, n + 1) / n
            X = e + s[:, None] * t
            Nx = np.tile(N[-1] if at_end else N[0], (n, 1))
            if B.kind[j] == FREE:
                # past a free edge the extension stops where it would come back over the surface
                # (a grazing end in a curved opening): that is painted by its own passes
                _, _, _, dq = context.closest.query(X)
                back = np.flatnonzero(dq < 0.5 * s * cosang)
                if len(back):
                    X, Nx, s = X[:back[0]], Nx[:back[0]], s[:back[0]]
                    if len(X) == 0:
                        continue
                    L = float(s[-1])
                    rec["extensions_cut"] += 1
            else:
                X, Nx = self._snap(X, Nx, s * cosang, context)
            adds[at_end] = (X, Nx, L)
        if not adds:
            return p
        pre = adds.get(False)
        post = adds.get(True)
        Pn = np.concatenate(([pre[0][::-1]] if pre else []) + [P] + ([post[0]] if post else []))
        Nn = np.concatenate(([pre[1][::-1]] if pre else []) + [N] + ([post[1]] if post else []))
        flow = None
        if p.flow is not None:
            flow = np.concatenate(([np.ones(len(pre[0]))] if pre else []) + [p.flow]
                                  + ([np.ones(len(post[0]))] if post else []))
        ext = (p.extension_m[0] + (pre[2] if pre else 0.0), p.extension_m[1] + (post[2] if post else 0.0))
        rec["ends_extended"] += len(adds)
        rec["extension_m"] += float(sum(a[2] for a in adds.values()))
        added = (pre[2] if pre else 0.0) + (post[2] if post else 0.0)
        return replace(p, points=Pn, normals=Nn, reference_tangents=reference_tangents(Pn, Nn, False), flow=flow,
                       extension_m=ext, length_m=p.length_m + added)

    def _snap(self, X: np.ndarray, Nx: np.ndarray, dist_m: np.ndarray, context):
        """Points within ``SNAP_RATIO`` of their distance ``dist_m`` past the border of the surface go onto it."""
        if len(X) == 0:
            return X, Nx
        Q, Nq, _, d = context.closest.query(X)
        ok = d <= SNAP_RATIO * np.asarray(dist_m)
        if ok.any():
            X = X.copy()
            Nx = Nx.copy()
            X[ok] = Q[ok]
            flip = np.einsum("ij,ij->i", Nq[ok], Nx[ok]) < 0
            Nq = Nq[ok]
            Nq[flip] *= -1.0
            Nx[ok] = Nq
        return X, Nx

    # ------------------------------------------------------------------ along
    def _along(self, cell_passes: list[Pass], B, idx: np.ndarray, tree, context, rec, other_tree=None) -> list[Pass]:
        """Passes added ``along_m`` past the free edges the passes of one cell run along; the flows of
        the copy and of the stretch of the pass it copies set by ``edge_film.along_flows``.  Replaces
        the flows of ``cell_passes`` in place; returns the added passes."""
        from scipy.spatial import cKDTree

        d = self.spacing_m
        cos_al = math.cos(math.radians(self.along_deg))
        pts = np.concatenate([q.points for q in cell_passes])
        owner = np.concatenate([np.full(len(q.points), k) for k, q in enumerate(cell_passes)])
        taken = cKDTree(pts)
        levels = np.array([q.level_m for q in cell_passes])
        lo, hi = float(levels.min()), float(levels.max())
        deltas, offsets, flows, _ = self._flow_table(context)
        mult = [np.ones(len(q.points)) for q in cell_passes]
        new_pts: list[np.ndarray] = []
        out: list[Pass] = []
        for k, q in enumerate(cell_passes):
            P, N = q.points, q.normals
            a, b = self._inner_range(q)
            Pi, Ni = P[a:b], N[a:b]
            if len(Pi) < 2:
                continue
            dist, j = tree.query(Pi)
            jj = idx[j]
            u = B.conormal[jj]
            delta = np.einsum("ij,ij->i", B.points[jj] - Pi, u)
            T = np.gradient(Pi, axis=0)
            T = _unit(T - np.einsum("ij,ij->i", T, Ni)[:, None] * Ni)
            along = np.abs(np.einsum("ij,ij->i", T, B.tangent[jj])) >= cos_al
            w = _unit(u - np.einsum("ij,ij->i", u, Ni)[:, None] * Ni)
            dc = np.clip(delta, deltas[0], deltas[-1])
            off = np.interp(dc, deltas, offsets)
            ok = along & (delta >= -0.25 * self.step_m) & (delta <= 0.6 * d) & (dist <= 0.75 * d) & (off > 0)
            Q = Pi + (np.maximum(delta, 0.0) + off)[:, None] * w
            if ok.any():
                # the copy lies past the edge, off the surface (not across a seam onto the next cell)
                _, _, _, dq = context.closest.query(Q[ok])
                ok[np.flatnonzero(ok)[dq < 0.5 * off[ok]]] = False
            if ok.any():
                near = taken.query_ball_point(Q[ok], 0.5 * d)
                clash = np.array([any(owner[m] != k for m in nb) for nb in near], dtype=bool)
                if new_pts:
                    nt = cKDTree(np.concatenate(new_pts))
                    clash |= np.array([len(nb) > 0 for nb in nt.query_ball_point(Q[ok], 0.5 * d)], dtype=bool)
                if other_tree is not None:
                    clash |= np.array([len(nb) > 0 for nb in other_tree.query_ball_point(Q[ok], 0.5 * d)], dtype=bool)
                ok[np.flatnonzero(ok)[clash]] = False
            w_copy = np.interp(dc, deltas, flows[:, 0])
            w_outer = np.interp(dc, deltas, flows[:, 1])
            for r0, r1 in _runs(ok):
                seg_Q, seg_N = Q[r0:r1], Ni[r0:r1]
                seg_f = w_copy[r0:r1]
                shift = (Q[r0:r1] - Pi[r0:r1])
                m0, m1 = a + r0, a + r1
                # a run reaching an end of the pass's stretch inside the cell goes on through its extension
                if r0 == 0 and a > 0:
                    seg_Q = np.concatenate([P[:a] + shift[0], seg_Q])
                    seg_N = np.concatenate([N[:a], seg_N])
                    seg_f = np.concatenate([np.full(a, seg_f[0]), seg_f])
                    m0 = 0
                if r1 == len(Pi) and b < len(P):
                    seg_Q = np.concatenate([seg_Q, P[b:] + shift[-1]])
                    seg_N = np.concatenate([seg_N, N[b:]])
                    seg_f = np.concatenate([seg_f, np.full(len(P) - b, seg_f[-1])])
                    m1 = len(P)
                closed = bool(q.closed and r0 == 0 and r1 == len(Pi) and a == 0 and b == len(P))
                n_pre = a if (r0 == 0 and a > 0) else 0
                n_post = len(P) - b if (r1 == len(Pi) and b < len(P)) else 0
                seg_off = np.r_[np.full(n_pre, off[r0]), off[r0:r1], np.full(n_post, off[r1 - 1])]
                seg_Q, seg_N = self._snap(seg_Q, seg_N, seg_off, context)
                level = q.level_m
                if len(cell_passes) > 1:
                    level = lo - 1e-6 if q.level_m <= lo else (hi + 1e-6 if q.level_m >= hi else q.level_m)
                np_ = make_pass(seg_Q, seg_N, level, closed, self.step_m, 3.0 * self.step_m)
                if np_ is None or np_.length_m < 0.25 * d:
                    continue
                # make_pass resamples: carry the flows over by arc length
                s_old = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(seg_Q, axis=0), axis=1))]
                s_new = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(np_.points, axis=0), axis=1))]
                f_new = np.interp(s_new * (s_old[-1] / max(s_new[-1], 1e-300)), s_old, seg_f)
                np_ = replace(np_, cell=q.cell, edge=True, fill=q.fill, flow=f_new)
                wo = np.ones(len(P))
                wo[a + r0:a + r1] = w_outer[r0:r1]
                wo[m0:a + r0] = w_outer[r0]
                wo[a + r1:m1] = w_outer[r1 - 1]
                mult[k] = mult[k] * wo
                new_pts.append(np_.points)
                out.append(np_)
                rec["edge_passes"] += 1
                rec["edge_pass_length_m"] += float(np_.length_m)
                rec["edge_pass_paint_m"] += float(np.sum(0.5 * (f_new[1:] + f_new[:-1])
                                                         * np.linalg.norm(np.diff(np_.points, axis=0), axis=1)))
        for k, q in enumerate(cell_passes):
            if np.any(mult[k] != 1.0):
                base = q.flow if q.flow is not None else np.ones(len(q.points))
                cell_passes[k] = replace(q, flow=base * mult[k])
        return out

    def _flow_table(self, context) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(deltas (q,), offsets (q,), flows (q, 2), worst 1D deviation (q,))`` on a grid of
        outermost-pass positions 0 .. 0.6 spacing inside the edge (``along_table``)."""
        from ...paint.spray_profiles import SprayConfig

        spray = context.spray if context.spray is not None else SprayConfig()
        return along_table(spray, float(self.spacing_m), None if self.along_m is None else float(self.along_m),
                           float(self.along_deviation))

    def _inner_range(self, q: Pass) -> tuple[int, int]:
        """Index range of the pass's points inside its cell (before its extensions)."""
        P = q.points
        seg = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
        a = int(np.searchsorted(seg, q.extension_m[0] - 1e-9)) if q.extension_m[0] > 0 else 0
        b = int(np.searchsorted(seg, seg[-1] - q.extension_m[1] + 1e-9, side="right")) if q.extension_m[1] > 0 \
            else len(P)
        return a, max(b, a)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Half-open index ranges of the runs of True in ``mask`` with at least 2 elements."""
    m = np.r_[False, np.asarray(mask, dtype=bool), False]
    dm = np.diff(m.astype(np.int8))
    starts, ends = np.flatnonzero(dm == 1), np.flatnonzero(dm == -1)
    return [(int(a), int(b)) for a, b in zip(starts, ends) if b - a >= 2]


@functools.lru_cache(maxsize=32)
def along_table(spray, spacing_m: float, along_m: float | None,
                along_deviation: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(deltas (13,), offsets (13,) m, flows (13, 2), worst 1D deviation (13,))`` for outermost passes
    0 .. 0.6 ``spacing_m`` inside a free edge: ``edge_film.along_placement`` of the spray model
    (``spray``, a ``SprayConfig``) for ``along_m`` None, else ``along_flows`` at that fixed offset.
    Cached by its arguments (every plan of one configuration asks for the same table); the arrays are
    read-only."""
    from ...paint.edge_film import along_flows, along_placement, strip_deviation

    prof = spray.make_profile()
    deltas = np.linspace(0.0, 0.6 * spacing_m, 13)
    if along_m is None:
        offsets, flows, dev = along_placement(prof, spacing_m, deltas, along_deviation)
    else:
        offsets = np.full(len(deltas), along_m)
        flows = along_flows(prof, spacing_m, along_m, deltas)
        dev = np.array([strip_deviation(prof, spacing_m, along_m, d, w) for d, w in zip(deltas, flows)])
    out = (deltas, offsets, flows, dev)
    for a in out:
        a.setflags(write=False)
    return out
