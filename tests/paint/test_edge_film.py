"""edge_film: the 1D film next to a free edge against closed forms of the Gaussian profile."""
import math

import numpy as np
import pytest
from scipy.stats import norm

from autoseg_sim.errors import InputError
from autoseg_sim.paint.edge_film import along_flows, along_offset_m, crossing_distance_m, raster_film
from autoseg_sim.paint.spray_profiles import SprayConfig


@pytest.fixture(scope="module")
def gauss():
    # a wide cutoff so the truncated Gaussian is a Gaussian to 1e-12
    from autoseg_sim.paint.spray_profiles import GaussianProfile

    return GaussianProfile(2e-6, 0.24, 0.03)


@pytest.mark.parametrize("fraction", [0.6, 0.9, 0.95])
def test_crossing_distance_is_the_gaussian_quantile(gauss, fraction):
    # the 1D collapse of a Gaussian of sigma is a Gaussian of sigma: F(L) = Phi(L / sigma)
    assert crossing_distance_m(gauss, fraction) == pytest.approx(0.03 * norm.ppf(fraction), abs=2e-4)


def test_raster_film_is_one_inside_an_endless_raster(gauss):
    s = 0.04  # 1.33 sigma: a uniform raster to 1e-4
    x = np.linspace(-0.02, 0.02, 9)
    f = raster_film(gauss, s, x, s * np.arange(-30, 31))
    assert np.allclose(f, 1.0, atol=1e-3)


def test_along_offset_reaches_the_fraction_at_the_edge(gauss):
    s = 0.04
    o = along_offset_m(gauss, s, 0.9)
    assert 0.0 < o < s
    # the raster continued past the edge: its outermost pass o past it (edge at 0, inside x > 0)
    centres = -o + s * np.arange(40)
    assert raster_film(gauss, s, [0.0], centres)[0] == pytest.approx(0.9, abs=1e-3)
    # closed form: sum_k Phi-weighted Gaussians; check one point against the direct sum
    direct = sum(math.exp(-0.5 * (c / 0.03) ** 2) for c in centres) / (math.sqrt(2 * math.pi) * 0.03 / s)
    assert direct == pytest.approx(0.9, abs=1e-3)


def test_along_flows_improve_the_film_next_to_the_edge():
    prof = SprayConfig().make_profile()
    s, o = 0.0755, 0.027
    x = np.linspace(0.0, 0.3, 301)
    for delta, w in zip([0.0, 0.02, 0.0377], along_flows(prof, s, o, [0.0, 0.02, 0.0377])):
        assert np.all((w >= 0.0) & (w <= 1.0))
        inner = delta + s * np.arange(12)
        plain = raster_film(prof, s, x, np.r_[-o, inner])
        fitted = raster_film(prof, s, x, np.r_[-o, inner], np.r_[w, np.ones(11)])
        assert np.mean((fitted - 1) ** 2) < np.mean((plain - 1) ** 2)
        assert np.mean(np.abs(fitted - 1) <= 0.1) >= 0.9   # the strip next to the edge in spec


def test_bad_fractions_are_input_errors():
    prof = SprayConfig().make_profile()
    with pytest.raises(InputError, match="film_fraction"):
        crossing_distance_m(prof, 1.0)
    with pytest.raises(InputError, match="spacing"):
        along_offset_m(prof, 0.0, 0.9)
