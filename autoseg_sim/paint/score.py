"""Film-thickness score of a painted surface.

``score(surface, thickness_um, target_thickness_um=...)`` summarises a
per-vertex film over the paint target:

* Every statistic is **area-weighted over faces**: the value of a face is the
  mean of its three vertex thicknesses, which is the mean over the face of
  the piecewise-linear film; its weight is the face area.  So ``mean_um`` is
  exactly the film integral divided by the target area.
* ``std_um`` is the area-weighted population standard deviation of the face
  values and ``cv = std / mean`` (``None`` in JSON when the mean is 0).
* ``min_um`` / ``max_um`` are the smallest / largest face values;
  ``p05_um`` / ``p95_um`` are area-weighted quantiles by the inverted CDF:
  the smallest face value ``v`` such that the faces with values ``<= v``
  hold at least 5 % (95 %) of the area.
* ``in_spec_fraction``: area share with ``|t - target| <= tolerance x target``;
  ``coverage_fraction``: area share with ``t >= 0.5 x target``.

The trajectory adds ``cycle_time_s`` (its duration), ``path_length_m`` (TCP
path including air moves), ``passes`` (distinct (cell, pass) ids) and
``turns`` (passes - 1 in every cell).  ``per_cell`` repeats the statistics
for every cell label (with that cell's passes and sprayed length from the
trajectory).

``bands`` splits the paint target by the straight-line (Euclidean, 3D)
distance from each face centroid to the nearest *free edge* (a border of
the paint target: a boundary edge of the mesh, or an edge between a target
face and one that is not painted -- window openings, wheel arches, panel
ends) and to the nearest boundary between two cells (``BANDS``; the seams
carry the deposition across cell boundaries that the paper sets aside): within
2 cm, 2-5 cm and 5-10 cm of a free edge, and, over 15 cm from every free
edge, within 3 cm of a cell boundary or over 15 cm from both; plus the
coarse split ``free_edge`` (within 5 cm of a free edge), ``seam`` (within
5 cm of a cell boundary, not ``free_edge``) and ``interior`` (the rest).
Each band has the statistics of ``film_statistics`` and its
``area_fraction`` of the target.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.surface import Surface
>>> V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
>>> s = Surface(V, [[0, 1, 2], [0, 2, 3]])
>>> r = score(s, np.array([30.0, 30.0, 45.0, 60.0]), target_thickness_um=40.0)
>>> r["mean_um"], r["min_um"], r["max_um"], r["in_spec_fraction"]
(40.0, 35.0, 45.0, 0.0)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..config import ConfigTable
from ..errors import InputError
from ..geometry.surface import Surface
from ..trajectory import Trajectory
from ..arrayops import lex_less

@dataclass(frozen=True)
class ScoreConfig(ConfigTable):
    """The ``[score]`` table: how the film is scored (the target film and its tolerance are the
    ``[paint]`` table, ``paint.film_target.FilmTarget``)."""

    section = "score"

    coverage_threshold: float = field(default=0.5, metadata={
        "gt": 0.0, "max": 1.0,
        "doc": "share of the target film from which an area counts as covered (coverage_fraction)"})


STAT_KEYS = ("mean_um", "std_um", "cv", "min_um", "p05_um", "p95_um", "max_um", "in_spec_fraction",
             "coverage_fraction")


def weighted_quantile(values: np.ndarray, weights: np.ndarray, q: float) -> float:
    """Smallest value whose cumulative weight share reaches ``q`` (inverted CDF)."""
    order = np.argsort(values, kind="stable")
    cw = np.cumsum(weights[order])
    if cw[-1] <= 0:
        return float("nan")
    i = int(np.searchsorted(cw, q * cw[-1] * (1 - 1e-12), side="left"))
    return float(values[order][min(i, len(values) - 1)])


def film_statistics(face_values_um: np.ndarray, face_areas: np.ndarray, target_um: float,
                    tolerance_fraction: float, coverage_threshold: float = 0.5) -> dict[str, Any]:
    """Area-weighted statistics of face values (um) with weights ``face_areas`` (m^2).

    Returns the keys of ``STAT_KEYS`` plus ``area_m2`` and ``faces``; values are ``None``
    (statistics) and 0 (area) for an empty set.
    """
    v = np.asarray(face_values_um, dtype=np.float64)
    w = np.asarray(face_areas, dtype=np.float64)
    area = float(w.sum())
    if len(v) == 0 or area <= 0:
        return {**{k: None for k in STAT_KEYS}, "area_m2": area, "faces": int(len(v))}
    mean = float(np.dot(w, v) / area)
    std = float(math.sqrt(max(np.dot(w, (v - mean) ** 2) / area, 0.0)))
    in_spec = np.abs(v - target_um) <= tolerance_fraction * target_um * (1 + 1e-12)
    covered = v >= coverage_threshold * target_um * (1 - 1e-12)
    return {
        "mean_um": mean,
        "std_um": std,
        "cv": std / mean if mean > 0 else None,
        "min_um": float(v.min()),
        "p05_um": weighted_quantile(v, w, 0.05),
        "p95_um": weighted_quantile(v, w, 0.95),
        "max_um": float(v.max()),
        "in_spec_fraction": float(w[in_spec].sum() / area),
        "coverage_fraction": float(w[covered].sum() / area),
        "area_m2": area,
        "faces": int(len(v)),
    }


def face_values_um(surface: Surface, thickness_um: np.ndarray) -> np.ndarray:
    """(..., m) film of each face: the mean of its three vertex values (the mean of the linear film
    over the face), for one film ``(n,)`` or frames ``(K, n)``."""
    t = np.asarray(thickness_um, dtype=np.float64)
    return t[..., surface.faces].mean(axis=-1)


def film_series(surface: Surface, frames_um: np.ndarray, target_thickness_um: float, tolerance_fraction: float,
                face_mask: np.ndarray | None = None, coverage_threshold: float = 0.5) -> dict[str, np.ndarray]:
    """``film_statistics`` of every film frame, as arrays: ``{key: (K,)}`` for the keys of
    ``STAT_KEYS`` (``None`` values become NaN).  The score of the last frame is ``score.json``'s:
    the recording and the score use this one definition.  Faces with a non-finite value are
    left out of their frame.

    Example
    -------
    >>> V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    >>> s = Surface(V, [[0, 1, 2], [0, 2, 3]])
    >>> st = film_series(s, np.array([[40.0] * 4, [30.0, 30.0, 45.0, 60.0]]), 40.0, 0.1)
    >>> st["mean_um"].tolist(), st["in_spec_fraction"].tolist()
    ([40.0, 40.0], [1.0, 0.0])
    """
    X = np.atleast_2d(np.asarray(frames_um, dtype=np.float64))
    if X.shape[1] != surface.n_vertices:
        raise InputError(f"film frames must have one value per vertex ({surface.n_vertices}), got {X.shape}")
    mask = np.ones(surface.n_faces, bool) if face_mask is None else np.asarray(face_mask, bool)
    areas = surface.face_areas
    out = {k: np.full(len(X), np.nan) for k in STAT_KEYS}
    for i, fv in enumerate(face_values_um(surface, X)):
        sel = mask & np.isfinite(fv)
        st = film_statistics(fv[sel], areas[sel], target_thickness_um, tolerance_fraction, coverage_threshold)
        for k in STAT_KEYS:
            out[k][i] = np.nan if st[k] is None else st[k]
    return out


def cell_boundary_segments(surface: Surface, cell_labels: np.ndarray) -> np.ndarray:
    """(k, 2, 3) segments (metres) of the edges between faces of two different cells (labels >= 0).

    Covers shared edges and, on surfaces cut into vertex-disjoint cells,
    boundary edges of one cell that coincide in position with a boundary
    edge of another.
    """
    V = surface.vertices
    lab = np.asarray(cell_labels, dtype=np.int64)
    ef = surface.edge_faces
    e = surface.edges
    inner = (ef[:, 1] >= 0)
    la = lab[ef[:, 0]]
    lb = np.where(inner, lab[np.maximum(ef[:, 1], 0)], -1)
    shared = inner & (la != lb) & (la >= 0) & (lb >= 0)
    segs = [np.stack([V[e[shared, 0]], V[e[shared, 1]]], axis=1)]
    be = surface.boundary_edges
    if len(be):
        scale = max(surface.diagonal, 1e-12) * 1e-9
        q = np.round(V / scale).astype(np.int64)
        qa, qb = q[be[:, 0]], q[be[:, 1]]
        a_first = lex_less(qa, qb)[:, None]
        lo = np.where(a_first, qa, qb)
        hi = np.where(a_first, qb, qa)
        key = np.concatenate([lo, hi], axis=1)
        fe = surface.face_edges
        counts = surface.edge_face_counts[fe.ravel()]
        bface = np.repeat(np.arange(surface.n_faces), 3)[counts == 1]
        bl = lab[bface]
        order = np.lexsort(key.T[::-1])
        ks, ls, bs = key[order], bl[order], be[order]
        same = np.all(ks[1:] == ks[:-1], axis=1) & (ls[1:] != ls[:-1]) & (ls[1:] >= 0) & (ls[:-1] >= 0)
        j = np.flatnonzero(same)
        if len(j):
            segs.append(np.stack([V[bs[j, 0]], V[bs[j, 1]]], axis=1))
    return np.concatenate(segs, axis=0)


def free_boundary_segments(surface: Surface, face_mask: np.ndarray | None = None) -> np.ndarray:
    """(k, 2, 3) segments (metres) of the free boundary of the paint target ``face_mask`` (default every
    face): boundary edges of the mesh on a target face, and edges between a target face and another.

    Example
    -------
    >>> from autoseg_sim.geometry.primitives import plane
    >>> s = Surface(*plane(1.0, 0.5, edge_length=0.1))
    >>> seg = free_boundary_segments(s)
    >>> round(float(np.linalg.norm(seg[:, 1] - seg[:, 0], axis=1).sum()), 6)    # the perimeter
    3.0
    """
    V = surface.vertices
    m = np.ones(surface.n_faces, bool) if face_mask is None else np.asarray(face_mask, dtype=bool)
    ef = surface.edge_faces
    e = surface.edges
    a_in = m[ef[:, 0]]
    b_in = np.where(ef[:, 1] >= 0, m[np.maximum(ef[:, 1], 0)], False)
    border = np.where(ef[:, 1] < 0, a_in, a_in != b_in)
    return np.stack([V[e[border, 0]], V[e[border, 1]]], axis=1)


def distance_to_segments(points: np.ndarray, segments: np.ndarray, max_m: float, step_m: float = 0.002) -> np.ndarray:
    """(q,) straight-line distance (m) from ``points`` (q, 3) to the nearest of ``segments`` (k, 2, 3),
    ``inf`` beyond ``max_m``.  The segments are sampled at most ``step_m`` apart, so a distance is
    exact to within ``step_m / 2`` (and never under-estimated by more than that).

    Example
    -------
    >>> seg = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    >>> distance_to_segments(np.array([[0.5, 0.03, 0.0], [0.5, 0.3, 0.0]]), seg, 0.1).round(4).tolist()
    [0.03, inf]
    """
    from scipy.spatial import cKDTree

    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    segs = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 3)
    if len(segs) == 0 or len(P) == 0:
        return np.full(len(P), np.inf)
    length = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1)
    n = np.maximum(1, np.ceil(length / step_m)).astype(np.int64)
    rep = np.repeat(np.arange(len(segs)), n + 1)
    k = np.arange(int((n + 1).sum())) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
    t = (k / n[rep])[:, None]
    pts = segs[rep, 0] * (1 - t) + segs[rep, 1] * t
    d, _ = cKDTree(pts).query(P, k=1, distance_upper_bound=float(max_m))
    return np.asarray(d, dtype=np.float64)


#: The distance bands of ``score``'s ``bands``: name -> (free-edge distance range, cell-boundary
#: distance range), metres, half-open ``[lo, hi)``.
BANDS: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {
    "free_edge_0_2cm": ((0.0, 0.02), (0.0, math.inf)),
    "free_edge_2_5cm": ((0.02, 0.05), (0.0, math.inf)),
    "free_edge_5_10cm": ((0.05, 0.10), (0.0, math.inf)),
    "free_edge_10_15cm": ((0.10, 0.15), (0.0, math.inf)),
    "seam_0_3cm": ((0.15, math.inf), (0.0, 0.03)),
    "seam_3_15cm": ((0.15, math.inf), (0.03, 0.15)),
    "interior_15cm": ((0.15, math.inf), (0.15, math.inf)),
    # the coarse split: free edge, seam, interior (the rest; 5 cm)
    "free_edge": ((0.0, 0.05), (0.0, math.inf)),
    "seam": ((0.05, math.inf), (0.0, 0.05)),
    "interior": ((0.05, math.inf), (0.05, math.inf)),
}


def _within(d: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (d >= lo) & ((d < hi) | (not math.isfinite(hi)))


def band_masks(surface: Surface, face_mask: np.ndarray | None = None,
               cell_labels: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """(m,) bool mask of the paint target faces in each band of ``BANDS`` (module doc); without
    ``cell_labels`` no face is near a cell boundary.

    Example
    -------
    >>> from autoseg_sim.geometry.primitives import plane
    >>> s = Surface(*plane(1.0, 1.0, edge_length=0.02))
    >>> lab = (s.face_centroids[:, 0] > 0.5).astype(np.int64)     # a seam at x = 0.5
    >>> b = band_masks(s, None, lab)
    >>> [round(float(s.face_areas[b[k]].sum()), 2) for k in ("free_edge_0_2cm", "seam_0_3cm", "interior_15cm")]
    [0.08, 0.04, 0.28]
    """
    m = np.ones(surface.n_faces, bool) if face_mask is None else np.asarray(face_mask, dtype=bool)
    C = surface.face_centroids
    reach = max(hi if math.isfinite(hi) else lo for (a, b) in BANDS.values() for lo, hi in (a, b))
    d_free = distance_to_segments(C, free_boundary_segments(surface, m), reach)
    d_seam = np.full(surface.n_faces, np.inf)
    if cell_labels is not None:
        lab = np.where(m, np.asarray(cell_labels, dtype=np.int64), -1)
        d_seam = distance_to_segments(C, cell_boundary_segments(surface, lab), reach)
    out = {}
    for name, ((f0, f1), (s0, s1)) in BANDS.items():
        out[name] = m & _within(d_free, f0, f1) & _within(d_seam, s0, s1)
    return out


def _trajectory_counts(traj: Trajectory) -> tuple[int, int, dict[int, set]]:
    by_cell: dict[int, set] = {}
    for c, p in zip(traj.cell_id.tolist(), traj.pass_id.tolist()):
        if p >= 0:
            by_cell.setdefault(int(c), set()).add(int(p))
    passes = sum(len(v) for v in by_cell.values())
    turns = sum(max(len(v) - 1, 0) for v in by_cell.values())
    return passes, turns, by_cell


def score(
    surface: Surface,
    thickness_um,
    *,
    target_thickness_um: float,
    tolerance_fraction: float = 0.1,
    face_mask=None,
    cell_labels=None,
    trajectory: Trajectory | None = None,
    transfer_efficiency: float | None = None,
    coverage_threshold: float = 0.5,
) -> dict[str, Any]:
    """Score a per-vertex film against a target (see the module docstring for every definition).

    Parameters
    ----------
    surface : the painted surface
    thickness_um : (n,) dry film per vertex, um
    target_thickness_um : target mean dry film, um (> 0)
    tolerance_fraction : in-spec band half width as a fraction of the target (default 0.1)
    face_mask : (m,) bool paint target (default every face)
    cell_labels : (m,) int cell of each face (-1 for none): enables ``per_cell`` and the seam bands
    trajectory : the trajectory that painted it (cycle time, path length, passes, turns)
    transfer_efficiency : from ``deposit`` (reported as given)
    coverage_threshold : share of the target that counts as covered (default 0.5)

    Returns
    -------
    dict with keys mean_um, std_um, cv, min_um, p05_um, p95_um, max_um, in_spec_fraction,
    coverage_fraction, transfer_efficiency, cycle_time_s, path_length_m, passes, turns, cells,
    target, per_cell, bands (``None`` where the input needed is not given).

    Example
    -------
    >>> from autoseg_sim.geometry import primitives as P
    >>> plate = Surface(*P.plane(1.0, 1.0, 0.1))
    >>> s = score(plate, np.full(plate.n_vertices, 42.0), target_thickness_um=40.0)
    >>> round(s["mean_um"], 3), round(s["cv"], 12), s["in_spec_fraction"]
    (42.0, 0.0, 1.0)
    """
    if not isinstance(surface, Surface):
        raise InputError("score needs a Surface")
    t = np.asarray(thickness_um, dtype=np.float64)
    if t.shape != (surface.n_vertices,):
        raise InputError(f"thickness_um must have one value per vertex ({surface.n_vertices}), got shape {t.shape}")
    if not np.all(np.isfinite(t)):
        raise InputError("thickness_um has NaN or inf values")
    target = float(target_thickness_um)
    if not (math.isfinite(target) and target > 0):
        raise InputError(f"target thickness must be > 0 um, got {target_thickness_um!r}")
    tol = float(tolerance_fraction)
    if not (0 < tol < 1):
        raise InputError(f"tolerance_fraction must be in (0, 1), got {tolerance_fraction!r}")
    if not (0 < coverage_threshold <= 1):
        raise InputError("coverage_threshold must be in (0, 1]")
    m = surface.n_faces
    if face_mask is None:
        mask = np.ones(m, bool)
    else:
        mask = np.asarray(face_mask)
        if mask.dtype != bool or mask.shape != (m,):
            raise InputError(f"face_mask must be a bool array with one entry per face ({m})")
    labels = None
    if cell_labels is not None:
        labels = np.asarray(cell_labels)
        if labels.shape != (m,) or not np.issubdtype(labels.dtype, np.integer):
            raise InputError(f"cell_labels must be integers with one entry per face ({m})")
        labels = labels.astype(np.int64)

    face_v = face_values_um(surface, t)
    areas = surface.face_areas
    idx = np.flatnonzero(mask)
    overall = film_statistics(face_v[idx], areas[idx], target, tol, coverage_threshold)

    out: dict[str, Any] = {k: overall[k] for k in STAT_KEYS}
    out["transfer_efficiency"] = None if transfer_efficiency is None else float(transfer_efficiency)
    summaries: dict[int, dict[str, float]] = {}
    by_cell: dict[int, set] = {}
    if trajectory is not None:
        if not isinstance(trajectory, Trajectory):
            raise InputError("trajectory must be a Trajectory")
        passes, turns, by_cell = _trajectory_counts(trajectory)
        summaries = trajectory.summaries()
        out["cycle_time_s"] = trajectory.duration_s
        out["path_length_m"] = trajectory.path_length_m
        out["passes"] = passes
        out["turns"] = turns
    else:
        out["cycle_time_s"] = out["path_length_m"] = out["passes"] = out["turns"] = None
    if labels is not None:
        cells = np.unique(labels[idx][labels[idx] >= 0])
        out["cells"] = int(len(cells))
    elif trajectory is not None:
        cells = np.unique(trajectory.cell_id[trajectory.cell_id >= 0])
        out["cells"] = int(len(cells))
    else:
        cells = np.zeros(0, np.int64)
        out["cells"] = None
    out["target"] = {
        "thickness_um": target,
        "tolerance_fraction": tol,
        "in_spec_min_um": target * (1 - tol),
        "in_spec_max_um": target * (1 + tol),
        "coverage_min_um": coverage_threshold * target,
        "target_area_m2": overall["area_m2"],
        "target_faces": overall["faces"],
    }
    per_cell: dict[str, Any] | None = None
    if labels is not None:
        per_cell = {}
        for c in cells.tolist():
            sel = idx[labels[idx] == c]
            entry = film_statistics(face_v[sel], areas[sel], target, tol, coverage_threshold)
            s = summaries.get(int(c))
            entry["passes"] = None if trajectory is None else len(by_cell.get(int(c), ()))
            entry["sprayed_length_m"] = None if s is None else s["length_m"]
            entry["spray_time_s"] = None if s is None else s["time_s"]
            per_cell[str(int(c))] = entry
    out["per_cell"] = per_cell
    total = overall["area_m2"]
    bands: dict[str, Any] = {"metric": "euclidean distance from face centroid to the nearest free-boundary "
                                       "edge of the paint target and to the nearest cell-boundary edge"}
    for name, sel in band_masks(surface, mask, labels).items():
        b = np.flatnonzero(sel)
        st = film_statistics(face_v[b], areas[b], target, tol, coverage_threshold)
        st["area_fraction"] = st["area_m2"] / total if total > 0 else 0.0
        bands[name] = st
    out["bands"] = bands
    return out
