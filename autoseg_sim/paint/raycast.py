"""Ray casting against a surface with Open3D's ``RaycastingScene`` (Embree).

Open3D is the fastest ray caster measured on a 2-core machine (any-hit 9.2M rays/s,
occlusion segments 1.8M/s, closest hit 2.0M/s at 1M triangles; trimesh with embreex
1.0M/s on one core, PyBullet's rayTestBatch 0.11M/s).
Open3D works in float32, so the scene is stored relative to the centre of
the surface's bounding box: coordinates stay small and rounding stays near
1e-7 of the body size.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.surface import Surface
>>> V = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], float)
>>> rc = RayCaster(Surface(V, [[0, 1, 2], [0, 2, 3]]))
>>> rc.segment_blocked(np.array([[0, 0, 1.0], [0, 0, 1.0]]), np.array([[0, 0, -1.0], [0, 0, 0.5]])).tolist()
[True, False]
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..geometry.surface import Surface


class RayCaster:
    """Occlusion and first-hit queries against one surface (built once, reused).

    Parameters
    ----------
    surface : the occluding surface (every face, whatever the paint target)
    """

    def __init__(self, surface: Surface):
        import open3d as o3d

        self._o3c = o3d.core
        self.surface = surface
        self.origin = 0.5 * (surface.bounds[0] + surface.bounds[1])
        V = np.ascontiguousarray(surface.vertices - self.origin, dtype=np.float32)
        F = np.ascontiguousarray(surface.faces, dtype=np.uint32)
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(V), o3d.core.Tensor(F))
        self.rays_cast = 0

    def _rays(self, origins: np.ndarray, directions: np.ndarray):
        rays = np.empty((len(origins), 6), dtype=np.float32)
        rays[:, :3] = origins - self.origin
        rays[:, 3:] = directions
        return self._o3c.Tensor(rays)

    def segment_blocked(self, starts: np.ndarray, ends: np.ndarray, end_gap_m: float = 1e-4) -> np.ndarray:
        """(k,) bool: does the surface cross the segment from ``starts[i]`` to ``ends[i]``?

        The last ``end_gap_m`` metres before ``ends[i]`` are not tested, so a
        segment ending *on* the surface (a painted vertex) is not blocked by
        the faces around its own end point.

        starts, ends : (k, 3) float, metres
        """
        starts = np.asarray(starts, dtype=np.float64)
        ends = np.asarray(ends, dtype=np.float64)
        if len(starts) == 0:
            return np.zeros(0, dtype=bool)
        d = ends - starts
        length = np.linalg.norm(d, axis=1)
        keep = np.clip((length - end_gap_m) / np.maximum(length, 1e-300), 0.0, 1.0)
        out = self._scene.test_occlusions(self._rays(starts, d * keep[:, None]), tnear=0.0, tfar=1.0)
        self.rays_cast += len(starts)
        return out.numpy().astype(bool)

    def pairs_blocked(self, start_table: np.ndarray, end_table: np.ndarray, start_index: np.ndarray,
                      end_index: np.ndarray, end_gap_m: float = 1e-4) -> np.ndarray:
        """``segment_blocked(start_table[start_index], end_table[end_index], end_gap_m)`` without
        gathering the (k, 3) arrays first (the rays are built by a compiled loop).

        start_table (s, 3), end_table (n, 3) float metres; start_index, end_index (k,) int64
        """
        si = np.ascontiguousarray(start_index, dtype=np.int64)
        vi = np.ascontiguousarray(end_index, dtype=np.int64)
        if len(si) == 0:
            return np.zeros(0, dtype=bool)
        rays = _segment_rays(np.ascontiguousarray(start_table, dtype=np.float64),
                             np.ascontiguousarray(end_table, dtype=np.float64), si, vi,
                             np.asarray(self.origin, dtype=np.float64), float(end_gap_m))
        out = self._scene.test_occlusions(self._o3c.Tensor(rays), tnear=0.0, tfar=1.0)
        self.rays_cast += len(si)
        return out.numpy().astype(bool)

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(k,) float: distance of each point (k, 3) to the nearest point of the surface, metres."""
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(P) == 0:
            return np.zeros(0)
        Q = np.ascontiguousarray(P - self.origin, dtype=np.float32)
        return self._scene.compute_distance(self._o3c.Tensor(Q)).numpy().astype(np.float64)

    def first_hit(self, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """First hit along each ray: (t (k,) in units of ``|direction|``, inf on a miss; face (k,) int64, -1 on a miss)."""
        origins = np.asarray(origins, dtype=np.float64)
        if len(origins) == 0:
            return np.zeros(0), np.zeros(0, dtype=np.int64)
        ans = self._scene.cast_rays(self._rays(origins, np.asarray(directions, dtype=np.float64)))
        self.rays_cast += len(origins)
        t = ans["t_hit"].numpy().astype(np.float64)
        face = ans["primitive_ids"].numpy().astype(np.int64)
        miss = ~np.isfinite(t)
        face[miss] = -1
        return t, face


@numba.njit(cache=True)
def _segment_rays(S, E, si, vi, origin, gap):
    """(k, 6) float32 rays (origin relative start, direction) of the segments S[si] -> E[vi],
    each shortened by ``gap`` metres at its end (as ``RayCaster.segment_blocked``)."""
    k = len(si)
    rays = np.empty((k, 6), np.float32)
    for j in range(k):
        s = si[j]
        v = vi[j]
        dx = E[v, 0] - S[s, 0]
        dy = E[v, 1] - S[s, 1]
        dz = E[v, 2] - S[s, 2]
        length = math.sqrt(dx * dx + dy * dy + dz * dz)
        keep = (length - gap) / max(length, 1e-300)
        keep = min(max(keep, 0.0), 1.0)
        rays[j, 0] = S[s, 0] - origin[0]
        rays[j, 1] = S[s, 1] - origin[1]
        rays[j, 2] = S[s, 2] - origin[2]
        rays[j, 3] = dx * keep
        rays[j, 4] = dy * keep
        rays[j, 5] = dz * keep
    return rays
