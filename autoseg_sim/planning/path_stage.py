"""The ``path`` segmentation stage: decomposition by the geometry of the passes (paper, section V).

For each cell of the topological stage (disk-like, with a per-vertex
``height`` whose level sets give the pass direction), work on a list of
pieces, starting with the cell itself:

1. Start curve (``start_curve``): the geodesic that halves the piece's
   integral of Gaussian curvature, traced along the level-set direction of
   the piece's height function.
2. Signed geodesic distance ``d`` from it by fast marching
   (``CurveDistanceSolver``); passes are its level sets.
3. Candidate pass levels at exactly the pass spacing, centred over the
   range of ``d`` (``centred_levels``); where the piece's border runs along
   the passes of a cell planned before it, its outermost level lies one
   spacing from those across the seam and the others evenly spaced at most
   one spacing apart (``align_seams``, ``seam_levels``: the cells are planned
   largest first, then always the largest next to one planned, and the gap
   filling counts the neighbour's passes along the seam as covering).  Going outwards on each side from
   the level nearest the start curve, each level's passes are checked: the
   first level where a pass at least ``min_pass_length_m`` long has
   ``|average geodesic curvature| > geodesic_curvature_limit_per_m`` stops
   that side (the level nearest the start curve is always kept, so every
   piece gets at least one pass; a piece of it over the limit is dropped,
   counted in the cell info as ``dropped_over_limit``).
4. If both sides reach the piece's edge, the piece is covered: it becomes a
   cell of the stage with all its passes.  Otherwise it is cut (with
   ``geometry.isocut``, so the new boundary *is* the offset curve) along the
   offset curve half a spacing beyond the last accepted pass on each
   stopped side, i.e. half a spacing before the first pass over the limit:
   the accepted passes' half-spacing bands cover the kept piece exactly up
   to the cut.  The kept middle part becomes a cell (one per connected
   component); each connected remainder goes back on the list with the
   distance ``d`` as its height function (its passes continue in the same
   direction, along the cut), gets its own start curve halving the
   integral of ``K`` over the remainder, and so on until the cell is covered.
   A piece smaller than ``TINY_PIECE`` spacings squared joins the neighbouring piece
   it shares most cut vertices with.
   A remainder narrower than one spacing (a *sliver* along a curve whose
   offsets were over the limit) takes passes across it instead: its
   height is the coordinate along its longest principal axis.
5. A piece that ends up less than 99 % covered without a split (a narrow
   strip crossed by short passes) also tries passes along each of its
   principal axes and keeps the best covered (``height_source`` in the cell
   info).
6. Coverage-driven gap filling (``_fill_gaps``): where the cell edge cuts
   the level sets obliquely, where a cell tapers to a tip (the arms of
   fork-shaped cells) or a corner is rounded, regions stay further than half
   a spacing from every pass.  For each such region the planner tries three
   families of partial level sets clipped to it, in this order: the cell's
   own offsets (parallel to its passes), the offsets of the cell edge (half a
   spacing inside it) and lines along the region's long axis (plane sections
   containing its mean normal: near-geodesic, for tips and slivers that the
   other two cross in pieces too short to paint); the first that covers at
   least ``FILL_PREFER`` of what the best one covers becomes ``fill`` passes
   (split at corners, dropped where over the curvature limit), until at most
   ``FILL_TRIGGER`` of the cell is uncovered.  A cell too small for any
   regular pass (a sliver) is covered the same way.  Fill passes repaint
   part of their neighbours' bands; ``plan`` paints them faster by their
   area share (``offset_passes.area_speed_factors``), so they lay only the
   paint of the area they add.
7. A piece whose split keeps nothing (the kept band has no pass, or is so
   small it joins the remainder, which would then be planned again
   forever) is accepted unsplit, with all its passes (``limit_reached``).

8. Small cells (``min_cell_area_m2 > 0``; ``plan`` sets it to the
   segmentation's smallest cell, the spray footprint): the splits leave
   remainders a spacing or two wide.  Smallest first, a path cell under the
   threshold joins a neighbouring path cell of its topological cell (longest
   shared cut first) when the union's passes all stay within the curvature
   limit and cover it as well as the two did (``_merge_small``).  Where a
   field continues across the cut (the small cell is a remainder cut from
   the neighbour, or the other way round): the neighbour's passes continued
   over it, or, where those bend too much (why it was cut), both cells' own
   passes, which run the same way, painted as one cell (the film as before).
   Where none continues: the union planned anew along a principal axis.  A
   cell no neighbour takes stays, ``verified: false`` with the reason in
   ``small``.

Only the paint target gets passes (``decompose(target_faces=...)``): each
topological cell is first cut to its target faces (``target_pieces``:
hidden specks inside the target stay, hidden regions are left out, each
visible piece is planned on its own); a cell with no target face is left
out, and the stage's ``not_paint_target`` parameter says what was.

Level-set pieces shorter than a quarter spacing (a cell corner clipped by a
level) are not passes.

The stage surface is the topological surface cut further along those offset
curves; cells are vertex-disjoint (``StageResult`` convention), with
``parent_face`` into the input surface and ``Cell.parent`` the topological
cell.  Vertex fields: ``distance`` (signed geodesic distance from the cell's
own start curve, metres; the cell's passes are its level sets) and
``height`` (the field the start curve was built from).

On a hemisphere of radius R with limit k, the offsets of the start curve (a
great semicircle) at distance ``d`` are small circles of geodesic curvature
``tan(d / R) / R``, so the first split lies at ``R atan(k R)`` (within half a
spacing); for ``k R = 1`` the two side caps then need no further split:
three cells, as in the paper's Fig. 8.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import hemisphere
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*hemisphere(1.0, 0.05))
>>> seg = single_cell_segmentation(s, height=s.vertices[:, 0])
>>> dec = PathDecomposer(spacing_m=0.1, geodesic_curvature_limit_per_m=1.0).decompose(seg)
>>> dec.stage.n_cells, [c.parent for c in dec.stage.cells]
(3, [0, 0, 0])
>>> bool(max(abs(p.mean_geodesic_curvature_per_m) for p in dec.passes) <= 1.0)
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import InputError, StageError
from ..geometry.surface import Surface
from ..segmentation.result import Segmentation, StageResult
from .geodesic_distance import CurveDistanceSolver
from .seam_levels import PlannedPasses, border_tangents, isoline_seam_vertices, pinned_levels, seam_pins
from .offset_passes import (Pass, PassExtractor, band_radius, centred_levels, covered_faces, make_pass,
                            surface_normals, transfer_normals)
from .start_curve import DEVELOPABLE_TOL_RAD, face_gaussian_curvature, start_curve
from .target_pieces import paint_target_pieces

STAGE = "path"
#: A piece covered less than this by its passes' bands also tries passes along its principal axes.
COVERAGE_RETRY = 0.99
#: Pieces of a split smaller than this x spacing^2 join a neighbouring piece.
TINY_PIECE = 2.0
#: Gap filling runs while more than this fraction of a cell's area is outside the bands ...
FILL_TRIGGER = 0.004
#: ... for at most this many rounds.
FILL_ROUNDS = 6
#: A fill candidate covering at least this share of the best candidate's new area is preferred in
#: the order offsets, edge offsets, long axis.
FILL_PREFER = 0.75
#: Fill pieces are split where they turn by more than this within half a spacing (degrees).
FILL_MAX_TURN_DEG = 5.0
#: A small path cell joins a neighbour only when the union's passes cover at least what the two
#: cells' passes covered apart, less this fraction of the union.
SMALL_MERGE_COVERAGE_LOSS = 0.01


class _PassesOverLimit(Exception):
    """An unsplit piece planned only to be kept if its passes stay within the limit bends more
    (``worst``: the largest mean geodesic curvature of its passes, 1/m); raised before its gaps
    are filled, which cannot change the verdict (``_clipped_pieces`` drops a fill pass at least
    ``min_pass_length_m`` long over the limit).  Planning focus at 1.15M faces this skips the gap
    filling of both axes of the one union planned anew in vain (6.0 s for that union before)."""

    def __init__(self, worst: float):
        super().__init__(f"passes bend {worst:.3f} 1/m")
        self.worst = float(worst)


@dataclass
class _Piece:
    surface: Surface
    topo_face: np.ndarray  # face of the topological stage surface each face lies in
    height: np.ndarray
    topo_cell: int
    generation: int


@dataclass
class _Final:
    surface: Surface
    topo_face: np.ndarray
    height: np.ndarray
    distance: np.ndarray
    passes: list
    start_curve: np.ndarray
    info: dict
    #: the height the piece came with (a remainder's: the distance it was cut along), before a
    #: sliver's passes across it replaced it; None: ``height``
    piece_height: np.ndarray | None = None


@dataclass(frozen=True)
class PathDecomposition:
    """What the path stage produces.

    segmentation : the input segmentation with the ``path`` stage appended
    stage : the ``path`` StageResult
    passes : all passes, each tagged with its path cell (``Pass.cell``), in
        cell order and, within a cell, by level
    start_curves : per path cell, its start curve (k, 3), metres
    """

    segmentation: Segmentation
    stage: StageResult
    passes: tuple[Pass, ...]
    start_curves: tuple[np.ndarray, ...]


def _unpinched(surface: Surface) -> tuple[Surface, np.ndarray]:
    """``surface`` with its non-manifold vertices split (``repair.make_manifold``: a cell of a real
    export can touch itself at a vertex, which the geodesic solvers refuse), and ``vmap (n2,)``, the
    vertex of ``surface`` each new vertex copies (identity when nothing was split).  Faces keep
    their order."""
    from ..geometry.repair import make_manifold, non_manifold_vertices

    n = surface.n_vertices
    if not len(non_manifold_vertices(surface.faces, n)):
        return surface, np.arange(n)
    V2, F2, _, origin = make_manifold(surface.vertices, surface.faces, return_origin=True)
    return Surface(V2, F2, name=surface.name), origin


def _principal_height(surface: Surface, axis: int = 1) -> np.ndarray:
    """Coordinate along a principal axis of the vertices: ``axis=1`` (second) gives level sets
    running along the longest extent, ``axis=0`` level sets across it."""
    V = surface.vertices
    c = V - V.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    return c @ vt[min(axis, len(vt) - 1)]


def single_cell_segmentation(surface: Surface, height, name: str = "topological") -> Segmentation:
    """A segmentation with one stage holding the whole surface as one cell with the given ``height``.

    For planning a single disk-like surface (and for tests) without running
    the segmentation stages.
    """
    h = np.asarray(height, dtype=np.float64).reshape(-1)
    if h.shape != (surface.n_vertices,):
        raise InputError(f"height must have one value per vertex ({surface.n_vertices}), got {h.shape}")
    m = surface.n_faces
    st = StageResult.from_labels(name, surface, np.zeros(m, np.int64), np.arange(m, dtype=np.int64),
                                 vertex_fields={"height": h}, cell_info=[{"height_function": "given"}])
    return Segmentation(surface, (st,), {})


def _touching(finals: list, i: int, tol_m: float = 1e-7) -> list[tuple[int, np.ndarray]]:
    """The cells of ``finals`` (``_Final``) whose boundary vertices lie where boundary vertices of
    cell ``i`` lie (within ``tol_m``; the cuts copy their vertices exactly): ``(j, pairs)`` with
    ``pairs`` (k, 2) = (vertex of ``j``, vertex of ``i``), the longest shared cut first."""
    from scipy.spatial import cKDTree

    s = finals[i].surface
    bi = np.flatnonzero(s.boundary_vertices)
    if not len(bi):
        return []
    tree = cKDTree(s.vertices[bi])
    out = []
    for j, g in enumerate(finals):
        if j == i:
            continue
        bj = np.flatnonzero(g.surface.boundary_vertices)
        if not len(bj):
            continue
        d, k = tree.query(g.surface.vertices[bj], distance_upper_bound=tol_m)
        hit = d <= tol_m
        if hit.sum() >= 2:
            out.append((j, np.stack([bj[hit], bi[k[hit]]], axis=1)))
    out.sort(key=lambda t: -len(t[1]))
    return out


def _continued_field(g, f, pairs: np.ndarray, tol: float):
    """A field that continues across the cut between path cells ``g`` and ``f`` (``_Final``;
    ``pairs`` as ``_touching`` gives them): ``(on g, on f, aligned)`` where ``aligned`` says the
    field on ``g`` is ``g``'s own distance (its passes' levels).  A remainder of a split has the
    distance it was cut along as its height, so ``g.distance`` continues into ``f.height`` (``f``
    cut from ``g``) and ``g.height`` into ``f.distance`` (``g`` cut from ``f``); pieces of one band
    share the distance.  None when none continues within ``tol`` (metres)."""
    a, b = pairs[:, 0], pairs[:, 1]
    gh = g.height if g.piece_height is None else g.piece_height
    fh = f.height if f.piece_height is None else f.piece_height
    for ug, uf, aligned in ((g.distance, fh, True), (g.distance, f.distance, True), (g.height, f.distance, False),
                            (gh, f.distance, False)):
        if np.all(np.isfinite(ug)) and np.all(np.isfinite(uf)) and float(np.max(np.abs(ug[a] - uf[b]))) <= tol:
            return np.asarray(ug, np.float64), np.asarray(uf, np.float64), aligned
    return None


def _straight_runs(P: np.ndarray, max_turn_deg: float, window_m: float) -> list[tuple[int, int]]:
    """Index ranges ``(i0, i1)`` (inclusive, sharing the cut points) of the polyline ``P`` split at
    its corners: points where the chords ``window_m`` back and ``window_m`` ahead turn by more than
    ``max_turn_deg`` (one cut at the sharpest point of each such stretch; chords, not segments, so
    the mesh-scale zig-zag of iso-lines is no corner)."""
    n = len(P)
    if n < 3:
        return [(0, n - 1)]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))])
    ia = np.clip(np.searchsorted(s, s - window_m, side="right") - 1, 0, n - 1)
    ib = np.clip(np.searchsorted(s, s + window_m, side="left"), 0, n - 1)
    back, ahead = P - P[ia], P[ib] - P
    lb, la = np.linalg.norm(back, axis=1), np.linalg.norm(ahead, axis=1)
    ok = (lb >= 0.5 * window_m) & (la >= 0.5 * window_m)
    cosang = np.einsum("ij,ij->i", back, ahead) / np.maximum(lb * la, 1e-300)
    sharp = ok & (cosang < math.cos(math.radians(max_turn_deg)))
    cuts = []
    idx = np.flatnonzero(sharp)
    if len(idx):
        runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
        cuts = [int(r[np.argmin(cosang[r])]) for r in runs]
    bounds = [0] + [c for c in cuts if 0 < c < n - 1] + [n - 1]
    return [(a0, b0) for a0, b0 in zip(bounds[:-1], bounds[1:]) if b0 > a0]


def _radius_components(tree, radius: float) -> np.ndarray:
    """Component id of every point of the cKDTree ``tree``: points closer than ``radius`` (metres)
    are connected."""
    import scipy.sparse as sp
    from scipy.sparse import csgraph

    n = tree.n
    pairs = tree.query_pairs(radius, output_type="ndarray")
    G = sp.csr_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return csgraph.connected_components(G, directed=False)[1]


def _dedupe(passes: list[Pass], tol: float, existing: list[Pass] = (), share: float = 0.8) -> list[Pass]:
    """Drop fill passes that repeat a pass already there: a pass is a repeat when at least ``share``
    of its points lie within ``tol`` (metres) of one pass of ``existing`` or of a pass kept before
    it.  Two uncovered regions can ask for the same piece of level set, widened pieces of one line
    overlap, and a round can propose again a piece of an earlier round; each repeat would paint
    the same strip once more."""
    from scipy.spatial import cKDTree

    trees = [cKDTree(q.points) for q in existing]
    kept: list[Pass] = []
    for p in passes:
        dup = False
        for tree in trees:
            d, _ = tree.query(p.points, distance_upper_bound=tol)
            if np.mean(d <= tol) >= share:
                dup = True
                break
        if not dup:
            kept.append(p)
            trees.append(cKDTree(p.points))
    return kept


class PathDecomposer:
    """The path stage solver; options as constructor arguments.

    Parameters
    ----------
    spacing_m : pass spacing, metres (> 0)
    geodesic_curvature_limit_per_m : limit on a pass's |average geodesic
        curvature|, 1/m (> 0)
    sample_step_m : point spacing along passes, metres (default spacing / 5)
    min_pass_length_m : passes shorter than this never trigger a split
        (their average curvature is set by their end tangents); default one
        spacing
    max_cells_per_cell : at most this many path cells per topological cell;
        beyond it pieces are accepted with all their passes (and say so in
        their cell info, ``limit_reached``)
    developable_tol_rad : see ``start_curve``
    min_cell_area_m2 : path cells smaller than this join a neighbour (``_merge_small``); default 0: none
    align_seams : a cell whose border runs along the passes of a cell planned before it (in the same
        geometric cell) continues them across the seam at one spacing (``seam_levels``); default False
    """

    def __init__(self, spacing_m: float, geodesic_curvature_limit_per_m: float, *,
                 sample_step_m: float | None = None, min_pass_length_m: float | None = None,
                 max_cells_per_cell: int = 64, developable_tol_rad: float = DEVELOPABLE_TOL_RAD,
                 min_cell_area_m2: float = 0.0, align_seams: bool = False):
        if not (spacing_m and spacing_m > 0 and math.isfinite(spacing_m)):
            raise InputError(f"pass spacing must be > 0 m, got {spacing_m!r}")
        if not (geodesic_curvature_limit_per_m and geodesic_curvature_limit_per_m > 0):
            raise InputError(f"geodesic curvature limit must be > 0 1/m, got {geodesic_curvature_limit_per_m!r}")
        self.spacing_m = float(spacing_m)
        self.limit = float(geodesic_curvature_limit_per_m)
        self.sample_step_m = float(sample_step_m) if sample_step_m else self.spacing_m / 5.0
        self.min_pass_length_m = float(min_pass_length_m) if min_pass_length_m is not None else self.spacing_m
        if int(max_cells_per_cell) < 1:
            raise InputError("max_cells_per_cell must be >= 1")
        self.max_cells_per_cell = int(max_cells_per_cell)
        self.developable_tol_rad = float(developable_tol_rad)
        if not (min_cell_area_m2 >= 0 and math.isfinite(min_cell_area_m2)):
            raise InputError(f"min_cell_area_m2 must be >= 0, got {min_cell_area_m2!r}")
        self.min_cell_area_m2 = float(min_cell_area_m2)
        #: level-set pieces shorter than this (a corner clipped by a level) are not painted
        self.min_keep_m = 0.25 * self.spacing_m
        self._solvers: dict[int, tuple[Surface, CurveDistanceSolver]] = {}  # ``_distance_solver``
        self.align_seams = bool(align_seams)
        self._planned = PlannedPasses()  # the regular passes of the cells planned so far (``seam_levels``)
        self._topo_parent: dict[int, int] = {}  # topological cell -> its geometric cell (``_region_of``)

    def parameters(self) -> dict[str, Any]:
        out = {"spacing_m": self.spacing_m, "geodesic_curvature_limit_per_m": self.limit,
               "sample_step_m": self.sample_step_m, "min_pass_length_m": self.min_pass_length_m,
               "max_cells_per_cell": self.max_cells_per_cell}
        if self.min_cell_area_m2 > 0:
            out["min_cell_area_m2"] = self.min_cell_area_m2
        return out

    # ------------------------------------------------------------------ API
    def decompose(self, segmentation: Segmentation, stage: str | None = None,
                  face_K: np.ndarray | None = None, target_faces: np.ndarray | None = None) -> PathDecomposition:
        """Run the stage on ``segmentation`` (its ``topological`` stage by default, else its last).

        ``face_K`` : Gaussian curvature per face of the input surface
        (default: from angle defects, ``face_gaussian_curvature``).
        ``target_faces`` : (m_input,) bool, the paint target (``paint.paint_target``; None: every
        face): each cell is cut to its target faces first (``paint_target_pieces``) and only those
        get passes; the stage's ``not_paint_target`` parameter says what was left out.
        """
        if stage is None:
            stage = "topological" if "topological" in segmentation.stage_names else None
        src = segmentation.stage(stage) if stage else segmentation.final
        if src.name == STAGE:
            raise InputError("the path stage cannot refine itself; give the stage before it")
        surface_in = segmentation.surface
        K_in = face_gaussian_curvature(surface_in) if face_K is None else np.asarray(face_K, dtype=np.float64)
        if K_in.shape != (surface_in.n_faces,):
            raise InputError(f"face_K must have one value per input face ({surface_in.n_faces})")
        K_stage = K_in[src.parent_face]
        self._K_stage = K_stage
        # tool normals: quadric-fit normals of the input surface, carried to the pieces
        self._ctx = {"surface_in": surface_in, "normals_in": surface_normals(surface_in),
                     "parent_face": np.asarray(src.parent_face)}
        heights = src.vertex_fields.get("height")
        self._planned = PlannedPasses()
        self._topo_parent = {int(c.id): (-1 if c.parent is None else int(c.parent)) for c in src.cells}
        tgt_stage = None
        if target_faces is not None:
            tf = np.asarray(target_faces, dtype=bool).reshape(-1)
            if tf.shape != (surface_in.n_faces,):
                raise InputError(f"target_faces must have one value per input face ({surface_in.n_faces})")
            if not tf.all():
                tgt_stage = tf[np.asarray(src.parent_face)]
        left_out: dict[str, Any] = {"cells": [], "faces": 0, "area_m2": 0.0, "fragments": 0,
                                    "fragment_area_m2": 0.0, "hidden_faces_painted": 0,
                                    "hidden_area_painted_m2": 0.0}
        by_cell: dict[int, list[_Final]] = {}  # in planning order; assembled in cell order below
        for c in self._planning_order(src):
            finals = by_cell.setdefault(c, [])
            mask = src.face_labels == c
            if not mask.any():
                continue
            if tgt_stage is None:
                parts = [mask]
            else:
                parts, rep = paint_target_pieces(src.surface, mask, tgt_stage,
                                                 hole_area_m2=TINY_PIECE * self.spacing_m ** 2,
                                                 min_area_m2=TINY_PIECE * self.spacing_m ** 2)
                left_out["faces"] += rep["faces_left_out"]
                left_out["area_m2"] += rep["area_left_out_m2"]
                left_out["hidden_faces_painted"] += rep["hidden_faces_painted"]
                left_out["hidden_area_painted_m2"] += rep["hidden_area_painted_m2"]
                left_out["fragments"] += rep["fragments_left_out"]
                left_out["fragment_area_m2"] += rep["fragment_area_m2"]
                if not parts:
                    left_out["cells"].append(int(c))
            for part in parts:
                sub = src.surface.submesh(part)
                h = None if heights is None else np.asarray(heights, dtype=np.float64)[sub.vertex_index]
                if h is None or not np.all(np.isfinite(h)) or np.ptp(h) <= 0:
                    h = _principal_height(sub.surface)
                cell_s, vmap = _unpinched(sub.surface)
                finals.extend(self._cell(_Piece(cell_s, sub.face_index, h[vmap], c, 0), K_stage))
        finals = [f for c in sorted(by_cell) for f in by_cell[c]]
        not_target = None
        if tgt_stage is not None:
            not_target = dict(left_out, why=(
                "not paint target ([paint_target]): a cell of the stage before with no target face is left "
                "out (cells: its ids), a target region of a cell smaller than "
                f"{TINY_PIECE:g} spacing^2 cut off from the rest by hidden faces is left out (fragments); "
                "hidden regions of a cell smaller than that inside its target are painted with it"))
        return self._assemble(segmentation, src, finals, not_target=not_target)

    def _planning_order(self, src: StageResult) -> list[int]:
        """The order the cells of ``src`` are planned in: ``range`` without ``align_seams``; with it,
        the largest cell first, then always the largest cell next to one planned (the largest left
        where none is), so that every cell but the first of each connected group can continue the
        passes of a cell planned before it across their seam.  The path cells keep the order of
        their topological cells."""
        n = src.n_cells
        if not self.align_seams or n <= 2:
            return list(range(n))
        area = np.bincount(src.face_labels, weights=src.surface.face_areas, minlength=n)
        nbrs: list[set[int]] = [set() for _ in range(n)]
        for a, b in np.asarray(src.adjacency, dtype=np.int64).reshape(-1, 2).tolist():
            nbrs[a].add(b)
            nbrs[b].add(a)
        left = set(range(n))
        order: list[int] = []
        while left:
            front = [c for c in left if any(o not in left for o in nbrs[c])]
            c = max(front or left, key=lambda k: (area[k], -k))
            order.append(c)
            left.remove(c)
        return order

    # ------------------------------------------------------------- per cell
    def _cell(self, piece: _Piece, K_stage: np.ndarray) -> list[_Final]:
        try:
            return self._cell_pieces(piece, K_stage)
        finally:
            self._solvers.clear()

    def _distance_solver(self, s: Surface) -> CurveDistanceSolver:
        """The fast-marching solver of piece ``s``, built once while its topological cell is
        planned: a piece's passes are planned from its start curve, its gaps filled from its
        boundary and it may be planned again along its principal axes, all on one surface
        (planning focus at 1.15M faces built 80 solvers for 52 surfaces, 2.9 s, before).  The
        solvers are let go after each topological cell: kept with their surfaces to the end of
        the path stage, they raised that plan's peak memory from 2.3 to 3.3 GB."""
        hit = self._solvers.get(id(s))
        if hit is None or hit[0] is not s:
            hit = self._solvers[id(s)] = (s, CurveDistanceSolver(s))
        return hit[1]

    def _cell_pieces(self, piece: _Piece, K_stage: np.ndarray) -> list[_Final]:
        todo = [piece]
        out: list[_Final] = []
        while todo:
            p = todo.pop(0)
            budget_left = self.max_cells_per_cell - len(out) - len(todo)
            try:
                out_p, rest = self._piece(p, K_stage, allow_split=budget_left > 1)
                if not out_p and len(rest) == 1 and abs(rest[0].surface.area - p.surface.area) <= 1e-9 * p.surface.area:
                    # the split kept nothing (the kept band had no pass, or was too small and joined
                    # the remainder): planning the remainder again would repeat it forever.  Passes
                    # along another direction (the piece's principal axes) may bend less; failing
                    # that the piece is accepted with all its passes (``limit_reached`` in its info)
                    alt = self._other_direction(p, K_stage, budget_left > 1)
                    out_p, rest = alt if alt is not None else self._piece(p, K_stage, allow_split=False)
                if not rest and len(out_p) == 1 and out_p[0].info["band_coverage"] < COVERAGE_RETRY:
                    out_p = [self._retry_directions(p, K_stage, out_p[0], budget_left > 1)]
            except StageError as exc:
                raise StageError(STAGE, str(exc).split(": ", 1)[-1], cell=p.topo_cell) from exc
            out.extend(out_p)
            todo.extend(rest)
            if self.align_seams:
                self._planned.add([ps for f in out_p for ps in f.passes], self._region_of(p.topo_cell))
        if self.min_cell_area_m2 > 0:
            out = self._merge_small(out)
        return out

    # ------------------------------------------------------- small cells
    def _merge_small(self, finals: list[_Final]) -> list[_Final]:
        """Path cells of one topological cell smaller than ``min_cell_area_m2`` joined to a
        neighbouring path cell of the same topological cell, smallest first.

        The curvature splits leave remainders a spacing or two wide beside the band they were cut
        from.  A small cell joins a neighbour when one field continues across their shared cut
        (the neighbour's distance from its start curve, or the one the small cell was cut along:
        ``_continued_field``): with the neighbour's passes continued over the union when every one
        stays within the geodesic-curvature limit and, with fill passes (``_final``), they cover at
        least what the two covered apart, less ``SMALL_MERGE_COVERAGE_LOSS``; else with both cells'
        own passes (``_joined``).  When no field continues, the union planned anew must pass the
        same tests (``_replanned_union``).  Neighbours sharing the longest cut are tried first.  A
        small cell no neighbour takes stays, ``verified: false`` with the reason in ``small``.
        """
        out = list(finals)
        while True:
            small = [i for i, f in enumerate(out)
                     if f.surface.area < self.min_cell_area_m2 and "small" not in f.info]
            if not small:
                return out
            i = min(small, key=lambda k: out[k].surface.area)
            f = out[i]
            why = f"area {f.surface.area:.4f} m^2 < {self.min_cell_area_m2:.4f} m^2"
            touching = _touching(out, i)
            reasons = []
            done = False
            for j, pairs in touching:
                res = self._union(out[j], f, pairs)
                if isinstance(res, str):
                    reasons.append(f"cell of {out[j].surface.area:.3f} m^2: {res}")
                    continue
                out[j] = res
                del out[i]
                done = True
                break
            if not done:
                f.info["verified"] = False
                f.info["small"] = why + ("; no neighbouring path cell in its topological cell" if not touching
                                         else "; joined to any neighbour, " + "; ".join(reasons))

    def _replanned_union(self, s: Surface, tf: np.ndarray, g: _Final, before: float, absorbed: int):
        """The union ``s`` of path cell ``g`` and a small cell no field continues into, planned
        anew as one cell (a start curve of its own along each principal axis in turn, no split):
        the first whose passes all stay within the limit and cover at least ``before`` (less
        ``SMALL_MERGE_COVERAGE_LOSS``), or the reason there is none."""
        why = []
        for axis in (1, 0):
            q = _Piece(s, tf, _principal_height(s, axis), g.info.get("topological_cell", -1), 0)
            try:
                out, rest = self._piece(q, self._K_stage, allow_split=False, within_limit=True)
            except _PassesOverLimit as exc:
                why.append(f"planned anew along axis {axis} its passes bend {exc.worst:.3f} 1/m > {self.limit:g} 1/m")
                continue
            except (StageError, InputError) as exc:
                why.append(f"axis {axis}: {exc}")
                continue
            if rest or len(out) != 1:
                continue
            u = out[0]
            if u.info["band_coverage"] < before - SMALL_MERGE_COVERAGE_LOSS:
                why.append(f"planned anew along axis {axis} its passes cover {u.info['band_coverage']:.1%}, "
                           f"the two cells {before:.1%}")
                continue
            u.info.update(absorbed_small_cells=absorbed, limit_reached=False,
                          small_cell_merge=f"no field continues across the cut: the union planned anew along "
                                           f"its principal axis {axis}")
            return u
        return "no field continues across the cut between them; " + "; ".join(why)

    def _union(self, g: _Final, f: _Final, pairs: np.ndarray):
        """The union of path cell ``g`` and the small cell ``f`` that touches it (``pairs`` (k, 2):
        vertex of ``g``, vertex of ``f`` at the same place) as one ``_Final``, or the reason it
        is not one."""
        field = _continued_field(g, f, pairs, 0.05 * self.spacing_m)
        ng = g.surface.n_vertices
        vmap_f = np.arange(f.surface.n_vertices) + ng
        vmap_f[pairs[:, 1]] = pairs[:, 0]
        V = np.concatenate([g.surface.vertices, f.surface.vertices])
        F = np.concatenate([g.surface.faces, vmap_f[f.surface.faces]])
        used = np.zeros(len(V), dtype=bool)
        used[F.ravel()] = True
        new = np.cumsum(used) - 1
        s0 = Surface(V[used], new[F], name=g.surface.name)
        s, vm = _unpinched(s0)
        tf = np.concatenate([g.topo_face, f.topo_face])
        before = (g.info["band_coverage"] * g.surface.area + f.info["band_coverage"] * f.surface.area) / (
            g.surface.area + f.surface.area)
        absorbed = int(g.info.get("absorbed_small_cells", 0)) + int(f.info.get("absorbed_small_cells", 0)) + 1
        if field is None:
            return self._replanned_union(s, tf, g, before, absorbed)
        ug, uf, aligned = field
        u = np.concatenate([ug, uf])[used][vm]
        h = np.concatenate([g.height, f.height])[used][vm]
        sp = self.spacing_m
        lo, hi = float(u.min()), float(u.max())
        regular = [q.level_m for q in g.passes if not q.fill]
        if aligned and regular:  # the neighbour's own levels, continued over the union
            L0 = float(regular[0])
            levels = L0 + sp * np.arange(math.floor((lo - L0) / sp + 0.5), math.ceil((hi - L0) / sp - 0.5) + 1)
            levels = levels[(levels > lo) & (levels < hi)]
            if not len(levels):
                levels = centred_levels(lo, hi, sp)
        else:
            levels = centred_levels(lo, hi, sp)
        ex = PassExtractor(s, self.sample_step_m, min_length_m=self.min_keep_m, normals=self._normals(s, tf),
                           curvature_step_m=self._curvature_step())
        passes = [q for L in levels for q in ex.passes_at(u, float(L))]
        worst = max((abs(q.mean_geodesic_curvature_per_m) for q in passes if q.length_m >= self.min_pass_length_m),
                    default=0.0)
        info = dict(g.info, limit_reached=bool(g.info.get("limit_reached") or f.info.get("limit_reached")),
                    split_low_m=None, split_high_m=None, distance_min_m=lo, distance_max_m=hi,
                    absorbed_small_cells=absorbed)
        if passes and worst <= self.limit:
            how = "the neighbour's passes continued over it"
            out = self._final(s, tf, h, u, passes, g.start_curve, dict(info, small_cell_merge=how), ex)
            if out.info["band_coverage"] >= before - SMALL_MERGE_COVERAGE_LOSS:
                return out
        # continued, the passes bend too much (why the cell was cut): both keep their own passes,
        # which run the same way (the field continues across the cut), painted as one cell
        return self._joined(s, tf, h, u, g, f, aligned, dict(info, small_cell_merge=(
            f"both cells' own passes kept, painted as one (continued over it the neighbour's passes bend "
            f"{worst:.3f} 1/m > {self.limit:g} 1/m)")))

    def _joined(self, s: Surface, tf, h, u, g: _Final, f: _Final, aligned: bool, info: dict) -> _Final:
        """The union ``s`` of ``g`` and ``f`` painted with both cells' own passes, each pass's
        level re-expressed in the union's field ``u`` (the mean of ``u`` at the pass's nearest
        vertices; ``g``'s keep theirs when ``u`` is ``g``'s distance), ``f``'s shifted past
        ``g``'s on its side so the linking paints the two blocks one after the other."""
        from dataclasses import replace

        from scipy.spatial import cKDTree

        tree = cKDTree(s.vertices)

        def relevel(q: Pass) -> Pass:
            _, k = tree.query(q.points)
            return replace(q, level_m=float(np.mean(u[k])))

        gp = list(g.passes) if aligned else [relevel(q) for q in g.passes]
        fp = [relevel(q) for q in f.passes]
        if gp and fp:
            # painted as two blocks, the small cell's on the side of the cut it lies on (its levels
            # shifted past the neighbour's, so the linking does not go to and fro between them)
            g_lo, g_hi = min(q.level_m for q in gp), max(q.level_m for q in gp)
            f_lo, f_hi = min(q.level_m for q in fp), max(q.level_m for q in fp)
            if np.mean([q.level_m for q in fp]) >= np.mean([q.level_m for q in gp]):
                shift = max(0.0, g_hi + self.spacing_m - f_lo)
            else:
                shift = min(0.0, g_lo - self.spacing_m - f_hi)
            fp = [replace(q, level_m=q.level_m + shift) for q in fp]
        passes = sorted(gp + fp, key=lambda ps: (ps.level_m, -ps.length_m))
        kappa = [abs(ps.mean_geodesic_curvature_per_m) for ps in passes if ps.length_m >= self.min_pass_length_m]
        cov = covered_faces(s, passes, self.spacing_m, self.sample_step_m)
        info = dict(info, passes=len(passes), fill_passes=int(sum(ps.fill for ps in passes)),
                    dropped_over_limit=int(g.info.get("dropped_over_limit", 0))
                    + int(f.info.get("dropped_over_limit", 0)),
                    pass_length_m=float(sum(ps.length_m for ps in passes)),
                    max_abs_mean_geodesic_curvature_per_m=float(max(kappa)) if kappa else 0.0,
                    band_coverage=float(s.face_areas[cov].sum() / max(s.area, 1e-300)))
        return _Final(s, np.asarray(tf, np.int64), np.asarray(h, np.float64), np.asarray(u, np.float64), passes,
                      np.asarray(g.start_curve, np.float64), info)

    def _along_axes(self, p: _Piece, K_stage: np.ndarray, allow_split: bool):
        """``(axis, finals, rest)`` of the piece planned along each of its principal axes in turn
        (axes whose planning fails are skipped)."""
        for axis in (0, 1):
            q = _Piece(p.surface, p.topo_face, _principal_height(p.surface, axis), p.topo_cell, p.generation)
            try:
                out_q, rest_q = self._piece(q, K_stage, allow_split=allow_split)
            except (StageError, InputError):
                continue
            yield axis, out_q, rest_q

    def _other_direction(self, p: _Piece, K_stage: np.ndarray, allow_split: bool):
        """``(finals, rest)`` of the piece planned along one of its principal axes, for a piece whose
        own height gives no usable split; None when neither axis makes progress."""
        for axis, out_q, rest_q in self._along_axes(p, K_stage, allow_split):
            stuck = not out_q and len(rest_q) == 1 and \
                abs(rest_q[0].surface.area - p.surface.area) <= 1e-9 * p.surface.area
            if not stuck:
                for f in out_q:
                    f.info["height_source"] = f"principal axis {axis} (the height gave no usable split)"
                return out_q, rest_q
        return None

    def _retry_directions(self, p: _Piece, K_stage: np.ndarray, best: _Final, allow_split: bool) -> _Final:
        """A piece its height's level sets cover badly (a narrow strip crossed by short passes):
        try passes along each principal axis of the piece instead and keep the best covered."""
        for axis, out_q, rest_q in self._along_axes(p, K_stage, allow_split):
            if rest_q or len(out_q) != 1:
                continue
            cand = out_q[0]
            if cand.info["band_coverage"] > best.info["band_coverage"] + 1e-3:
                cand.info["height_source"] = f"principal axis {axis} (better coverage than the height)"
                best = cand
        return best

    def _curvature_step(self) -> float | None:
        """Resampling step of the curvature estimate: the same for every piece of the input
        (``max(sample step, 3 x mean edge length of the input surface)``), so a pass measured
        before and after its cell is cut gives the same value."""
        ctx = getattr(self, "_ctx", None)
        if ctx is None:
            return None
        return max(self.sample_step_m, 3.0 * ctx["surface_in"].mean_edge_length)

    def _normals(self, s: Surface, topo_face: np.ndarray) -> np.ndarray:
        """(n,) unit normals at the vertices of a piece, from the input surface's fitted normals."""
        ctx = getattr(self, "_ctx", None)
        if ctx is None:
            return s.vertex_normals
        F = s.faces
        v, first = np.unique(F.ravel(), return_index=True)
        face_of_v = np.zeros(s.n_vertices, dtype=np.int64)
        face_of_v[v] = first // 3
        in_face = ctx["parent_face"][np.asarray(topo_face)[face_of_v]]
        return transfer_normals(s.vertices, in_face, ctx["surface_in"], ctx["normals_in"])

    def _piece(self, p: _Piece, K_stage: np.ndarray, allow_split: bool, within_limit: bool = False):
        """``(finals, rest)``: the piece's kept band as path cells and the pieces left to plan.

        ``within_limit`` (with ``allow_split`` off): the piece is wanted only if its passes stay
        within the curvature limit; ``_PassesOverLimit`` when they do not.
        """
        s = p.surface
        K = K_stage[p.topo_face]
        h = p.height
        sliver = p.generation > 0 and float(np.ptp(h)) < self.spacing_m
        if sliver:
            # a remainder less than one spacing wide lies along a curve whose offsets were over the
            # limit: cover it with passes across it instead of along it
            h = _principal_height(s, axis=0)
        elif np.ptp(h) <= 0:
            h = _principal_height(s)
        try:
            sc = start_curve(s, h, K, developable_tol_rad=self.developable_tol_rad)
        except (InputError, StageError) as exc:
            # no usable level set of the height (constant on the piece, or its halving level set
            # degenerate on a real export's tiny faces): the piece's principal axes instead
            sc = None
            for axis in (1, 0):
                h = _principal_height(s, axis)
                try:
                    sc = start_curve(s, h, K, developable_tol_rad=self.developable_tol_rad)
                    break
                except (InputError, StageError):
                    continue
            if sc is None:
                raise exc
        d = self._distance_solver(s).signed_distance(sc.curve, extend_ends=True)
        if not np.all(np.isfinite(d)):
            raise StageError(STAGE, "fast marching did not reach every vertex of the cell")
        levels, pins, cover = self._levels(s, d, p.topo_cell)
        ex = PassExtractor(s, self.sample_step_m, min_length_m=self.min_keep_m,
                           normals=self._normals(s, p.topo_face), curvature_step_m=self._curvature_step())
        n = len(levels)
        c0 = int(np.argmin(np.abs(levels)))
        by_level: dict[int, list[Pass]] = {}

        def exceeds(i: int) -> bool:
            if i not in by_level:
                by_level[i] = ex.passes_at(d, float(levels[i]))
            return any(ps.length_m >= self.min_pass_length_m and abs(ps.mean_geodesic_curvature_per_m) > self.limit
                       for ps in by_level[i])

        exceeds(c0)  # computed, never a reason to stop
        k_hi = c0
        while k_hi + 1 < n and not (allow_split and exceeds(k_hi + 1)):
            k_hi += 1
        k_lo = c0
        while k_lo - 1 >= 0 and not (allow_split and exceeds(k_lo - 1)):
            k_lo -= 1
        base_info = {
            "topological_cell": int(p.topo_cell),
            "generation": int(p.generation),
            "start_curve_length_m": float(sc.length_m),
            "start_curve_level": float(sc.level),
            "curvature_weight": sc.curvature_weight,
            "start_curve_kind": sc.kind,
            "integral_gaussian_curvature_rad": float(sc.integral_K),
            "spacing_m": self.spacing_m,
            "geodesic_curvature_limit_per_m": self.limit,
            "limit_reached": not allow_split,
            "sliver": bool(sliver),
            "height_source": "principal axis 0 (sliver)" if sliver else "height",
            "seam_pinned": pins,
        }
        split_hi = float(levels[k_hi] + 0.5 * self.spacing_m) if k_hi < n - 1 else None
        split_lo = float(levels[k_lo] - 0.5 * self.spacing_m) if k_lo > 0 else None
        if split_hi is None and split_lo is None:
            passes = [ps for i in range(n) for ps in (by_level[i] if i in by_level else ex.passes_at(d, float(levels[i])))]
            if within_limit:
                worst = max((abs(ps.mean_geodesic_curvature_per_m) for ps in passes
                             if ps.length_m >= self.min_pass_length_m), default=0.0)
                if worst > self.limit:
                    raise _PassesOverLimit(worst)
            info = dict(base_info, split_low_m=None, split_high_m=None,
                        distance_min_m=float(d.min()), distance_max_m=float(d.max()))
            return [self._final(s, p.topo_face, h, d, passes, sc.curve.points, info, ex, piece_height=p.height,
                                cover_points=cover)], []
        return self._split(p, s, h, d, levels[k_lo:k_hi + 1], split_lo, split_hi, sc, base_info, cover)

    def _region_of(self, topo_cell: int) -> int:
        """The geometric cell a topological cell lies in (-1 where unknown): passes continue across a
        seam only inside one geometric cell, where the surface runs on smoothly across it (two cells
        cut from one height function); across the border of two curvature basins the surface bends
        and the two sides' films do not add up as on one sheet.  (On focus, sphere_cap and
        extruded_hole every seam a cell was pinned to lies inside one geometric cell anyway.)"""
        return int(self._topo_parent.get(int(topo_cell), -1))

    def _levels(self, s: Surface, d: np.ndarray, topo_cell: int = -1):
        """(levels, pinned sides [low, high], planned pass points that cover next to the seams): the
        levels centred over ``d`` (``centred_levels``), or, with ``align_seams``, continuing across
        the seams the passes of the cells planned before (``seam_levels``)."""
        lo, hi = float(d.min()), float(d.max())
        none = (centred_levels(lo, hi, self.spacing_m), [False, False], None)
        if not self.align_seams or len(self._planned) == 0:
            return none
        E = s.boundary_edges
        if len(E) == 0:
            return none
        along, tangents = isoline_seam_vertices(s.vertices, E, d)
        edge = float(np.mean(np.linalg.norm(s.vertices[E[:, 1]] - s.vertices[E[:, 0]], axis=1)))
        group = self._region_of(topo_cell)
        lo_pin, hi_pin = seam_pins(s.vertices, d, along, tangents, self._planned, self.spacing_m, edge,
                                   group=group)
        levels = pinned_levels(lo, hi, self.spacing_m, lo_pin=lo_pin, hi_pin=hi_pin)
        # the strip between a seam and this cell's own bands that the bands of neighbour passes running
        # along it reach is theirs: those passes (of the same geometric cell, as for the pins) count as
        # covering when the gaps are filled
        bv = np.unique(E)
        cover = self._planned.near_along(s.vertices[bv], border_tangents(s.vertices, E)[bv], self.spacing_m,
                                         group=group)
        return levels, [lo_pin is not None, hi_pin is not None], cover

    def _split(self, p: _Piece, s: Surface, h, d, kept_levels, split_lo, split_hi, sc, base_info, cover=None):
        from ..geometry.isocut import cut_along_levels

        cuts = [c for c in (split_lo, split_hi) if c is not None]
        cut = cut_along_levels(s.vertices, s.faces, d, cuts)
        cs = Surface(cut.vertices, cut.faces, name=s.name)
        W = cut.interpolation
        h2 = np.asarray(W @ h).reshape(-1)
        d2 = np.asarray(cut.values, dtype=np.float64)
        tf2 = p.topo_face[cut.parent_face]
        mid_band = 1 if split_lo is not None else 0
        finals: list[_Final] = []
        rest: list[_Piece] = []
        # connected pieces of every band; a piece smaller than half a spacing squared is not worth a
        # cell of its own and joins the neighbouring piece it shares most cut vertices with
        comp = -np.ones(cs.n_faces, dtype=np.int64)
        is_mid: list[bool] = []
        for band in range(len(cut.levels) + 1):
            m = cut.band == band
            if not m.any():
                continue
            sub = cs.submesh(m)
            fc = sub.surface.face_components
            comp[sub.face_index] = fc + len(is_mid)
            is_mid += [band == mid_band] * (int(fc.max()) + 1)
        ncomp = len(is_mid)
        area = np.bincount(comp, weights=cs.face_areas, minlength=ncomp)
        tiny_area = TINY_PIECE * self.spacing_m ** 2
        for _ in range(ncomp):
            live = np.flatnonzero(np.bincount(comp, minlength=ncomp) > 0)
            small = [c for c in live if area[c] < tiny_area]
            if not small or len(live) == 1:
                break
            c = min(small, key=lambda k: area[k])
            verts = np.unique(cs.faces[comp == c])
            touch = np.isin(cs.faces, verts).any(axis=1) & (comp != c)
            if not touch.any():
                area[c] = np.inf  # isolated: keep it
                continue
            target = int(np.bincount(comp[touch]).argmax())
            comp[comp == c] = target
            area[target] += area[c]
            area[c] = 0.0
            if is_mid[c] and not is_mid[target]:
                pass  # a tiny part of the kept band goes with the remainder that is planned anew
        for k in np.flatnonzero(np.bincount(comp, minlength=ncomp) > 0):
            sub2 = cs.submesh(comp == k)
            faces = sub2.face_index
            piece_s, vmap = _unpinched(sub2.surface)
            verts = sub2.vertex_index[vmap]
            if is_mid[k]:
                ex = PassExtractor(piece_s, self.sample_step_m, min_length_m=self.min_keep_m,
                                   normals=self._normals(piece_s, tf2[faces]),
                                   curvature_step_m=self._curvature_step())
                passes = [ps for L in kept_levels for ps in ex.passes_at(d2[verts], float(L))]
                if not passes and piece_s.area >= tiny_area:
                    # a part of the kept band that none of its levels crosses: plan it anew
                    rest.append(_Piece(piece_s, tf2[faces], d2[verts], p.topo_cell, p.generation + 1))
                    continue
                info = dict(base_info, split_low_m=split_lo, split_high_m=split_hi,
                            distance_min_m=float(d2[verts].min()), distance_max_m=float(d2[verts].max()))
                finals.append(self._final(piece_s, tf2[faces], h2[verts], d2[verts], passes,
                                          sc.curve.points, info, ex, cover_points=cover))
            else:
                rest.append(_Piece(piece_s, tf2[faces], d2[verts], p.topo_cell, p.generation + 1))
        return finals, rest

    def _final(self, s: Surface, topo_face, h, d, passes, start_pts, info, ex: PassExtractor,
               piece_height=None, cover_points=None) -> _Final:
        dropped = 0
        if not info.get("limit_reached"):
            # only the level next to the start curve is kept whatever its curvature; a piece of it
            # over the limit is not painted (gap filling may cover its area within the limit)
            keep = [ps for ps in passes if not (ps.length_m >= self.min_pass_length_m
                                                and abs(ps.mean_geodesic_curvature_per_m) > self.limit)]
            dropped = len(passes) - len(keep)
            passes = keep
        regular = len(passes)
        fill, cov = self._fill_gaps(s, d, passes, ex, cover_points)
        passes = sorted(list(passes) + fill, key=lambda ps: (ps.level_m, -ps.length_m))
        kappa = [abs(ps.mean_geodesic_curvature_per_m) for ps in passes if ps.length_m >= self.min_pass_length_m]
        info = dict(info, passes=len(passes), fill_passes=len(passes) - regular, dropped_over_limit=dropped,
                    pass_length_m=float(sum(ps.length_m for ps in passes)),
                    max_abs_mean_geodesic_curvature_per_m=float(max(kappa)) if kappa else 0.0,
                    band_coverage=float(s.face_areas[cov].sum() / max(s.area, 1e-300)))
        return _Final(s, np.asarray(topo_face, np.int64), np.asarray(h, np.float64), np.asarray(d, np.float64),
                      passes, np.asarray(start_pts, np.float64), info,
                      None if piece_height is None else np.asarray(piece_height, np.float64))

    def _clipped_pieces(self, values: np.ndarray, levels, near: np.ndarray, ex: PassExtractor,
                        distance: np.ndarray) -> list[Pass]:
        """The pieces of the iso-lines of ``values`` at ``levels`` within a band radius (plus one
        point step) of the points ``near``, widened by one point each side, as ``fill`` passes.

        A piece shorter than a quarter spacing, or at least ``min_pass_length_m`` long and over
        the curvature limit, is dropped.  Its ``level_m`` is the mean of ``distance`` (the cell's
        signed distance from its start curve) along it, so that fill passes are painted in their
        place among the cell's offsets."""
        from scipy.spatial import cKDTree

        step = self.sample_step_m
        r = band_radius(self.spacing_m, step) + step
        tree = cKDTree(near)
        out: list[Pass] = []
        for L in np.atleast_1d(levels):
            for line, N in ex.lines_at(values, float(L)):
                dist, _ = tree.query(line.points, distance_upper_bound=r)
                idx = np.flatnonzero(dist <= r)
                if not len(idx):
                    continue
                dl = line.interpolate(distance)
                breaks = np.flatnonzero(np.diff(idx) > 1)
                for a, b in zip(np.r_[idx[0], idx[breaks + 1]], np.r_[idx[breaks], idx[-1]]):
                    a0, b0 = max(int(a) - 1, 0), min(int(b) + 1, len(line.points) - 1)
                    whole = line.closed and a0 == 0 and b0 == len(line.points) - 1
                    if b0 <= a0:
                        continue
                    for i0, i1 in _straight_runs(line.points[a0:b0 + 1], FILL_MAX_TURN_DEG, 0.5 * self.spacing_m):
                        seg = slice(a0 + i0, a0 + i1 + 1)
                        p = make_pass(line.points[seg], N[seg], float(dl[seg].mean()),
                                      bool(whole) and i0 == 0 and i1 == b0 - a0, step, ex.curvature_step_m,
                                      fill=True)
                        if p is None or p.length_m < self.min_keep_m:
                            continue
                        if p.length_m >= self.min_pass_length_m and abs(p.mean_geodesic_curvature_per_m) > self.limit:
                            continue
                        out.append(p)
        return out

    def _gap_candidates(self, s: Surface, d: np.ndarray, b: np.ndarray | None, gap: np.ndarray,
                        ex: PassExtractor) -> list[list[Pass]]:
        """Candidate fill passes for one uncovered region ``gap`` (face indices): each is a set of
        level-set pieces clipped to the region, at levels centred over the region's range at the
        spacing (``centred_levels``), of

        * ``d``, the cell's own offsets: parallel to the regular passes;
        * the boundary distance ``b``: along the cell edge the region lies on, at half a spacing
          inside the edge and every spacing further in (centred over the region where the cell
          is thinner than that);
        * the height across the region's long axis (its area-weighted principal direction in its
          mean tangent plane): plane sections containing the mean normal, i.e. near-geodesic
          lines along the region, for tapering tips, corners and slivers that the other
          two fields cross in short pieces.
        """
        F = s.faces[gap]
        C = s.face_centroids[gap]
        A = s.face_areas[gap]
        fields = [d]
        if b is not None:
            fields.append(b)
        n = (A[:, None] * s.face_normals[gap]).sum(axis=0)
        c = (A[:, None] * C).sum(axis=0) / max(A.sum(), 1e-300)
        if np.linalg.norm(n) > 0:
            n = n / np.linalg.norm(n)
            X = C - c
            X = X - (X @ n)[:, None] * n
            M = np.einsum("i,ij,ik->jk", A, X, X)
            _, vec = np.linalg.eigh(M)
            across = np.cross(vec[:, -1], n)
            if np.linalg.norm(across) > 1e-9:
                fields.append((s.vertices - c) @ (across / np.linalg.norm(across)))
        out = []
        sp = self.spacing_m
        for i, f in enumerate(fields):
            v = f[F]
            if not np.all(np.isfinite(v)):
                continue
            lo, hi = float(v.min()), float(v.max())
            if b is not None and i == 1:
                # edge offsets at half a spacing inside the edge and every spacing further in (the
                # band of the first ends at the edge; nearer the edge it would only spray off it)
                # (in a cell thinner than a spacing those levels do not exist: then centred over the gap)
                k = np.arange(max(0, math.floor((lo - sp) / sp)), math.ceil(hi / sp) + 1)
                levels = 0.5 * sp + sp * k
                levels = levels[(levels >= lo - 0.5 * sp) & (levels <= min(hi + 0.5 * sp, float(f.max())))]
                if not len(levels):
                    levels = centred_levels(lo, hi, sp)
            else:
                levels = centred_levels(lo, hi, sp)
            out.append(self._clipped_pieces(f, levels, C, ex, d))
        return out

    def _fill_gaps(self, s: Surface, d: np.ndarray, passes: list[Pass],
                   ex: PassExtractor, cover_points: np.ndarray | None = None) -> tuple[list[Pass], np.ndarray]:
        """Coverage-driven fill passes for the regions of the cell outside every pass's band, and
        the faces covered with them (``covered_faces`` of ``passes`` and the fill passes).

        Where the cell edge cuts the level sets obliquely, where a cell tapers
        to a tip or a corner is rounded, the regular offsets leave regions
        further than half a spacing from every pass (level sets that would
        reach them leave the cell first, or cross them in pieces too short to
        paint).  Each round takes the uncovered regions (faces whose centroids
        are outside every band, grouped when within half a spacing of each
        other, so a row of specks along a cell edge is one region), largest
        first, and for each region the first candidate of ``_gap_candidates``
        in the order offsets, edge offsets, lines along the region's long axis
        whose bands cover at least ``FILL_PREFER`` of the uncovered area the
        best candidate covers (so fill passes run with the cell's passes
        wherever that covers the gap); candidates that repeat a pass already
        there are dropped (``_dedupe``).  Rounds repeat (at most
        ``FILL_ROUNDS``) until at most ``FILL_TRIGGER`` of the cell is
        uncovered or no candidate covers anything new.  Regions are taken
        while the uncovered area left after them would exceed half of
        ``FILL_TRIGGER``, so tiny specks do not each get a pass.

        The coverage is kept from round to round: a face covered stays covered, so after a round
        only the faces uncovered before it are tested against the new passes (the same faces as
        testing every face against every pass).
        """
        from scipy.spatial import cKDTree

        step = self.sample_step_m
        r = band_radius(self.spacing_m, step)
        A = s.face_areas
        C = s.face_centroids
        total = max(float(A.sum()), 1e-300)
        out: list[Pass] = []
        b = None
        cov = covered_faces(s, passes, self.spacing_m, step)
        if cover_points is not None and len(cover_points):
            # a neighbour's passes this cell continues across a seam cover the strip next to it
            cov |= cKDTree(cover_points).query(C)[0] <= r
        for _ in range(FILL_ROUNDS):
            unc = np.flatnonzero(~cov)
            if A[unc].sum() <= FILL_TRIGGER * total:
                break
            if b is None:
                b = self._distance_solver(s).boundary_distance()
                if not np.all(np.isfinite(b)):
                    b = np.full(s.n_vertices, np.nan)
            tree_unc = cKDTree(C[unc])
            # gaps: uncovered faces within half a spacing of each other are one region (a strip
            # between the last pass and the edge is often a row of specks one face apart; one
            # fill pass along the row, not one per speck)
            comp = _radius_components(tree_unc, 0.5 * self.spacing_m)
            g_area = np.bincount(comp, weights=A[unc])
            order = np.argsort(-g_area)
            left = A[unc].sum() - np.cumsum(g_area[order])  # uncovered area left after this gap
            new: list[Pass] = []
            for k, rest_area in zip(order.tolist(), left.tolist()):
                gap = unc[comp == k]
                best, best_area, best_len = None, 0.0, np.inf
                scored = []
                for cand in self._gap_candidates(s, d, None if np.isnan(b).any() else b, gap, ex):
                    if not cand:
                        continue
                    hit = np.zeros(len(unc), dtype=bool)
                    for p in cand:
                        for j in tree_unc.query_ball_point(p.points, r):
                            hit[j] = True
                    scored.append((float(A[unc][hit].sum()), sum(p.length_m for p in cand), cand))
                if scored:
                    # the first candidate (offsets, then edge offsets, then the long axis) that
                    # covers nearly as much as the best: fill passes run with the cell's passes
                    # wherever that covers the gap
                    top = max(a for a, _, _ in scored)
                    for a, length, cand in scored:
                        if a >= FILL_PREFER * top and a > 0:
                            best, best_area, best_len = cand, a, length
                            break
                if best is not None:
                    new.extend(best)
                if rest_area <= 0.5 * FILL_TRIGGER * total:
                    break
            new = _dedupe(new, 0.25 * self.spacing_m, list(passes) + out)
            if not new:
                break
            before = A[unc].sum()
            out.extend(new)
            cov[unc] = covered_faces(s, new, self.spacing_m, step, faces=unc)
            after = A[~cov].sum()
            if after >= before - 1e-12:
                break
        return out, cov

    # ------------------------------------------------------------- assembly
    def _assemble(self, segmentation: Segmentation, src: StageResult, finals: list[_Final],
                  not_target: dict | None = None) -> PathDecomposition:
        if not finals:
            raise StageError(STAGE, "no cells to plan" + (" in the paint target" if not_target else ""))
        Vs, Fs, labels, topo_faces, dist, hgt = [], [], [], [], [], []
        off = 0
        infos = []
        passes: list[Pass] = []
        starts = []
        for k, f in enumerate(finals):
            Vs.append(np.asarray(f.surface.vertices))
            Fs.append(np.asarray(f.surface.faces) + off)
            off += f.surface.n_vertices
            labels.append(np.full(f.surface.n_faces, k, np.int64))
            topo_faces.append(f.topo_face)
            dist.append(f.distance)
            hgt.append(f.height)
            infos.append(f.info)
            passes.extend(ps.with_cell(k) for ps in f.passes)
            starts.append(f.start_curve)
        surf = Surface(np.concatenate(Vs), np.concatenate(Fs), name=segmentation.surface.name)
        tf = np.concatenate(topo_faces)
        stage = StageResult.from_labels(
            STAGE, surf, np.concatenate(labels), src.parent_face[tf],
            parent_labels=src.face_labels[tf], cell_info=infos,
            parameters=dict(self.parameters(), **({"not_paint_target": not_target} if not_target else {})),
            vertex_fields={"distance": np.concatenate(dist), "height": np.concatenate(hgt)}, cuts_surface=True)
        return PathDecomposition(segmentation=segmentation.with_stage(stage), stage=stage, passes=tuple(passes),
                                 start_curves=tuple(starts))
