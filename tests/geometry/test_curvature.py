"""Curvature against analytic ground truth on ~10k-vertex primitives.

Normalisations used below (all RMS over the vertices named in each test):

* sphere / cylinder: ``rel_rms(k, k_true, scale) = sqrt(mean((k - k_true)^2)) / scale``
  with ``scale = 1/r``, separately for ``k_max`` and ``k_min``;
* torus: pooled over both principal curvatures,
  ``sqrt(mean((k_max - k1)^2 + (k_min - k2)^2) / 2) / sqrt(mean(k1^2 + k2^2) / 2)``
  (RMS error over RMS of the true |k|).

Boundary vertices have one-sided estimates; the accuracy targets are asserted
on interior vertices (those on no boundary edge), and the boundary rows are
checked separately with looser bounds where the brief makes no claim.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.curvature import (
    Curvature,
    corner_areas,
    curvature,
    curvature_tensor,
    fitted_vertex_normals,
    tangent_frames,
    vertex_measures,
)
from autoseg_sim.geometry.vertex_measures import topology_from_faces as _topology_from_faces
from autoseg_sim.geometry.surface import Surface

R_SPHERE = 1.5
R_HEMI = 0.8
TORUS_R, TORUS_r = 2.0, 0.5
R_CYL = 0.3


def rel_rms(k, k_true, scale):
    return float(np.sqrt(np.mean((np.asarray(k) - k_true) ** 2)) / scale)


def line_angle_deg(a, b):
    """Angle between the lines spanned by the rows of a and b (sign-free), degrees."""
    c = np.abs(np.einsum("ij,ij->i", a, b)) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return np.degrees(np.arccos(np.clip(c, 0.0, 1.0)))


def random_rigid(seed):
    rng = np.random.default_rng(seed)
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    T = np.eye(4)
    T[:3, :3] = q
    T[:3, 3] = rng.uniform(-5, 5, 3)
    return T


def torus_truth(V):
    u = np.arctan2(V[:, 1], V[:, 0])
    v = np.arctan2(V[:, 2], np.hypot(V[:, 0], V[:, 1]) - TORUS_R)
    k1 = np.full(len(V), 1.0 / TORUS_r)
    k2 = np.cos(v) / (TORUS_R + TORUS_r * np.cos(v))
    d_tube = np.stack([-np.sin(v) * np.cos(u), -np.sin(v) * np.sin(u), np.cos(v)], 1)  # direction of k1
    d_ring = np.stack([-np.sin(u), np.cos(u), np.zeros_like(u)], 1)  # direction of k2
    normal = np.stack([np.cos(v) * np.cos(u), np.cos(v) * np.sin(u), np.sin(v)], 1)
    return k1, k2, d_tube, d_ring, normal


def assert_frames(c: Curvature, used=None):
    used = np.ones(c.n_vertices, bool) if used is None else used
    d1, d2, n = c.dir_max[used], c.dir_min[used], c.normals[used]
    np.testing.assert_allclose(np.linalg.norm(d1, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d2, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    assert np.abs(np.einsum("ij,ij->i", d1, d2)).max() < 1e-12
    assert np.abs(np.einsum("ij,ij->i", d1, n)).max() < 1e-12
    assert np.abs(np.einsum("ij,ij->i", d2, n)).max() < 1e-12
    assert np.all(c.k_max >= c.k_min)


# ------------------------------------------------------------------ meshes (about 10k vertices, seeded)
@pytest.fixture(scope="module")
def sphere():
    return Surface(*P.sphere(R_SPHERE, R_SPHERE * 0.033), name="icosphere")


@pytest.fixture(scope="module")
def hemisphere():
    return Surface(*P.hemisphere(R_HEMI, R_HEMI * 0.025, jitter=0.1, seed=7), name="hemisphere")


@pytest.fixture(scope="module")
def torus():
    return Surface(*P.torus(TORUS_R, TORUS_r, 0.07, jitter=0.2, seed=3), name="torus")


@pytest.fixture(scope="module")
def cylinder():
    return Surface(*P.cylinder(R_CYL, 1.0, 0.0137, jitter=0.2, seed=5), name="cylinder")


def plane_with_hole(seed=2):
    V, F = P.plane(2.0, 1.0, 0.02, jitter=0.2, seed=seed)
    c = V[F].mean(axis=1)
    keep = np.hypot(c[:, 0] - 1.0, c[:, 1] - 0.5) > 0.2
    return Surface(V, F).submesh(keep).surface


def test_meshes_have_the_intended_size_and_are_valid(sphere, hemisphere, torus, cylinder):
    for s in (sphere, hemisphere, torus, cylinder):
        assert 9_000 <= s.n_vertices <= 11_000, (s.name, s.n_vertices)
        # jitter levels are chosen so that no triangle folds over
        assert np.degrees(s.corner_angles.min()) > 5.0, s.name
        assert s.is_edge_manifold


# ------------------------------------------------------------------ accuracy
def test_icosphere_is_umbilic_with_k_equal_one_over_r(sphere):
    c = curvature(sphere)
    k = 1.0 / R_SPHERE
    assert rel_rms(c.k_max, k, k) < 0.01
    assert rel_rms(c.k_min, k, k) < 0.01
    assert c.umbilic.all() and not c.flat.any()
    # positive with respect to the outward normal
    assert np.all(np.einsum("ij,ij->i", c.normals, sphere.vertices) > 0)
    assert c.k_min.min() > 0
    # angle-defect Gaussian curvature: 1/r^2 (measured 0.03 % RMS here)
    assert rel_rms(c.gaussian, k * k, k * k) < 0.005
    np.testing.assert_allclose(c.mean, k, rtol=0.01)
    np.testing.assert_allclose(c.rms, k, rtol=0.01)
    assert_frames(c)


def test_jittered_hemisphere_interior_is_umbilic(hemisphere):
    c = curvature(hemisphere)
    inner = ~c.boundary
    assert c.boundary.sum() > 100 and inner.sum() > 9_000
    k = 1.0 / R_HEMI
    assert rel_rms(c.k_max[inner], k, k) < 0.01
    assert rel_rms(c.k_min[inner], k, k) < 0.01
    assert c.umbilic[inner].all()
    # boundary rows: no target in the brief; measured 0.04 % on this mesh, bounded loosely
    assert rel_rms(c.k_max[~inner], k, k) < 0.05
    assert rel_rms(c.k_min[~inner], k, k) < 0.05
    # Gaussian: angle defect inside, k_max * k_min on the rim
    assert rel_rms(c.gaussian[inner], k * k, k * k) < 0.06
    np.testing.assert_array_equal(c.gaussian[~inner], (c.k_max * c.k_min)[~inner])
    assert_frames(c)


def test_jittered_torus_principal_curvatures_and_directions(torus):
    c = curvature(torus)
    assert not c.boundary.any()
    k1, k2, d_tube, d_ring, normal = torus_truth(torus.vertices)
    # k1 = 1/r > k2 everywhere on this torus, so k_max pairs with k1
    err = np.sqrt(np.mean(((c.k_max - k1) ** 2 + (c.k_min - k2) ** 2) / 2))
    scale = np.sqrt(np.mean((k1 ** 2 + k2 ** 2) / 2))
    assert err / scale < 0.02  # measured 0.40 %
    # directions where the curvatures are distinct: |k1 - k2| > 0.1 |k1| (here: everywhere)
    distinct = np.abs(k1 - k2) > 0.1 * np.abs(k1)
    assert distinct.mean() > 0.99
    a_max = line_angle_deg(c.dir_max[distinct], d_tube[distinct])
    a_min = line_angle_deg(c.dir_min[distinct], d_ring[distinct])
    assert np.sqrt(np.mean(a_max ** 2)) < 5.0  # measured 0.19 degrees
    assert np.sqrt(np.mean(a_min ** 2)) < 5.0
    # the outward normal is used and the inner equator is saddle-shaped (k_min < 0)
    assert np.all(np.einsum("ij,ij->i", c.normals, normal) > 0.999)
    inner_eq = np.cos(np.arctan2(torus.vertices[:, 2], np.hypot(*torus.vertices[:, :2].T) - TORUS_R)) < -0.9
    assert np.all(c.k_min[inner_eq] < 0) and np.all(c.gaussian_tensor[inner_eq] < 0)
    assert not c.umbilic.any()
    assert_frames(c)


def test_torus_fitted_normals_beat_angle_weighted_normals(torus):
    """The reason for the quadric fit: angle-weighted normals limit the tensor to ~3.7 % here."""
    k1, k2, _, _, normal = torus_truth(torus.vertices)

    def angle_err(N):
        return float(np.sqrt(np.mean(np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", N, normal), -1, 1))) ** 2)))

    fitted = fitted_vertex_normals(torus.vertices, torus.faces, torus.vertex_normals)
    assert angle_err(fitted) < angle_err(torus.vertex_normals) / 3
    scale = np.sqrt(np.mean((k1 ** 2 + k2 ** 2) / 2))

    def k_err(c):
        return np.sqrt(np.mean(((c.k_max - k1) ** 2 + (c.k_min - k2) ** 2) / 2)) / scale

    with_angle = curvature(torus, normals=torus.vertex_normals)
    with_exact = curvature(torus, normals=normal)
    default = curvature(torus)
    assert k_err(default) < k_err(with_angle) / 3
    assert k_err(with_exact) < 0.01
    np.testing.assert_allclose(default.normals, fitted, atol=1e-12)


def test_cylinder_curvatures_and_axis_direction(cylinder):
    c = curvature(cylinder)
    inner = ~c.boundary
    assert c.boundary.sum() > 200
    k = 1.0 / R_CYL
    assert rel_rms(c.k_max[inner], k, k) < 0.01  # measured 0.02 %
    assert rel_rms(c.k_min[inner], 0.0, k) < 0.01
    axis = np.tile([0.0, 0.0, 1.0], (cylinder.n_vertices, 1))
    ang = line_angle_deg(c.dir_min, axis)
    assert ang[inner].max() < 2.0  # every interior vertex within 2 degrees (measured max 0.02)
    # boundary rows (the two rims): no target in the brief; measured 0.1 % and 0.02 degrees here
    assert rel_rms(c.k_max[~inner], k, k) < 0.05
    assert np.sqrt(np.mean(ang[~inner] ** 2)) < 2.0
    assert not c.umbilic[inner].any()
    assert_frames(c)


def test_rigidly_moved_plane_is_flat_and_umbilic():
    V, F = P.plane(2.0, 1.0, 0.02, jitter=0.2, seed=11)
    s = Surface(V, F).transformed(random_rigid(4))
    c = curvature(s)
    h = c.local_edge_length
    assert np.all(np.abs(c.k_max) * h < 1e-6) and np.all(np.abs(c.k_min) * h < 1e-6)
    assert np.all(np.abs(c.gaussian) * h * h < 1e-6)
    assert c.flat.all() and c.umbilic.all()
    n = c.normals - c.normals.mean(axis=0)
    assert np.abs(n).max() < 1e-9
    assert_frames(c)


# ------------------------------------------------------------------ Gauss-Bonnet
def _gb_cases():
    return {
        "sphere": (lambda: Surface(*P.sphere(1.0, 0.1)), 2),
        "torus": (lambda: Surface(*P.torus(2.0, 0.5, 0.1, jitter=0.2, seed=1)), 0),
        "hemisphere": (lambda: Surface(*P.hemisphere(1.0, 0.05, jitter=0.1, seed=2)), 1),
        "cylinder": (lambda: Surface(*P.cylinder(0.3, 1.0, 0.03, jitter=0.2, seed=3)), 0),
        "cylinder_panel": (lambda: Surface(*P.cylinder(0.3, 1.0, 0.03, angle=2.0, jitter=0.2, seed=4)), 1),
        "plane_with_hole": (plane_with_hole, 0),
    }


@pytest.mark.parametrize("name", list(_gb_cases()))
def test_gauss_bonnet_to_1e9(name):
    make, chi = _gb_cases()[name]
    s = make()
    assert s.euler_characteristic == chi
    c = curvature(s)
    total = c.angle_defect.sum() + c.boundary_turning.sum()
    assert abs(total - 2 * math.pi * chi) < 1e-9
    assert abs(c.gauss_bonnet_residual) < 1e-9
    assert c.euler_characteristic == chi
    # the two terms live on disjoint vertex sets
    assert np.all(c.angle_defect[c.boundary] == 0) and np.all(c.boundary_turning[~c.boundary] == 0)
    if not c.boundary.any():
        assert abs(c.angle_defect.sum() - 2 * math.pi * chi) < 1e-9


def test_gauss_bonnet_with_a_vertex_on_two_boundary_loops():
    # two triangles sharing only a vertex (a bow tie): that vertex has 4 boundary edges, chi = V - E + F = 1
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0.2], [0, -1, 0.1]], float)
    F = np.array([[0, 1, 2], [0, 3, 4]])
    s = Surface(V, F)
    c = curvature(s)
    assert abs(c.gauss_bonnet_residual) < 1e-12
    assert c.euler_characteristic == 1


# ------------------------------------------------------------------ conventions and invariances
def test_flipped_winding_negates_and_swaps_curvatures(torus):
    c = curvature(torus)
    flipped = curvature(Surface(torus.vertices, torus.faces[:, ::-1]))
    np.testing.assert_allclose(flipped.normals, -c.normals, atol=1e-12)
    np.testing.assert_allclose(flipped.k_max, -c.k_min, atol=1e-9)
    np.testing.assert_allclose(flipped.k_min, -c.k_max, atol=1e-9)


def test_rigid_motion_invariance(torus):
    T = random_rigid(9)
    c = curvature(torus)
    m = curvature(torus.transformed(T))
    np.testing.assert_allclose(m.k_max, c.k_max, atol=1e-8)
    np.testing.assert_allclose(m.k_min, c.k_min, atol=1e-8)
    assert line_angle_deg(m.dir_max, c.dir_max @ T[:3, :3].T).max() < 1e-4


def test_scaling_scales_curvature(sphere):
    small = Surface(sphere.vertices * 1e-3, sphere.faces)
    c, cs = curvature(sphere), curvature(small)
    np.testing.assert_allclose(cs.k_max, c.k_max * 1e3, rtol=1e-8)
    np.testing.assert_allclose(cs.gaussian, c.gaussian * 1e6, rtol=1e-8)


def test_inputs_not_modified_and_outputs_read_only(torus):
    V0, F0 = torus.vertices.copy(), torus.faces.copy()
    N_in = torus.vertex_normals.copy() * 2.0  # not unit: normalised inside, the argument untouched
    N_keep = N_in.copy()
    c = curvature(torus, normals=N_in)
    np.testing.assert_array_equal(N_in, N_keep)
    np.testing.assert_array_equal(torus.vertices, V0)
    np.testing.assert_array_equal(torus.faces, F0)
    np.testing.assert_allclose(c.normals, torus.vertex_normals, atol=1e-15)
    n_before = torus.vertex_normals.copy()
    fitted_vertex_normals(torus.vertices, torus.faces, torus.vertex_normals)
    curvature_tensor(torus.vertices, torus.faces, torus.vertex_normals)
    np.testing.assert_array_equal(torus.vertex_normals, n_before)
    for name in ("k_max", "k_min", "dir_max", "dir_min", "normals", "gaussian", "angle_defect",
                 "boundary_turning", "mean", "rms", "flat", "umbilic", "boundary", "local_edge_length"):
        arr = getattr(c, name)
        assert not arr.flags.writeable, name
    with pytest.raises(Exception):
        c.k_max = np.zeros(3)


def test_surface_curvature_property_is_cached(sphere):
    c = sphere.curvature
    assert isinstance(c, Curvature) and sphere.curvature is c
    np.testing.assert_allclose(c.k_max, curvature(sphere).k_max)


# ------------------------------------------------------------------ helpers and report
def test_face_helpers_and_summary(hemisphere):
    c = curvature(hemisphere)
    F = hemisphere.faces
    np.testing.assert_allclose(c.face_rms(), c.rms[F].mean(axis=1))
    two = np.stack([c.k_max, c.k_min], axis=1)
    assert c.face_mean(two).shape == (hemisphere.n_faces, 2)
    with pytest.raises(InputError):
        c.face_mean(np.zeros(5))
    s = c.summary()
    json.dumps(s)  # plain types only
    assert s["euler_characteristic"] == 1
    assert abs(s["total_curvature"] - 2 * math.pi) < 1e-9
    assert abs(s["gauss_bonnet_residual"]) < 1e-9
    assert s["integral_gaussian"] == pytest.approx(c.angle_defect.sum())
    k = 1.0 / R_HEMI
    for key in ("k_max", "k_min", "rms", "mean"):
        st = s[key]
        assert st["min"] <= st["p1"] <= st["p5"] <= st["median"] <= st["p95"] <= st["p99"] <= st["max"]
        assert st["median"] == pytest.approx(k, rel=0.01)
    assert s["umbilic_fraction"] > 0.95 and s["flat_fraction"] == 0.0


def test_corner_areas_match_surface_vertex_areas():
    # a mesh with obtuse triangles
    rng = np.random.default_rng(5)
    V, F = P.plane(1.0, 1.0, 0.1)
    V = V + np.c_[rng.uniform(-0.04, 0.04, (len(V), 2)), rng.uniform(-0.02, 0.02, len(V))]
    s = Surface(V, F)
    ca = corner_areas(s.vertices, s.faces)
    assert (s.corner_angles > math.pi / 2).any()
    np.testing.assert_allclose(ca.sum(axis=1), s.face_areas, rtol=1e-12)
    va = np.bincount(s.faces.ravel(), weights=ca.ravel(), minlength=s.n_vertices)
    np.testing.assert_allclose(va, s.vertex_areas, rtol=1e-10, atol=1e-15)


def test_tangent_frames_are_orthonormal():
    rng = np.random.default_rng(3)
    n = rng.normal(size=(500, 3))
    n[:3] = [[1, 0, 0], [0, 0, -1], [0, 1, 0]]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t1, t2 = tangent_frames(n)
    np.testing.assert_allclose(np.cross(t1, t2), n, atol=1e-12)
    assert np.abs(np.einsum("ij,ij->i", t1, n)).max() < 1e-12


def test_fit_keeps_angle_weighted_normals_at_a_crease():
    # a plane folded by 90 degrees along the grid line x = 0: the crease is no smooth height field
    h = 0.05
    V, F = P.plane(1.0, 1.0, h)
    x0 = V[:, 0] - 0.5
    V = np.c_[np.minimum(x0, 0.0), V[:, 1], np.maximum(x0, 0.0)]
    s = Surface(V, F)
    n, resid = fitted_vertex_normals(s.vertices, s.faces, s.vertex_normals, return_residual=True)
    crease = (np.abs(x0) < 1e-9) & ~s.boundary_vertices
    assert crease.sum() == 19
    assert np.all(resid[crease] > 0.02)
    np.testing.assert_array_equal(n[crease], s.vertex_normals[crease])
    # beyond the 2-ring of the crease both faces are flat and the fit is exact
    far = np.abs(x0) > 2.5 * h
    assert np.all(resid[far] < 1e-9)
    np.testing.assert_allclose(n[far], s.vertex_normals[far], atol=1e-9)
    c = curvature(s)
    assert np.all(np.isfinite(c.k_max))
    assert c.rms[crease].min() > 0.25 / h and np.abs(c.k_max[far]).max() * h < 1e-6


def test_unreferenced_and_degenerate_elements_stay_finite():
    V, F = P.cylinder(0.3, 0.5, 0.05, jitter=0.2, seed=8)
    V = np.vstack([V, [[5.0, 5.0, 5.0]], V[F[0]].mean(axis=0, keepdims=True)])
    iso = len(V) - 2
    mid = len(V) - 1
    # a zero-area sliver: its third vertex on the first edge's midpoint
    a, b = F[0, 0], F[0, 1]
    V[mid] = 0.5 * (V[a] + V[b])
    F = np.vstack([F, [[a, b, mid]]])
    s = Surface(V, F)
    c = curvature(s)
    for name in ("k_max", "k_min", "dir_max", "dir_min", "gaussian", "rms", "mean"):
        assert np.all(np.isfinite(getattr(c, name))), name
    assert c.k_max[iso] == 0 and c.k_min[iso] == 0 and not c.umbilic[iso] and not c.flat[iso]
    np.testing.assert_array_equal(c.normals[iso], 0.0)


def test_bad_input_is_refused_with_one_line_messages(sphere):
    with pytest.raises(InputError, match="needs a Surface"):
        curvature(np.zeros((3, 3)))
    with pytest.raises(InputError, match="shape"):
        curvature(sphere, normals=np.ones((3, 3)))
    bad = sphere.vertex_normals.copy()
    bad[0] = np.nan
    with pytest.raises(InputError, match="NaN"):
        curvature(sphere, normals=bad)
    bad[0] = 0.0
    with pytest.raises(InputError, match="zero"):
        curvature(sphere, normals=bad)
    for kw in ({"umbilic_rtol": -1.0}, {"flat_tol": float("nan")}, {"max_fit_residual": "x"}):
        with pytest.raises(InputError) as e:
            curvature(sphere, **kw)
        assert "\n" not in str(e.value)


def test_real_meshes_give_finite_orthonormal_results(shared_meshes):
    """Raw third-party exports (not repaired: may be non-manifold) never give NaN or broken frames."""
    import trimesh

    for path in sorted(shared_meshes.glob("*.obj")):
        m = trimesh.load(path, force="mesh", process=False)
        s = Surface(np.asarray(m.vertices), np.asarray(m.faces))
        c = curvature(s)
        used = s.referenced
        for name in ("k_max", "k_min", "dir_max", "dir_min", "gaussian", "rms"):
            assert np.all(np.isfinite(getattr(c, name))), (path.name, name)
        assert np.all(c.k_max >= c.k_min)
        d1, d2 = c.dir_max[used], c.dir_min[used]
        assert np.abs(np.einsum("ij,ij->i", d1, d2)).max() < 1e-9, path.name
        if s.is_edge_manifold:
            assert abs(c.gauss_bonnet_residual) < 1e-8, path.name


def test_vertex_measures_match_the_surface_caches(hemisphere):
    s = hemisphere
    ang_sum, normals, area, h = vertex_measures(s.vertices, s.faces)
    ref = np.bincount(s.faces.ravel(), weights=s.corner_angles.ravel(), minlength=s.n_vertices)
    np.testing.assert_allclose(ang_sum, ref, atol=1e-12)
    np.testing.assert_allclose(normals, s.vertex_normals, atol=1e-12)
    np.testing.assert_allclose(area, s.vertex_areas, rtol=1e-10)
    # mean length of the face edges at a vertex lies between the shortest and longest of them
    L = s.edge_lengths
    lo = np.full(s.n_vertices, np.inf)
    hi = np.zeros(s.n_vertices)
    for i in range(3):
        np.minimum.at(lo, s.faces[:, i], L.min(axis=1))
        np.maximum.at(hi, s.faces[:, i], L.max(axis=1))
    assert np.all((h >= lo - 1e-15) & (h <= hi + 1e-15))


@pytest.mark.parametrize("case", ["cylinder_panel", "nonmanifold_and_self_edge", "unreferenced_vertex"])
def test_topology_from_faces_matches_surface(case):
    if case == "cylinder_panel":
        V, F = P.cylinder(0.3, 0.5, 0.05, angle=2.0, jitter=0.2, seed=1)
    else:
        V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [2, 2, 2]], float)
        F = np.array([[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 2, 4]]) if case == "nonmanifold_and_self_edge" \
            else np.array([[0, 1, 2], [1, 0, 3]])
    s = Surface(V, F)
    A, nb, chi = _topology_from_faces(s.faces, s.n_vertices)
    assert chi == s.euler_characteristic
    be = s.boundary_edges
    np.testing.assert_array_equal(nb, np.bincount(be.ravel(), minlength=s.n_vertices))
    assert (A != s.vertex_adjacency).nnz == 0


def test_result_does_not_depend_on_which_surface_caches_exist(torus):
    fresh = Surface(torus.vertices, torus.faces)
    a = curvature(fresh)
    warm = Surface(torus.vertices, torus.faces)
    for name in ("vertex_adjacency", "boundary_edges", "euler_characteristic", "vertex_normals", "vertex_areas"):
        getattr(warm, name)
    b = curvature(warm)
    for name in ("k_max", "k_min", "dir_max", "normals", "gaussian", "angle_defect"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
