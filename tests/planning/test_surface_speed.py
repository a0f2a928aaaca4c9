import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.planning.surface_speed import surface_speed_ratio


def _arc(rng, R, n, jitter):
    th = np.linspace(0.0, 1.5, n)
    th[1:-1] += rng.uniform(-jitter, jitter, n - 2) * (th[1] - th[0])
    return th, R * np.c_[np.cos(th), np.sin(th), np.zeros(n)]


@pytest.mark.parametrize("sigma", [0.0, 0.05])
def test_cylinder_ratio_is_exact_with_uneven_spacing(rng, sigma):
    R, h = 0.4, 0.2
    th, P = _arc(rng, R, 80, 0.4)
    B = P * (R + h) / R
    assert np.allclose(surface_speed_ratio(P, B, sigma), (R + h) / R, rtol=1e-12)


def test_pass_time_is_that_of_its_surface_length(rng):
    # noisy bell offsets (normals with 1 degree of noise at 0.2 m): the ratio is smoothed, the
    # pass's total time at bell speed v0 r is its surface length over v0
    s = np.linspace(0.0, 1.0, 70)
    P = np.c_[s, np.zeros(70), np.zeros(70)]
    N = np.c_[rng.normal(0, np.radians(1.0), (70, 2)), np.ones(70)]
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    B = P + 0.2 * N
    lb = np.linalg.norm(np.diff(B, axis=0), axis=1)
    raw = surface_speed_ratio(P, B, 0.0)
    r = surface_speed_ratio(P, B, 0.05)
    assert np.allclose(raw, lb / np.linalg.norm(np.diff(P, axis=0), axis=1))
    assert (lb / r).sum() == pytest.approx(1.0, rel=1e-12)
    assert np.abs(np.diff(r)).max() < 0.2 * np.abs(np.diff(raw)).max()


def test_degenerate_and_bad_input():
    P = np.zeros((4, 3))
    assert surface_speed_ratio(P, P, 0.05).tolist() == [1.0, 1.0, 1.0]
    assert surface_speed_ratio(P[:1], P[:1], 0.05).shape == (0,)
    with pytest.raises(InputError):
        surface_speed_ratio(P, P[:3], 0.05)
    with pytest.raises(InputError):
        surface_speed_ratio(P, P, -1.0)
