"""Tool poses along a pass: the bell at the standoff along the surface normal, spraying at the surface.

Frame convention (``autoseg_sim.trajectory``): the tool frame's origin is
the bell cup and its z axis is the spray axis, pointing *at* the surface.
At a pass point ``p`` with unit surface normal ``n`` (pointing to the side
the bell is on):

* origin ``p + standoff_m * n`` (so the standoff is exact: the bell is
  ``standoff_m`` from ``p`` along the normal);
* ``z = -n``;
* ``y`` = the pass's *reference* tangent projected onto the plane normal to
  ``z`` (the tangent of the pass in its reference orientation, not its
  painting direction, so the tool does not spin half a turn about its axis
  between back-and-forth passes); ``x = y x z``.

Example
-------
>>> import numpy as np
>>> P = np.array([[0.0, 0, 0], [0.1, 0, 0]]); N = np.tile([0.0, 0, 1], (2, 1)); T = np.tile([1.0, 0, 0], (2, 1))
>>> W = tool_frames(P, N, T, standoff_m=0.2)
>>> W[0, :3, 3].tolist(), W[0, :3, 2].tolist()   # bell 0.2 m above, spraying down
([0.0, 0.0, 0.2], [-0.0, -0.0, -1.0])
>>> bool(np.allclose(np.linalg.det(W[:, :3, :3]), 1.0))
True
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def _unit(a: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(a, axis=-1, keepdims=True)
    return np.divide(a, n, out=np.zeros_like(a), where=n > 0)


def tool_frames(points, normals, tangents, standoff_m: float) -> np.ndarray:
    """``world_from_tool (k, 4, 4)`` for pass points.

    Parameters
    ----------
    points : (k, 3) surface points, metres
    normals : (k, 3) surface normals (normalised here), pointing to the bell's side
    tangents : (k, 3) reference tangents along the pass (any length; a tangent
        parallel to the normal falls back to the previous usable one, or to
        any direction perpendicular to the normal)
    standoff_m : bell-to-surface distance along the normal, metres (> 0)

    Returns
    -------
    (k, 4, 4) rigid transforms.
    """
    P = np.asarray(points, dtype=np.float64)
    N = np.asarray(normals, dtype=np.float64)
    T = np.asarray(tangents, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or N.shape != P.shape or T.shape != P.shape:
        raise InputError("tool_frames needs points, normals and tangents of the same shape (k, 3)")
    if not (standoff_m > 0 and np.isfinite(standoff_m)):
        raise InputError(f"standoff must be > 0 m, got {standoff_m!r}")
    N = _unit(N)
    if np.any(np.linalg.norm(N, axis=1) == 0):
        raise InputError("tool_frames: a surface normal is zero")
    z = -N
    y = T - np.einsum("ij,ij->i", T, z)[:, None] * z
    ly = np.linalg.norm(y, axis=1)
    bad = ly <= 1e-9 * np.maximum(np.linalg.norm(T, axis=1), 1e-300)
    if bad.any():
        good = np.flatnonzero(~bad)
        for i in np.flatnonzero(bad):
            if len(good):
                j = good[np.argmin(np.abs(good - i))]
                cand = y[j]
            else:
                cand = np.eye(3)[int(np.argmin(np.abs(z[i])))]
            cand = cand - (cand @ z[i]) * z[i]
            if np.linalg.norm(cand) <= 1e-12:
                cand = np.eye(3)[int(np.argmin(np.abs(z[i])))]
                cand = cand - (cand @ z[i]) * z[i]
            y[i] = cand
    y = _unit(y)
    x = np.cross(y, z)
    W = np.tile(np.eye(4), (len(P), 1, 1))
    W[:, :3, 0] = x
    W[:, :3, 1] = y
    W[:, :3, 2] = z
    W[:, :3, 3] = P + standoff_m * N
    return W


def smooth_pass(points, normals, sigma_m: float, closed: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Gaussian smoothing of a pass polyline and its normals along the arc length.

    Iso-lines traced on a mesh bend at every mesh edge (the facets' dihedral angles: a few degrees
    at most points, over ten at some), and a robot following them at paint speed must slow down at
    each kink (joint accelerations), which is what thickens the film.  Points and normals are
    averaged with the same Gaussian weights over the arc length (points within 4 sigma); closed
    polylines wrap around.  On open ones the average is a local *linear* fit (Gaussian-weighted
    least squares of a straight line in the arc length, its value at the point): in the interior,
    where the neighbours lie evenly on both sides, that is the plain weighted average; within
    4 sigma of an end, where they lie on one side, it follows the trend instead of lagging it, so a
    straight pass stays straight, the spray axis follows the surface normal to the end (within
    about k sigma^2 dk/ds, second order; an end that is held or reflected lags it by about
    0.8 k sigma, k the normal curvature along the pass: 7 degrees at k = 2 1/m, sigma 8 cm), and a
    hook in the last points (iso-lines clipped at a cell border turn by 30-60 degrees in their last
    two or three 1.5 cm steps on focus) is straightened rather than pinned.  The spray axis keeps
    turning up to the pass end, where the overshoot keeps the end orientation: the robots' time
    scaling takes that stop on the overshoot, which is not held (``sim.time_scaling``).  On a
    surface of normal curvature k the smoothed points lie about k sigma^2 / 2 inside the surface
    (0.4 mm at k = 2 1/m, sigma 2 cm).

    Parameters
    ----------
    points : (k, 3) float64, metres;  normals : (k, 3) unit normals
    sigma_m : metres (>= 0; 0 returns copies of the inputs)
    closed : the polyline is a loop (its last point joins its first)

    Returns
    -------
    (points (k, 3), normals (k, 3) unit): new arrays; the inputs are not modified.

    Example
    -------
    >>> s = np.linspace(0.0, 1.0, 101)
    >>> zig = np.c_[s, 0.002 * (-1.0) ** np.arange(101), np.zeros(101)]  # 2 mm zig-zag
    >>> P, N = smooth_pass(zig, np.tile([0.0, 0, 1], (101, 1)), 0.02)
    >>> bool(np.abs(P[10:-10, 1]).max() < 1e-4), bool(np.abs(P[:, 0] - s).max() < 1e-9)
    (True, True)
    >>> line = np.c_[s, 0.5 * s, np.zeros(101)]                               # straight: kept
    >>> bool(np.allclose(smooth_pass(line, np.tile([0.0, 0, 1], (101, 1)), 0.05)[0], line))
    True
    """
    P = np.array(points, dtype=np.float64)
    N = np.array(normals, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or N.shape != P.shape:
        raise InputError("smooth_pass needs points and normals of the same shape (k, 3)")
    sigma = float(sigma_m)
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"pass smoothing must be >= 0 m, got {sigma_m!r}")
    k = len(P)
    if sigma == 0 or k < 3:
        return P, _unit(N)
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    reach = 4.0 * sigma
    if closed:
        total = s[-1] + float(np.linalg.norm(P[0] - P[-1]))
        if total <= 0:
            return P, _unit(N)
        reps = int(np.ceil(reach / total))
        shifts = np.arange(-reps, reps + 1)
        S = np.concatenate([s + m * total for m in shifts])
        PP = np.tile(P, (len(shifts), 1))
        NN = np.tile(N, (len(shifts), 1))
    else:
        S, PP, NN = s, P, N
    lo = np.searchsorted(S, s - reach, side="left")
    hi = np.searchsorted(S, s + reach, side="right")
    outP = np.empty_like(P)
    outN = np.empty_like(N)
    for i0 in range(0, k, 256):
        i1 = min(i0 + 256, k)
        j0, j1 = int(lo[i0:i1].min()), int(hi[i0:i1].max())
        d = S[None, j0:j1] - s[i0:i1, None]
        w = np.exp(-0.5 * (d / sigma) ** 2) * (np.abs(d) <= reach)
        if not closed:  # local linear fit: weights w (S2 - d S1) / (S0 S2 - S1^2)
            S0, S1, S2 = w.sum(axis=1), (w * d).sum(axis=1), (w * d * d).sum(axis=1)
            det = S0 * S2 - S1 * S1
            ok = det > 1e-12 * np.maximum(S0 * S2, 1e-300)
            lw = w * (S2[:, None] - d * S1[:, None]) / np.where(ok, det, 1.0)[:, None]
            w = np.where(ok[:, None], lw, w / S0[:, None])
        else:
            w /= w.sum(axis=1, keepdims=True)
        outP[i0:i1] = w @ PP[j0:j1]
        outN[i0:i1] = w @ NN[j0:j1]
    bad = np.linalg.norm(outN, axis=1) < 1e-9
    outN[bad] = N[bad]
    return outP, _unit(outN)


