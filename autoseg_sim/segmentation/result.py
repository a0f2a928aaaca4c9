"""What a segmentation produces: per stage, a labelled surface and its cells.

Stages run in order (``geometric``, ``topological``, ``path``); each refines
the cells of the one before.  A stage's ``surface`` is the surface its
``face_labels`` refer to:

* the geometric stage labels the input surface itself (``parent_face`` is
  the identity);
* a stage that cuts the surface (topological, path) stores the cut surface,
  in which **cells are vertex-disjoint** (vertices are duplicated along cell
  boundaries, so per-vertex fields such as a cell's height function are
  unambiguous), with ``parent_face`` giving the face of the *input* surface
  each new face lies in.

Cell ids are per stage (0..k-1); ``Cell.parent`` is the id of the cell of the
previous stage that contains it.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
>>> st = StageResult.from_labels("geometric", s, np.array([0, 1]), np.arange(2))
>>> [c.face_count for c in st.cells], st.adjacency.tolist()
([1, 1], [[0, 1]])
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from ..arrayops import lex_less

STAGE_ORDER = ("geometric", "topological", "path")


@dataclass(frozen=True)
class Cell:
    """One cell of one stage.

    ``area_m2`` in m^2; ``mean_rms_curvature_per_m`` is the area-weighted mean
    RMS curvature (1/m) of the cell's faces on the input surface (NaN when no
    curvature was given); ``info`` holds stage-specific facts (the chosen
    height function, the cell height in metres, ...).
    """

    id: int
    parent: int | None
    stage: str
    area_m2: float
    face_count: int
    boundary_loops: int
    mean_rms_curvature_per_m: float
    info: Mapping[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["info"] = dict(self.info)
        return d


def _cell_from_dict(d: Mapping[str, Any]) -> Cell:
    d = dict(d)
    if d.get("mean_rms_curvature_per_m") is None:  # NaN is written to JSON as null
        d["mean_rms_curvature_per_m"] = float("nan")
    return Cell(**d)


def cell_adjacency(surface: Surface, face_labels: np.ndarray) -> np.ndarray:
    """(k, 2) sorted unique pairs of cell ids whose faces share an edge or, on a
    vertex-disjoint cut surface, coincide along an edge (same vertex positions)."""
    fa = surface.face_adjacency
    a, b = face_labels[fa[:, 0]], face_labels[fa[:, 1]]
    pairs = [np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)[a != b]]
    # vertex-disjoint cells: match boundary edges by position
    be = surface.boundary_edges
    if len(be):
        V = surface.vertices
        scale = max(surface.diagonal, 1e-12) * 1e-9
        q = np.round(V / scale).astype(np.int64)
        qa, qb = q[be[:, 0]], q[be[:, 1]]
        swap = ~lex_less(qa, qb)[:, None]
        lo = np.where(swap, qb, qa)
        hi = np.where(swap, qa, qb)
        key = np.concatenate([lo, hi], axis=1)
        # faces of boundary edges
        fe = surface.face_edges
        counts = surface.edge_face_counts[fe.ravel()]
        bface = np.repeat(np.arange(surface.n_faces), 3)[counts == 1]
        lab = face_labels[bface]
        order = np.lexsort(key.T[::-1])
        ks, ls = key[order], lab[order]
        same = np.all(ks[1:] == ks[:-1], axis=1) & (ls[1:] != ls[:-1])
        la, lb = ls[:-1][same], ls[1:][same]
        pairs.append(np.stack([np.minimum(la, lb), np.maximum(la, lb)], axis=1))
    p = np.concatenate(pairs, axis=0)
    if len(p) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    return np.unique(p, axis=0).astype(np.int64)


def boundary_loop_counts(surface: Surface, face_labels: np.ndarray, n_cells: int) -> np.ndarray:
    """(k,) number of boundary loops of each cell's submesh, in one pass over the half-edges.

    A half-edge lies on its cell's boundary when the face across its edge is in another cell
    or there is none; the loops of a cell are the connected components of its boundary
    half-edges joined at shared vertices (two loops touching at a single vertex count as one).
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    F = surface.faces
    lab = np.asarray(face_labels, dtype=np.int64)
    fe = surface.face_edges                     # (m, 3) edge of the half-edge from corner i to i+1
    ef = surface.edge_faces                     # (e, 2)
    counts = surface.edge_face_counts
    f_idx = np.repeat(np.arange(surface.n_faces), 3)
    e_idx = fe.ravel()
    other = np.where(ef[e_idx, 0] == f_idx, ef[e_idx, 1], ef[e_idx, 0])
    on_boundary = (counts[e_idx] != 2) | (other < 0) | (lab[np.maximum(other, 0)] != lab[f_idx])
    src = F.ravel()[on_boundary]
    dst = np.roll(F, -1, axis=1).ravel()[on_boundary]
    cell = lab[f_idx[on_boundary]]
    out = np.zeros(n_cells, dtype=np.int64)
    if len(src) == 0:
        return out
    n = np.int64(surface.n_vertices)
    nodes, inv = np.unique(np.r_[cell * n + src, cell * n + dst], return_inverse=True)
    inv = inv.reshape(-1)
    k = len(src)
    g = coo_matrix((np.ones(k), (inv[:k], inv[k:])), shape=(len(nodes), len(nodes)))
    n_comp, comp = connected_components(g, directed=False)
    comp_cell = np.zeros(n_comp, dtype=np.int64)
    comp_cell[comp] = nodes // n
    np.add.at(out, comp_cell, 1)
    return out


