import math

import numpy as np
import pytest

from autoseg_sim.geometry.primitives import hemisphere
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import film_integral_m3
from autoseg_sim.paint.spray_model import ConeIndex, film_rate_m_s
from autoseg_sim.paint.spray_profiles import SprayConfig

DOWN_AXIS = np.array([0.0, 0.0, -1.0])


def test_rate_on_the_reference_plane_is_the_profile():
    cfg = SprayConfig()  # ring
    p = cfg.make_profile()
    rng = np.random.default_rng(3)
    xy = rng.uniform(-0.2, 0.2, (500, 2))
    pts = np.c_[xy, np.zeros(500)]
    n = np.tile([0.0, 0.0, 1.0], (500, 1))
    rate = film_rate_m_s(np.array([0, 0, cfg.standoff_m]), DOWN_AXIS, pts, n, p, cfg.standoff_m)
    assert np.allclose(rate, p.rate_m_s(np.linalg.norm(xy, axis=1)), rtol=1e-12, atol=0)
    assert np.any(rate == 0) and np.any(rate > 0)


def test_inverse_square_law_along_the_axis():
    cfg = SprayConfig(profile="gaussian")
    p = cfg.make_profile()
    d0 = cfg.standoff_m
    pts = np.array([[0, 0, 0.0], [0, 0, -d0], [0, 0, -3 * d0]])
    n = np.tile([0.0, 0.0, 1.0], (3, 1))
    rate = film_rate_m_s(np.array([0, 0, d0]), DOWN_AXIS, pts, n, p, d0)
    assert rate[0] == pytest.approx(p.peak_rate_m_s, rel=1e-12)
    assert rate[1] == pytest.approx(p.peak_rate_m_s / 4, rel=1e-12)
    assert rate[2] == pytest.approx(p.peak_rate_m_s / 16, rel=1e-12)


def test_tilted_point_follows_the_projection_formula():
    # rate = q(p) (d0/d)^2 cos(gamma) / cos(theta), d0 the ray length to the reference plane
    cfg = SprayConfig(profile="beta")
    p = cfg.make_profile()
    s0 = cfg.standoff_m
    c = np.zeros(3)
    a = np.array([0.0, 0.0, 1.0])
    x = np.array([0.05, 0.02, 0.31])
    nrm = np.array([0.3, -0.2, -1.0])
    nrm /= np.linalg.norm(nrm)
    u = x - c
    d = np.linalg.norm(u)
    cos_t = u @ a / d
    cos_g = -(u @ nrm) / d
    d0 = s0 / cos_t
    r = s0 * math.tan(math.acos(cos_t))
    expected = p.rate_m_s(r) * (d0 / d) ** 2 * cos_g / cos_t
    got = film_rate_m_s(c, a, x[None], nrm[None], p, s0)[0]
    assert got == pytest.approx(float(expected), rel=1e-12)


def test_facing_away_behind_and_outside_get_nothing():
    cfg = SprayConfig(profile="gaussian")
    p = cfg.make_profile()
    c = np.array([0, 0, cfg.standoff_m])
    pts = np.array([[0, 0, 0.0], [0, 0, 0.5], [0.5, 0, 0.0], [0.01, 0, 0.0]])
    n = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, 1.0], [1.0, 0, 0]])  # away, behind, outside, edge-on
    assert np.all(film_rate_m_s(c, DOWN_AXIS, pts, n, p, cfg.standoff_m) == 0)


def test_flux_is_conserved_on_a_sphere_around_the_bell():
    # a hemisphere of radius rho centred on the bell (normals inward) catches every ray once:
    # the film rate integrated over it must equal the flux, whatever rho
    cfg = SprayConfig()
    p = cfg.make_profile()
    for rho in (0.12, 0.35):
        V, F = hemisphere(rho, rho / 40)
        s = Surface(V, F[:, ::-1])  # inward normals
        rate = film_rate_m_s(np.zeros(3), np.array([0, 0, 1.0]), V, s.vertex_normals, p, cfg.standoff_m)
        assert film_integral_m3(s, rate) == pytest.approx(cfg.flux_m3_s, rel=5e-3)