def pass_tool_frames(points, normals, reference_tangents, closed: bool, standoff_m: float,
                     smoothing_m: float = 0.0, axis_smoothing_m: float | None = None
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The bell poses along a pass, as the linking paints it: the pass points smoothed along its arc
    length (``smooth_pass``, ``smoothing_m``), the normals, which give the spray axis and the bell's
    offset from the surface, with ``axis_smoothing_m`` (default: ``smoothing_m``), then
    ``tool_frames`` at the standoff with the reference tangents (central differences of the
    smoothed points when ``reference_tangents`` is None).

    The normals take the longer smoothing because the standoff amplifies their noise: a normal
    that tilts by 0.5 degrees from one pass point to the next moves the bell 1.7 mm sideways
    (0.2 m standoff), a kink of 6.7 degrees in a 1.5 cm segment.  On the focus plan (1.5 cm point
    steps, 0.2 m standoff, bell speeds over a 5 cm ``surface_speed`` window) the spray axis's
    angular acceleration at p99 over the sprayed waypoints is 95 rad/s^2 with points and normals
    at 2 cm and 10 rad/s^2 with the normals at 12 cm (the ``[plan]`` defaults), the bell's normal
    acceleration 12.8 and 7.3 m/s^2 (``planning.trajectory_dynamics``,
    ``scripts/bench_plan_dynamics.py``).  Smoothing the points further (6 cm) lowered the latter to
    4.5 m/s^2 but, on the robots, thickened single spots of the sphere_cap regression case (cv 0.068
    with points at 2 cm, 0.124 at 6 cm, 0.133 at 3 cm, normals at 12 cm each time).  The
    axis still passes through the smoothed pass point (the bell is at ``P + standoff N``), so the
    centre of the spray pattern stays on the pass; what the longer smoothing changes is the spray
    angle, by a second-order error (``smooth_pass``: sigma^2 / 2 times the part of the normal's
    second derivative along the pass that is normal to it; on a sphere of radius R, sigma^2 k_g / 2R
    for a pass of geodesic curvature k_g, 0.4 degrees at R = 1 m, k_g = 1 1/m, sigma 12 cm).

    Returns ``(smoothed points (k, 3), smoothed unit normals (k, 3), world_from_tool (k, 4, 4))``; one pose
    per pass point.

    Example
    -------
    >>> P = np.c_[np.linspace(0.0, 1.0, 11), np.zeros(11), np.zeros(11)]
    >>> S, N, W = pass_tool_frames(P, np.tile([0.0, 0, 1], (11, 1)), None, False, 0.2, 0.02)
    >>> W.shape, bool(np.allclose(W[:, 2, 3], 0.2))
    ((11, 4, 4), True)
    >>> bend = np.c_[np.zeros(11), np.sin(np.linspace(0, 1, 11)), np.cos(np.linspace(0, 1, 11))]  # normals
    >>> _, N2, W2 = pass_tool_frames(P, bend, None, False, 0.2, 0.02, axis_smoothing_m=0.08)
    >>> bool(np.allclose(W2[:, :3, 3], P + 0.2 * N2)), bool(np.allclose(N2, smooth_pass(P, bend, 0.08)[1]))
    (True, True)
    """
    P, N = smooth_pass(points, normals, smoothing_m, closed)
    if axis_smoothing_m is not None and axis_smoothing_m != smoothing_m:
        N = smooth_pass(points, normals, axis_smoothing_m, closed)[1]
    T = reference_tangents if reference_tangents is not None else np.gradient(P, axis=0)
    return P, N, tool_frames(P, N, T, standoff_m)
