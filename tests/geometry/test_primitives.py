"""primitives.bump: a cosine-squared bump on a flat face, against its analytic profile."""
import numpy as np
import pytest

from autoseg_sim.geometry import primitives as P


def test_bump_follows_its_profile_on_the_face_only():
    # two faces of a box edge: the plate z = 0 and a wall x = 0 (below the plate's edge)
    V, F = P.plane(0.4, 0.4, 0.01)
    wall = np.c_[np.zeros(50), np.linspace(0.0, 0.4, 50), -np.linspace(0.001, 0.05, 50)]
    V = np.r_[V, wall]
    centre, n = np.array([0.03, 0.2, 0.0]), np.array([0.0, 0.0, 2.0])  # normal not unit: normalised
    W = P.bump(V, centre, n, 0.02, 0.1)
    r = np.hypot(V[:, 0] - centre[0], V[:, 1] - centre[1])
    expected = np.where((r < 0.05) & (V[:, 2] == 0.0), 0.02 * np.cos(np.pi * r / 0.1) ** 2, 0.0)
    assert np.allclose(W[:, 2] - V[:, 2], expected, atol=1e-15)
    assert np.array_equal(W[:, :2], V[:, :2])  # only along the normal
    assert np.array_equal(W[len(V) - 50:], wall)  # the wall is within 5 cm of the centre, but off the plane
    assert (W[:, 2] - V[:, 2]).max() == pytest.approx(0.02, rel=1e-12)  # a vertex at the centre
    dent = P.bump(V, centre, n, -0.01, 0.1)
    assert dent[:, 2].min() == pytest.approx(-0.05) and (dent[: len(V) - 50, 2]).min() == pytest.approx(-0.01)
    with pytest.raises(ValueError):
        P.bump(V, centre, [0, 0, 0], 0.02, 0.1)
    with pytest.raises(ValueError):
        P.bump(V, centre, n, 0.02, 0.0)
