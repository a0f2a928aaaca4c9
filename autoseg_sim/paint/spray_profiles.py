"""Spray flux profiles on the reference plane and the ``[spray]`` configuration.

A profile is the dry-film deposition rate ``q(r)`` (metres of dry film per
second, i.e. m^3 of dry film per m^2 per s) on the *reference plane*: the
plane normal to the spray axis at the standoff distance, as a function of
the distance ``r`` from the axis.  Three families share one interface
(``SprayProfile``):

``gaussian``  ``q_max exp(-r^2 / 2 sigma^2)``, the classic model of
              Antonio 1994 and of most offline paint simulators.
``beta``      ``q_max (1 - r^2 / R^2)^(beta - 1)``, the beta-distribution
              model of Balkan and Arikan (T. Balkan, M. A. S. Arikan,
              "Modeling of paint flow rate flux for circular paint sprays by
              using experimental paint thickness distribution", Mechanics
              Research Communications 26(5), 1999).
``ring``      the default: ``q_max exp(-(r - r0)^2 / 2 w^2)``, an offset
              Gaussian around the axis, i.e. the bimodal (in cross-section)
              profile of electrostatic rotating bells with shaping air
              (Conner et al., "Paint deposition modeling for trajectory
              planning on automotive surfaces", IEEE T-ASE 2(4), 2005, the
              paper's reference [5], measure such two-peaked ESRB profiles).

Every profile has **compact support**: it is exactly zero for
``r > cutoff_radius_m`` (the *pattern radius* of the configuration).  The
Gaussian and the ring are truncated there and renormalised, the beta
profile vanishes there by construction.  So a point outside the cone
``r <= pattern_radius`` gets exactly nothing and evaluating only the points
inside the cone gives exactly the same film as evaluating all of them.

Every profile is normalised so that its integral over the reference plane,
``int q dA = 2 pi int_0^R q(r) r dr``, equals ``flux_m3_s``: the paint flow
rate times the volume solids fraction (dry film volume per second).

Example
-------
>>> cfg = SprayConfig(profile="gaussian")
>>> p = cfg.make_profile()
>>> round(float(p.radial_cdf(p.cutoff_radius_m)), 12)
1.0
>>> abs(p.plane_integral_m3_s() / cfg.flux_m3_s - 1.0) < 1e-9
True
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any, Mapping

import numpy as np
from scipy.special import beta as beta_fn
from scipy.special import erf

from ..config import ConfigTable
from ..errors import InputError

#: Gauss-Legendre nodes used by the generic quadratures (radial normalisation, line integrals).
_GL_NODES = 192


def _gauss_legendre(a: float, b: float, n: int = _GL_NODES) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (b - a) * x + 0.5 * (b + a), 0.5 * (b - a) * w


class SprayProfile(ABC):
    """Axisymmetric dry-film rate on the reference plane with compact support.

    Subclasses give the un-normalised ``shape(r)`` on ``[0, cutoff]``; this
    class scales it so that the plane integral equals ``flux_m3_s`` and
    provides the radial CDF (for sampling rays by flux) and the 1D collapse
    (line integral across a straight pass).

    Parameters
    ----------
    flux_m3_s : float
        Dry film volume per second through the reference plane, m^3/s.
    cutoff_radius_m : float
        Radius on the reference plane beyond which the rate is exactly 0, m.
    """

    name = "profile"

    def __init__(self, flux_m3_s: float, cutoff_radius_m: float):
        if not (math.isfinite(flux_m3_s) and flux_m3_s > 0):
            raise InputError(f"spray flux must be > 0 m^3/s, got {flux_m3_s!r}")
        if not (math.isfinite(cutoff_radius_m) and cutoff_radius_m > 0):
            raise InputError(f"spray cut-off radius must be > 0 m, got {cutoff_radius_m!r}")
        self.flux_m3_s = float(flux_m3_s)
        self.cutoff_radius_m = float(cutoff_radius_m)

    # --------------------------------------------------------------- shape
    @abstractmethod
    def shape(self, r: np.ndarray) -> np.ndarray:
        """Un-normalised profile at radii ``r >= 0`` (only used on ``[0, cutoff]``)."""

    def shape_integral(self) -> float:
        """``2 pi int_0^R shape(r) r dr`` (m^2); subclasses override with a closed form."""
        r, w = _gauss_legendre(0.0, self.cutoff_radius_m)
        return float(2.0 * math.pi * np.sum(w * self.shape(r) * r))

    @cached_property
    def scale(self) -> float:
        """Factor turning ``shape`` into the rate ``q`` (m/s)."""
        return self.flux_m3_s / self.shape_integral()

    # ---------------------------------------------------------------- rate
    def rate_m_s(self, r) -> np.ndarray:
        """Dry-film rate ``q(r)`` on the reference plane, m/s; exactly 0 for ``r > cutoff``.

        ``r`` : array of radii from the spray axis, metres (any shape).
        """
        r = np.asarray(r, dtype=np.float64)
        inside = r <= self.cutoff_radius_m
        out = np.zeros(r.shape)
        if np.any(inside):
            out[inside] = self.scale * self.shape(r[inside])
        return out

    @cached_property
    def peak_rate_m_s(self) -> float:
        """Maximum of ``q`` over the pattern, m/s (the ``q_max`` of the formulas)."""
        r = np.linspace(0.0, self.cutoff_radius_m, 4097)
        return float(self.rate_m_s(r).max())

    def plane_integral_m3_s(self) -> float:
        """Numerical ``int q dA`` over the reference plane (checks the normalisation), m^3/s."""
        r, w = _gauss_legendre(0.0, self.cutoff_radius_m, 400)
        return float(2.0 * math.pi * np.sum(w * self.rate_m_s(r) * r))

    # ------------------------------------------------------------ 1D collapse
    def line_integral_m2_s(self, x) -> np.ndarray:
        """``int q(sqrt(x^2 + y^2)) dy`` over the whole line at distance ``x`` from the axis, m^2/s.

        A straight pass at speed ``v`` leaves ``line_integral(x) / v`` of dry
        film at cross distance ``x``.  Generic quadrature (substitution
        ``y = Y sin(phi)``, Gauss-Legendre); the Gaussian and beta profiles
        override it with closed forms.
        """
        x = np.abs(np.asarray(x, dtype=np.float64))
        R = self.cutoff_radius_m
        out = np.zeros(x.shape)
        m = x < R
        if not np.any(m):
            return out
        xs = x[m]
        Y = np.sqrt(R * R - xs * xs)
        phi, w = _gauss_legendre(0.0, 0.5 * math.pi)
        y = Y[:, None] * np.sin(phi)[None, :]
        r = np.sqrt(xs[:, None] ** 2 + y * y)
        vals = self.rate_m_s(np.minimum(r, R)) * (Y[:, None] * np.cos(phi)[None, :])
        out[m] = 2.0 * (vals @ w)
        return out

    # -------------------------------------------------------- radial sampling
    @cached_property
    def _cdf_table(self) -> tuple[np.ndarray, np.ndarray]:
        # fine piecewise Gauss-Legendre cumulative integral of q(r) 2 pi r
        R = self.cutoff_radius_m
        edges = np.linspace(0.0, R, 2049)
        x, w = np.polynomial.legendre.leggauss(8)
        a, b = edges[:-1, None], edges[1:, None]
        r = 0.5 * (b - a) * x + 0.5 * (b + a)
        seg = np.sum(0.5 * (b - a) * w * self.rate_m_s(r) * 2 * math.pi * r, axis=1)
        F = np.r_[0.0, np.cumsum(seg)]
        F /= F[-1]
        return edges, F

    def radial_cdf(self, r) -> np.ndarray:
        """Fraction of the flux within radius ``r`` of the axis (0 at 0, 1 at the cut-off)."""
        edges, F = self._cdf_table
        return np.interp(np.asarray(r, dtype=np.float64), edges, F)

    def radius_quantile(self, u) -> np.ndarray:
        """Inverse of ``radial_cdf``: the radius holding a fraction ``u`` in [0, 1] of the flux, m."""
        edges, F = self._cdf_table
        keep = np.r_[True, np.diff(F) > 0]
        return np.interp(np.asarray(u, dtype=np.float64), F[keep], edges[keep])

    def describe(self) -> dict[str, Any]:
        """Plain-data summary for reports."""
        return {"profile": self.name, "flux_m3_s": self.flux_m3_s, "cutoff_radius_m": self.cutoff_radius_m,
                "peak_rate_um_s": self.peak_rate_m_s * 1e6}


class GaussianProfile(SprayProfile):
    """``q_max exp(-r^2 / 2 sigma^2)`` truncated at the cut-off radius and renormalised."""

    name = "gaussian"

    def __init__(self, flux_m3_s: float, cutoff_radius_m: float, sigma_m: float):
        super().__init__(flux_m3_s, cutoff_radius_m)
        if not (math.isfinite(sigma_m) and sigma_m > 0):
            raise InputError(f"gaussian sigma must be > 0 m, got {sigma_m!r}")
        self.sigma_m = float(sigma_m)

    def shape(self, r):
        return np.exp(-0.5 * (np.asarray(r) / self.sigma_m) ** 2)

    def shape_integral(self) -> float:
        s, R = self.sigma_m, self.cutoff_radius_m
        return 2.0 * math.pi * s * s * (-math.expm1(-0.5 * (R / s) ** 2))

    @cached_property
    def peak_rate_m_s(self) -> float:
        return self.scale

    def line_integral_m2_s(self, x):
        """Closed form: ``q_max sqrt(2 pi) sigma exp(-x^2/2 sigma^2) erf(Y / (sigma sqrt 2))``, ``Y = sqrt(R^2 - x^2)``."""
        x = np.abs(np.asarray(x, dtype=np.float64))
        s, R = self.sigma_m, self.cutoff_radius_m
        Y = np.sqrt(np.maximum(R * R - x * x, 0.0))
        return self.scale * math.sqrt(2 * math.pi) * s * np.exp(-0.5 * (x / s) ** 2) * erf(Y / (s * math.sqrt(2)))

    def describe(self):
        return {**super().describe(), "sigma_m": self.sigma_m}


class BetaProfile(SprayProfile):
    """Balkan-Arikan beta profile ``q_max (1 - r^2 / R^2)^(beta - 1)``, zero beyond ``R`` = cut-off."""

    name = "beta"

    def __init__(self, flux_m3_s: float, cutoff_radius_m: float, exponent: float):
        super().__init__(flux_m3_s, cutoff_radius_m)
        if not (math.isfinite(exponent) and exponent >= 1.0):
            raise InputError(f"beta exponent must be >= 1, got {exponent!r}")
        self.exponent = float(exponent)

    def shape(self, r):
        u = np.clip(1.0 - (np.asarray(r) / self.cutoff_radius_m) ** 2, 0.0, 1.0)
        return u ** (self.exponent - 1.0)

    def shape_integral(self) -> float:
        return math.pi * self.cutoff_radius_m ** 2 / self.exponent

    @cached_property
    def peak_rate_m_s(self) -> float:
        return self.scale

    def line_integral_m2_s(self, x):
        """Closed form: ``q_max R B(1/2, beta) (1 - x^2/R^2)^(beta - 1/2)``."""
        x = np.abs(np.asarray(x, dtype=np.float64))
        R, b = self.cutoff_radius_m, self.exponent
        u = np.clip(1.0 - (x / R) ** 2, 0.0, 1.0)
        return self.scale * R * beta_fn(0.5, b) * u ** (b - 0.5)

    def describe(self):
        return {**super().describe(), "exponent": self.exponent}


class RingProfile(SprayProfile):
    """ESRB ring: ``q_max exp(-(r - r0)^2 / 2 w^2)`` truncated at the cut-off and renormalised."""

    name = "ring"

    def __init__(self, flux_m3_s: float, cutoff_radius_m: float, ring_radius_m: float, ring_width_m: float):
        super().__init__(flux_m3_s, cutoff_radius_m)
        if not (math.isfinite(ring_radius_m) and 0.0 <= ring_radius_m < cutoff_radius_m):
            raise InputError(f"ring radius must be in [0, cut-off radius), got {ring_radius_m!r}")
        if not (math.isfinite(ring_width_m) and ring_width_m > 0):
            raise InputError(f"ring width must be > 0 m, got {ring_width_m!r}")
        self.ring_radius_m = float(ring_radius_m)
        self.ring_width_m = float(ring_width_m)

    def shape(self, r):
        return np.exp(-0.5 * ((np.asarray(r) - self.ring_radius_m) / self.ring_width_m) ** 2)

    def shape_integral(self) -> float:
        # 2 pi int_0^R exp(-(r - r0)^2 / 2 w^2) r dr in closed form
        r0, w, R = self.ring_radius_m, self.ring_width_m, self.cutoff_radius_m
        s2 = math.sqrt(2.0)
        a = w * w * (math.exp(-0.5 * (r0 / w) ** 2) - math.exp(-0.5 * ((R - r0) / w) ** 2))
        b = r0 * w * math.sqrt(math.pi / 2) * (math.erf((R - r0) / (w * s2)) + math.erf(r0 / (w * s2)))
        return 2.0 * math.pi * (a + b)

    def describe(self):
        return {**super().describe(), "ring_radius_m": self.ring_radius_m, "ring_width_m": self.ring_width_m}


# ---------------------------------------------------------------- configuration
PROFILES = ("ring", "gaussian", "beta")


@dataclass(frozen=True)
class SprayConfig(ConfigTable):
    """The ``[spray]`` table: the bell, the paint and the flux profile.

    Defaults and where they come from (SI units unless the name says otherwise):

    ``profile = "ring"``            rotating bells with shaping air give a ring (bimodal
                                    cross-section) pattern (Conner et al. 2005).
    ``flow_rate_cm3_min = 300``     wet paint flow; Ray and Henshaw (J. Coat. Technol. Res.
                                    15(1), 2018) ran a clearcoat bell at 100-300 cm^3/min; 300 is
                                    the top of that range, so that a 40-45 um clearcoat at the
                                    uniform spacing needs a TCP speed inside 0.6-1.5 m/s.
    ``solids_fraction = 0.45``      volume solids of the wet paint; an assumption in the range
                                    of automotive clearcoats (about 0.4-0.55).  The defaults
                                    describe a clearcoat; for a 15 um basecoat use e.g.
                                    ``solids_fraction = 0.25`` and ``flow_rate_cm3_min = 200``.
    ``pattern_radius_m = 0.15``     cut-off radius of the pattern on the reference plane (a
                                    300 mm pattern): an assumption, typical of shaped bell patterns.
    ``standoff_m = 0.2``            bell-to-surface distance of the reference plane; bells are
                                    run at 150-250 mm (the bell makers' data).
    ``gaussian_sigma_fraction = 0.3``  sigma / pattern radius: the cut-off is at 3.33 sigma and
                                    keeps 99.6 % of an untruncated Gaussian (a convention).
    ``beta_exponent = 2.0``         Balkan-Arikan exponent beta; 2 is the paraboloid profile
                                    (assumption; b = 2 overlaps to below 1 % CV at spacings
                                    <= 0.75 R, from the 1D collapse of the beta profile).
    ``ring_radius_fraction = 0.4``  ring radius / pattern radius (assumption, chosen so the
                                    ring's two peaks sit well inside the pattern).
    ``ring_width_fraction = 0.2``   ring width (Gaussian sigma across the ring) / pattern
                                    radius (assumption; the cut-off is then 3 widths outside
                                    the ring, where the profile is 1.1 % of its peak).

    Example
    -------
    >>> cfg = SprayConfig.from_mapping({"profile": "beta", "beta_exponent": 2.5})
    >>> cfg.profile, round(cfg.flux_m3_s * 6e7, 6)
    ('beta', 135.0)
    """

    section = "spray"

    profile: str = field(default="ring", metadata={
        "choices": PROFILES, "doc": "flux profile on the reference plane: ring (rotating bell with shaping "
                                    "air, Conner et al. 2005), gaussian or beta (Balkan and Arikan)"})
    flow_rate_cm3_min: float = field(default=300.0, metadata={
        "gt": 0.0, "max": 5000.0, "unit": "cm^3/min",
        "doc": "nominal wet paint flow (Ray and Henshaw 2018 ran a clearcoat bell at 100-300 cm^3/min)"})
    solids_fraction: float = field(default=0.45, metadata={
        "gt": 0.0, "max": 1.0, "doc": "volume solids of the wet paint (automotive clearcoats: about 0.4-0.55)"})
    pattern_radius_m: float = field(default=0.15, metadata={
        "gt": 0.0, "max": 2.0, "unit": "m",
        "doc": "cut-off radius of the pattern on the reference plane (a 300 mm shaped bell pattern)"})
    standoff_m: float = field(default=0.2, metadata={
        "gt": 0.0, "max": 2.0, "unit": "m",
        "doc": "bell-to-surface distance: the reference plane of the pattern and the standoff the passes "
               "are planned at (bells: 150-250 mm)"})
    gaussian_sigma_fraction: float = field(default=0.3, metadata={
        "gt": 0.0, "max": 1.0, "doc": "gaussian profile: sigma over the pattern radius (cut-off at 3.33 sigma)"})
    beta_exponent: float = field(default=2.0, metadata={
        "min": 1.0, "max": 50.0, "doc": "beta profile: the Balkan-Arikan exponent (2: paraboloid)"})
    ring_radius_fraction: float = field(default=0.4, metadata={
        "min": 0.0, "lt": 1.0, "doc": "ring profile: ring radius over the pattern radius"})
    ring_width_fraction: float = field(default=0.2, metadata={
        "gt": 0.0, "max": 1.0, "doc": "ring profile: ring width (Gaussian sigma across the ring) over the "
                                      "pattern radius"})

    @property
    def flux_m3_s(self) -> float:
        """Dry film volume per second: flow rate x volume solids, m^3/s."""
        return self.flow_rate_cm3_min * 1e-6 / 60.0 * self.solids_fraction

    @property
    def flow_rate_m3_s(self) -> float:
        """Wet paint volume per second, m^3/s."""
        return self.flow_rate_cm3_min * 1e-6 / 60.0

    @property
    def cone_half_angle_rad(self) -> float:
        """Half angle of the spray cone: ``atan(pattern_radius / standoff)``."""
        return math.atan2(self.pattern_radius_m, self.standoff_m)

    def make_profile(self) -> SprayProfile:
        """The profile this configuration describes (cached per configuration)."""
        return _make_profile(self)


@lru_cache(maxsize=64)
def _make_profile(cfg: SprayConfig) -> SprayProfile:
    R = cfg.pattern_radius_m
    if cfg.profile == "gaussian":
        return GaussianProfile(cfg.flux_m3_s, R, cfg.gaussian_sigma_fraction * R)
    if cfg.profile == "beta":
        return BetaProfile(cfg.flux_m3_s, R, cfg.beta_exponent)
    return RingProfile(cfg.flux_m3_s, R, cfg.ring_radius_fraction * R, cfg.ring_width_fraction * R)
