"""Bell speed of a pass painted at a given speed of the spray pattern over the surface.

With ``[plan] speed_reference = "surface"`` the centre of the spray pattern
(the pass point) moves over the surface at the nominal speed, so the film per
pass is the plane's: the bell, at the standoff along the normal, moves faster
than the pattern centre on a convex panel by ``(R + standoff) / R`` and slower on
a concave one.  Segment by segment that ratio is ``|bell step| / |surface
step|``, but the bell's steps carry the noise of the normals times the standoff
(a tilt of 0.5 degrees between neighbouring normals moves the bell 1.7 mm at
0.2 m), so the ratio jitters from one segment to the next, and at paint speed a
jitter of 10 % over 1.5 cm steps is a tangential acceleration of 5 m/s^2.  On the
focus plan (1.5 cm steps, 0.74 m/s nominal) the per-segment ratio gave tangential
bell accelerations of 5.6 m/s^2 at p90 and 26 m/s^2 at p99 over the sprayed
waypoints (``planning.trajectory_dynamics``), where the robots' rail allows 4; over a 5 cm
window (with the ``[plan]`` smoothing defaults of points and normals) 0.86 and 1.5 m/s^2
(``scripts/bench_plan_dynamics.py``).

``surface_speed_ratio`` therefore takes the ratio of the bell's and the
surface's path lengths within a Gaussian window along the pass (``sigma_m``; the
ratio of the smoothed lengths, not a smoothed ratio, so a long straight stretch
next to a short bend weighs by its length), and scales it so that the pass takes
exactly the time of its surface length at the nominal speed: the film of the
whole pass is the plane's, and within it the dwell follows the surface within
the window (at most a few centimetres, well inside the spray pattern).
``sigma_m = 0`` gives the per-segment ratio.

Example
-------
A pass over a cylinder of radius 0.5 m, the bell 0.2 m further out: the ratio is
(R + standoff) / R = 1.4 on every segment, however unevenly the points are spaced.

>>> import numpy as np
>>> th = np.sort(np.random.default_rng(0).uniform(0.0, 1.0, 40))
>>> P = 0.5 * np.c_[np.cos(th), np.sin(th), 0 * th]; B = P * 0.7 / 0.5
>>> r = surface_speed_ratio(P, B, 0.05)
>>> bool(np.allclose(r, 1.4))
True
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def surface_speed_ratio(surface_points, bell_points, sigma_m: float) -> np.ndarray:
    """(k-1,) bell speed over pattern-centre speed for each segment of a pass (module doc).

    Parameters
    ----------
    surface_points : (k, 3) pass points on the surface (the tool path's), metres
    bell_points : (k, 3) bell positions at those points, metres
    sigma_m : Gaussian window along the surface arc length, metres (>= 0; 0: per segment)

    Returns
    -------
    (k-1,) float ratios r with ``sum(|bell step| / r) == sum(|surface step|)`` (the pass's time at
    bell speed ``v0 r`` is its surface length over ``v0``); with ``sigma_m = 0`` the per-segment
    ``|bell step| / |surface step|``, 1 where a surface step has no length.
    """
    P = np.asarray(surface_points, float)
    B = np.asarray(bell_points, float)
    if P.ndim != 2 or P.shape[1] != 3 or B.shape != P.shape:
        raise InputError("surface_speed_ratio needs surface and bell points of the same shape (k, 3)")
    sigma = float(sigma_m)
    if not (np.isfinite(sigma) and sigma >= 0):
        raise InputError(f"speed smoothing must be >= 0 m, got {sigma_m!r}")
    ls = np.linalg.norm(np.diff(P, axis=0), axis=1)
    lb = np.linalg.norm(np.diff(B, axis=0), axis=1)
    r = np.ones(len(ls))
    if len(ls) == 0 or ls.sum() <= 0:
        return r
    if sigma == 0:
        ok = ls > 1e-12
        r[ok] = lb[ok] / ls[ok]
    else:
        s = np.concatenate([[0.0], np.cumsum(ls)])
        mid = 0.5 * (s[1:] + s[:-1])
        reach = 4.0 * sigma
        lo = np.searchsorted(mid, mid - reach, side="left")
        hi = np.searchsorted(mid, mid + reach, side="right")
        for i0 in range(0, len(mid), 256):
            i1 = min(i0 + 256, len(mid))
            j0, j1 = int(lo[i0:i1].min()), int(hi[i0:i1].max())
            d = mid[None, j0:j1] - mid[i0:i1, None]
            w = np.exp(-0.5 * (d / sigma) ** 2) * (np.abs(d) <= reach)
            den = w @ ls[j0:j1]
            r[i0:i1] = np.where(den > 1e-12, (w @ lb[j0:j1]) / np.maximum(den, 1e-300), 1.0)
        r = np.maximum(r, 1e-9)
        # the pass's time at the nominal surface speed: sum(lb / r) == sum(ls)
        t = float((lb / r).sum())
        if t > 0:
            r *= t / float(ls.sum())
    return r
