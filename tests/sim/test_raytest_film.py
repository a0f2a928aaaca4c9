"""The PyBullet reference film build (one rayTestBatch ray per pair) against ``deposit``'s film build
and against the analytic shadow of a strip held above a plate."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import DepositionSolver, exposure_steps
from autoseg_sim.paint.spray_model import film_rate_m_s
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.sim.raytest_film import MAX_BATCH, RaytestFilm, raytest_film_um
from autoseg_sim.trajectory import Trajectory

DOWN = np.diag([1.0, -1.0, -1.0, 1.0])  # tool z along -z
STRIP_Z = 0.1  # height of the occluding strip, m
STRIP_LEN, STRIP_WIDTH = 1.4, 0.06  # long enough that its short ends are never crossed
STRIP_CENTRE = np.array([0.0, 0.02])
#: pairs whose bell -> vertex segment crosses the strip's plane closer than this to the strip's
#: border may be judged differently by the two ray casters: both hold the vertices in float32
#: (rounding ~4e-8 m at these coordinates) and test rays in float32, so a crossing point is
#: placed to ~1e-7 m; 1e-5 m is 100 times that.  Further from the border both must be exact.
#: (Measured: no pair is judged differently; the closest crossing is 1.6 um from the border.)
BORDER_M = 1e-5


def _scene(angle: float):
    """A 0.6 m plate (normal +z, jittered) with a 1.4 m x 6 cm strip 0.1 m above it, turned by ``angle``
    about z; returns (surface, plate vertex count)."""
    Vp, Fp = plane(0.6, 0.6, 0.01, jitter=0.3, seed=3)
    Vp = Vp - [0.3, 0.3, 0.0]
    Vs, Fs = plane(STRIP_LEN, STRIP_WIDTH, 0.01)  # no jitter: its border is the exact rectangle
    Vs = Vs - [STRIP_LEN / 2, STRIP_WIDTH / 2, 0.0]
    c, s = math.cos(angle), math.sin(angle)
    Vs = Vs @ np.array([[c, s, 0], [-s, c, 0], [0, 0, 1.0]]) + [*STRIP_CENTRE, STRIP_Z]
    return Surface(np.r_[Vp, Vs], np.r_[Fp, Fs + len(Vp)]), len(Vp)


def _pass(spray: SprayConfig) -> Trajectory:
    """A pass along x beside the strip, climbing from 0.18 to 0.24 m so the shadow's border moves."""
    T = np.tile(DOWN, (2, 1, 1))
    T[:, :3, 3] = [[-0.4, 0.08, 0.18], [0.4, 0.08, 0.24]]
    return Trajectory.from_arrays([0.0, 0.8], T, [True, True])


def _strip_crossing(ex, V, angle):
    """For every (step, vertex) pair: the signed distance (m, > 0 inside) of the point where the
    segment bell -> vertex crosses the strip's plane from the strip's border, or +-inf when it does
    not cross the plane (vertex at or above it); (steps, n)."""
    c = ex.bell_positions[:, None, :]
    x = V[None, :, :]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (c[..., 2] - STRIP_Z) / (c[..., 2] - x[..., 2])
    crosses = (x[..., 2] < STRIP_Z - 1e-9) & (t > 0) & (t < 1)
    q = c[..., :2] + t[..., None] * (x[..., :2] - c[..., :2]) - STRIP_CENTRE
    co, si = math.cos(angle), math.sin(angle)
    u = q[..., 0] * co + q[..., 1] * si  # along the strip
    w = -q[..., 0] * si + q[..., 1] * co  # across it
    du, dw = STRIP_LEN / 2 - np.abs(u), STRIP_WIDTH / 2 - np.abs(w)
    inside = (du >= 0) & (dw >= 0)
    outside_dist = np.hypot(np.maximum(-du, 0), np.maximum(-dw, 0))
    signed = np.where(inside, np.minimum(du, dw), -outside_dist)
    return np.where(crosses, signed, -np.inf)


@pytest.fixture(scope="module")
def spray():
    return SprayConfig()


