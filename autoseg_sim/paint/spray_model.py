"""The spray cone and its projection from the reference plane onto any surface point.

The bell sits at ``c`` with unit spray axis ``a``; the reference plane is
normal to ``a`` at the standoff ``s0``.  For a surface point ``x`` with unit
normal ``n``, let ``u = x - c``, ``d = |u|``, ``theta`` the angle between
``u`` and ``a`` and ``gamma`` the angle between ``u`` and ``-n``.  The ray
from the bell through ``x`` crosses the reference plane at ``p``, at radius
``r = s0 tan(theta)`` from the axis and at distance ``d0 = s0 / cos(theta)``
from the bell.  Paint travels along rays, so the flux through the plane
element at ``p`` lands on the surface element at ``x`` (Conner et al. 2005,
"Paint deposition modeling for trajectory planning on automotive surfaces"):

    rate(x) = q(r) (d0 / d)^2 cos(gamma) / cos(theta)
            = q(r) s0^2 (-u . n) / (u . a)^3          (the same, without trigonometry)

so on the reference plane itself (``d = d0``, ``gamma = theta``) the rate is
``q`` exactly, and the rate integrated over any surface that catches every
ray once equals the flux.  Points behind the bell (``u . a <= 0``), points
facing away (``u . n >= 0``) and points outside the cone (``r`` beyond the
profile's cut-off, where ``q`` is exactly 0) get exactly nothing.  Hidden
points (the body crosses the segment from ``c`` to ``x``) are removed by the
caller with ``RayCaster.segment_blocked``.

``ConeIndex`` finds the points that can receive paint from a bell pose
without looking at all of them: points are grouped into a tree of voxel
clusters, each with a bounding sphere and a cone of normals; a cluster is
kept when its sphere meets the spray cone *and* at least one of its points
could face the bell.  Both tests are conservative bounds (with a margin for rounding),
so every point with a non-zero rate is kept and the culled film equals the
dense one.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> cfg = SprayConfig(profile="gaussian")
>>> p = cfg.make_profile()
>>> x = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -0.2]])   # on the plane and twice as far
>>> n = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
>>> r = film_rate_m_s(np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.0, -1.0]), x, n, p, cfg.standoff_m)
>>> [round(float(v / p.peak_rate_m_s), 12) for v in r]
[1.0, 0.25]
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ..errors import InputError
from .spray_profiles import SprayProfile

#: Angular safety margin of the conservative cluster tests, radians.
_ANGLE_MARGIN = 1e-7


def film_rate_m_s(bell_positions, spray_axes, points, normals, profile: SprayProfile, standoff_m: float) -> np.ndarray:
    """Dry-film rate at surface points from bells, without occlusion, m/s.

    Parameters
    ----------
    bell_positions : (k, 3) or (3,) float, metres
    spray_axes : (k, 3) or (3,) float, unit spray axes (pointing at the surface)
    points : (k, 3) float, surface points, metres
    normals : (k, 3) float, unit outward normals at the points
    profile : the flux profile on the reference plane
    standoff_m : distance from the bell to the reference plane, metres

    All arrays broadcast against each other row by row.

    Returns
    -------
    (k,) rate in metres of dry film per second (0 behind the bell, facing away, outside the cone).
    """
    c = np.asarray(bell_positions, dtype=np.float64)
    a = np.asarray(spray_axes, dtype=np.float64)
    x = np.asarray(points, dtype=np.float64)
    n = np.asarray(normals, dtype=np.float64)
    u = x - c
    ua = np.einsum("...i,...i->...", u, np.broadcast_to(a, u.shape))
    un = np.einsum("...i,...i->...", u, np.broadcast_to(n, u.shape))
    out = np.zeros(ua.shape)
    m = (ua > 0) & (un < 0)
    if not np.any(m):
        return out
    um, uam = u[m], ua[m]
    am = np.broadcast_to(a, u.shape)[m]
    perp = um - uam[:, None] * am
    r = standoff_m * np.sqrt(np.einsum("ij,ij->i", perp, perp)) / uam
    out[m] = profile.rate_m_s(r) * (standoff_m * standoff_m) * (-un[m]) / (uam * uam * uam)
    return out


#: How far from the bell the film builds evaluate the spray (``DepositionSolver`` and ``FilmInfluence``
#: default ``max_distance_m``), metres: five standoffs.  The spray cone reaches every point in it, but
#: on a body the far ones are behind the panel being painted: on the shared TORCS car (72k vertices, a
#: 2,000-step stretch of its plan) 7,800 bell -> vertex rays a step were tested, 98 % of them blocked
#: and 97 % longer than 0.5 m; the clear ones longer than 1 m carried under 0.01 % of the film (the
#: rate falls as 1 / distance^2: 4 % of the standoff's at 1 m).  Cutting there leaves 4 % of the rays.
REACH_M = 1.0


def pair_rate_terms(bell_positions, spray_axes, points, normals, step, point, standoff_m: float,
                    max_distance_m: float = math.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The geometric part of ``film_rate_m_s`` for (bell pose, surface point) pairs, compiled.

    For pair ``k`` (pose ``step[k]``, point ``point[k]``) in front of the bell
    (``u . a > 0``) and facing it (``u . n < 0``): its plane radius
    ``r = s0 |u - (u . a) a| / (u . a)`` and factor ``g = s0^2 (-u . n) / (u . a)^3``,
    so that the rate is ``profile.rate_m_s(r) * g``.  The other pairs get nothing.

    Parameters
    ----------
    bell_positions, spray_axes : (s, 3) float, metres and unit axes
    points, normals : (n, 3) float, metres and unit normals
    step, point : (k,) int64 pair indices into them
    standoff_m : reference-plane distance, metres
    max_distance_m : pairs whose point is farther from the bell get nothing (default: no limit;
        ``REACH_M`` in the film builds), metres

    Returns
    -------
    (kept pair indices (j,) int64, r (j,) metres, g (j,))

    Example
    -------
    >>> import numpy as np
    >>> k, r, g = pair_rate_terms(np.array([[0, 0, 0.2]]), np.array([[0, 0, -1.0]]),
    ...                           np.array([[0.1, 0, 0.0], [0, 0, 0.5]]), np.array([[0, 0, 1.0]] * 2),
    ...                           np.array([0, 0]), np.array([0, 1]), 0.2)
    >>> k.tolist(), np.round(r, 12).tolist(), np.round(g, 12).tolist()
    ([0], [0.1], [1.0])
    """
    C = np.ascontiguousarray(bell_positions, dtype=np.float64)
    A = np.ascontiguousarray(spray_axes, dtype=np.float64)
    X = np.ascontiguousarray(points, dtype=np.float64)
    N = np.ascontiguousarray(normals, dtype=np.float64)
    si = np.ascontiguousarray(step, dtype=np.int64)
    vi = np.ascontiguousarray(point, dtype=np.int64)
    if len(si) != len(vi):
        raise InputError("need one point per pose index")
    if not max_distance_m > 0:
        raise InputError("max_distance_m must be > 0")
    return _pair_rate_terms(C, A, X, N, si, vi, float(standoff_m), float(max_distance_m) ** 2)


