"""Closest points on a surface, with the interpolated vertex normal there (Open3D ``RaycastingScene``).

Used to put points made off the surface (a pass extended in its tangent
plane across a seam) back on it.  Open3D works in float32, so the scene is
stored relative to the centre of the bounding box (as ``paint.raycast``);
the points returned are recomputed in float64 from the face and the
barycentric coordinates Open3D reports.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> cp = ClosestPoints(Surface(*plane(1.0, 1.0, edge_length=0.25)))
>>> P, N, F, d = cp.query(np.array([[0.3, 0.4, 0.05], [1.2, 0.5, 0.0]]))
>>> np.round(P, 6).tolist(), np.round(d, 6).tolist(), N[:, 2].round(6).tolist()
([[0.3, 0.4, 0.0], [1.0, 0.5, 0.0]], [0.05, 0.2], [1.0, 1.0])
"""
from __future__ import annotations

import numpy as np

from ..geometry.surface import Surface


class ClosestPoints:
    """Closest-point queries against one surface (built once).

    Parameters
    ----------
    surface : the surface
    normals : (n, 3) vertex normals to interpolate (default ``surface.vertex_normals``)
    """

    def __init__(self, surface: Surface, normals: np.ndarray | None = None):
        import open3d as o3d

        self._o3c = o3d.core
        self.surface = surface
        self.origin = 0.5 * (surface.bounds[0] + surface.bounds[1])
        self.normals = surface.vertex_normals if normals is None else np.asarray(normals, dtype=np.float64)
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(np.ascontiguousarray(surface.vertices - self.origin, np.float32)),
                                  o3d.core.Tensor(np.ascontiguousarray(surface.faces, np.uint32)))

    def query(self, points) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """For points (k, 3), metres: (closest points (k, 3), unit interpolated normals (k, 3), face (k,)
        int64, distance (k,) m)."""
        Q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(Q) == 0:
            z = np.zeros((0, 3))
            return z, z.copy(), np.zeros(0, np.int64), np.zeros(0)
        ans = self._scene.compute_closest_points(self._o3c.Tensor(np.ascontiguousarray(Q - self.origin, np.float32)))
        f = ans["primitive_ids"].numpy().astype(np.int64)
        uv = ans["primitive_uvs"].numpy().astype(np.float64)
        F = self.surface.faces[f]
        w = np.c_[1.0 - uv[:, 0] - uv[:, 1], uv[:, 0], uv[:, 1]]
        w = np.clip(w, 0.0, 1.0)
        w /= np.maximum(w.sum(axis=1, keepdims=True), 1e-300)
        V = self.surface.vertices
        P = np.einsum("ki,kij->kj", w, V[F])
        N = np.einsum("ki,kij->kj", w, self.normals[F])
        N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
        return P, N, f, np.linalg.norm(P - Q, axis=1)
