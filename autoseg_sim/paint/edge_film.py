"""The film next to a free edge in 1D: how far past the edge to paint, and with what flows.

Beyond a free edge of the paint target (a window opening, a wheel arch, a
panel end) no other pass paints, so a raster that stops at the edge leaves
about half the film there.  Collapsing the spray pattern across a straight
pass (``SprayProfile.line_integral_m2_s``, ``g(x)``) gives the film of a
raster of parallel passes in 1D, and from it the two figures a planner needs:

* **crossing** (``crossing_distance_m``): passes that cross the edge leave,
  averaged across the raster, the film ``F(L) = int_{-inf}^{L} g / int g``
  at the edge when they keep spraying ``L`` past it; the distance for a given
  share of the target film is a quantile of ``g``.  Default ring profile:
  7.3 cm for 90 %, 8.8 cm for 95 %.
* **along** (``along_offset_m``): a raster continued past an edge it runs
  along, its outermost pass ``o`` past the edge, leaves at the edge (the
  worst point of the strip) a share of the target that grows with ``o``;
  the offset for a given share is found by bisection.  Default ring
  profile and spacing 75.5 mm: 0.85 at 2.0 cm, 0.96 at 4 cm.

When a planner adds one pass ``o`` past an edge its raster runs along, the
outermost pass of the raster lies anywhere from on the edge to half a
spacing inside (``delta``).  ``along_flows`` gives, for each ``delta``, the
flows of the added pass and of the outermost pass (relative to the nominal
flow, within 0 .. 1; the other passes at 1) minimising the squared
deviation of the 1D film from the target over the pattern diameter next to
the edge (bounded least squares, ``scipy.optimize.lsq_linear``).

Example
-------
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> prof = SprayConfig().make_profile()
>>> round(crossing_distance_m(prof, 0.95), 3), round(along_offset_m(prof, 0.0755, 0.85), 3)
(0.088, 0.02)
>>> w = along_flows(prof, 0.0755, 0.02, [0.0, 0.0377])
>>> w.round(2).tolist()
[[0.77, 0.55], [0.99, 0.86]]
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError
from .spray_profiles import SprayProfile


def _collapse(profile: SprayProfile, samples: int = 4001) -> tuple[np.ndarray, np.ndarray]:
    R = float(profile.cutoff_radius_m)
    x = np.linspace(-R, R, samples)
    return x, np.asarray(profile.line_integral_m2_s(x), dtype=np.float64)


def crossing_distance_m(profile: SprayProfile, film_fraction: float) -> float:
    """Distance (m) past a free edge that passes crossing it must keep spraying for the film at the
    edge to reach ``film_fraction`` (0 .. 1) of the film away from it (module doc)."""
    if not 0.0 < film_fraction < 1.0:
        raise InputError(f"film_fraction must be in (0, 1), got {film_fraction!r}")
    x, g = _collapse(profile)
    G = np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(x))])
    G /= G[-1]
    return float(np.interp(film_fraction, G, x))


def raster_film(profile: SprayProfile, spacing_m: float, x_m, centres_m, flows=None) -> np.ndarray:
    """Film at ``x_m`` of passes at ``centres_m`` (1D, each with its relative flow, default 1),
    relative to the film of an endless raster at ``spacing_m``."""
    x = np.asarray(x_m, dtype=np.float64)
    c = np.asarray(centres_m, dtype=np.float64).reshape(-1)
    w = np.ones(len(c)) if flows is None else np.asarray(flows, dtype=np.float64).reshape(-1)
    # an endless raster lays int g / spacing everywhere
    xs, g = _collapse(profile)
    level = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(xs))) / float(spacing_m)
    f = np.zeros_like(x)
    for ci, wi in zip(c, w):
        f += wi * profile.line_integral_m2_s(x - ci)
    return f / level


def _inner_centres(profile: SprayProfile, spacing_m: float, delta_m: float) -> np.ndarray:
    n = int(np.ceil(3.0 * profile.cutoff_radius_m / spacing_m)) + 2
    return float(delta_m) + spacing_m * np.arange(n)


def along_offset_m(profile: SprayProfile, spacing_m: float, film_fraction: float) -> float:
    """Offset (m) past a free edge of the outermost pass of a raster continued past it for the film
    at the edge to reach ``film_fraction`` of the target (module doc; the edge at 0, the raster
    inside at ``-o + k x spacing``)."""
    if not 0.0 < film_fraction < 1.0:
        raise InputError(f"film_fraction must be in (0, 1), got {film_fraction!r}")
    if not spacing_m > 0:
        raise InputError(f"spacing must be > 0, got {spacing_m!r}")

    def edge(o: float) -> float:
        return float(raster_film(profile, spacing_m, [0.0], _inner_centres(profile, spacing_m, -o))[0])

    lo, hi = 0.0, float(spacing_m)
    if edge(lo) >= film_fraction:
        return 0.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if edge(mid) >= film_fraction else (mid, hi)
    return hi


def along_flows(profile: SprayProfile, spacing_m: float, offset_m: float, deltas_m) -> np.ndarray:
    """(q, 2) flows ``(added pass, outermost pass)`` for outermost passes ``deltas_m`` (q,) inside the
    edge and an added pass ``offset_m`` past it (module doc)."""
    from scipy.optimize import lsq_linear

    R = float(profile.cutoff_radius_m)
    x = np.linspace(0.0, 2.0 * R, 401)
    out = []
    for d in np.asarray(deltas_m, dtype=np.float64).reshape(-1):
        inner = _inner_centres(profile, spacing_m, d)
        fixed = raster_film(profile, spacing_m, x, inner[1:])
        A = np.stack([raster_film(profile, spacing_m, x, [-float(offset_m)]),
                      raster_film(profile, spacing_m, x, inner[:1])], axis=1)
        out.append(lsq_linear(A, 1.0 - fixed, bounds=(0.0, 1.0)).x)
    return np.array(out).reshape(-1, 2)