@numba.njit(cache=True)
def _pair_rate_terms(C, A, X, N, si, vi, s0, d2max):
    m = len(si)
    keep = np.empty(m, np.int64)
    r = np.empty(m)
    g = np.empty(m)
    j = 0
    for k in range(m):
        s = si[k]
        v = vi[k]
        ux = X[v, 0] - C[s, 0]
        uy = X[v, 1] - C[s, 1]
        uz = X[v, 2] - C[s, 2]
        ax = A[s, 0]
        ay = A[s, 1]
        az = A[s, 2]
        ua = ux * ax + uy * ay + uz * az
        un = ux * N[v, 0] + uy * N[v, 1] + uz * N[v, 2]
        if ua > 0.0 and un < 0.0 and ux * ux + uy * uy + uz * uz <= d2max:
            px = ux - ua * ax
            py = uy - ua * ay
            pz = uz - ua * az
            keep[j] = k
            r[j] = s0 * math.sqrt(px * px + py * py + pz * pz) / ua
            g[j] = s0 * s0 * (-un) / (ua * ua * ua)
            j += 1
    return keep[:j], r[:j], g[:j]


@numba.njit(cache=True)
def _keep_fused(centers, radii, axes, spread, node, step, c, a, half_angle_rad, max_distance):  # pragma: no cover
    """(n,) bool: node ``node[i]`` of a ``ConeIndex`` level may hold points painted by bell ``step[i]``.

    A node (bounding sphere ``centers``, ``radii``; normal cone ``axes``, ``spread``) is kept when the
    bell is inside its sphere, or when the sphere (seen under the angle ``phi`` from the bell) meets
    the spray cone (axis ``a[step]``, ``half_angle_rad``) and not every normal in the node faces away
    from the bell, unless the whole sphere is farther than ``max_distance``.  One compiled loop over
    the pairs: in NumPy form, with seven temporaries per tree level, this test took 146 of the 607 s
    of a profiled hierarchical simulate of a 140k-face car body.
    """
    n = len(node)
    out = np.empty(n, np.bool_)
    for i in range(n):
        k = node[i]
        j = step[i]
        wx = centers[k, 0] - c[j, 0]
        wy = centers[k, 1] - c[j, 1]
        wz = centers[k, 2] - c[j, 2]
        dist = math.sqrt(wx * wx + wy * wy + wz * wz)
        r = radii[k]
        if dist <= r:
            out[i] = True
            continue
        if dist - r > max_distance:
            out[i] = False
            continue
        phi = math.asin(min(r / dist, 1.0))
        cb = min(max((wx * a[j, 0] + wy * a[j, 1] + wz * a[j, 2]) / dist, -1.0), 1.0)
        if math.acos(cb) - phi > half_angle_rad + _ANGLE_MARGIN:
            out[i] = False
            continue
        cm = min(max((wx * axes[k, 0] + wy * axes[k, 1] + wz * axes[k, 2]) / dist, -1.0), 1.0)
        out[i] = not (spread[k] + math.acos(cm) + phi < 0.5 * math.pi - _ANGLE_MARGIN)
    return out