@dataclass(frozen=True)
class StageResult:
    """One stage's output; see the module docstring for the meaning of each field.

    Fields
    ------
    name : stage name
    surface : the surface ``face_labels`` refer to
    parent_face : (m_stage,) int64, face of the input surface each face lies in
    face_labels : (m_stage,) int64, cell id of each face
    cells : one ``Cell`` per id, in id order
    adjacency : (k, 2) int64 pairs of adjacent cell ids
    parameters : the stage's configuration as a plain mapping
    vertex_fields : per-vertex arrays of ``surface`` (e.g. ``height``)
    cuts_surface : True when ``surface`` is not the input surface
    """

    name: str
    surface: Surface
    parent_face: np.ndarray
    face_labels: np.ndarray
    cells: tuple[Cell, ...]
    adjacency: np.ndarray
    parameters: Mapping[str, Any] = field(default_factory=dict)
    vertex_fields: Mapping[str, np.ndarray] = field(default_factory=dict)
    cuts_surface: bool = False

    def __post_init__(self):
        m = self.surface.n_faces
        if self.face_labels.shape != (m,) or self.parent_face.shape != (m,):
            raise ValueError(f"stage {self.name}: label arrays must have one entry per face ({m})")
        if len(self.cells) and (self.face_labels.min() < 0 or self.face_labels.max() >= len(self.cells)):
            raise ValueError(f"stage {self.name}: face labels out of range")
        for k, v in self.vertex_fields.items():
            if len(v) != self.surface.n_vertices:
                raise ValueError(f"stage {self.name}: vertex field {k} has wrong length")

    @property
    def n_cells(self) -> int:
        return len(self.cells)

    @classmethod
    def from_labels(
        cls,
        name: str,
        surface: Surface,
        face_labels: np.ndarray,
        parent_face: np.ndarray,
        *,
        parent_labels: np.ndarray | None = None,
        face_rms_curvature: np.ndarray | None = None,
        cell_info: Sequence[Mapping[str, Any]] | None = None,
        parameters: Mapping[str, Any] | None = None,
        vertex_fields: Mapping[str, np.ndarray] | None = None,
        cuts_surface: bool = False,
    ) -> "StageResult":
        """Build a stage from per-face labels, computing each cell's summary.

        ``face_labels`` may be any integers; they are relabelled to 0..k-1 in
        order of first appearance of the smallest original label.
        ``parent_labels (m_stage,)`` is the previous stage's cell id of each
        face (taken as the majority per cell).  ``face_rms_curvature`` is per
        face of the *input* surface (indexed through ``parent_face``).
        """
        face_labels = np.asarray(face_labels, dtype=np.int64)
        parent_face = np.asarray(parent_face, dtype=np.int64)
        uniq, lab = np.unique(face_labels, return_inverse=True)
        lab = lab.reshape(-1).astype(np.int64)
        k = len(uniq)
        areas = np.bincount(lab, weights=surface.face_areas, minlength=k)
        counts = np.bincount(lab, minlength=k)
        loops = boundary_loop_counts(surface, lab, k)
        if face_rms_curvature is not None:
            w = surface.face_areas * np.asarray(face_rms_curvature)[parent_face]
            mean_rms = np.bincount(lab, weights=w, minlength=k) / np.maximum(areas, 1e-300)
        else:
            mean_rms = np.full(k, np.nan)
        parents: list[int | None] = [None] * k
        if parent_labels is not None:  # the majority parent of each cell (ties: the lowest id)
            pl = np.asarray(parent_labels, dtype=np.int64)
            n_par = int(pl.max()) + 1 if len(pl) else 1
            votes = np.bincount(lab * n_par + pl, minlength=k * n_par).reshape(k, n_par)
            parents = [int(x) for x in np.argmax(votes, axis=1)]
        if cell_info is not None and len(cell_info) != k:
            raise ValueError(f"stage {name}: {len(cell_info)} cell infos for {k} cells")
        cells = tuple(
            Cell(
                id=c,
                parent=parents[c],
                stage=name,
                area_m2=float(areas[c]),
                face_count=int(counts[c]),
                boundary_loops=int(loops[c]),
                mean_rms_curvature_per_m=float(mean_rms[c]),
                info=dict(cell_info[c]) if cell_info is not None else {},
            )
            for c in range(k)
        )
        for a in (lab, parent_face):
            a.setflags(write=False)
        return cls(
            name=name,
            surface=surface,
            parent_face=parent_face,
            face_labels=lab,
            cells=cells,
            adjacency=cell_adjacency(surface, lab),
            parameters=dict(parameters or {}),
            vertex_fields=dict(vertex_fields or {}),
            cuts_surface=cuts_surface,
        )

    def labels_on_input(self, n_input_faces: int) -> np.ndarray:
        """(m_input,) cell id per *input* face: the cell holding most of that face's area, -1 for an
        input face no cell holds (the path stage leaves out faces that are not paint target)."""
        if not self.cuts_surface:
            return np.asarray(self.face_labels)
        k = self.n_cells
        key = self.parent_face * k + self.face_labels
        w = np.bincount(key, weights=self.surface.face_areas, minlength=n_input_faces * k).reshape(n_input_faces, k)
        out = np.argmax(w, axis=1).astype(np.int64)
        held = np.zeros(n_input_faces, dtype=bool)
        held[self.parent_face] = True
        out[~held] = -1
        return out

    def summary(self) -> dict[str, Any]:
        areas = np.array([c.area_m2 for c in self.cells])
        return {
            "cells": self.n_cells,
            "faces": self.surface.n_faces,
            "vertices": self.surface.n_vertices,
            "area_m2": float(areas.sum()),
            "largest_cell_area_m2": float(areas.max()) if len(areas) else 0.0,
            "smallest_cell_area_m2": float(areas.min()) if len(areas) else 0.0,
            "adjacent_pairs": int(len(self.adjacency)),
            "cuts_surface": self.cuts_surface,
        }