def test_cone_index_never_drops_a_point_with_paint():
    rng = np.random.default_rng(7)
    cfg = SprayConfig(pattern_radius_m=0.12, standoff_m=0.2)
    p = cfg.make_profile()
    X = rng.uniform(-1, 1, (20000, 3))
    N = rng.normal(size=(20000, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    idx = ConeIndex(X, N, 0.05, top_nodes=8)
    assert idx.counts.sum() == len(X) and idx.n_clusters > 100 and len(idx.levels) >= 3
    C = rng.uniform(-1.2, 1.2, (40, 3))
    A = rng.normal(size=(40, 3))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    si, vi = idx.query(C, A, cfg.cone_half_angle_rad)
    assert np.all(np.diff(si) >= 0)
    for k in range(40):  # no point twice
        assert len(np.unique(vi[si == k])) == np.count_nonzero(si == k)
    kept = 0
    for k in range(40):
        rate = film_rate_m_s(C[k], A[k], X, N, p, cfg.standoff_m)
        painted = set(np.flatnonzero(rate > 0).tolist())
        cand = set(vi[si == k].tolist())
        assert painted <= cand
        kept += len(cand)
    assert kept < 0.5 * 40 * len(X)  # and it does cull


def test_cone_culling_kernel_on_analytic_nodes():
    from autoseg_sim.paint.spray_model import _keep_fused

    # one bell at the origin spraying down -z with a 30 degree half angle; nodes of radius 0.05 m
    bell, axis = np.zeros((1, 3)), np.array([[0.0, 0.0, -1.0]])
    centers = np.array([
        [0.0, 0.0, 0.02],    # the bell inside its sphere: kept whatever its normals
        [0.0, 0.0, -0.3],    # straight below, normals up at the bell: kept
        [0.0, 0.0, -0.3],    # straight below, every normal facing away (down): dropped
        [0.5, 0.0, -0.3],    # 59 degrees off the axis, the sphere 5 degrees: outside the cone
        [0.2, 0.0, -0.3],    # centre 33.7 degrees off the axis, outside; its sphere (8 degrees) reaches in
        [0.0, 0.0, 0.3],     # behind the bell: dropped
    ])
    radii = np.full(6, 0.05)
    axes = np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, -1.0], [0, 0, 1.0], [0, 0, 1.0], [0, 0, 1.0]])
    spread = np.full(6, 0.1)
    got = _keep_fused(centers, radii, axes, spread, np.arange(6), np.zeros(6, np.int64), bell, axis,
                      math.radians(30.0), math.inf)
    assert got.tolist() == [True, True, False, False, True, False]
    # with a reach of 0.3 m: the sphere straight below (0.25-0.35 m away) is kept, one at 0.36 m not
    far = np.array([[0.0, 0.0, -0.41]])
    got = _keep_fused(np.r_[centers[1:2], far], radii[:2], axes[:2], spread[:2], np.arange(2), np.zeros(2, np.int64),
                      bell, axis, math.radians(30.0), 0.3)
    assert got.tolist() == [True, False]


def test_the_film_builds_leave_out_what_is_beyond_their_reach():
    # a plate 0.2 m below the bell and a second one 1.2 m below it, seen past the first's edge:
    # the spray reaches both; with the reach of 1 m only the near one gets film, by both builds
    from autoseg_sim.geometry.primitives import plane
    from autoseg_sim.geometry.surface import Surface
    from autoseg_sim.paint.deposition import DepositionSolver
    from autoseg_sim.paint.film_influence import FilmInfluence
    from autoseg_sim.paint.spray_model import REACH_M, pair_rate_terms
    from autoseg_sim.trajectory import Trajectory

    V1, F1 = plane(0.3, 0.3, 0.02)
    V2, F2 = plane(1.0, 1.0, 0.05)
    V = np.r_[V1 + [0.05, -0.15, 0.0], V2 + [-0.5, -0.5, -1.0]]
    F = np.r_[F1, F2 + len(V1)]
    s = Surface(V, F)
    near = np.arange(len(V1))
    T = np.tile(np.diag([1.0, -1.0, -1.0, 1.0]), (2, 1, 1))   # spray axis -z
    T[:, :3, 3] = [[0.0, -0.1, 0.2], [0.0, 0.1, 0.2]]
    traj = Trajectory.from_arrays([0.0, 0.2], T, [True, True])
    cfg = SprayConfig()
    for kw in ({"max_distance_m": 10.0}, {}):
        film = DepositionSolver(s, cfg, **kw).deposit(traj).thickness_um
        dense = DepositionSolver(s, cfg, **kw).deposit(traj, dense=True).thickness_um
        np.testing.assert_allclose(film, dense, rtol=1e-9, atol=1e-12)
        assert film[near].max() > 1.0
        if kw:
            assert film[len(V1):].max() > 0.01 * film[near].max()   # the far plate is painted
        else:
            assert REACH_M == 1.0 and film[len(V1):].max() == 0.0
    A = FilmInfluence(s, cfg, s.vertices, s.vertex_normals).matrix(
        T[:, :3, 3], T[:, :3, 2], np.array([0.1, 0.1]), np.array([[0], [0]]), np.ones((2, 1)), 1)
    assert A[len(V1):].nnz == 0 and A[near].nnz > 0
    # the kernel's default has no reach
    k, _, _ = pair_rate_terms(T[:1, :3, 3], T[:1, :3, 2], s.vertices, s.vertex_normals, np.zeros(len(V), np.int64),
                              np.arange(len(V)), 0.2)
    assert (k >= len(V1)).any()


def test_compiled_pair_terms_give_the_rate_of_film_rate_m_s():
    from autoseg_sim.paint.spray_model import pair_rate_terms

    cfg = SprayConfig()
    p = cfg.make_profile()
    rng = np.random.default_rng(21)
    bells = np.c_[rng.uniform(-0.1, 0.1, (30, 2)), rng.uniform(0.15, 0.3, 30)]
    axes = np.c_[rng.normal(scale=0.2, size=(30, 2)), -np.ones(30)]
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    X = np.c_[rng.uniform(-0.3, 0.3, (400, 2)), rng.uniform(-0.05, 0.4, 400)]  # some behind the bells
    N = rng.normal(size=(400, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)  # some facing away
    si = rng.integers(0, 30, 20_000)
    vi = rng.integers(0, 400, 20_000)
    want = film_rate_m_s(bells[si], axes[si], X[vi], N[vi], p, cfg.standoff_m)
    k, r, g = pair_rate_terms(bells, axes, X, N, si, vi, cfg.standoff_m)
    got = np.zeros(len(si))
    got[k] = p.rate_m_s(r) * g
    assert 0 < np.count_nonzero(want) < len(want) and len(k) < len(si)
    assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * want.max())
    assert np.array_equal(got > 0, want > 0)
