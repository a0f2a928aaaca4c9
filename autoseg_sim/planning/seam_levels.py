"""Pass levels that continue a neighbouring cell's passes across the seam between them.

Each path cell lays its passes at the level sets of its own distance ``d``
from its start curve; centred over the cell (``offset_passes.centred_levels``)
the outermost pass sits anywhere from 0 to half a spacing inside the cell's
border.  Where two cells meet along a seam that both run along (the seam is
a level set of both distances: two topological cells cut from one height
function, as below and beside a window opening), the two outermost passes
are then anywhere from 0 to a full spacing apart, and the strip between them
gets up to twice the target film or a gap the film-speed optimisation
cannot close (it changes the speed *along* passes, not their place).  On
``extruded_hole`` (four cells around a window) the passes of the cell above
the opening sat 1.7 cm from those of the cell beside it, and the seam bands
came out at 2.5-4 % RMS deviation against 0.4 % inside a single raster cell.

The fix is the one a painter makes: the cell planned second places its
outermost pass so that, across the seam, it continues the first cell's at
exactly one spacing (``seam_pins``), the rest of its passes evenly spaced at
most one spacing apart up to half a spacing inside its other side
(``pinned_levels``), and its gap filling counts the first cell's passes near
the seam as covering (the strip between the seam and its own outermost band
is theirs).  Passes of the
neighbour count only where they run along the seam (their tangent within
``ALONG_DEG`` of the seam's, the seam point beside the pass, not past its
end); a seam crossed by the neighbour's passes, or met at an angle, pins
nothing.

``PlannedPasses`` holds the regular (not fill) passes of the cells planned
so far, each with a group (the path stage: the geometric cell) so that only
passes of the same group pin.

The option is off by default (``[path] align_seams``): on the ideal
trajectory it lowers the film's cv on ``extruded_hole`` from 0.022 to 0.017
(cycle 98.8 -> 86.4 s) and on ``focus`` from 0.019 to 0.018 (cycle 658 ->
688 s), but the robot replay holds the plans it makes worse: ``focus`` at
0.04 with the robots cv 0.024 -> 0.035 (the free-edge band 0.032 -> 0.085).

Example
-------
>>> import numpy as np
>>> pinned_levels(0.0, 0.5, 0.1, lo_pin=0.06).round(4).tolist()   # the far side half a spacing inside
[0.06, 0.1575, 0.255, 0.3525, 0.45]
>>> pinned_levels(0.0, 0.5, 0.1, lo_pin=0.06, hi_pin=0.46).round(3).tolist()
[0.06, 0.16, 0.26, 0.36, 0.46]
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import InputError

#: a neighbour's pass runs along the seam where its tangent is within this many degrees of the seam's
ALONG_DEG = 15.0
#: the seam runs along a level set of the cell's distance where |d d / d s| along it is below this
ISOLINE_SLOPE = 0.25
#: seam points whose pins disagree by more than this share of a spacing (inter-quartile range) pin
#: nothing: the two cells' passes are not parallel along that seam
PIN_SPREAD = 0.2
#: a side is pinned only by at least this length of seam, in spacings
MIN_PIN_LENGTH = 2.0


class PlannedPasses:
    """The regular passes of the cells planned so far: points, unit tangents and whether a point is
    an end of its pass (``add``), and the distance of query points to them (``foot``)."""

    def __init__(self):
        self._pts: list[np.ndarray] = []
        self._tan: list[np.ndarray] = []
        self._end: list[np.ndarray] = []
        self._grp: list[np.ndarray] = []
        self._tree = None
        self._cat = None

    def __len__(self) -> int:
        return int(sum(len(p) for p in self._pts))

    def add(self, passes, group: int = 0) -> None:
        """Add passes (``offset_passes.Pass``) of one ``group`` (the surface region they belong to, for
        ``foot``); fill passes and passes of under two points are skipped."""
        for p in passes:
            if getattr(p, "fill", False) or len(p.points) < 2:
                continue
            P = np.asarray(p.points, dtype=np.float64)
            t = np.gradient(P, axis=0)
            t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
            end = np.zeros(len(P), dtype=bool)
            if not p.closed:
                end[[0, -1]] = True
            self._pts.append(P)
            self._tan.append(t)
            self._end.append(end)
            self._grp.append(np.full(len(P), int(group), np.int64))
        self._tree = None

    def foot(self, points: np.ndarray, tangents: np.ndarray, max_distance: float,
             group: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """For (k, 3) points with (k, 3) unit tangents (of the seam there): the distance to the nearest
        planned pass (inf beyond ``max_distance`` or with nothing planned) and whether that pass runs
        along the tangent (within ``ALONG_DEG``) with the point beside it, not past one of its ends,
        and (with ``group``) belongs to that group."""
        from scipy.spatial import cKDTree

        Q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        Tq = np.asarray(tangents, dtype=np.float64).reshape(-1, 3)
        dist = np.full(len(Q), np.inf)
        along = np.zeros(len(Q), dtype=bool)
        if not self._pts or len(Q) == 0:
            return dist, along
        self._build()
        P, T, E, G = self._cat
        d, j = self._tree.query(Q, distance_upper_bound=max_distance)
        ok = np.isfinite(d)
        jj = j[ok]
        u = Q[ok] - P[jj]
        nu = np.linalg.norm(u, axis=1)
        # the distance to the pass's polyline (not its points): the component across its tangent
        c = np.abs(np.einsum("ij,ij->i", u, T[jj])) / np.maximum(nu, 1e-300)
        dist[ok] = nu * np.sqrt(np.clip(1.0 - c ** 2, 0.0, 1.0))
        parallel = np.abs(np.einsum("ij,ij->i", Tq[ok], T[jj])) >= math.cos(math.radians(ALONG_DEG))
        along[ok] = parallel & ~E[jj] & ((G[jj] == group) if group is not None else True)
        return dist, along

    def _build(self) -> None:
        from scipy.spatial import cKDTree

        if self._tree is None:
            self._cat = (np.concatenate(self._pts), np.concatenate(self._tan), np.concatenate(self._end),
                         np.concatenate(self._grp))
            self._tree = cKDTree(self._cat[0])

    def near_along(self, points: np.ndarray, tangents: np.ndarray, radius: float,
                   group: int | None = None) -> np.ndarray:
        """(k, 3) the planned pass points within ``radius`` of one of ``points`` (n, 3) whose pass runs
        along that point's unit tangent (``tangents`` (n, 3), within ``ALONG_DEG``), not at its end, and
        (with ``group``) belongs to that group: the neighbour passes whose bands lie along a border,
        not the ends of passes crossing it."""
        from scipy.spatial import cKDTree

        Q = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        Tq = np.asarray(tangents, dtype=np.float64).reshape(-1, 3)
        if not self._pts or len(Q) == 0:
            return np.zeros((0, 3))
        self._build()
        P, T, E, G = self._cat
        hit = np.unique(np.fromiter((j for h in self._tree.query_ball_point(Q, float(radius)) for j in h),
                                    dtype=np.int64))
        if len(hit) == 0:
            return np.zeros((0, 3))
        _, near = cKDTree(Q).query(P[hit])
        parallel = np.abs(np.einsum("ij,ij->i", T[hit], Tq[near])) >= math.cos(math.radians(ALONG_DEG))
        keep = parallel & ~E[hit] & ((G[hit] == group) if group is not None else True)
        return P[hit[keep]]


def border_tangents(vertices: np.ndarray, boundary_edges: np.ndarray) -> np.ndarray:
    """(n, 3) unit tangents of the border at its vertices (the mean of the directed border edges
    meeting there; zero off the border)."""
    V = np.asarray(vertices, dtype=np.float64)
    E = np.asarray(boundary_edges, dtype=np.int64).reshape(-1, 2)
    tan = np.zeros((len(V), 3))
    if len(E):
        e = V[E[:, 1]] - V[E[:, 0]]
        e /= np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-300)
        np.add.at(tan, E[:, 0], e)
        np.add.at(tan, E[:, 1], e)
    n = np.linalg.norm(tan, axis=1)
    ok = n > 1e-9
    tan[ok] /= n[ok][:, None]
    return tan


def pinned_levels(lo: float, hi: float, spacing: float, *, lo_pin: float | None = None,
                  hi_pin: float | None = None) -> np.ndarray:
    """Pass levels over ``[lo, hi]`` whose outermost pass on a pinned side takes the pinned level.

    lo_pin, hi_pin : the level the outermost pass on that side must take (None: a free side, whose
    outermost pass lies half a spacing inside it, so the cell's own bands reach it).  Between the two
    outermost levels the levels are evenly spaced at most ``spacing`` apart (the fewest that are).

    Returns the increasing levels (at least one).  With neither side pinned: ``centred_levels``.
    """
    from .offset_passes import centred_levels

    s = float(spacing)
    if not s > 0:
        raise InputError(f"pass spacing must be > 0, got {spacing!r}")
    lo, hi = (float(lo), float(hi)) if lo <= hi else (float(hi), float(lo))
    if lo_pin is None and hi_pin is None:
        return centred_levels(lo, hi, s)
    a = float(lo_pin) if lo_pin is not None else min(lo + 0.5 * s, float(hi_pin))
    b = float(hi_pin) if hi_pin is not None else max(hi - 0.5 * s, float(lo_pin))
    if b - a <= 1e-9 * s:
        return np.array([0.5 * (a + b)])
    m = max(int(math.ceil((b - a) / s - 1e-9)), 1)
    return np.linspace(a, b, m + 1)


def isoline_seam_vertices(vertices: np.ndarray, boundary_edges: np.ndarray,
                          d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The border vertices along which ``d`` changes by less than ``ISOLINE_SLOPE`` per metre (the
    border runs along the passes): ((n,) bool, (n, 3) unit border tangents, zero elsewhere).

    vertices (n, 3); boundary_edges (b, 2) directed border edges; d (n,) the cell's distance.
    """
    V = np.asarray(vertices, dtype=np.float64)
    E = np.asarray(boundary_edges, dtype=np.int64).reshape(-1, 2)
    out = np.zeros(len(V), dtype=bool)
    tan = np.zeros((len(V), 3))
    if len(E) == 0:
        return out, tan
    e = V[E[:, 1]] - V[E[:, 0]]
    ln = np.linalg.norm(e, axis=1)
    flat = (np.abs(d[E[:, 1]] - d[E[:, 0]]) <= ISOLINE_SLOPE * ln) & (ln > 0)
    good = E[flat]
    u = e[flat] / ln[flat][:, None]
    np.add.at(tan, good[:, 0], u)
    np.add.at(tan, good[:, 1], u)
    out[good.ravel()] = True
    nt = np.linalg.norm(tan, axis=1)
    out &= nt > 1e-9
    tan[out] /= nt[out][:, None]
    return out, tan


def seam_pins(vertices: np.ndarray, d: np.ndarray, seam_along: np.ndarray, seam_tangents: np.ndarray,
              planned: PlannedPasses, spacing: float, edge_length_m: float,
              group: int | None = None) -> tuple[float | None, float | None]:
    """(lo_pin, hi_pin): the levels at which the cell's outermost passes continue the planned
    neighbours' passes at one spacing across the seams (module doc), or None for a side no
    neighbour pins.

    vertices (n, 3) and d (n,) of the piece; seam_along (n,) bool and seam_tangents (n, 3) from
    ``isoline_seam_vertices``;
    edge_length_m : the mean boundary edge length (the seam length a vertex stands for); group : only
    the planned passes of that group pin (``PlannedPasses.add``).
    """
    s = float(spacing)
    idx = np.flatnonzero(seam_along)
    if len(idx) == 0 or len(planned) == 0:
        return None, None
    delta, along = planned.foot(np.asarray(vertices)[idx], np.asarray(seam_tangents)[idx], s, group)
    ok = along & (delta < s)
    mid = 0.5 * (float(d.min()) + float(d.max()))
    pins: list[float | None] = []
    for side in (-1, 1):
        sel = ok & ((d[idx] < mid) if side < 0 else (d[idx] >= mid))
        if sel.sum() * edge_length_m < MIN_PIN_LENGTH * s or sel.sum() < 3:
            pins.append(None)
            continue
        # lo side: the pass one spacing past the neighbour's lies (s - delta) inside the seam
        want = d[idx][sel] - side * (s - delta[sel])
        q1, q2, q3 = np.percentile(want, [25, 50, 75])
        pins.append(float(q2) if (q3 - q1) <= PIN_SPREAD * s else None)
    lo_pin, hi_pin = pins
    lo, hi = float(d.min()), float(d.max())
    if lo_pin is not None and not lo < lo_pin < hi:
        lo_pin = None
    if hi_pin is not None and not lo < hi_pin < hi:
        hi_pin = None
    if lo_pin is not None and hi_pin is not None and hi_pin - lo_pin < 0.5 * s:
        lo_pin = hi_pin = None  # too narrow to honour both: the centred levels
    return lo_pin, hi_pin
