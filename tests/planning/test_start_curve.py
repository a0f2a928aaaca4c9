"""Start curve: Gauss-Bonnet of the per-face curvature, the halving level, the geodesic along the level set."""
import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import hemisphere, plane, torus
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.start_curve import (choose_weights, face_gaussian_curvature,
                                              face_integral_gaussian_curvature, halving_level, start_curve)


def test_face_curvature_integrates_like_gauss_bonnet():
    hemi = Surface(*hemisphere(0.7, 0.05, jitter=0.1, seed=5))
    # a hemisphere bounded by a great circle (a geodesic): integral of K = 2 pi
    assert face_integral_gaussian_curvature(hemi).sum() == pytest.approx(2 * np.pi, rel=5e-3)
    # interior faces: K = 1 / R^2
    K = face_gaussian_curvature(hemi)
    inner = hemi.face_centroids[:, 2] > 0.2
    assert np.median(K[inner]) == pytest.approx(1 / 0.49, rel=0.02)
    tor = Surface(*torus(2.0, 0.5, 0.1))
    assert abs(face_integral_gaussian_curvature(tor).sum()) < 1e-9  # closed torus: chi = 0
    flat = Surface(*plane(1.0, 1.0, 0.1, jitter=0.3, seed=1))
    assert np.abs(face_integral_gaussian_curvature(flat)).max() < 1e-12


def test_halving_level_of_uniform_weights_is_the_median():
    rng = np.random.default_rng(3)
    lo = rng.uniform(0, 1, 200)
    hi = lo + rng.uniform(0, 0.1, 200)
    w = np.ones(200)
    L = halving_level(lo, hi, w)
    below = np.clip((L - lo) / (hi - lo), 0, 1).sum()
    assert below == pytest.approx(100.0, abs=1e-6)
    # weights concentrated in one face move the level inside that face
    w2 = np.full(200, 1e-6)
    w2[17] = 1.0
    assert lo[17] <= halving_level(lo, hi, w2) <= hi[17]


def test_weights_choice():
    flat = Surface(*plane(1.0, 1.0, 0.1))
    _, kind = choose_weights(flat, face_integral_gaussian_curvature(flat))
    assert kind == "area"
    hemi = Surface(*hemisphere(1.0, 0.1))
    _, kind = choose_weights(hemi, face_integral_gaussian_curvature(hemi))
    assert kind == "gaussian"


@pytest.mark.parametrize("angle", [0.0, 0.7])
def test_hemisphere_start_curve_is_the_halving_great_circle(angle):
    R = 1.0
    s = Surface(*hemisphere(R, 0.04))
    axis = np.array([np.cos(angle), np.sin(angle), 0.0])
    sc = start_curve(s, s.vertices @ axis, face_gaussian_curvature(s))
    assert sc.curvature_weight == "gaussian"
    assert abs(sc.level) < 0.01  # equal integrals of K on both sides: the plane through the axis
    P = sc.curve.points
    assert np.abs(P @ axis).max() < 0.01  # the great semicircle orthogonal to the axis
    assert sc.length_m == pytest.approx(np.pi * R, rel=5e-3)
    assert abs(sc.direction @ axis) < 0.05  # started along the level set


def test_plane_start_curve_halves_the_area():
    s = Surface(*plane(1.0, 0.6, 0.03, jitter=0.2, seed=2))
    h = s.vertices @ np.array([0.6, 0.8, 0.0])
    sc = start_curve(s, h, face_gaussian_curvature(s))
    assert sc.curvature_weight == "area"
    # the straight start curve: every point at the halving level of h
    assert np.abs(sc.curve.points @ np.array([0.6, 0.8, 0.0]) - sc.level).max() < 1e-6
    C = s.face_centroids @ np.array([0.6, 0.8, 0.0])
    assert s.face_areas[C < sc.level].sum() == pytest.approx(s.area / 2, rel=0.02)


def test_constant_height_is_refused():
    s = Surface(*plane(1.0, 1.0, 0.25))
    with pytest.raises(InputError):
        start_curve(s, np.zeros(s.n_vertices), np.zeros(s.n_faces))


def test_level_set_start_curve_when_the_geodesic_cannot_be_located(monkeypatch):
    # when the traced geodesic cannot be followed across the mesh (the tracer's points leave the
    # faces of the walk, as on the tiny faces of real exports), the halving level set is the start
    # curve, and says so
    import autoseg_sim.planning.start_curve as sc_mod
    from autoseg_sim.errors import StageError

    s = Surface(*hemisphere(0.5, 0.03))
    h = s.vertices[:, 0]
    ok = start_curve(s, h, face_gaussian_curvature(s))
    assert ok.kind == "geodesic"

    def lost(*args, **kwargs):
        raise StageError("path", "geodesic trace point 3 is not on face 7 (off by 0.04 m)")

    monkeypatch.setattr(sc_mod, "_trace", lost)
    sc = start_curve(s, h, face_gaussian_curvature(s))
    assert sc.kind == "level_set" and sc.level == pytest.approx(ok.level)
    assert np.abs(sc.curve.points[:, 0] - sc.level).max() < 1e-9  # on the level set of h
    assert sc.length_m > 0.9 * np.pi * 0.5  # the whole half great circle (x = 0), not a piece
