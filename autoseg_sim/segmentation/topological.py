"""The topological stage: disk-like, monotone cells from Morse height functions (paper section IV).

``TopologicalStage(config).segment(surface, segmentation)`` splits every
cell of the geometric stage into cells that are topological disks and
monotone for a height function ``h`` whose level sets are the paint passes
(every level set inside a cell is one connected curve, so back-and-forth
passes cover it without crossing a hole).

Per geometric cell (each edge-connected component of it separately):

1. **Kind of cell.**
   ``planar`` when the face normals of all but ``PLANAR_AREA_OUTLIERS`` (1%)
   of the area are within ``planar_max_normal_angle_deg`` of the area-weighted
   mean normal (so that a few faces tilted by mesh noise do not make a flat
   panel curved, where noisy principal directions would cut it).  Otherwise the principal directions are
   taken from ``autoseg_sim.geometry.curvature`` (ordered by *absolute*
   curvature: ``dir_min`` is the direction of least bending, the ruling of an
   extruded surface whatever the normal's sign); a vertex's direction is
   *undefined* where the curvature module flags it umbilic or flat or where
   ``||k_max| - |k_min|| <= direction_rtol * rms``.  ``single`` (one
   orientation only, the paper's surfaces of high Gaussian curvature) when
   the undefined vertices hold at least ``single_min_umbilic_fraction`` of the
   area or ``integral |K| dA >= single_min_total_curvature_sr`` (a sphere cap
   of half-angle 33 degrees has 1 sr); otherwise ``h1``/``h2``.
2. **Height functions.**
   *h1 / h2* (level sets along ``dir_min`` / ``dir_max``): the line field
   ``u1 = dir_max`` (the gradient direction of h1) is filled at undefined
   vertices by parallel transport from the nearest defined vertex
   (:func:`~autoseg_sim.segmentation.direction_field.transport_line_field`),
   oriented consistently
   (:func:`~autoseg_sim.segmentation.direction_field.orient_line_field`), and
   ``u2 = n x u1``; each height is the least-squares integral ``grad h ~ u``
   (:class:`~autoseg_sim.segmentation.morse_height.GradientIntegrator`, one
   factorisation for both).  This replaces the paper's ``<v x n, x>``, which
   degenerates on a cylinder centred on the origin.
   *planar / single*: ``h = <x - x0, a>`` with ``a`` orthogonal to the mean
   normal ``n0``: the section planes ``h = t`` contain ``n0``, so they are as
   orthogonal to the surface as one plane family can be on average (exactly
   orthogonal on a plane); ``a`` is the best of ``candidate_directions``
   directions spread over 180 degrees, minimising the sum of cell heights.
   Every height is divided by its area-weighted mean ``|grad h|`` so that it
   reads in metres across the passes.
3. **Choice.**  The sum of cell heights of a monotone decomposition is half
   the total variation of ``h`` along the boundary
   (:func:`~autoseg_sim.segmentation.morse_height.boundary_variation`, with
   wiggles below the prune height ignored), known before cutting: h1 or h2,
   whichever is smaller (ties to h1), both sums recorded; the direction of a
   linear height the same way.
4. **Decomposition.**  First the height is simplified by topological
   persistence (:func:`~autoseg_sim.segmentation.persistence.simplify_height`):
   extremum-saddle pairs less persistent than the prune height (by default
   half the spray's pass spacing, ``spray_scales``: a pair that low changes no
   pass) are cancelled, as is an inside extremum less than that beyond the
   boundary's, so mesh noise makes no critical point; what was cancelled is in
   each cell's info (``persistence``) and the stage parameters
   (``persistence_simplification``).  Then critical points (interior by link sign changes,
   boundary ones including hole boundaries: local extrema of ``h`` along each
   loop) give the critical levels; the cell is cut along those iso-lines
   (vertices inserted on the crossed edges) and the slab pieces between
   consecutive levels are merged into one cell per Reeb-graph arc
   (:func:`~autoseg_sim.segmentation.reeb_decomposition.reeb_decomposition`).
   With ``coarsen_cuts`` the cell meshes keep only the cuts along levels that
   bound a cell (same cells, a third of the faces on focus).
   Two tolerances keep noise from making cells: critical values chained
   closer than ``2 * level_tolerance_m`` are cut as one level (the vertices
   within their span snapped onto it, which provably adds no critical point
   elsewhere), and Reeb-graph branches that begin or end at a boundary wiggle
   and are lower than the prune height are merged into the cell they join (a
   watershed cell is made of whole faces, so its boundary is a staircase that
   wiggles by up to an edge length).
5. **Small cells.**  A cell smaller than the geometric stage's
   ``min_cell_area_m2`` (the spray footprint by default) or of mean width
   ``2A/P`` below ``min_cell_width_m`` (one pass spacing by default) joins a
   neighbour in its geometric cell (:mod:`~autoseg_sim.segmentation.small_cells`):
   one whose union is a monotone disk first, then one keeping the estimated
   pass curvature within ``merge_curvature_limit_per_m``; never into a ring
   around a hole (the cell then stays, ``small`` in its info with the reason).
   A merged cell that fails the checks below is flagged, its problem naming
   the merge (stage parameters: ``small_cell_merging``).
6. **Verification.**  Every final cell is checked to be a disk (connected,
   Euler characteristic 1, one boundary loop) and monotone: no interior
   critical vertex and ``h`` along the boundary with a single minimum and a
   single maximum once wiggles lower than the prune height are ignored.  So
   every level set of ``h`` in a cell is one curve, apart from stubs inside
   pruned boundary wiggles (cells with clean boundaries have none).  If the
   preferred height fails, the other one is tried, then the linear one (the
   attempts are recorded in ``failed_attempts``).  When none passes (real
   exports: a bump whose level loops touch the cell boundary, holes smaller
   than the prune height, closed parts), the attempt with the fewest failing
   cells is kept and its failing cells are flagged ``verified: false`` with
   the problem in ``cell_info`` (and counted in the stage parameters as
   ``unverified_cells``), so the planner still covers them; with
   ``require_verified = true`` the stage raises ``StageError`` naming the
   cell and the problem instead.

Output: a ``StageResult`` named ``topological`` on the cut surface (cells
vertex-disjoint), ``parent_face`` the input face of each face, each cell's
parent the geometric cell, ``cell_info`` with the height function and why,
the cell height in metres, both height sums of the geometric cell, and the
vertex field ``height`` (the cell's chosen height, metres) for tracing passes
as level sets.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.segmentation.result import StageResult, Segmentation
>>> s = Surface(*P.plane(1.0, 0.6, 0.05))
>>> geo = StageResult.from_labels("geometric", s, np.zeros(s.n_faces, int), np.arange(s.n_faces))
>>> st = TopologicalStage().segment(s, Segmentation(s, (geo,)))
>>> st.n_cells, st.cells[0].info["height_function"], round(st.cells[0].info["height_m"], 9)
(1, 'planar', 0.6)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..config import ConfigTable, to_mapping
from ..errors import InputError, StageError
from ..geometry.surface import Surface
from .critical_points import critical_points
from .direction_field import frustrated_edge_fraction, orient_line_field, transport_line_field
from .morse_height import GradientIntegrator, boundary_variation, face_gradients, hat_gradients
from .persistence import SimplifyReport, simplify_height
from .reeb_decomposition import ReebDecomposition, check_cells, coarsened, reeb_decomposition, relabelled
from .result import Segmentation, StageResult
from .small_cells import face_gaussian_integral, merge_small_cells
from .spray_scales import spray_scales

__all__ = ["TopologicalConfig", "TopologicalStage", "topological_segment", "level_direction_error_deg",
           "HEIGHT_FUNCTIONS"]

#: Values of ``Cell.info["height_function"]``.
HEIGHT_FUNCTIONS = ("h1", "h2", "planar", "single")


@dataclass(frozen=True)
class TopologicalConfig(ConfigTable):
    """The ``[topological]`` table: the split of each cell into monotone disks for a Morse height function.

    height_function : "auto" (default: planar / single / the better of h1 and h2 as described in the
        module docstring), "h1" or "h2" (force that principal height on every curved cell), or
        "linear" (the single-orientation linear height on every cell)
    planar_max_normal_angle_deg : a cell is planar when the face normals of 99% of its area lie
        within this angle of the mean normal (default 3 degrees)
    single_min_umbilic_fraction : area fraction of undefined principal directions from which a
        curved cell gets the single orientation (default 0.5)
    single_min_total_curvature_sr : integral of |K| (steradians) from which a curved cell gets the
        single orientation (default 1.0)
    direction_rtol : principal directions are undefined where ``||k_max| - |k_min|| <= direction_rtol
        * rms`` (default 0.1, as the curvature module's umbilic test)
    candidate_directions : directions tried for linear heights, over 180 degrees (default 180, at
        least 36)
    prune_height_m, prune_edge_lengths : the *prune height* is ``max(prune_height_m,
        prune_edge_lengths * mean edge length)``: critical-point pairs of the height function less
        persistent than it are cancelled before the cell is cut (``persistence.simplify_height``:
        mesh noise makes extrema and saddles that are no feature of the body), and Reeb-graph
        branches that begin or end at a boundary extremum and are lower than it are merged into the
        cell they join (the staircase boundary of a cell made of whole faces wiggles by up to an
        edge length).  ``prune_height_m`` None (default): half the spray's pass spacing
        (``spray_scales``; 0.038 m for the default spray), since a pair lower than that changes no
        pass; ``prune_edge_lengths`` default 2
    min_cell_width_m : a final cell whose mean width ``2 A / P`` is below this joins a neighbour in
        its geometric cell (``small_cells.merge_small_cells``), as does one smaller than the
        geometric stage's ``min_cell_area_m2`` (the spray footprint by default).  None (default):
        the spray's pass spacing (0.0755 m for the default spray): a narrower cell gets at most one
        pass of its own
    merge_curvature_limit_per_m : the pass geodesic-curvature limit a small cell's choice of
        neighbour respects (default 0.5 1/m, the ``[plan] geodesic_curvature_limit_per_m``
        default; set both together)
    level_tolerance_m : critical values chained closer than twice this are cut as one level and
        the vertices within their span snapped onto it (default 0.0002 m): a boundary running along
        the level sets carries noise of the estimated directions that would otherwise put many
        critical levels a hair apart
    snap : relative snap tolerance of the iso-line cuts (default 1e-9)
    coarsen_cuts : cut the cell meshes only along the levels that bound a cell, once the cells are
        found on the cut along every critical level (default false).  The cells are the same, but
        the meshes handed on lose the extra vertices and thin faces of the levels inside cells: on
        focus at 200k faces 1.04 instead of 3.3 times the input's faces; at 1.15M faces the
        run without robots took 133 s instead of 202 s and 2.8 instead of 4.8 GB.  The passes
        planned on those meshes differ in detail: the ideal film is as uniform (focus at 4 cm, cv
        0.1045 either way), but the robot replay of the regression case moved from cv 0.217 to
        0.247, so it is not the default until the replay is less sensitive
    require_verified : raise ``StageError`` when no height function gives verified monotone disks
        for a cell (default false: keep the best attempt and flag its failing cells
        ``verified: false``; the built-in scenes always verify)
    """

    section = "topological"

    height_function: str = field(default="auto", metadata={
        "choices": ("auto", "h1", "h2", "linear"),
        "doc": "auto: planar / single / the better of h1 and h2 per cell; h1 or h2: that principal height on "
               "every curved cell; linear: the single-orientation linear height on every cell"})
    planar_max_normal_angle_deg: float = field(default=3.0, metadata={
        "gt": 0.0, "lt": 90.0, "unit": "deg",
        "doc": "a cell is planar when the face normals of 99% of its area lie within this angle of the mean "
               "normal (a few faces tilted by mesh noise do not count)"})
    single_min_umbilic_fraction: float = field(default=0.5, metadata={
        "min": 0.0, "max": 1.0, "doc": "area fraction of undefined principal directions from which a curved "
                                       "cell gets the single orientation"})
    single_min_total_curvature_sr: float = field(default=1.0, metadata={
        "gt": 0.0, "max": 1e6, "unit": "sr", "doc": "integral of |K| from which a curved cell gets the single "
                                                    "orientation"})
    direction_rtol: float = field(default=0.1, metadata={
        "min": 0.0, "max": 1.0, "doc": "principal directions are undefined where ||k_max| - |k_min|| <= this x "
                                       "the RMS curvature"})
    candidate_directions: int = field(default=180, metadata={
        "min": 36, "max": 3600, "doc": "directions over 180 degrees tried for linear heights"})
    prune_height_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 10.0, "unit": "m",
        "doc": "critical-point pairs of a cell's height less persistent than max(this, prune_edge_lengths x mean "
               "edge length) are cancelled before the cut, and Reeb-graph branches at a boundary extremum lower "
               "than it merge into the cell they join (a staircase boundary would give a sliver per stair)",
        "computed": "half the pass spacing of the [spray] model"})
    prune_edge_lengths: float = field(default=2.0, metadata={
        "min": 0.0, "max": 100.0, "doc": "the same pruning height in mean edge lengths"})
    min_cell_width_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 10.0, "unit": "m",
        "doc": "a final cell of smaller mean width 2A/P joins a neighbour in its geometric cell (0: off)",
        "computed": "the pass spacing of the [spray] model"})
    merge_curvature_limit_per_m: float = field(default=0.5, metadata={
        "gt": 0.0, "max": 1e6, "unit": "1/m",
        "doc": "pass geodesic-curvature limit respected where possible when a small cell chooses the neighbour "
               "it joins (as the [plan] geodesic_curvature_limit_per_m default)"})
    level_tolerance_m: float = field(default=0.0002, metadata={
        "min": 0.0, "max": 1.0, "unit": "m",
        "doc": "critical values closer than twice this are cut as one level (noise of the estimated "
               "directions along a boundary would otherwise put many levels a hair apart)"})
    snap: float = field(default=1e-9, metadata={
        "min": 0.0, "lt": 0.5, "doc": "relative snap tolerance of the iso-line cuts"})
    require_verified: bool = field(default=False, metadata={
        "doc": "raise an error when no height function makes a cell a verified monotone disk (else keep the "
               "best attempt, flagged verified: false)"})
    coarsen_cuts: bool = field(default=False, metadata={
        "doc": "cut the cell meshes only along the levels that bound a cell (same cells on fewer faces; the "
               "robot replay of focus was less uniform with it, so off by default)"})


# ---------------------------------------------------------------------------- helpers


#: Area fraction whose face normals the planar test ignores (the most tilted faces): mesh noise.
PLANAR_AREA_OUTLIERS = 0.01


def _mean_normal(s: Surface) -> tuple[np.ndarray, float]:
    """Area-weighted mean unit normal and the angle (degrees) from it within which the face normals
    of all but ``PLANAR_AREA_OUTLIERS`` of the area lie."""
    w = s.face_normals * s.face_areas[:, None]
    m = w.sum(axis=0)
    nm = np.linalg.norm(m)
    if nm <= 1e-12 * max(s.area, 1e-300):
        return np.array([0.0, 0.0, 1.0]), 180.0
    n0 = m / nm
    ok = s.face_areas > 0
    if not ok.any():
        return n0, 180.0
    ang = np.degrees(np.arccos(np.clip(s.face_normals[ok] @ n0, -1.0, 1.0)))
    order = np.argsort(ang)
    cum = np.cumsum(s.face_areas[ok][order])
    i = int(np.searchsorted(cum, (1.0 - PLANAR_AREA_OUTLIERS) * cum[-1]))
    return n0, float(ang[order[min(i, len(order) - 1)]])


def _plane_basis(n0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    ax = np.argmin(np.abs(n0))
    helper = np.zeros(3)
    helper[ax] = 1.0
    e1 = np.cross(helper, n0)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n0, e1)


def _best_linear_direction(s: Surface, n0: np.ndarray, k: int) -> tuple[np.ndarray, float, float, float]:
    """Direction ``a`` orthogonal to ``n0`` minimising half the boundary variation of ``<x, a>``.

    Returns ``(a, best_sum, worst_sum, angle_deg)``; candidates are ``k`` angles over [0, 180)
    degrees from the first plane axis (ties to the smallest angle).
    """
    e1, e2 = _plane_basis(n0)
    be = s.boundary_edges
    theta = np.arange(k) * (math.pi / k)
    if len(be) == 0:
        return e1, 0.0, 0.0, 0.0
    d = s.vertices[be[:, 1]] - s.vertices[be[:, 0]]
    b = np.stack([d @ e1, d @ e2], axis=1)
    sums = 0.5 * np.abs(b @ np.stack([np.cos(theta), np.sin(theta)])).sum(axis=0)
    i = int(np.argmin(sums))
    a = math.cos(theta[i]) * e1 + math.sin(theta[i]) * e2
    return a, float(sums[i]), float(sums.max()), float(np.degrees(theta[i]))


def _scaled(s: Surface, h: np.ndarray) -> tuple[np.ndarray, float]:
    """``h`` divided by its area-weighted mean gradient norm (so it reads in metres), and that norm."""
    G, A = hat_gradients(s.vertices, s.faces)
    g = np.linalg.norm(np.einsum("fij,fi->fj", G, h[s.faces]), axis=1)
    mg = float((g * A).sum() / max(A.sum(), 1e-300))
    if not mg > 0:
        return h.copy(), 0.0
    return h / mg, mg


def _surface_curvature(surface):
    cached = getattr(type(surface), "curvature", None)
    if cached is not None:
        return surface.curvature
    from ..geometry.curvature import curvature

    return curvature(surface)


@dataclass
class _Candidate:
    kind: str            # h1 / h2 / planar / single
    h: np.ndarray        # height in metres on the work cell's vertices
    reason: str
    direction: list[float] | None = None


@dataclass
class _WorkResult:
    decomposition: ReebDecomposition
    candidate: _Candidate
    info: dict[str, Any]
    problems: dict[int, str] = field(default_factory=dict)  # unverified cell -> problem
    absorbed: dict[int, int] = field(default_factory=dict)  # cell -> small cells merged into it
    small: dict[int, str] = field(default_factory=dict)     # cell still small -> why it could not merge
    simplified: SimplifyReport | None = None                # persistence simplification of the kept height
    cells_before_merging: int = 0


class _Totals:
    """Counts over the work cells for the stage parameters (what was simplified and why)."""

    def __init__(self):
        self.cancelled = 0
        self.max_persistence = 0.0
        self.max_change = 0.0
        self.work_cells_simplified = 0
        self.not_converged = 0
        self.before = 0
        self.merged = 0
        self.kept_small = 0
        self.merged_unverified = 0

    def add(self, res: _WorkResult) -> None:
        r = res.simplified
        if r is not None and (r.cancelled_minima or r.cancelled_maxima):
            self.work_cells_simplified += 1
            self.cancelled += r.cancelled_minima + r.cancelled_maxima
            self.max_persistence = max(self.max_persistence, r.max_cancelled_persistence)
            self.max_change = max(self.max_change, r.max_change)
            self.not_converged += int(not r.converged)
        self.before += res.cells_before_merging
        self.merged += sum(res.absorbed.values())
        self.kept_small += len(res.small)
        self.merged_unverified += sum(1 for c in res.absorbed if c in res.problems)

    def summary(self, params: Mapping[str, Any]) -> dict[str, Any]:
        tau = params["prune_height_m_used"]
        return {
            "persistence_simplification": {
                "threshold_m": tau,
                "why": (f"critical-point pairs of the height functions less persistent than the prune height "
                        f"(max({tau:.4f} m, prune_edge_lengths x mean edge length); {params['prune_height_m_source']}) "
                        f"were cancelled before cutting: a pair that low changes no pass, and mesh noise makes "
                        f"many"),
                "cancelled_extrema": self.cancelled,
                "work_cells_simplified": self.work_cells_simplified,
                "max_cancelled_persistence_m": self.max_persistence,
                "max_height_change_m": self.max_change,
                "not_converged": self.not_converged,
            },
            "small_cell_merging": {
                "min_cell_area_m2": params["min_cell_area_m2_used"],
                "min_cell_width_m": params["min_cell_width_m_used"],
                "curvature_limit_per_m": params["merge_curvature_limit_per_m"],
                "why": ("a cell smaller than the spray footprint or narrower than a pass spacing cannot be "
                        "painted by passes of its own: it joins a neighbour in its geometric cell, one whose "
                        "union is a monotone disk first, then one keeping the passes' estimated geodesic "
                        "curvature within the limit (else the least curved union); a cell whose every "
                        "union would be a ring around a hole stays, flagged small"),
                "cells_before": self.before,
                "merged": self.merged,
                "still_small": self.kept_small,
                "merged_cells_unverified": self.merged_unverified,
            },
        }


class TopologicalStage:
    """Splits each geometric cell into monotone disks for a Morse height function (module docstring)."""

    name = "topological"
    #: ``segment()`` hands the ``[spray]`` configuration to this stage (its defaults derive from it)
    uses_spray = True

    def __init__(self, config: TopologicalConfig | None = None, *, spray=None):
        if config is None:
            config = TopologicalConfig()
        if not isinstance(config, TopologicalConfig):
            raise InputError(f"TopologicalStage needs a TopologicalConfig, got {type(config).__name__}")
        self.config = config
        self.scales = spray_scales(spray)
        self._min_area = None  # set per run from the geometric stage

    def prune_height(self, s: Surface) -> float:
        """The prune height on cell surface ``s`` (metres; see ``TopologicalConfig``)."""
        return self._prune_height(s)

    def resolved(self) -> dict[str, Any]:
        """The thresholds in use and where they come from (for the stage parameters)."""
        cfg = self.config
        sc = self.scales
        out = {"spray_scales": sc.to_dict()}
        if cfg.prune_height_m is None:
            out["prune_height_m_used"] = 0.5 * sc.spacing_m
            out["prune_height_m_source"] = f"half the pass spacing of {sc.source}"
        else:
            out["prune_height_m_used"] = cfg.prune_height_m
            out["prune_height_m_source"] = "config"
        if cfg.min_cell_width_m is None:
            out["min_cell_width_m_used"] = sc.spacing_m
            out["min_cell_width_m_source"] = f"the pass spacing of {sc.source}"
        else:
            out["min_cell_width_m_used"] = cfg.min_cell_width_m
            out["min_cell_width_m_source"] = "config"
        return out

    # ------------------------------------------------------------------ public
    def segment(self, surface: Surface, segmentation: Segmentation | None = None, *, curvature=None) -> StageResult:
        """Decompose every cell of the geometric stage of ``segmentation`` (the whole surface as one cell
        when ``segmentation`` is None).

        Parameters
        ----------
        surface : the input Surface
        segmentation : the stages run so far; its ``geometric`` stage is refined
        curvature : optional ``Curvature`` of the geometric stage's surface (computed when needed
            and not given)

        Returns
        -------
        StageResult named ``topological`` (see the module docstring).

        Raises
        ------
        InputError  bad arguments (not a Surface, no geometric stage, curvature of another surface)
        StageError  a cell that no height function decomposes into verified monotone disks
        """
        if not isinstance(surface, Surface):
            raise InputError(f"the topological stage needs a Surface, got {type(surface).__name__}")
        if segmentation is None:
            prev = StageResult.from_labels("geometric", surface, np.zeros(surface.n_faces, dtype=np.int64),
                                           np.arange(surface.n_faces, dtype=np.int64))
        else:
            if not isinstance(segmentation, Segmentation):
                raise InputError(f"segmentation must be a Segmentation, got {type(segmentation).__name__}")
            prev = segmentation.stage("geometric")
        base = prev.surface
        if not prev.cuts_surface and base.n_faces != surface.n_faces:
            raise InputError("the geometric stage does not belong to this surface (face counts differ)")
        if curvature is not None and getattr(curvature, "n_vertices", None) != base.n_vertices:
            raise InputError("curvature was computed on another surface (vertex counts differ)")
        self._curv = curvature
        self._base = base
        cfg = self.config
        gp = prev.parameters
        if gp.get("min_cell_area_m2_used") is not None:
            self._min_area = (float(gp["min_cell_area_m2_used"]), "the geometric stage's min_cell_area_m2")
        else:
            self._min_area = (self.scales.footprint_m2, f"the spray footprint of {self.scales.source}")

        Vs, Fs, Hs, parent_face, parent_label, labels, infos = [], [], [], [], [], [], []
        totals = _Totals()
        offset_v = 0
        next_label = 0
        n_geo = prev.n_cells
        for g in range(n_geo):
            mask = prev.face_labels == g
            if not mask.any():
                continue
            sub = base.submesh(mask)
            comps = sub.surface.face_components
            for ci in range(int(comps.max()) + 1):
                part = sub.surface.submesh(comps == ci) if comps.max() > 0 else sub
                face_index = sub.face_index[part.face_index] if comps.max() > 0 else sub.face_index
                vertex_index = sub.vertex_index[part.vertex_index] if comps.max() > 0 else sub.vertex_index
                res = self._work_cell(part.surface, vertex_index, g)
                dec = res.decomposition
                cut = dec.cut
                V2, F2, vp = dec.split_vertices, dec.split_faces, dec.split_parent
                Vs.append(V2)
                Fs.append(F2 + offset_v)
                Hs.append(cut.values[vp])
                offset_v += len(V2)
                pf = face_index[cut.parent_face]
                parent_face.append(prev.parent_face[pf])
                parent_label.append(np.full(len(F2), g, dtype=np.int64))
                labels.append(dec.labels + next_label)
                heights = dec.checks.height
                hmin = np.full(dec.n_cells, np.inf)
                hmax = np.full(dec.n_cells, -np.inf)
                fmin = cut.values[cut.faces].min(axis=1)
                fmax = cut.values[cut.faces].max(axis=1)
                np.minimum.at(hmin, dec.labels, fmin)
                np.maximum.at(hmax, dec.labels, fmax)
                for c in range(dec.n_cells):
                    info = dict(res.info)
                    info.update({"height_m": float(heights[c]), "height_min_m": float(hmin[c]),
                                 "height_max_m": float(hmax[c]), "verified": c not in res.problems})
                    if c in res.problems:
                        info["problem"] = res.problems[c]
                    if c in res.absorbed:
                        info["absorbed_small_cells"] = res.absorbed[c]
                    if c in res.small:
                        info["small"] = res.small[c]
                    infos.append(info)
                next_label += dec.n_cells
                totals.add(res)
        V_all = np.concatenate(Vs)
        F_all = np.concatenate(Fs)
        out_surface = Surface(V_all, F_all, name=surface.name)
        face_rms = None
        if self._curv is not None and not prev.cuts_surface:
            face_rms = np.asarray(self._curv.rms)[surface.faces].mean(axis=1)
        params = to_mapping(cfg)
        params.update({
            "geometric_cells": int(n_geo),
            "cells": int(next_label),
            "height_functions": {k: int(sum(1 for i in infos if i["height_function"] == k)) for k in HEIGHT_FUNCTIONS},
            "unverified_cells": int(sum(1 for i in infos if not i["verified"])),
        })
        params.update(self.resolved())
        params["min_cell_area_m2_used"], params["min_cell_area_m2_source"] = self._min_area
        params.update(totals.summary(params))
        return StageResult.from_labels(
            self.name, out_surface, np.concatenate(labels), np.concatenate(parent_face),
            parent_labels=np.concatenate(parent_label), face_rms_curvature=face_rms, cell_info=infos,
            parameters=params, vertex_fields={"height": np.concatenate(Hs)}, cuts_surface=True)

    # --------------------------------------------------------------- internals
    def _curvature(self):
        if self._curv is None:
            self._curv = _surface_curvature(self._base)
        return self._curv

    def _work_cell(self, s: Surface, vertex_index: np.ndarray, g: int) -> _WorkResult:
        cfg = self.config
        n0, spread = _mean_normal(s)
        info: dict[str, Any] = {"geometric_cell": int(g), "normal_spread_deg": spread}
        candidates: list[_Candidate] = []
        force = cfg.height_function
        kind = None
        if force == "linear":
            kind, why = "single", "height_function = linear in the config"
        elif spread <= cfg.planar_max_normal_angle_deg and force == "auto":
            kind, why = "planar", (f"planar: face normals of 99% of the area within {spread:.2f} deg of the mean normal "
                                   f"(<= {cfg.planar_max_normal_angle_deg} deg)")
        sums: dict[str, float | None] = {"h1": None, "h2": None}
        if kind is None:
            curv = self._curvature()
            kmax = np.asarray(curv.k_max)[vertex_index]
            kmin = np.asarray(curv.k_min)[vertex_index]
            dmax = np.asarray(curv.dir_max)[vertex_index]
            dmin = np.asarray(curv.dir_min)[vertex_index]
            N = np.asarray(curv.normals)[vertex_index]
            swap = np.abs(kmin) > np.abs(kmax)
            amax = np.where(swap, np.abs(kmin), np.abs(kmax))
            amin = np.where(swap, np.abs(kmax), np.abs(kmin))
            d_least = np.where(swap[:, None], dmax, dmin)   # direction of least |curvature|
            d_most = np.where(swap[:, None], dmin, dmax)
            rms = np.sqrt(0.5 * (kmax ** 2 + kmin ** 2))
            undefined = (np.asarray(curv.umbilic)[vertex_index] | np.asarray(curv.flat)[vertex_index]
                         | ((amax - amin) <= cfg.direction_rtol * rms))
            va = s.vertex_areas
            umb_frac = float(va[undefined].sum() / max(va.sum(), 1e-300))
            total_k = float((np.abs(kmax * kmin) * va).sum())
            info.update({"undefined_direction_fraction": umb_frac, "total_abs_gaussian_sr": total_k})
            if force in ("h1", "h2"):
                kind, why = "principal", f"height_function = {force} in the config"
            elif umb_frac >= cfg.single_min_umbilic_fraction:
                kind, why = "single", (f"single orientation: principal directions undefined (umbilic or flat) "
                                       f"on {100 * umb_frac:.0f}% of the area")
            elif total_k >= cfg.single_min_total_curvature_sr:
                kind, why = "single", (f"single orientation: high Gaussian curvature (integral |K| = "
                                       f"{total_k:.2f} sr >= {cfg.single_min_total_curvature_sr})")
            else:
                kind, why = "principal", (f"curved ({100 * (1 - umb_frac):.0f}% of the area with defined "
                                          f"principal directions, integral |K| = {total_k:.2f} sr)")
            if kind == "principal":
                h1, h2, extra = self._principal_heights(s, N, d_most, d_least, ~undefined)
                info.update(extra)
                if h1 is not None:
                    tol = self._prune_height(s)
                    sums = {"h1": boundary_variation(s, h1, tol), "h2": boundary_variation(s, h2, tol)}
                    order = ["h1", "h2"] if sums["h1"] <= sums["h2"] else ["h2", "h1"]
                    if force in ("h1", "h2"):
                        order = [force]
                    hs = {"h1": h1, "h2": h2}
                    for j, k in enumerate(order):
                        other = "h2" if k == "h1" else "h1"
                        if j == 0:
                            r = why + (f"; {k} gives the smaller sum of cell heights ({sums[k]:.4f} m vs "
                                       f"{sums[other]:.4f} m for {other})" if force == "auto" else "")
                        else:
                            r = f"{order[0]} failed verification; {k} instead"
                        candidates.append(_Candidate(k, hs[k], r))
                    why_linear = "principal heights failed verification; single orientation instead"
                else:
                    why_linear = "no vertex with defined principal directions; single orientation instead"
                if force == "auto":
                    candidates.append(self._linear_candidate(s, n0, "single", why_linear))
        if kind in ("planar", "single"):
            candidates.append(self._linear_candidate(s, n0, kind, why))
        if not candidates:
            candidates.append(self._linear_candidate(
                s, n0, "single", "no vertex with defined principal directions; single orientation instead"))
        info["height_sum_h1_m"] = sums["h1"]
        info["height_sum_h2_m"] = sums["h2"]
        failures = []
        best = None
        tau = self._prune_height(s)
        for cand in candidates:
            hs, simp = simplify_height(s.vertex_adjacency, cand.h, tau, s.boundary_vertices) if tau > 0 \
                else (cand.h, None)
            cp = critical_points(s, hs)
            dec = reeb_decomposition(s.vertices, s.faces, hs, cp.levels, snap=cfg.snap, prune_height=tau,
                                     level_tolerance=self._level_tolerance(s))
            ok = dec.checks.ok
            if best is None or int((~ok).sum()) < int((~best[2].checks.ok).sum()):
                best = (cand, cp, dec, simp)
            if ok.all():
                break
            failures.append(f"{cand.kind}: " + "; ".join(dec.checks.problems()[:3]))
        cand, cp, dec, simp = best
        ok_before = dec.checks.ok.copy()
        n_before = dec.n_cells
        dec, absorbed, small, origin = self._merge_small(s, dec, tau)
        if cfg.coarsen_cuts:  # only the kept attempt: the others are thrown away
            dec = coarsened(s.vertices, s.faces, dec, snap=cfg.snap)
        problems: dict[int, str] = {}
        if not dec.checks.ok.all():
            bad = {int(c): msg.split(": ", 1)[1]
                   for c, msg in zip(np.flatnonzero(~dec.checks.ok), dec.checks.problems())}
            # a merged cell fails because of the merge when every cell it was made of passed alone
            merge_made = {c for c in bad if c in absorbed and ok_before[origin[c]].all()}
            if cfg.require_verified and len(merge_made) < len(bad):
                raise StageError(self.name, "no height function gives monotone disk cells: " + " | ".join(failures),
                                 cell=g)
            problems = {c: (f"merged with {absorbed[c]} cell(s) too small or narrow to paint alone: " + p
                            if c in absorbed else p) for c, p in bad.items()}
        info.update({
            "height_function": cand.kind,
            "reason": cand.reason if not problems else
            cand.reason + "; kept unverified: no height function gave monotone disks (fewest failing cells)",
            "level_direction": cand.direction,
            "height_sum_m": float(dec.checks.height.sum()),
            "critical_points": int(len(cp.vertex)),
            "critical_levels": int(len(cp.levels)),
            "cells_in_parent": int(dec.n_cells),
        })
        if failures:
            info["failed_attempts"] = failures
        if simp is not None and (simp.cancelled_minima or simp.cancelled_maxima):
            info["persistence"] = {"cancelled_extrema": simp.cancelled_minima + simp.cancelled_maxima,
                                   "max_cancelled_persistence_m": simp.max_cancelled_persistence,
                                   "max_height_change_m": simp.max_change, "converged": simp.converged}
        return _WorkResult(dec, cand, info, problems, absorbed, small, simp, n_before)

    def _merge_small(self, s: Surface, dec: ReebDecomposition, tau: float):
        """Small and narrow cells of one work cell joined to neighbours (``small_cells``).

        Returns the decomposition (relabelled when anything merged), ``{new cell: number of small
        cells it absorbed}``, ``{new cell: why it is still small}`` and ``origin`` (a list per new
        cell of the cells it was made of, in the decomposition's old ids).
        """
        cfg = self.config
        min_area = self._min_area[0]
        min_width = self.resolved()["min_cell_width_m_used"]
        ident = [np.array([c]) for c in range(dec.n_cells)]
        if min_area <= 0 and min_width <= 0:
            return dec, {}, {}, ident
        if dec.n_cells <= 1:
            a = float(s.area)
            be = s.boundary_edges
            perim = float(np.linalg.norm(s.vertices[be[:, 1]] - s.vertices[be[:, 0]], axis=1).sum()) if len(be) else 0.0
            width = 2.0 * a / perim if perim > 0 else math.inf
            why = (f"area {a:.4f} m^2 < {min_area:.4f} m^2" if a < min_area else
                   f"mean width {width:.4f} m < {min_width:.4f} m" if width < min_width else None)
            small = {0: why + "; the whole of its geometric cell: no neighbouring cell in it to join"} if why else {}
            return dec, {}, small, ident
        cut = dec.cut
        cs = Surface(cut.vertices, cut.faces)
        Ks = face_gaussian_integral(s)
        pf = cut.parent_face
        Kf = Ks[pf] * cs.face_areas / np.maximum(s.face_areas[pf], 1e-300)
        def accept(faces: np.ndarray) -> bool:  # the union is a monotone disk, as the decomposition checks it
            return bool(check_cells(cut.vertices, cut.faces[faces], cut.values, np.zeros(len(faces), np.int64),
                                    tau, dec.exempt).ok.all())

        res = merge_small_cells(cut.vertices, cut.faces, cut.values, dec.labels, Kf, min_area_m2=min_area,
                                min_width_m=min_width, curvature_limit_per_m=cfg.merge_curvature_limit_per_m,
                                accept=accept)
        small = {}
        old_to_new = np.zeros(dec.n_cells, dtype=np.int64)
        old_to_new[dec.labels] = res.labels
        for k in res.kept_small:
            small[int(old_to_new[k["cell"]])] = k["reason"]
        if not res.merges:
            return dec, {}, small, ident
        n_new = int(res.labels.max()) + 1
        origin = [np.flatnonzero(old_to_new == c) for c in range(n_new)]
        absorbed = {c: int(len(o) - 1) for c, o in enumerate(origin) if len(o) > 1}
        return relabelled(dec, res.labels, tau), absorbed, small, origin

    def _prune_height(self, s: Surface) -> float:
        cfg = self.config
        base = cfg.prune_height_m if cfg.prune_height_m is not None else 0.5 * self.scales.spacing_m
        return max(base, cfg.prune_edge_lengths * s.mean_edge_length)

    def _level_tolerance(self, s: Surface) -> float:
        return self.config.level_tolerance_m

    def _linear_candidate(self, s: Surface, n0: np.ndarray, kind: str, why: str) -> _Candidate:
        cfg = self.config
        a, best, worst, ang = _best_linear_direction(s, n0, cfg.candidate_directions)
        h = (s.vertices - s.vertices.mean(axis=0)) @ a
        h, _ = _scaled(s, h)
        why = why + (f"; sweep direction chosen among {cfg.candidate_directions} for the smallest sum of "
                     f"cell heights ({best:.4f} m; worst direction {worst:.4f} m)")
        return _Candidate(kind, h, why, direction=[float(x) for x in a])

    def _principal_heights(self, s: Surface, N, d_most, d_least, defined):
        """h1 (gradient along the direction of most bending) and h2, in metres, boundary-simplified."""
        cfg = self.config
        extra: dict[str, Any] = {}
        if not defined.any():
            return None, None, extra
        u, reached = transport_line_field(s.vertices, s.faces, N, d_most, defined)
        if not reached.all():
            # components of the cell without any defined direction: give them the mean-normal plane
            # direction (projected), so the field is defined everywhere
            n0, _ = _mean_normal(s)
            e1, _ = _plane_basis(n0)
            fill = e1 - (N[~reached] @ e1)[:, None] * N[~reached]
            fill /= np.maximum(np.linalg.norm(fill, axis=1, keepdims=True), 1e-12)
            u[~reached] = fill
        signs = orient_line_field(s.vertices, s.faces, u)
        u1 = u * signs[:, None]
        u2 = np.cross(N, u1)
        extra["transported_vertices"] = int((~defined).sum())
        extra["frustrated_edge_fraction"] = frustrated_edge_fraction(s.faces, u1)
        integ = GradientIntegrator(s)
        h1, _ = _scaled(s, integ.integrate(u1))
        h2, _ = _scaled(s, integ.integrate(u2))
        return h1, h2, extra


def topological_segment(surface: Surface, segmentation: Segmentation | None = None,
                        config: TopologicalConfig | None = None, *, curvature=None) -> StageResult:
    """One-off ``TopologicalStage(config).segment(surface, segmentation)``."""
    return TopologicalStage(config).segment(surface, segmentation, curvature=curvature)


def level_direction_error_deg(surface: Surface, h: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(m,) angle in degrees between the level-set direction of ``h`` on each face (``n x grad h``) and
    the line field ``directions`` (per face, (m, 3)); NaN where ``grad h`` vanishes."""
    g = face_gradients(surface.vertices, surface.faces, h)
    t = np.cross(surface.face_normals, g)
    nt = np.linalg.norm(t, axis=1)
    d = np.asarray(directions, dtype=np.float64)
    nd = np.linalg.norm(d, axis=1)
    c = np.abs(np.einsum("ij,ij->i", t, d)) / np.where((nt > 0) & (nd > 0), nt * nd, np.nan)
    return np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))
