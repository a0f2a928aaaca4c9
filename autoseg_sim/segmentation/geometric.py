"""The geometric stage: watershed segmentation of the surface on RMS curvature (paper section III).

``GeometricStage(config).segment(surface, segmentation)`` computes a
per-vertex height field (default RMS curvature, see
:mod:`autoseg_sim.segmentation.height_fields`), smooths it, runs the mesh
watershed (:mod:`autoseg_sim.segmentation.watershed`) with tolerances
resolved from the config, and turns the vertex regions into face cells:

1. **Face rule.**  A face takes the region shared by at least two of its
   three vertices; when all three differ, the region of its lowest vertex
   (smoothed height; ties to the lower region id).  High-curvature bands are
   where regions meet, so the rule follows the watershed lines to within one
   face.
2. **Clean-up.**  A cell split into several edge-connected pieces keeps its
   largest (by area, ties by face count); every other piece joins the
   neighbouring cell it shares the most edges with (ties to the lower id),
   smallest piece first, until every cell is edge-connected.
3. **One minimum per cell.**  The minimum of a region lies in the cell that
   holds most of the area of the faces around the minimum's vertex.  A region
   whose minimum does not lie in its own cell (it got no faces, e.g. a single
   vertex of low curvature inside a fillet, or lost them to the clean-up) is
   merged by the watershed's own rule into the neighbour across its lowest
   boundary point (:func:`~autoseg_sim.segmentation.watershed.force_merge`),
   and steps 1-3 are repeated.
4. **Small cells.**  A cell smaller than ``min_cell_area_m2`` (by default the
   footprint of the spray pattern, ``pi R^2``) is merged the same way (a cell
   smaller than the spray pattern cannot be painted by passes of its own); a
   cell alone in its component stays, flagged ``small`` in its info with the
   reason.  ``min_cell_area_m2 = 0`` keeps every cell.

At the end every cell holds exactly one surviving minimum of the (smoothed)
height field and every minimum lies in its own cell; this is checked, and a
violation raises ``StageError``.

Vertices shared by two edge-connected components of the surface (a bow-tie
or a non-manifold vertex) are duplicated for the watershed, so a region
never spans two components and step 2 always finds a neighbouring cell.

Defaults (``GeometricConfig``) are chosen for car-body panels meshed at 5
mm to 3 cm: RMS curvature smoothed over 3 cm (two averaging steps at 3 cm
edges, about 70 at 5 mm, so that the dips of the curvature along the middle
of a blend, which a fine mesh resolves, do not become cells of their own),
expansion tolerance 2% and merge tolerance 15% of the height range.  The
height range runs from flat (0) to the top of the smoothed height (its
area-weighted 99.9% quantile, see
:func:`~autoseg_sim.segmentation.height_fields.height_range`), so it is set
by the tightest fillets and creases; panels (curvature a few 1/m) separated
by fillets (tens of 1/m) are far deeper than 15%, while the curvature noise
inside a panel, the gentle swells of a curved panel and the narrow strips
left between a window opening and a fillet mostly are not (on ``focus``
at 3 cm edges, 10% left 17 cells and 15% left 11 when this was written).

Example
-------
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.segmentation.result import Segmentation
>>> s = Surface(*P.sphere(1.0, 0.1))
>>> st = GeometricStage(GeometricConfig()).segment(s, Segmentation(s, ()))
>>> st.n_cells, st.cells[0].face_count == s.n_faces
(1, True)
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from ..config import ConfigTable, to_mapping
from ..errors import InputError, StageError
from .height_fields import HEIGHT_UNITS, HEIGHTS, TOLERANCE_MODES, absolute_tolerance, height_field, \
    height_range, smoothing_steps_for_length, surface_curvature
from .result import Segmentation, StageResult
from .spray_scales import spray_scales
from .watershed import WatershedResult, force_merge, sorted_unique, watershed

__all__ = ["GeometricConfig", "GeometricStage", "face_labels_from_vertices", "clean_up_cells"]


@dataclass(frozen=True)
class GeometricConfig(ConfigTable):
    """The ``[geometric]`` table: the watershed on curvature that cuts the body at its fillets.

    height : ``"rms"`` (RMS curvature, 1/m), ``"normal_covariance"``
        (dimensionless) or ``"abs_gaussian"`` (|K|, 1/m^2).
    rings : neighbourhood of the normal covariance, in edges.
    radius_m : Euclidean neighbourhood radius of the normal covariance in
        metres, instead of ``rings`` (None: use rings).
    smoothing_length_m : smoothing of the height before the watershed, as a
        length in metres (the standard deviation of the area-weighted one-ring
        averaging, converted to steps with the mean edge length, see
        ``height_fields.smoothing_steps_for_length``), so that the same
        features survive at every resolution; 0: none.
    smoothing_steps : rounds of one-ring averaging instead of
        ``smoothing_length_m`` (None: use the length).
    tolerance_mode : ``"fraction"`` (tolerances are fractions of the height
        range, from 0 to the top of the smoothed height) or ``"absolute"`` (in the
        height's unit: 1/m for RMS curvature).
    expansion_tolerance : minima whose basins meet within this of both
        minima become one (watershed step 2).
    merge_tolerance : regions with watershed depth below this merge into a
        neighbour (step 4).
    range_quantile : top of the height range for ``"fraction"`` tolerances:
        the area-weighted quantile of the smoothed height (1.0: its maximum).
        The default 0.999 ignores the highest heights on the last 0.1% of the
        area, so a few spikes (a sliver, a degenerate corner) cannot inflate
        the tolerances, while any real crease or fillet (more than 0.1% of the
        area) still sets the scale.
    min_cell_area_m2 : cells smaller than this merge into the neighbour across
        their lowest boundary point (0: off).  None (default): the footprint of the
        spray pattern, ``pi R^2`` with ``R = [spray] pattern_radius_m`` (0.0707 m^2
        for the default spray; ``spray_scales``): a smaller cell cannot be painted by
        passes of its own.  The topological stage merges its cells smaller than
        this too.
    """

    section = "geometric"

    height: str = field(default="rms", metadata={
        "choices": HEIGHTS, "doc": "the watershed's height: rms (RMS curvature, 1/m), normal_covariance "
                                   "(dimensionless) or abs_gaussian (|K|, 1/m^2)"})
    rings: int = field(default=2, metadata={
        "min": 1, "max": 8, "doc": "neighbourhood of the normal covariance, in edges"})
    radius_m: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 10.0, "unit": "m", "doc": "Euclidean neighbourhood radius of the normal covariance",
        "computed": "not used: the neighbourhood is rings edges"})
    smoothing_length_m: float = field(default=0.03, metadata={
        "min": 0.0, "max": 10.0, "unit": "m",
        "doc": "smoothing of the height before the watershed, as a length, so the same features survive at "
               "every resolution (0: none)"})
    smoothing_steps: int | None = field(default=None, metadata={
        "min": 0, "max": 10000, "doc": "rounds of one-ring averaging instead of smoothing_length_m",
        "computed": "from smoothing_length_m and the mean edge length"})
    tolerance_mode: str = field(default="fraction", metadata={
        "choices": TOLERANCE_MODES, "doc": "fraction: tolerances are fractions of the height range; absolute: "
                                           "in the height's unit"})
    expansion_tolerance: float = field(default=0.02, metadata={
        "min": 0.0, "max": 1e12, "doc": "minima whose basins meet within this of both minima become one "
                                       "(watershed step 2)"})
    merge_tolerance: float = field(default=0.15, metadata={
        "min": 0.0, "max": 1e12, "doc": "regions whose watershed depth is below this merge into a neighbour "
                                       "(step 4)"})
    range_quantile: float = field(default=0.999, metadata={
        "gt": 0.0, "max": 1.0, "doc": "top of the height range of fraction tolerances: this area-weighted "
                                      "quantile of the smoothed height, so a few spikes cannot inflate it"})
    min_cell_area_m2: float | None = field(default=None, metadata={
        "min": 0.0, "max": 1e6, "unit": "m^2", "doc": "cells smaller than this merge into the neighbour across "
                                                      "their lowest boundary point (0: off)",
        "computed": "the spray footprint pi R^2 of the [spray] pattern radius R"})


# ------------------------------------------------------------------ face rules
def face_labels_from_vertices(F: np.ndarray, vertex_labels: np.ndarray, height: np.ndarray) -> np.ndarray:
    """(m,) int64: the region of each face by the majority rule (module docstring, step 1).

    Parameters
    ----------
    F : (m, 3) int64 faces;  vertex_labels : (n,) int64 region per vertex;
    height : (n,) float64 height per vertex.

    Example
    -------
    >>> F = np.array([[0, 1, 2], [1, 2, 3]])
    >>> face_labels_from_vertices(F, np.array([0, 0, 1, 2]), np.array([0.0, 1.0, 2.0, 0.5])).tolist()
    [0, 2]
    """
    L = np.asarray(vertex_labels, dtype=np.int64)[F]
    h = np.asarray(height, dtype=np.float64)[F]
    out = np.where(L[:, 1] == L[:, 2], L[:, 1], L[:, 0])
    all_differ = (L[:, 0] != L[:, 1]) & (L[:, 0] != L[:, 2]) & (L[:, 1] != L[:, 2])
    if all_differ.any():
        sub_h = h[all_differ]
        sub_l = L[all_differ]
        # lowest height, ties to the lower region id
        key_h = sub_h.min(axis=1, keepdims=True)
        cand = np.where(sub_h == key_h, sub_l, np.iinfo(np.int64).max)
        out[all_differ] = cand.min(axis=1)
    return out


def _face_pieces(face_adj: np.ndarray, labels: np.ndarray, m: int):
    same = labels[face_adj[:, 0]] == labels[face_adj[:, 1]]
    e = face_adj[same]
    G = sp.csr_matrix((np.ones(len(e), dtype=np.int8), (e[:, 0], e[:, 1])), shape=(m, m))
    _, comp = connected_components(G, directed=False)
    return comp.astype(np.int64)


def clean_up_cells(face_adjacency: np.ndarray, face_areas: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(m,) int64 face labels with every cell edge-connected (module docstring, step 2).

    Parameters
    ----------
    face_adjacency : (k, 2) int64 pairs of faces sharing a manifold edge
    face_areas : (m,) float64, m^2
    labels : (m,) int64 cell per face (not modified)

    A piece with no neighbouring cell (a separate component of the surface)
    keeps its label: cells are only made connected within a component.

    Example
    -------
    >>> adj = np.array([[0, 1], [1, 2], [2, 3]])
    >>> clean_up_cells(adj, np.ones(4), np.array([0, 1, 0, 0])).tolist()  # face 0 is cut off from cell 0
    [1, 1, 0, 0]
    """
    lab = np.array(labels, dtype=np.int64, copy=True)
    m = len(lab)
    fa = np.asarray(face_adjacency, dtype=np.int64).reshape(-1, 2)
    area = np.asarray(face_areas, dtype=np.float64)
    FA = sp.csr_matrix((np.ones(2 * len(fa), dtype=np.int8), (np.r_[fa[:, 0], fa[:, 1]], np.r_[fa[:, 1], fa[:, 0]])),
                       shape=(m, m))
    while True:
        comp = _face_pieces(fa, lab, m)
        n_comp = int(comp.max()) + 1 if m else 0
        comp_lab = np.zeros(n_comp, dtype=np.int64)
        comp_lab[comp] = lab
        comp_area = np.bincount(comp, weights=area, minlength=n_comp)
        comp_count = np.bincount(comp, minlength=n_comp)
        # the kept piece of each cell: largest area, then most faces, then lowest component id
        order = np.lexsort((np.arange(n_comp), -comp_count, -comp_area, comp_lab))
        first = np.ones(n_comp, dtype=bool)
        first[1:] = comp_lab[order][1:] != comp_lab[order][:-1]
        small = np.sort(order[~first])
        if len(small) == 0:
            return lab
        # pieces in order of increasing area (ties by id)
        small = small[np.lexsort((small, comp_area[small]))]
        members = np.argsort(comp, kind="stable")
        starts = np.searchsorted(comp[members], np.arange(n_comp + 1))
        moved = 0
        for p in small.tolist():
            faces = members[starts[p]:starts[p + 1]]
            own = lab[faces[0]]
            nb = FA[faces].indices
            nb = nb[comp[nb] != p]  # edges leaving the piece
            nb_lab = lab[nb]
            if np.any(nb_lab == own):
                continue  # joined to another piece of its own cell during this pass
            if len(nb_lab) == 0:
                continue  # a separate component of the surface
            vals, cnt = np.unique(nb_lab, return_counts=True)
            lab[faces] = vals[np.argmax(cnt)]  # most shared edges, ties to the lower id
            moved += 1
        if moved == 0:
            return lab


# ----------------------------------------------------------------------- stage
def _split_graph(surface):
    """Vertex ids with vertices shared by several face components duplicated.

    Returns ``(F2, orig)``: faces in the new ids and the original vertex of each new vertex.
    """
    F = surface.faces
    comp = surface.face_components
    key = F * np.int64(surface.n_components) + comp[:, None]
    flat = key.ravel()
    order = np.argsort(flat, kind="stable")
    srt = flat[order]
    first = np.ones(len(srt), dtype=bool)
    first[1:] = srt[1:] != srt[:-1]
    n_new = int(first.sum())
    if n_new == surface.n_vertices and surface.referenced.all():
        return F, np.arange(surface.n_vertices, dtype=np.int64)
    inv = np.empty(len(flat), dtype=np.int64)
    inv[order] = np.cumsum(first) - 1
    orig = srt[first] // np.int64(surface.n_components)
    return inv.reshape(F.shape), orig.astype(np.int64)


def _adjacency(F2: np.ndarray, n2: int) -> sp.csr_matrix:
    i = np.concatenate([F2[:, 0], F2[:, 1], F2[:, 2]])
    j = np.concatenate([F2[:, 1], F2[:, 2], F2[:, 0]])
    A = sp.csr_matrix((np.ones(len(i), dtype=np.int8), (i, j)), shape=(n2, n2))
    A = (A + A.T).tocsr()
    A.data[:] = 1
    return A


def _minimum_home_cells(F2: np.ndarray, face_areas: np.ndarray, face_labels: np.ndarray, minima: np.ndarray,
                        n_regions: int) -> np.ndarray:
    """(k,) the cell holding most of the face area around each minimum vertex (-1 if none)."""
    pos = np.full(int(F2.max()) + 1, -1, dtype=np.int64)
    pos[minima] = np.arange(len(minima))
    hit = pos[F2]  # (m, 3) index of the minimum at each corner, -1 if not a minimum
    rows, cols = np.nonzero(hit >= 0)
    home = np.full(len(minima), -1, dtype=np.int64)
    if len(rows) == 0:
        return home
    mi = hit[rows, cols]
    cell = face_labels[rows]
    w = np.bincount(mi * n_regions + cell, weights=face_areas[rows], minlength=len(minima) * n_regions)
    w = w.reshape(len(minima), n_regions)
    has = np.bincount(mi, minlength=len(minima)) > 0
    home[has] = np.argmax(w[has], axis=1)
    return home


def cells_from_watershed(F: np.ndarray, face_areas: np.ndarray, face_adjacency: np.ndarray, adjacency,
                         height: np.ndarray, ws: WatershedResult, *,
                         min_cell_area_m2: float = 0.0) -> tuple[np.ndarray, WatershedResult, int]:
    """Face cells from watershed regions: steps 1-3 of the module docstring, repeated until each
    cell holds exactly one minimum.

    Parameters
    ----------
    F : (m, 3) int64 faces in the watershed's vertex ids
    face_areas : (m,) m^2;  face_adjacency : (k, 2) faces sharing a manifold edge
    adjacency, height : the graph and height the watershed ran on
    ws : the watershed result
    min_cell_area_m2 : a cell smaller than this (m^2) is merged like a region
        without a cell (step 4 of the module docstring), unless it has no
        neighbour; 0 keeps every cell

    Returns
    -------
    labels : (m,) int64, the region id of each face's cell (ids of the returned result)
    ws : the watershed result after the forced merges (``ws`` itself when none was needed)
    rounds : how many times steps 1-3 ran

    Raises
    ------
    RuntimeError
        The end state breaks "one minimum per cell" (a bug, never expected).

    Example
    -------
    A fan of six faces around vertex 0, which is a deep minimum of its own
    (0.5 under a ring at 1) but owns no face: it is merged into the outer region.

    >>> import scipy.sparse as sp
    >>> from autoseg_sim.segmentation.watershed import watershed
    >>> ang = np.arange(6) * np.pi / 3
    >>> V = np.r_[[[0, 0, 0]], np.c_[np.cos(ang), np.sin(ang), 0 * ang], np.c_[2 * np.cos(ang), 2 * np.sin(ang), 0 * ang]]
    >>> F = np.r_[[[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)],
    ...           [[1 + i, 7 + i, 7 + (i + 1) % 6] for i in range(6)], [[1 + i, 7 + (i + 1) % 6, 1 + (i + 1) % 6] for i in range(6)]]
    >>> from autoseg_sim.geometry.surface import Surface
    >>> s = Surface(V, F)
    >>> h = np.r_[0.5, np.ones(6), np.zeros(6)]
    >>> ws = watershed(s.vertex_adjacency, h, merge_tolerance=0.2)
    >>> ws.n_regions
    2
    >>> labels, ws2, rounds = cells_from_watershed(s.faces, s.face_areas, s.face_adjacency, s.vertex_adjacency, h, ws)
    >>> ws2.n_regions, set(labels.tolist()), rounds, ws2.merge_forced.tolist()
    (1, {0}, 2, [True])
    """
    rounds = 0
    while True:
        rounds += 1
        labels = face_labels_from_vertices(F, ws.labels, height)
        labels = clean_up_cells(face_adjacency, face_areas, labels)
        home = _minimum_home_cells(F, face_areas, labels, ws.minima, ws.n_regions)
        lost = home != np.arange(ws.n_regions)
        small = np.zeros(ws.n_regions, dtype=bool)
        if min_cell_area_m2 > 0:
            area = np.bincount(labels, weights=face_areas, minlength=ws.n_regions)
            small = (area < min_cell_area_m2) & ~lost
        if not (lost | small).any():
            break
        merged = force_merge(adjacency, height, ws, lost | small)
        if merged.n_regions == ws.n_regions:
            if lost.any():
                raise RuntimeError(f"{int(lost.sum())} watershed regions own no cell and cannot be merged")
            break  # the small cells left have no neighbour (whole components)
        ws = merged
    # the invariant: the cells are exactly the surviving regions, each the home of its own minimum only
    present = sorted_unique(labels)
    if len(present) != ws.n_regions or not np.array_equal(home, np.arange(ws.n_regions)):
        raise RuntimeError("a cell does not hold exactly one minimum of the height field")
    return labels, ws, rounds


class GeometricStage:
    """Watershed on RMS curvature (or another height), faces labelled and cleaned as in the module docstring."""

    name = "geometric"
    #: ``segment()`` hands the ``[spray]`` configuration to this stage (its defaults derive from it)
    uses_spray = True

    def __init__(self, config: GeometricConfig | None = None, *, spray=None):
        if config is None:
            config = GeometricConfig()
        if not isinstance(config, GeometricConfig):
            raise InputError(f"GeometricStage needs a GeometricConfig, got {type(config).__name__}")
        self.config = config
        self.scales = spray_scales(spray)

    @property
    def min_cell_area_m2(self) -> tuple[float, str]:
        """The smallest cell area in use (m^2) and where it comes from."""
        if self.config.min_cell_area_m2 is not None:
            return float(self.config.min_cell_area_m2), "config"
        return self.scales.footprint_m2, f"the spray footprint pi R^2 of {self.scales.source}"

    def segment(self, surface, segmentation: Segmentation | None = None) -> StageResult:
        """Segment ``surface``; ``segmentation`` (the stages run so far) is not needed by this first stage.

        Returns a ``StageResult`` named ``"geometric"`` on the input surface
        (``parent_face`` the identity), with per-cell info ``minimum_vertex``,
        ``minimum_height`` and ``depth`` (watershed depth, in the height's
        unit; None for a cell with no neighbour), the vertex field
        ``height`` (the smoothed height) and parameters holding the config,
        the absolute tolerances used and the watershed counts.
        """
        from ..geometry.surface import Surface

        if not isinstance(surface, Surface):
            raise InputError(f"the geometric stage needs a Surface, got {type(surface).__name__}")
        cfg = self.config
        curv = surface_curvature(surface)
        rms = np.asarray(curv.rms, dtype=np.float64)
        face_rms = rms[surface.faces].mean(axis=1)
        steps = cfg.smoothing_steps
        if steps is None:
            steps = smoothing_steps_for_length(cfg.smoothing_length_m, surface.mean_edge_length)
        h = height_field(surface, cfg.height, rings=cfg.rings, radius_m=cfg.radius_m,
                         smoothing_steps=steps, curv=curv)
        used = surface.referenced
        rng_kw = {"weights": surface.vertex_areas, "quantile": cfg.range_quantile}
        tol_e = absolute_tolerance(h, cfg.expansion_tolerance, cfg.tolerance_mode, used, **rng_kw)
        tol_m = absolute_tolerance(h, cfg.merge_tolerance, cfg.tolerance_mode, used, **rng_kw)

        min_area, min_area_source = self.min_cell_area_m2
        F2, orig = _split_graph(surface)
        n2 = len(orig)
        h2 = h[orig]
        A2 = surface.vertex_adjacency if F2 is surface.faces else _adjacency(F2, n2)
        ws = watershed(A2, h2, expansion_tolerance=tol_e, merge_tolerance=tol_m)
        n_merging_regions = ws.n_regions
        try:
            labels, ws, rounds = cells_from_watershed(F2, surface.face_areas, surface.face_adjacency, A2, h2, ws,
                                                      min_cell_area_m2=min_area)
        except RuntimeError as exc:
            raise StageError(self.name, str(exc)) from None

        present = sorted_unique(labels)  # region ids with faces, in order; from_labels relabels them 0..k-1
        depth = ws.depth[present]
        cell_area = np.bincount(labels, weights=surface.face_areas)[present]
        cell_info = [
            {"minimum_vertex": int(orig[ws.minima[r]]), "minimum_height": float(ws.minimum_height[r]),
             "depth": float(d) if np.isfinite(d) else None, "height": cfg.height}
            for r, d in zip(present.tolist(), depth)
        ]
        for info, a in zip(cell_info, cell_area.tolist()):
            if a < min_area:  # merging stops only at cells with no neighbour
                info["small"] = (f"area {a:.4f} m^2 < {min_area:.4f} m^2; a whole connected component of the "
                                 f"surface: no neighbouring cell to join")
        params = to_mapping(cfg)
        params.update({
            "height_unit": HEIGHT_UNITS[cfg.height],
            "smoothing_steps_used": int(steps),
            "height_range": height_range(h, used, **rng_kw),
            "height_max": float(h[used].max()) if used.any() else 0.0,
            "expansion_tolerance_abs": tol_e,
            "merge_tolerance_abs": tol_m,
            "min_cell_area_m2_used": min_area,
            "min_cell_area_m2_source": min_area_source,
            "small_cells_without_neighbour": int(sum(1 for i in cell_info if "small" in i)),
            "watershed": ws.summary() | {"regions_before_forced_merges": n_merging_regions, "cell_rounds": rounds},
        })
        return StageResult.from_labels(
            self.name, surface, labels, np.arange(surface.n_faces, dtype=np.int64),
            face_rms_curvature=face_rms, cell_info=cell_info, parameters=params,
            vertex_fields={"height": h},
        )

