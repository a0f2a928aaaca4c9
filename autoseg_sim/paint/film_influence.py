"""The film at surface sample points as a linear map of per-exposure weights (the dwell's basis).

The film is linear in the time the bell spends at each pose (``deposition``).
Given bell poses (``bell_positions``, ``spray_axes``) that each stand for a
dose (duration x relative flow, seconds) and spread that dose over a few
columns (``columns``, ``weights``: pose ``k`` gives ``weights[k, j]`` of its
film to column ``columns[k, j]``, e.g. the values of a spline basis of the
dwell along a pass at the pose), ``FilmInfluence.matrix`` returns the sparse
matrix ``A`` (points x columns) such that the film at the points, in metres,
is ``A @ x`` when column ``j`` is scaled by ``x[j]`` (``x = 1``: the film of
the poses as given).

The spray model and the occlusion test are the film build's
(``spray_model.pair_rate_terms`` for the pair terms, the body's
``RayCaster`` for the segments bell -> point), evaluated on the sample
points instead of the mesh vertices, so the cost follows the number of
samples, not the mesh resolution.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.geometry.primitives import plane
>>> from autoseg_sim.geometry.surface import Surface
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> s = Surface(*plane(0.6, 0.6, 0.02))
>>> inf = FilmInfluence(s, SprayConfig(), s.vertices, s.vertex_normals)
>>> bell = np.array([[0.3, 0.3, 0.2], [0.35, 0.3, 0.2]]); axis = np.array([[0, 0, -1.0]] * 2)
>>> A = inf.matrix(bell, axis, np.array([0.1, 0.1]), np.array([[0], [1]]), np.ones((2, 1)), 2)
>>> A.shape, bool(A.sum() > 0), bool(np.allclose(A[:, 0].sum(), A[:, 1].sum(), rtol=0.05))
((961, 2), True, True)
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..errors import InputError
from ..geometry.surface import Surface
from .raycast import RayCaster
from .spray_model import REACH_M, ConeIndex, pair_rate_terms
from .spray_profiles import SprayConfig


class FilmInfluence:
    """Film of bell poses at fixed sample points of a body (set-up reused across pose sets).

    Parameters
    ----------
    body : the surface that occludes (every face)
    spray : the ``[spray]`` configuration
    points, normals : (q, 3) sample points on the body, metres, and their unit normals
    occlusion : test bell -> point segments against the body (default True)
    occlusion_gap_m : length before the point not tested (default 1e-4 m, as the film build)
    max_pairs : (pose, point) pairs evaluated per batch (memory bound)
    max_distance_m : points farther from the bell get nothing from it (default
        ``spray_model.REACH_M``, as the film build)
    """

    def __init__(self, body: Surface, spray: SprayConfig, points, normals, *, occlusion: bool = True,
                 occlusion_gap_m: float = 1e-4, max_pairs: int = 2_000_000, max_distance_m: float = REACH_M):
        if not isinstance(body, Surface):
            raise InputError("FilmInfluence needs the body as a Surface")
        if not isinstance(spray, SprayConfig):
            raise InputError("FilmInfluence needs a SprayConfig")
        P = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        N = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        if len(P) != len(N):
            raise InputError("need one normal per sample point")
        self.points, self.normals = P, N
        self.spray = spray
        self.profile = spray.make_profile()
        self.half_angle = spray.cone_half_angle_rad
        self.occlusion = bool(occlusion)
        self.occlusion_gap_m = float(occlusion_gap_m)
        self.max_pairs = max(int(max_pairs), 1000)
        if not max_distance_m > 0:
            raise InputError("max_distance_m must be > 0")
        self.max_distance_m = float(max_distance_m)
        self.index = ConeIndex(P, N, spray.pattern_radius_m / 5.0)
        self.caster = RayCaster(body) if self.occlusion else None
        self.pairs = 0

    def matrix(self, bell_positions, spray_axes, dose_s, columns, weights, n_columns: int) -> sp.csr_matrix:
        """(q, n_columns) film in metres per unit of each column (module doc).

        bell_positions, spray_axes : (k, 3) poses (metres, unit axes); dose_s : (k,) seconds at
        nominal flow; columns : (k, c) int64 in [0, n_columns); weights : (k, c) float.
        """
        B = np.ascontiguousarray(bell_positions, dtype=np.float64).reshape(-1, 3)
        X = np.ascontiguousarray(spray_axes, dtype=np.float64).reshape(-1, 3)
        dose = np.asarray(dose_s, dtype=np.float64).reshape(-1)
        cols = np.asarray(columns, dtype=np.int64).reshape(len(B), -1)
        w = np.asarray(weights, dtype=np.float64).reshape(cols.shape)
        if not (len(X) == len(dose) == len(B)):
            raise InputError("need one spray axis, dose and column row per bell position")
        if len(cols) and (cols.min() < 0 or cols.max() >= n_columns):
            raise InputError("column index out of range")
        q = len(self.points)
        out = sp.csr_matrix((q, int(n_columns)))
        if len(B) == 0 or q == 0:
            return out
        parts = []
        block = 256
        for a in range(0, len(B), block):
            b = min(a + block, len(B))
            step, leaf = self.index.leaf_hits(B[a:b], X[a:b], self.half_angle, self.max_distance_m)
            if len(step) == 0:
                continue
            si, vi = self.index.leaf_points(step + a, leaf)
            for lo in range(0, len(si), self.max_pairs):
                parts.append(self._block(B, X, dose, cols, w, si[lo:lo + self.max_pairs],
                                         vi[lo:lo + self.max_pairs], q, int(n_columns)))
        while len(parts) > 1:  # pairwise sums: each entry is copied log(blocks) times, not once per block
            parts = [parts[i] + parts[i + 1] if i + 1 < len(parts) else parts[i] for i in range(0, len(parts), 2)]
        return parts[0].tocsr() if parts else out

    def _block(self, B, X, dose, cols, w, si, vi, q, n) -> sp.csr_matrix:
        k, r, g = pair_rate_terms(B, X, self.points, self.normals, si, vi, self.spray.standoff_m,
                                  self.max_distance_m)
        rate = self.profile.rate_m_s(r) * g
        pos = rate > 0
        s, v, rate = si[k[pos]], vi[k[pos]], rate[pos]
        if self.occlusion and len(s):
            clear = ~self.caster.pairs_blocked(B, self.points, s, v, self.occlusion_gap_m)
            s, v, rate = s[clear], v[clear], rate[clear]
        self.pairs += len(s)
        c = cols.shape[1]
        data = (rate * dose[s])[:, None] * w[s]
        return sp.coo_matrix((data.reshape(-1), (np.repeat(v, c), cols[s].reshape(-1))), shape=(q, n)).tocsr()

