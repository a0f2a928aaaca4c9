"""Area samples of a surface about ``spacing_m`` apart, whatever the mesh resolution.

The faces are grouped by the cube of a grid of side ``spacing_m`` their
centroid falls in and by the side their normal faces against the normal of
the cube's largest face (so the two sides of a thin sheet, or a panel and
the flange behind it, stay apart, while a curved or noisy panel stays one
group per cube).  Each group gives one sample: the centroid of its
face nearest to the group's area-weighted centroid (so the sample lies on
the surface), that face's normal, and the group's total area.  Once the
faces are smaller than the spacing the count stops growing with the mesh
(about 1.15 x area / spacing^2: cubes cut obliquely by the surface hold
pieces; on focus at 2 cm, 36k samples at 200k faces, 38k at 1.15M); a
coarser mesh gives fewer (25.7k at 33k faces: cubes without a centroid).
A mesh of ``m`` faces costs two sorts of ``m`` keys.

Example
-------
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*plane(1.0, 0.5, edge_length=0.005))
>>> smp = surface_samples(s, 0.02)
>>> len(smp) == 50 * 25, bool(abs(smp.areas.sum() - 0.5) < 1e-9)
(True, True)
>>> len(surface_samples(Surface(*plane(1.0, 0.5, edge_length=0.0025)), 0.02)) == len(smp)   # finer mesh
True
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .surface import Surface


@dataclass(frozen=True)
class SurfaceSamples:
    """points (q, 3) m on the surface; normals (q, 3) unit; areas (q,) m^2 (summing to the sampled
    area); faces (q,) int64: the face each sample lies on."""

    points: np.ndarray
    normals: np.ndarray
    areas: np.ndarray
    faces: np.ndarray

    def __len__(self) -> int:
        return len(self.areas)


def surface_samples(surface: Surface, spacing_m: float, face_mask: np.ndarray | None = None) -> SurfaceSamples:
    """Samples of the faces of ``surface`` (those with ``face_mask``, (m,) bool; default all) about
    ``spacing_m`` apart (module doc).  Faces of zero area are left out."""
    if not isinstance(surface, Surface):
        raise InputError("surface_samples needs a Surface")
    h = float(spacing_m)
    if not (np.isfinite(h) and h > 0):
        raise InputError(f"sample spacing must be > 0 m, got {spacing_m!r}")
    A = surface.face_areas
    keep = A > 0
    if face_mask is not None:
        mask = np.asarray(face_mask, dtype=bool)
        if mask.shape != (surface.n_faces,):
            raise InputError(f"face_mask must have shape ({surface.n_faces},), got {mask.shape}")
        keep &= mask
    idx = np.flatnonzero(keep)
    empty = np.zeros((0, 3))
    if len(idx) == 0:
        return SurfaceSamples(empty, empty.copy(), np.zeros(0), np.zeros(0, np.int64))
    C = surface.face_centroids[idx]
    N = surface.face_normals[idx]
    a = A[idx]
    cube = np.floor((C - C.min(axis=0)) / h).astype(np.int64)
    dims = cube.max(axis=0) + 1
    cell = (cube[:, 0] * dims[1] + cube[:, 1]) * dims[2] + cube[:, 2]
    # the side of each face against the largest face of its cube: the two sides of a sheet part
    by = np.lexsort((-a, cell))
    cs = cell[by]
    head = by[np.r_[True, cs[1:] != cs[:-1]]]
    ref = np.empty_like(N)
    ref[by] = N[head[np.cumsum(np.r_[True, cs[1:] != cs[:-1]]) - 1]]
    key = cell * 2 + (np.einsum("ij,ij->i", N, ref) < 0)
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]])
    group = np.repeat(np.arange(len(starts)), np.diff(np.r_[starts, len(ks)]))
    a_s = a[order]
    area = np.add.reduceat(a_s, starts)
    mean = np.add.reduceat(C[order] * a_s[:, None], starts, axis=0) / area[:, None]
    d2 = np.einsum("ij,ij->i", C[order] - mean[group], C[order] - mean[group])
    # the face nearest to its group's mean: smallest (d2, position) per group
    best = np.lexsort((np.arange(len(d2)), d2, group))
    first = best[np.r_[True, group[best][1:] != group[best][:-1]]]
    faces = idx[order[first]]
    return SurfaceSamples(points=surface.face_centroids[faces].copy(), normals=surface.face_normals[faces].copy(),
                          areas=area, faces=faces.astype(np.int64))
