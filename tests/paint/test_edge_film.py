"""edge_film: the 1D film next to a free edge against closed forms of the Gaussian profile."""
import math

import numpy as np
import pytest
from scipy.stats import norm

from autoseg_sim.errors import InputError
from autoseg_sim.paint.edge_film import (along_flows, along_offset_m, along_placement, crossing_distance_m, raster_film,
                                         strip_deviation)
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


def test_along_placement_is_the_smallest_offset_that_keeps_the_strip_in_bound():
    """For each outermost-pass distance inside the edge: the fitted flows are along_flows' at that offset,
    the 1D strip is within the bound (checked on its own grid by raster_film), and one grid step nearer
    the edge it is not (the least paint past the edge)."""
    prof = SprayConfig().make_profile()
    s, bound, step = 0.0755, 0.09, 0.0025
    deltas = np.array([0.0, 0.01, 0.02, 0.03, 0.04])
    offsets, flows, dev = along_placement(prof, s, deltas, bound, step_m=step)
    x = np.linspace(0.0, 0.3, 601)
    for d, o, w, e in zip(deltas, offsets, flows, dev):
        assert np.allclose(w, along_flows(prof, s, o, [d])[0], atol=1e-6)
        inner = d + s * np.arange(12)
        film = raster_film(prof, s, x, np.r_[-o, inner], np.r_[w, np.ones(11)])
        assert np.abs(film - 1).max() <= bound + 2e-3 and e <= bound
        if o - step > 1e-9:
            nearer = along_flows(prof, s, o - step, [d])[0]
            assert strip_deviation(prof, s, o - step, d, nearer) > bound
    # a pass on the edge needs its partner further out than one half a spacing inside
    assert offsets[0] > offsets[-1]


def test_a_single_offset_leaves_the_edge_out_of_spec_and_the_placement_does_not():
    """The 2.7 cm offset of a raster continued past the edge, used for every distance with fitted flows,
    leaves the strip more than 10 % off the target for an outermost pass on the edge; the placement keeps
    it within 9 % wherever it lies up to 0.6 spacing inside."""
    prof = SprayConfig().make_profile()
    s = 0.0755
    o = along_offset_m(prof, s, 0.9)
    deltas = np.linspace(0.0, 0.6 * s, 7)
    single = [strip_deviation(prof, s, o, d, w) for d, w in zip(deltas, along_flows(prof, s, o, deltas))]
    assert max(single) > 0.1
    _, _, dev = along_placement(prof, s, deltas, 0.09)
    assert dev.max() <= 0.09


def test_along_placement_rejects_bad_bounds():
    prof = SprayConfig().make_profile()
    with pytest.raises(InputError, match="max_deviation"):
        along_placement(prof, 0.0755, [0.0], 1.5)
    with pytest.raises(InputError, match="spacing"):
        along_placement(prof, 0.0, [0.0], 0.09)