@pytest.mark.parametrize("angle", [0.0, 0.35])
def test_the_pybullet_film_is_the_analytic_shadowed_film_and_deposits(spray, angle):
    surf, n_plate = _scene(angle)
    ex = exposure_steps(_pass(spray), spray)
    V, N = surf.vertices, surf.vertex_normals
    with RaytestFilm(surf, spray) as rt:
        film_pb = rt.film_m(ex)
        rays = rt.rays_cast
    solver = DepositionSolver(surf, spray)
    film_dep, _, dep_rays = solver.film_m(ex)
    bare, _, _ = DepositionSolver(surf, spray, occlusion=False).film_m(ex)

    # analytic ground truth: the rate of every pair, blocked where its segment crosses the strip
    rate = np.stack([film_rate_m_s(ex.bell_positions[k], ex.spray_axes[k], V, N, solver.profile, spray.standoff_m)
                     for k in range(len(ex))]) * ex.dose_s[:, None]
    d = _strip_crossing(ex, V, angle)
    sure_blocked, sure_clear = d > BORDER_M, d < -BORDER_M
    assert np.all(sure_blocked[:, n_plate:] == 0)  # the strip never shadows itself
    near_border = (rate > 0) & ~sure_blocked & ~sure_clear
    exact = np.where(sure_clear, rate, 0.0).sum(axis=0)  # border pairs counted as blocked
    upper = exact + np.where(near_border, rate, 0.0).sum(axis=0)  # ... or as clear

    # the test can fail: the strip really shadows part of the plate, and the border is crossed
    shadowed = ((rate > 0) & sure_blocked).any(axis=0)
    assert shadowed[:n_plate].sum() > 100 and np.all(film_pb[shadowed & (bare > 0)] < bare[shadowed & (bare > 0)])
    assert near_border.any()

    # one ray per pair with a positive rate: the pairs deposit tests for occlusion
    assert rays == int((rate > 0).sum()) == dep_rays

    # away from the shadow's border (every pair of the vertex > BORDER_M from it): the analytic film;
    # only the rounding of the rate formula differs (1e-15 per term, ~60 terms)
    away = ~near_border.any(axis=0)
    assert away.sum() > surf.n_vertices / 2 and (away & shadowed).sum() > 100  # shadowed ones included
    for film in (film_pb, film_dep):
        scale = np.maximum(exact[away], 1e-300)
        assert np.all((exact[away] == 0) == (film[away] == 0))
        assert np.max(np.abs(film[away] - exact[away]) / scale) < 1e-9
        # near the border, between all border pairs blocked and all clear
        assert np.all(film >= exact * (1 - 1e-9)) and np.all(film <= upper * (1 + 1e-9))
    # the same occluded set: painted at some step yet shadowed at another, the same vertices
    clear_pb = film_pb > 0.999 * bare
    clear_dep = film_dep > 0.999 * bare
    assert np.array_equal(clear_pb[away], clear_dep[away])


def test_the_body_loaded_through_an_obj_file_gives_the_same_film(spray):
    surf, _ = _scene(0.35)
    ex = exposure_steps(_pass(spray), spray).slice(10, 30)
    with RaytestFilm(surf, spray, via_file=False) as a, RaytestFilm(surf, spray, via_file=True) as b:
        fa, fb = a.film_m(ex), b.film_m(ex)
    assert fa.max() > 0
    # the OBJ holds the vertices to 9 significant digits: the same rays hit
    assert np.array_equal(fa > 0, fb > 0) and np.allclose(fa, fb, rtol=1e-12, atol=0)


def test_more_rays_than_one_batch_are_cast_in_batches(spray):
    # a bell held still above the plate: every vertex in the pattern gets one ray per step
    surf, _ = _scene(0.0)
    T = np.tile(DOWN, (80, 1, 1))
    T[:, :3, 3] = [0.0, 0.2, 0.2]  # beside the strip, nothing between bell and plate
    from autoseg_sim.paint.deposition import Exposures

    ex = Exposures.from_poses(T, np.full(80, 0.01))
    with RaytestFilm(surf, spray) as rt:
        film = rt.film_m(ex)
        assert rt.rays_cast > 2 * MAX_BATCH
    bare, _, _ = DepositionSolver(surf, spray, occlusion=False).film_m(ex)
    assert np.allclose(film, bare, rtol=1e-12, atol=0) and film.max() > 0


def test_the_one_off_function_returns_micrometres(spray):
    surf, _ = _scene(0.0)
    ex = exposure_steps(_pass(spray), spray).slice(0, 5)
    with RaytestFilm(surf, spray) as rt:
        ref = rt.film_m(ex)
    assert np.allclose(raytest_film_um(surf, ex, spray), ref * 1e6, rtol=1e-15, atol=0)


def test_bad_input_is_refused(spray):
    surf, _ = _scene(0.0)
    with pytest.raises(InputError):
        RaytestFilm(surf.vertices, spray)
    with pytest.raises(InputError):
        RaytestFilm(surf, spray, tolerance_m=-1.0)
    with pytest.raises(InputError):
        raytest_film_um(surf, _pass(spray), spray)
