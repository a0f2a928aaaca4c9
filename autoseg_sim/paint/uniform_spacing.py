"""Pass spacing and speed that make a uniform film on a plane.

Parallel straight passes at spacing ``s`` and speed ``v`` over a plane at
the reference standoff leave the periodic film

    T(x) = (1 / v) sum_k g(x - k s),      g(x) = int q(sqrt(x^2 + y^2)) dy

(the *1D collapse* ``g`` of the profile, ``SprayProfile.line_integral_m2_s``).
Its mean over a period is ``int g / (v s) = flux / (v s)`` whatever the
profile, and its coefficient of variation ``CV(s) = std / mean`` over one
period depends on the spacing only.

``uniform_spacing`` scans ``CV(s)`` over the search range
``[min_spacing_fraction, max_spacing_fraction] x pattern radius`` (default
0.2 to 2.0 pattern radii: closer passes only add cycle time, passes further
apart than the pattern diameter leave bare stripes).  The CV is not monotone
(overlap ripples and the truncated edge of the profile make local minima),
and for bell-shaped profiles it keeps falling towards small spacings, so
every spacing whose CV is within ``cv_slack`` (absolute, default 0.005 =
half a percentage point) of the minimum over the range counts as optimal and
the *widest* of them is returned: the fewest passes, the shortest cycle,
for a film as uniform as the profile allows to within the slack.  With
``cv_slack = 0`` the plain argmin is returned.

The speed then follows from the target mean thickness:
``v = flux / (s x target)``.  It must lie in the realistic TCP speed range
(0.6-1.5 m/s for robot bells, from the bell makers' data); if it does not, the result says so
(``feasible = False`` and a ``message``) and keeps the unclamped speed, so
a caller can change the flow rate or the target instead.

Example
-------
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> u = uniform_spacing(SprayConfig(), 45.0)
>>> u.cv < 0.01, u.feasible
(True, True)
>>> abs(SprayConfig().flux_m3_s / (u.speed_m_s * u.spacing_m) * 1e6 - 45.0) < 1e-9
True
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..errors import InputError
from .spray_profiles import SprayConfig, SprayProfile

#: Realistic robot TCP speed range for bells, m/s (the bell makers' data).
TCP_SPEED_RANGE_M_S = (0.6, 1.5)


@dataclass(frozen=True)
class UniformSpacing:
    """The spacing, speed and film uniformity of parallel passes on a plane.

    spacing_m : pass spacing, m
    speed_m_s : TCP speed giving the target mean thickness at that spacing (not clamped), m/s
    cv : coefficient of variation of the film over one period at ``spacing_m``
    cv_min : smallest CV over the search range
    ripple_fraction : (max - min) / mean of the film over one period
    target_thickness_um : requested mean dry film, um
    feasible : ``speed_m_s`` lies in ``speed_range_m_s``
    message : empty when feasible, else why not and what would fix it
    spacing_range_m : searched spacings (min, max), m
    speed_range_m_s : accepted speeds (min, max), m/s
    profile : profile family name
    """

    spacing_m: float
    speed_m_s: float
    cv: float
    cv_min: float
    ripple_fraction: float
    target_thickness_um: float
    feasible: bool
    message: str
    spacing_range_m: tuple[float, float]
    speed_range_m_s: tuple[float, float]
    profile: str

    def to_dict(self) -> dict:
        return asdict(self)


def collapse_table(profile: SprayProfile, samples: int = 4097) -> tuple[np.ndarray, np.ndarray]:
    """Tabulated 1D collapse ``g(|x|)`` on ``[0, cutoff]``: (x (k,) m, g (k,) m^2/s)."""
    x = np.linspace(0.0, profile.cutoff_radius_m, samples)
    return x, profile.line_integral_m2_s(x)


def periodic_film(profile: SprayProfile, spacing_m, speed_m_s: float = 1.0, samples: int = 256,
                  table: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """Film of infinitely many parallel passes over one period, dry film in metres.

    Parameters
    ----------
    profile : the spray profile
    spacing_m : float or (k,) array of pass spacings, m
    speed_m_s : TCP speed, m/s
    samples : points per period (midpoints of ``samples`` equal bins)

    Returns
    -------
    (k, samples) film thickness in metres at ``x = (i + 1/2) s / samples``.

    Example
    -------
    >>> from autoseg_sim.paint.spray_profiles import SprayConfig
    >>> p = SprayConfig(profile="gaussian").make_profile()
    >>> T = periodic_film(p, 0.05)
    >>> bool(abs(T.mean() * 0.05 / p.flux_m3_s - 1) < 1e-6)
    True
    """
    s = np.atleast_1d(np.asarray(spacing_m, dtype=np.float64))
    if np.any(~np.isfinite(s)) or np.any(s <= 0):
        raise InputError("pass spacing must be > 0")
    xt, gt = table if table is not None else collapse_table(profile)
    R = profile.cutoff_radius_m
    frac = (np.arange(samples) + 0.5) / samples
    out = np.zeros((len(s), samples))
    K = int(math.ceil(R / s.min())) + 1
    for k in range(-K, K + 1):
        d = np.abs(frac[None, :] * s[:, None] - k * s[:, None])
        out += np.interp(d, xt, gt, right=0.0)
    return out / speed_m_s


def film_cv(profile: SprayProfile, spacing_m, samples: int = 256, table=None) -> np.ndarray:
    """Coefficient of variation of the periodic film at each spacing (dimensionless)."""
    T = periodic_film(profile, spacing_m, 1.0, samples, table)
    return T.std(axis=1) / T.mean(axis=1)


def uniform_spacing(
    spray_config: SprayConfig,
    target_thickness_um: float,
    *,
    min_spacing_fraction: float = 0.2,
    max_spacing_fraction: float = 2.0,
    cv_slack: float = 0.005,
    speed_range_m_s: tuple[float, float] = TCP_SPEED_RANGE_M_S,
    grid: int = 361,
) -> UniformSpacing:
    """The pass spacing minimising the film CV on a plane, and the speed giving the target mean.

    Parameters
    ----------
    spray_config : the ``[spray]`` configuration (profile, flux, pattern radius)
    target_thickness_um : requested mean dry film thickness, um (> 0)
    min_spacing_fraction, max_spacing_fraction : search range in pattern radii (default 0.2-2.0)
    cv_slack : spacings with CV <= min CV + slack count as optimal; the widest is returned
    speed_range_m_s : realistic TCP speeds (default 0.6-1.5 m/s, the bell makers' data)
    grid : number of spacings scanned before the boundary is refined by bisection

    Returns
    -------
    UniformSpacing (``feasible`` False with a message when the speed falls outside the range).
    """
    if not isinstance(spray_config, SprayConfig):
        raise InputError("uniform_spacing needs a SprayConfig")
    t = float(target_thickness_um)
    if not (math.isfinite(t) and t > 0):
        raise InputError(f"target thickness must be > 0 um, got {target_thickness_um!r}")
    if not (0 < min_spacing_fraction < max_spacing_fraction):
        raise InputError("spacing search range must satisfy 0 < min < max")
    if not (cv_slack >= 0 and math.isfinite(cv_slack)):
        raise InputError("cv_slack must be >= 0")
    lo_v, hi_v = (float(v) for v in speed_range_m_s)
    if not (0 < lo_v <= hi_v):
        raise InputError("speed range must satisfy 0 < min <= max")
    profile = spray_config.make_profile()
    R = spray_config.pattern_radius_m
    table = collapse_table(profile)
    S = np.linspace(min_spacing_fraction * R, max_spacing_fraction * R, int(grid))
    cv = film_cv(profile, S, table=table)

    def cv_at(s: float) -> float:
        return float(film_cv(profile, s, table=table)[0])

    # the smallest CV: best grid spacing, refined between its neighbours
    j = int(np.argmin(cv))
    res = minimize_scalar(cv_at, bounds=(S[max(j - 1, 0)], S[min(j + 1, len(S) - 1)]), method="bounded",
                          options={"xatol": 1e-7 * R})
    s_min, cv_min = (float(res.x), float(res.fun)) if res.fun < cv[j] else (float(S[j]), float(cv[j]))
    limit = cv_min + cv_slack
    s_best = s_min
    if cv_slack > 0:
        i = int(np.flatnonzero(cv <= limit).max())  # the grid minimum itself qualifies
        s_best = max(float(S[i]), s_min)
        if i + 1 < len(S) and S[i] >= s_min:
            a, b = S[i], S[i + 1]  # cv(a) <= limit < cv(b): bisect the crossing
            for _ in range(40):
                m = 0.5 * (a + b)
                if cv_at(m) <= limit:
                    a = m
                else:
                    b = m
            s_best = float(a)
    T = periodic_film(profile, s_best, 1.0, 256, table)[0]
    cv_best = float(T.std() / T.mean())
    ripple = float((T.max() - T.min()) / T.mean())
    speed = spray_config.flux_m3_s / (s_best * t * 1e-6)
    feasible = lo_v <= speed <= hi_v
    message = ""
    if not feasible:
        side = "below" if speed < lo_v else "above"
        bound = lo_v if speed < lo_v else hi_v
        flow = spray_config.flow_rate_cm3_min * bound / speed
        message = (f"a {t:g} um film at spacing {s_best * 1000:.1f} mm needs {speed:.3f} m/s, {side} the "
                   f"TCP range {lo_v:g}-{hi_v:g} m/s; a flow rate of {flow:.0f} cm^3/min would give "
                   f"{bound:g} m/s")
    return UniformSpacing(
        spacing_m=s_best, speed_m_s=float(speed), cv=cv_best, cv_min=min(cv_min, cv_best),
        ripple_fraction=ripple, target_thickness_um=t, feasible=bool(feasible), message=message,
        spacing_range_m=(float(S[0]), float(S[-1])), speed_range_m_s=(lo_v, hi_v), profile=profile.name,
    )