@dataclass(frozen=True)
class Segmentation:
    """The result of ``autoseg_sim.segment``: the input surface and one ``StageResult`` per stage run."""

    surface: Surface
    stages: tuple[StageResult, ...]
    parameters: Mapping[str, Any] = field(default_factory=dict)

    @property
    def stage_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.stages)

    def stage(self, name: str) -> StageResult:
        for s in self.stages:
            if s.name == name:
                return s
        raise InputError(f"segmentation has no stage '{name}' (has: {', '.join(self.stage_names) or 'none'})")

    @property
    def final(self) -> StageResult:
        if not self.stages:
            raise InputError("segmentation has no stages")
        return self.stages[-1]

    def with_stage(self, stage: StageResult) -> "Segmentation":
        """A new segmentation with ``stage`` appended (replacing a stage of that name and all after it)."""
        kept = []
        for s in self.stages:
            if s.name == stage.name:
                break
            kept.append(s)
        return Segmentation(self.surface, tuple(kept) + (stage,), self.parameters)

    # ------------------------------------------------------------ file forms
    def to_json(self) -> dict[str, Any]:
        """The content of ``segmentation.json``."""
        return {
            "surface": {"vertices": self.surface.n_vertices, "faces": self.surface.n_faces,
                        "area_m2": self.surface.area, "name": self.surface.name},
            "stages": [s.name for s in self.stages],
            "parameters": {s.name: dict(s.parameters) for s in self.stages},
            "summary": {s.name: s.summary() for s in self.stages},
            "cells": [c.to_dict() for s in self.stages for c in s.cells],
            "adjacency": {s.name: s.adjacency for s in self.stages},
        }

    def to_npz_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of ``segmentation.npz``: one face-label array per stage; cut stages add
        ``<stage>_vertices``, ``<stage>_faces``, ``<stage>_parent_face`` and ``<stage>_<field>``
        for each per-vertex field."""
        out: dict[str, np.ndarray] = {}
        for s in self.stages:
            out[s.name] = np.asarray(s.face_labels)
            if s.cuts_surface:
                out[f"{s.name}_vertices"] = np.asarray(s.surface.vertices)
                out[f"{s.name}_faces"] = np.asarray(s.surface.faces)
                out[f"{s.name}_parent_face"] = np.asarray(s.parent_face)
            for k, v in s.vertex_fields.items():
                out[f"{s.name}_{k}"] = np.asarray(v)
        return out

    @classmethod
    def from_files(cls, surface: Surface, doc: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> "Segmentation":
        """Rebuild a segmentation from ``segmentation.json`` (parsed) and ``segmentation.npz`` arrays."""
        stages = []
        try:
            for name in doc["stages"]:
                cells = tuple(_cell_from_dict(c) for c in doc["cells"] if c["stage"] == name)
                labels = np.asarray(arrays[name], dtype=np.int64)
                cut = f"{name}_vertices" in arrays
                if cut:
                    st_surface = Surface(arrays[f"{name}_vertices"], arrays[f"{name}_faces"], name=surface.name)
                    parent_face = np.asarray(arrays[f"{name}_parent_face"], dtype=np.int64)
                else:
                    st_surface = surface
                    parent_face = np.arange(surface.n_faces, dtype=np.int64)
                skip = {f"{name}_vertices", f"{name}_faces", f"{name}_parent_face"}
                prefix = f"{name}_"
                fields = {k[len(prefix):]: np.asarray(v) for k, v in arrays.items()
                          if k.startswith(prefix) and k not in skip
                          and not any(k.startswith(f"{o}_") and len(o) > len(name) for o in doc["stages"])}
                adj = np.asarray(doc.get("adjacency", {}).get(name, []), dtype=np.int64).reshape(-1, 2)
                stages.append(StageResult(name=name, surface=st_surface, parent_face=parent_face,
                                          face_labels=labels, cells=cells, adjacency=adj,
                                          parameters=dict(doc.get("parameters", {}).get(name, {})),
                                          vertex_fields=fields, cuts_surface=cut))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"segmentation files are inconsistent or from another surface: {exc}") from None
        return cls(surface, tuple(stages), {})
