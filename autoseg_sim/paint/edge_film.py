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

One offset for every ``delta`` does not keep the strip in spec: with the
default ring profile, spacing 75.5 mm and the added pass 2.7 cm past the
edge (``along_offset_m`` for 90 % of the target with the raster continued
at full flow), the fitted flows leave the worst point of the strip (the
edge itself) 9 to 16 % under the target for an outermost pass 0 to 4.5 cm
inside (``strip_deviation``).  ``along_placement`` gives, for each
``delta``, the smallest offset (about the least paint past the edge) at
which the fitted flows keep the 1D film within ``max_deviation`` of the
target over the strip: for 9 %, 4.75 cm for a pass on the edge down to
2.75 cm for one 0.6 spacing inside, and 8 % more paint past the edge than
the single 2.7 cm offset (7.4 against 6.8 cm of target film per metre of
edge, averaged over ``delta``).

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


def strip_deviation(profile: SprayProfile, spacing_m: float, offset_m: float, delta_m: float, flows) -> float:
    """Worst ``|film - 1|`` (a fraction of the target) of the 1D film over the pattern diameter next
    to a free edge, with the raster's outermost pass ``delta_m`` inside it, a pass added ``offset_m``
    past it and ``flows`` (2,) (added pass, outermost pass; the other passes at 1)."""
    R = float(profile.cutoff_radius_m)
    x = np.linspace(0.0, 2.0 * R, 401)
    inner = _inner_centres(profile, spacing_m, delta_m)
    w = np.asarray(flows, dtype=np.float64).reshape(2)
    f = raster_film(profile, spacing_m, x, np.r_[-float(offset_m), inner], np.r_[w, np.ones(len(inner) - 1)])
    return float(np.max(np.abs(f - 1.0)))


def _box_lsq2(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """argmin |A w - b|^2 over w in [0, 1]^2 (A (k, 2)), exactly: the free optimum if inside the box,
    else the best of the optima on its four sides."""
    G, h = A.T @ A, A.T @ b
    cands = []
    try:
        cands.append(np.linalg.solve(G, h))
    except np.linalg.LinAlgError:
        pass
    for i in (0, 1):
        j = 1 - i
        for v in (0.0, 1.0):
            w = np.zeros(2)
            w[i] = v
            w[j] = np.clip((h[j] - G[j, i] * v) / G[j, j], 0.0, 1.0) if G[j, j] > 0 else 0.0
            cands.append(w)
    ok = [w for w in cands if np.all((w >= -1e-12) & (w <= 1 + 1e-12))]
    return min(ok, key=lambda w: float(np.sum((A @ w - b) ** 2)))


def along_placement(profile: SprayProfile, spacing_m: float, deltas_m, max_deviation: float,
                    step_m: float = 0.0025) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where to put the pass added past a free edge a raster runs along, and its flows.

    For each distance ``deltas_m`` (q,) of the raster's outermost pass inside the edge (m), the
    smallest offset past the edge, on a grid ``step_m`` apart up to one spacing, at which the fitted
    flows (those of ``along_flows``) keep the 1D film within ``max_deviation`` (a fraction of the
    target) over the pattern diameter next to the edge; where no offset does, the one with the
    smallest worst deviation.  Returns ``(offsets (q,) m, flows (q, 2) (added pass, outermost pass),
    worst deviation (q,))``.

    Example
    -------
    >>> from autoseg_sim.paint.spray_profiles import SprayConfig
    >>> o, w, dev = along_placement(SprayConfig().make_profile(), 0.0755, [0.0, 0.0377], 0.09)
    >>> o.round(4).tolist(), bool(np.all(dev <= 0.09))
    ([0.0475, 0.03], True)
    """
    if not 0.0 < max_deviation < 1.0:
        raise InputError(f"max_deviation must be in (0, 1), got {max_deviation!r}")
    if not spacing_m > 0:
        raise InputError(f"spacing must be > 0, got {spacing_m!r}")
    R = float(profile.cutoff_radius_m)
    x = np.linspace(0.0, 2.0 * R, 401)
    grid = np.arange(1, int(np.floor(float(spacing_m) / step_m + 1e-9)) + 1) * float(step_m)
    # the collapsed profile once, shifted by interpolation (raster_film evaluates it per pass)
    xs, g = _collapse(profile)
    level = float(np.sum(0.5 * (g[1:] + g[:-1]) * np.diff(xs))) / float(spacing_m)

    def film(centres) -> np.ndarray:
        c = np.asarray(centres, dtype=np.float64).reshape(-1, 1)
        return np.interp(x[None, :] - c, xs, g, left=0.0, right=0.0).sum(axis=0) / level

    copies = [film([-o]) for o in grid]
    d_in = np.asarray(deltas_m, dtype=np.float64).reshape(-1)
    offs, flows, devs = np.zeros(len(d_in)), np.zeros((len(d_in), 2)), np.zeros(len(d_in))
    for k, d in enumerate(d_in):
        inner = _inner_centres(profile, spacing_m, d)
        fixed = film(inner[1:])
        outer = film(inner[:1])
        best = None
        for o, copy in zip(grid, copies):
            A = np.stack([copy, outer], axis=1)
            w = _box_lsq2(A, 1.0 - fixed)
            dev = float(np.max(np.abs(A @ w + fixed - 1.0)))
            if best is None or dev < best[0] or dev <= max_deviation:
                best = (dev, o, w)
            if dev <= max_deviation:
                break
        devs[k], offs[k], flows[k] = best
    return offs, flows, devs