def _ragged(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For ranges ``[starts[i], starts[i] + counts[i])``: (owner i of each element, element)."""
    total = int(counts.sum())
    owner = np.repeat(np.arange(len(counts)), counts)
    if total == 0:
        return owner, np.zeros(0, np.int64)
    first = np.cumsum(counts) - counts
    return owner, np.arange(total) - np.repeat(first - starts, counts)


class ConeIndex:
    """A tree of point clusters with bounding spheres and normal cones, for spray-cone queries.

    The leaves are voxel clusters of edge ``cell_size_m``; each level above
    groups the nodes below by voxels four times larger, up to a few dozen
    nodes at the top.  Every node holds a bounding sphere of its points and
    a cone of their normals (axis and half angle).  A query descends from
    the top, keeping a node when its sphere meets the spray cone and one of
    its points could face the bell; both tests are conservative bounds (with
    a margin for rounding), so no point with a non-zero rate is ever dropped.

    Parameters
    ----------
    points : (n, 3) float, metres
    normals : (n, 3) float, unit normals (rows of zeros are never returned)
    cell_size_m : leaf voxel edge, metres (a fifth of the pattern radius is a good choice)
    top_nodes : the tree grows levels until at most this many nodes are left at the top

    Example
    -------
    >>> X = np.array([[0, 0, 0.0], [1, 0, 0.0], [0, 0.05, 0.0]])
    >>> N = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, -1.0]])   # the third faces away
    >>> idx = ConeIndex(X, N, 0.05)
    >>> step, point = idx.query(np.array([[0, 0, 0.2]]), np.array([[0, 0, -1.0]]), 0.64)
    >>> sorted(point.tolist())
    [0]
    """

    def __init__(self, points: np.ndarray, normals: np.ndarray, cell_size_m: float, top_nodes: int = 64):
        if not (math.isfinite(cell_size_m) and cell_size_m > 0):
            raise InputError(f"cluster cell size must be > 0, got {cell_size_m!r}")
        X = np.asarray(points, dtype=np.float64)
        N = np.asarray(normals, dtype=np.float64)
        usable = np.flatnonzero(np.einsum("ij,ij->i", N, N) > 0.5)
        self.n_points = len(X)
        self.cell_size_m = float(cell_size_m)
        # levels[0] are the leaves; each level: centers, radii, axes, spread, child starts/counts
        self.levels: list[dict[str, np.ndarray]] = []
        if len(usable) == 0:
            self.order = np.zeros(0, np.int64)
            self.starts = np.zeros(0, np.int64)
            self.counts = np.zeros(0, np.int64)
            return
        Xu, Nu = X[usable], N[usable]
        origin = Xu.min(axis=0)
        scale = max(float(np.abs(Xu).max()), 1.0)
        order, starts, counts = self._group(Xu, origin, cell_size_m)
        Xs, Ns = Xu[order], Nu[order]
        rep = np.repeat(np.arange(len(starts)), counts)
        centers = np.add.reduceat(Xs, starts, axis=0) / counts[:, None]
        radii = np.maximum.reduceat(np.linalg.norm(Xs - centers[rep], axis=1), starts)
        axes, spread = self._normal_cone(Ns, np.ones(len(Ns)), starts, rep, np.zeros(len(Ns)))
        self.order = usable[order].astype(np.int64)
        self.starts = starts.astype(np.int64)
        self.counts = counts.astype(np.int64)
        self.levels.append(self._node(centers, radii, axes, spread, self.counts, scale))
        size = cell_size_m
        while len(self.levels[-1]["centers"]) > top_nodes and len(self.levels) < 12:
            size *= 4.0
            lv = self.levels[-1]
            c_order, c_starts, c_counts = self._group(lv["centers"], origin, size)
            cc = lv["centers"][c_order]
            w = lv["weight"][c_order].astype(float)
            rep = np.repeat(np.arange(len(c_starts)), c_counts)
            centers = np.add.reduceat(cc * w[:, None], c_starts, axis=0) / np.add.reduceat(w, c_starts)[:, None]
            radii = np.maximum.reduceat(np.linalg.norm(cc - centers[rep], axis=1) + lv["radii"][c_order], c_starts)
            axes, spread = self._normal_cone(lv["axes"][c_order], w, c_starts, rep, lv["spread"][c_order])
            # reorder the level below so that each parent's children are contiguous
            for key in ("centers", "radii", "axes", "spread", "weight", "child_starts", "child_counts"):
                if key in lv:
                    lv[key] = lv[key][c_order]
            if len(self.levels) == 1:  # leaves carry the point ranges
                self.starts, self.counts = self.starts[c_order], self.counts[c_order]
            node = self._node(centers, radii, axes, spread, np.add.reduceat(lv["weight"], c_starts), scale)
            node["child_starts"], node["child_counts"] = c_starts.astype(np.int64), c_counts.astype(np.int64)
            self.levels.append(node)

    @staticmethod
    def _group(P: np.ndarray, origin: np.ndarray, size: float):
        key = np.floor((P - origin) / size).astype(np.int64)
        _, cid = np.unique(key, axis=0, return_inverse=True)
        cid = cid.reshape(-1)
        order = np.argsort(cid, kind="stable")
        cs = cid[order]
        starts = np.flatnonzero(np.r_[True, cs[1:] != cs[:-1]])
        counts = np.diff(np.r_[starts, len(cs)])
        return order, starts, counts

    @staticmethod
    def _normal_cone(axes_in, weight, starts, rep, spread_in):
        nsum = np.add.reduceat(axes_in * weight[:, None], starts, axis=0)
        nlen = np.linalg.norm(nsum, axis=1)
        axes = np.divide(nsum, nlen[:, None], out=np.zeros_like(nsum), where=nlen[:, None] > 1e-9)
        ang = np.arccos(np.clip(np.einsum("ij,ij->i", axes_in, axes[rep]), -1.0, 1.0)) + spread_in
        spread = np.minimum(np.maximum.reduceat(ang, starts) + _ANGLE_MARGIN, math.pi)
        spread[nlen <= 1e-9] = math.pi
        return axes, spread

    @staticmethod
    def _node(centers, radii, axes, spread, weight, scale):
        return {"centers": centers, "radii": radii * (1 + 1e-9) + 1e-12 * scale, "axes": axes, "spread": spread,
                "weight": np.asarray(weight, dtype=np.int64)}

    @property
    def n_clusters(self) -> int:
        """Number of leaf clusters."""
        return len(self.starts)

    def leaf_hits(self, bell_positions, spray_axes, half_angle_rad: float, max_distance_m: float = math.inf
                  ) -> tuple[np.ndarray, np.ndarray]:
        """(step (h,), leaf (h,)) pairs of leaf clusters that may hold painted points, ordered by step.

        bell_positions, spray_axes : (b, 3) poses; half_angle_rad : half angle of the spray cone;
        max_distance_m : leave out clusters wholly farther from the bell (default: no limit).
        """
        c = np.asarray(bell_positions, dtype=np.float64).reshape(-1, 3)
        a = np.asarray(spray_axes, dtype=np.float64).reshape(-1, 3)
        if not self.levels:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        top = self.levels[-1]
        k = len(top["centers"])
        step = np.repeat(np.arange(len(c)), k)
        node = np.tile(np.arange(k), len(c))
        for li in range(len(self.levels) - 1, -1, -1):
            lv = self.levels[li]
            keep = _keep_fused(lv["centers"], lv["radii"], lv["axes"], lv["spread"], node, step, c, a,
                               float(half_angle_rad), float(max_distance_m))
            step, node = step[keep], node[keep]
            if li == 0:
                break
            owner, child = _ragged(lv["child_starts"][node], lv["child_counts"][node])
            step, node = step[owner], child
        return step.astype(np.int64), node.astype(np.int64)

    def leaf_points(self, step: np.ndarray, leaf: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Expand (step, leaf) pairs into (step (p,), point (p,)) pairs, in the same order."""
        owner, pos = _ragged(self.starts[leaf], self.counts[leaf])
        return step[owner], self.order[pos]

    def query(self, bell_positions, spray_axes, half_angle_rad: float, max_distance_m: float = math.inf
              ) -> tuple[np.ndarray, np.ndarray]:
        """(step (p,), point (p,)) candidate pairs for bell poses, ordered by step."""
        return self.leaf_points(*self.leaf_hits(bell_positions, spray_axes, half_angle_rad, max_distance_m))
