import math
import tomllib

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.paint.spray_profiles import (BetaProfile, GaussianProfile, RingProfile, SprayConfig,
                                              SprayProfile)

CONFIGS = [
    SprayConfig(),
    SprayConfig(profile="gaussian"),
    SprayConfig(profile="beta"),
    SprayConfig(profile="beta", beta_exponent=1.5, pattern_radius_m=0.2),
    SprayConfig(profile="ring", ring_radius_fraction=0.0, ring_width_fraction=0.5),
]


@pytest.mark.parametrize("cfg", CONFIGS, ids=lambda c: f"{c.profile}-{c.beta_exponent}-{c.ring_radius_fraction}")
def test_plane_integral_is_flow_times_solids_and_support_is_compact(cfg):
    p = cfg.make_profile()
    assert cfg.flux_m3_s == pytest.approx(cfg.flow_rate_cm3_min * 1e-6 / 60 * cfg.solids_fraction, rel=1e-15)
    # the closed-form normalisation agrees with an independent quadrature of the rate
    assert p.plane_integral_m3_s() == pytest.approx(cfg.flux_m3_s, rel=1e-9)
    R = cfg.pattern_radius_m
    r = np.linspace(R * (1 + 1e-12), 5 * R, 50)
    assert np.all(p.rate_m_s(r) == 0.0)
    assert np.all(p.rate_m_s(np.linspace(0, 0.99 * R, 50)) >= 0)
    # the 1D collapse integrates to the flux too
    x = np.linspace(-R, R, 4001)
    g = p.line_integral_m2_s(x)
    assert np.trapezoid(g, x) == pytest.approx(cfg.flux_m3_s, rel=2e-5)
    assert np.all(p.line_integral_m2_s([R * 1.01, 2 * R]) == 0)


@pytest.mark.parametrize("cfg", CONFIGS[:4], ids=lambda c: c.profile)
def test_radial_cdf_and_quantile_are_inverse(cfg):
    p = cfg.make_profile()
    u = np.linspace(0.01, 0.99, 23)
    r = p.radius_quantile(u)
    assert np.all(np.diff(r) > 0)
    assert np.allclose(p.radial_cdf(r), u, atol=1e-6)
    assert float(p.radial_cdf(0.0)) == 0.0 and float(p.radial_cdf(cfg.pattern_radius_m)) == pytest.approx(1.0)


def test_closed_form_line_integrals_match_the_generic_quadrature():
    x = np.linspace(0, 0.149, 37)
    for p in (GaussianProfile(1e-6, 0.15, 0.04), BetaProfile(1e-6, 0.15, 2.5), BetaProfile(1e-6, 0.15, 1.0)):
        generic = SprayProfile.line_integral_m2_s(p, x)
        assert np.allclose(p.line_integral_m2_s(x), generic, rtol=1e-7, atol=1e-12 * generic.max())


def test_gaussian_peak_and_truncation():
    p = GaussianProfile(2e-6, 0.2, 0.05)
    untruncated_peak = 2e-6 / (2 * math.pi * 0.05 ** 2)
    assert p.peak_rate_m_s == pytest.approx(untruncated_peak / (1 - math.exp(-0.5 * (0.2 / 0.05) ** 2)), rel=1e-12)
    assert p.rate_m_s(0.0) == pytest.approx(p.peak_rate_m_s, rel=1e-15)
    assert p.rate_m_s(0.05) == pytest.approx(p.peak_rate_m_s * math.exp(-0.5), rel=1e-12)


def test_ring_peaks_on_the_ring():
    p = RingProfile(1e-6, 0.15, 0.06, 0.03)
    r = np.linspace(0, 0.15, 3001)
    assert r[np.argmax(p.rate_m_s(r))] == pytest.approx(0.06, abs=1e-4)
    assert p.rate_m_s(0.0) < p.rate_m_s(0.06)
    # bimodal across the axis: two peaks on a diameter
    q = p.rate_m_s(np.abs(np.linspace(-0.15, 0.15, 601)))
    peaks = np.flatnonzero((q[1:-1] > q[:-2]) & (q[1:-1] > q[2:]))
    assert len(peaks) == 2


def test_config_from_toml_table():
    doc = tomllib.loads("""
[spray]
profile = "gaussian"
flow_rate_cm3_min = 250
solids_fraction = 0.5
pattern_radius_m = 0.2
standoff_m = 0.25
gaussian_sigma_fraction = 0.25
""")
    cfg = SprayConfig.from_mapping(doc["spray"])
    assert cfg.profile == "gaussian" and cfg.flow_rate_cm3_min == 250.0
    assert cfg.flux_m3_s == pytest.approx(250e-6 / 60 * 0.5)
    p = cfg.make_profile()
    assert isinstance(p, GaussianProfile) and p.sigma_m == pytest.approx(0.05)
    assert cfg.cone_half_angle_rad == pytest.approx(math.atan(0.2 / 0.25))
    assert SprayConfig.from_mapping({}) == SprayConfig()


@pytest.mark.parametrize("table, words", [
    ({"flow_rate_cm3_min": -5}, "flow_rate_cm3_min"),
    ({"flow_rate_cm3_min": 0}, "flow_rate_cm3_min"),
    ({"solids_fraction": 1.5}, "solids_fraction"),
    ({"solids_fraction": 0}, "solids_fraction"),
    ({"pattern_radius_m": 0}, "pattern_radius_m"),
    ({"standoff_m": -0.2}, "standoff_m"),
    ({"profile": "cone"}, "profile"),
    ({"ring_radius_fraction": 1.0}, "ring_radius_fraction"),
    ({"ring_width_fraction": 0}, "ring_width_fraction"),
    ({"beta_exponent": 0.5}, "beta_exponent"),
    ({"gaussian_sigma_fraction": -1}, "gaussian_sigma_fraction"),
    ({"flow_rate_cm3_min": "fast"}, "flow_rate_cm3_min"),
    ({"flow_rate_cm3_min": float("nan")}, "flow_rate_cm3_min"),
    ({"nozzle": 3}, "unknown key 'nozzle'"),
])
def test_bad_config_values_raise_input_error(table, words):
    with pytest.raises(InputError, match=words) as exc:
        SprayConfig.from_mapping(table)
    assert "[spray]" in str(exc.value) and "\n" not in str(exc.value)


def test_direct_construction_is_checked_too():
    with pytest.raises(InputError, match="solids_fraction"):
        SprayConfig(solids_fraction=2.0)
    with pytest.raises(InputError, match="cut-off"):
        RingProfile(1e-6, 0.1, 0.2, 0.01)
    with pytest.raises(InputError):
        GaussianProfile(-1.0, 0.1, 0.01)
