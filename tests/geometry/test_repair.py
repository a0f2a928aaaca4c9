"""Tests of autoseg_sim.geometry.repair against known answers and on the shared messy meshes."""
import math

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from autoseg_sim.config import from_mapping
from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.load import read_mesh
from autoseg_sim.geometry.repair import (
    RepairConfig,
    make_manifold,
    non_manifold_vertices,
    refine_long_edges,
    repair_mesh,
)
from autoseg_sim.geometry.surface import Surface

NO_REFINE = RepairConfig(refine=False)


# ----------------------------------------------------------- independent checks
def fan_count(s: Surface) -> int:
    """Number of (vertex, fan) pairs, built from Surface's own edge tables (not repair's code)."""
    F = s.faces
    ef = s.edge_faces[s.edge_face_counts == 2]
    e = s.edges[s.edge_face_counts == 2]
    rows, cols = [], []
    for end in (0, 1):
        v = e[:, end]
        ia = (F[ef[:, 0]] == v[:, None]).argmax(axis=1)
        ib = (F[ef[:, 1]] == v[:, None]).argmax(axis=1)
        rows.append(3 * ef[:, 0] + ia)
        cols.append(3 * ef[:, 1] + ib)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    G = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * s.n_faces,) * 2)
    return connected_components(G, directed=False)[0]


def assert_clean(s: Surface, report=None):
    """Edge-manifold, every vertex a single fan, and each orientable component consistently wound."""
    assert s.is_edge_manifold
    assert s.referenced.all()
    assert fan_count(s) == s.n_vertices  # one fan per vertex: no non-manifold vertex
    he = np.stack([s.faces, np.roll(s.faces, -1, axis=1)], axis=2).reshape(-1, 2)
    if report is not None:
        orientable = np.asarray(report.components_orientable)[np.repeat(s.face_components, 3)]
        he = he[orientable]
    # every interior edge traversed in opposite directions: no directed half-edge twice
    assert len(np.unique(he, axis=0)) == len(he)
    if report is not None:
        assert report.counts_consistent
        assert report.face_origin.shape == (s.n_faces,) and not report.face_origin.flags.writeable
        assert "face_origin" not in report.to_dict()
        assert report.vertices_after == s.n_vertices and report.faces_after == s.n_faces
        # per-component flags follow Surface.face_components
        bface = s.edge_faces[s.edge_face_counts == 1, 0]
        closed = np.bincount(s.face_components[bface], minlength=s.n_components) == 0
        assert report.n_components == s.n_components
        assert report.components_closed == tuple(bool(c) for c in closed)


def signed_volume(s: Surface) -> float:
    V, F = s.vertices, s.faces
    return float(np.einsum("ij,ij->i", V[F[:, 0]], np.cross(V[F[:, 1]], V[F[:, 2]])).sum() / 6.0)


def outward_fraction(s: Surface) -> float:
    """Fraction of faces of a mesh centred at the origin whose normal points away from it."""
    return float(np.mean(np.einsum("ij,ij->i", s.face_normals, s.face_centroids) > 0))


# ----------------------------------------------------------------- shared meshes
SHARED = ["torcs_car8-trb1_parts.obj", "cgal_holes.obj", "utah_teapot_panda3d.obj"]


def distinct_face_area(V, F) -> float:
    """Area of the input counting faces with the same three corner positions once (independent of repair)."""
    corners = np.round(V[F], 9)
    key = np.sort(corners.view([("x", float), ("y", float), ("z", float)]).reshape(len(F), 3), axis=1)
    _, first = np.unique(key.view(np.float64).reshape(len(F), 9), axis=0, return_index=True)
    Fd = F[np.sort(first)]
    return float(0.5 * np.linalg.norm(np.cross(V[Fd[:, 1]] - V[Fd[:, 0]], V[Fd[:, 2]] - V[Fd[:, 0]]), axis=1).sum())


def assert_faces_inside_origins(s: Surface, V, F, origin, tol):
    """Each output face lies in its input face: centroid on the input plane, barycentric coordinates >= 0."""
    A, B, C = (V[F[origin, i]] for i in range(3))
    p = s.face_centroids
    n = np.cross(B - A, C - A)
    area2 = np.linalg.norm(n, axis=1)
    nu = n / area2[:, None]
    assert np.abs(np.einsum("ij,ij->i", p - A, nu)).max() < tol
    for X, Y in ((A, B), (B, C), (C, A)):  # signed sub-areas, relative to the face
        w = np.einsum("ij,ij->i", np.cross(Y - X, p - X), nu) / area2
        assert w.min() > -1e-6


@pytest.mark.parametrize("name", SHARED)
def test_shared_meshes_repaired(shared_meshes, name):
    V, F = read_mesh(shared_meshes / name)
    s, rep = repair_mesh(V, F)
    assert_clean(s, rep)
    assert_faces_inside_origins(s, V, F, rep.face_origin, 1e-5)
    assert all(rep.components_orientable)
    assert rep.vertices_before == len(V) and rep.faces_before == len(F)
    assert rep.area_before_m2 == pytest.approx(Surface(V, F).area, rel=1e-12)
    # area changes only by dropped duplicate/degenerate faces and tiny components ...
    expected = (rep.area_before_m2 - rep.duplicate_faces_area_m2 - rep.degenerate_faces_area_m2
                - sum(rep.dropped_component_areas_m2))
    assert s.area == pytest.approx(expected, rel=1e-6)
    assert sum(rep.dropped_component_areas_m2) < 0.01 * rep.area_before_m2
    # ... so it is within 1% of the input's surface (each distinct triangle counted once)
    assert abs(s.area - distinct_face_area(V, F)) < 0.01 * distinct_face_area(V, F)
    # refinement reached its target
    assert not rep.refinement_capped
    assert s.edge_lengths.max() <= rep.target_edge_length_m * (1 + 1e-12)
    assert rep.faces_after >= rep.faces_before - rep.duplicate_faces_dropped - rep.faces_dropped_with_components


def test_torcs_report_counts(shared_meshes):
    """The TORCS car is glued from artist parts: merging joins them and makes non-manifold edges."""
    V, F = read_mesh(shared_meshes / "torcs_car8-trb1_parts.obj")
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert_clean(s, rep)
    assert rep.merged_vertices > 0 and rep.non_manifold_edges_split > 0
    assert rep.vertices_added_by_splitting >= rep.non_manifold_vertices_split > 0
    # the inner roof panel duplicates part of the main body with opposite winding
    assert rep.duplicate_faces_dropped > 0
    assert rep.faces_after == rep.faces_before - rep.duplicate_faces_dropped - rep.degenerate_faces_dropped \
        - rep.faces_dropped_with_components
    d = rep.to_dict()
    assert isinstance(d["dropped_component_areas_m2"], list) and len(d["components_closed"]) == rep.n_components


# ------------------------------------------------------------------- synthetic
def test_clean_mesh_is_unchanged():
    V, F = P.torus(2.0, 0.5, 0.2, jitter=0.3, seed=1)
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert np.array_equal(s.vertices, V) and np.array_equal(s.faces, F)
    assert rep.merged_vertices == rep.faces_flipped == rep.vertices_added_by_splitting == 0
    assert rep.components_closed == (True,) and rep.components_orientable == (True,)


def test_inputs_not_modified():
    V, F = P.sphere(1.0, 0.4)
    F = F.copy()
    F[::3] = F[::3, ::-1]
    V0, F0 = V.copy(), F.copy()
    repair_mesh(V, F)
    assert np.array_equal(V, V0) and np.array_equal(F, F0)


def test_duplicated_vertices_merged_exactly(rng):
    V, F = P.plane(1.0, 0.5, 0.1)
    diag = math.hypot(1.0, 0.5)
    # triangle soup: every face gets its own three corners, moved by far less than the tolerance
    Vs = V[F].reshape(-1, 3) + rng.uniform(-1e-8, 1e-8, (3 * len(F), 3)) * diag
    Fs = np.arange(3 * len(F)).reshape(-1, 3)
    s, rep = repair_mesh(Vs, Fs, RepairConfig(refine=False, merge_tolerance=1e-6))
    assert rep.merged_vertices == 3 * len(F) - len(V)
    assert s.n_vertices == len(V) and s.n_faces == len(F)
    assert s.n_components == 1 and s.euler_characteristic == 1
    assert s.area == pytest.approx(0.5, rel=1e-6)
    assert_clean(s, rep)


def test_merge_exact_fallback_on_hash_collisions(monkeypatch, rng):
    from autoseg_sim.geometry import repair as R

    V = np.round(rng.random((600, 3)), 1)  # a coarse lattice: many exact duplicates
    F = np.arange(600).reshape(-1, 3)
    V1, F1, k1 = R.merge_duplicate_vertices(V, F, 0.0)
    assert k1 == 600 - len(np.unique(V, axis=0))
    monkeypatch.setattr(R, "_mix64", lambda x: x & np.uint64(0))  # every point hashes alike
    V2, F2, k2 = R.merge_duplicate_vertices(V, F, 0.0)
    assert k2 == k1 and np.array_equal(V1, V2) and np.array_equal(F1, F2)
    assert np.array_equal(V1[F1], V[F])  # every corner kept its position


def test_vertices_beyond_tolerance_not_merged():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1 + 1e-4, 0, 0], [1, 1, 0]], float)
    F = np.array([[0, 1, 2], [3, 4, 2]])
    s, rep = repair_mesh(V, F, RepairConfig(refine=False, merge_tolerance=1e-6))
    # not merged: the two triangles only touch at vertex 2, which is then split as a bowtie
    assert rep.merged_vertices == 0 and rep.non_manifold_vertices_split == 1 and s.n_components == 2
    s, rep = repair_mesh(V, F, RepairConfig(refine=False, merge_tolerance=1e-3))
    assert rep.merged_vertices == 1 and s.n_vertices == 4 and s.n_components == 1
    assert rep.vertices_added_by_splitting == 0


def test_duplicate_and_flipped_duplicate_faces():
    V, F = P.sphere(1.0, 0.3)
    extra = np.stack([F[5], F[7][::-1], F[9][[1, 2, 0]]])  # same, flipped, rotated
    s, rep = repair_mesh(V, np.concatenate([F, extra]), NO_REFINE)
    assert rep.duplicate_faces_dropped == 3
    assert np.array_equal(rep.face_origin, np.arange(len(F)))  # the first copy is kept
    assert s.n_faces == len(F) and s.area == pytest.approx(Surface(V, F).area, rel=1e-12)
    assert rep.duplicate_faces_area_m2 == pytest.approx(Surface(V, extra).area, rel=1e-12)
    assert rep.faces_flipped == 0 and outward_fraction(s) == 1.0
    assert_clean(s, rep)


def test_degenerate_faces_dropped():
    V, F = P.sphere(1.0, 0.3)
    a, b = F[0, 0], F[0, 1]
    mid = 0.5 * (V[a] + V[b])
    V2 = np.concatenate([V, mid[None]])
    bad = np.array([[a, a, b], [a, b, len(V)]])  # repeated index; collinear corners
    s, rep = repair_mesh(V2, np.concatenate([F, bad]), NO_REFINE)
    assert rep.degenerate_faces_dropped == 2
    assert rep.unreferenced_vertices_dropped == 1  # the midpoint was only used by the sliver
    assert s.n_faces == len(F) and s.n_vertices == len(V)
    assert_clean(s, rep)


def test_three_faces_on_one_edge():
    # a flat square (two faces on the diagonal 0-2) and a vertical fin on the same diagonal
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 1]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [2, 0, 4]])
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert rep.non_manifold_edges_split == 1
    assert rep.non_manifold_vertices_split == 2 and rep.vertices_added_by_splitting == 2
    assert s.n_vertices == 7 and s.n_faces == 3
    assert_clean(s, rep)
    # the flat continuation stays glued; the fin is cut loose along the edge
    z = s.vertices[s.faces][:, :, 2].max(axis=1)
    flat = np.flatnonzero(z == 0)
    assert s.face_components[flat[0]] == s.face_components[flat[1]]
    assert s.n_components == 2


def test_fin_along_a_plate():
    V, F = P.plane(1.0, 1.0, 0.1)  # 11 x 11 grid, vertex (i, j) = 11 i + j
    # a vertical fin strip standing on the grid line y = 0.5, sharing its 10 edges
    line = np.array([11 * i + 5 for i in range(11)])
    top = len(V) + np.arange(11)
    Vt = V[line] + [0, 0, 0.1]
    fin = np.concatenate([np.stack([line[:-1], line[1:], top[1:]], 1), np.stack([line[:-1], top[1:], top[:-1]], 1)])
    s, rep = repair_mesh(np.concatenate([V, Vt]), np.concatenate([F, fin]), NO_REFINE)
    assert rep.non_manifold_edges_split == 10
    assert_clean(s, rep)
    assert s.n_components == 2
    plate = s.submesh(s.face_components == 0).surface
    assert plate.n_faces == len(F) and plate.area == pytest.approx(1.0) and plate.euler_characteristic == 1
    assert rep.vertices_added_by_splitting == 11  # the fin's bottom row gets its own vertices


def test_bowtie_vertex_split():
    V = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    F = np.array([[0, 1, 2], [0, 3, 4]])
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert rep.non_manifold_edges_split == 0
    assert rep.non_manifold_vertices_split == 1 and rep.vertices_added_by_splitting == 1
    assert s.n_vertices == 6 and s.n_components == 2
    assert np.allclose(s.vertices[5], V[0])
    assert_clean(s, rep)
    assert non_manifold_vertices(F).tolist() == [0]
    assert non_manifold_vertices(s.faces).tolist() == []


def test_two_cubes_touching_along_an_edge():
    import trimesh

    a, b = trimesh.creation.box(), trimesh.creation.box()
    b.apply_translation([1.0, 1.0, 0.0])
    V = np.concatenate([a.vertices, b.vertices])
    F = np.concatenate([a.faces, b.faces + 8])
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert rep.merged_vertices == 2 and rep.non_manifold_edges_split == 1
    assert_clean(s, rep)
    # each cube's walls stay together: two closed unit cubes
    assert rep.components_closed == (True, True) and s.n_vertices == 16
    for c in range(2):
        assert signed_volume(s.submesh(s.face_components == c).surface) == pytest.approx(1.0)


def test_mixed_winding_sphere_fixed_outward(rng):
    V, F = P.sphere(1.5, 0.2)
    flip = rng.random(len(F)) < 0.3
    F2 = F.copy()
    F2[flip] = F2[flip][:, ::-1]
    s, rep = repair_mesh(V, F2, NO_REFINE)
    assert rep.faces_flipped == flip.sum() and rep.components_flipped_outward == 0
    assert outward_fraction(s) == 1.0
    assert signed_volume(s) > 0 and signed_volume(s) == pytest.approx(4 / 3 * math.pi * 1.5**3, rel=0.02)
    assert_clean(s, rep)
    # mostly inward: the minority is re-wound, then the whole sphere turned outward
    s, rep = repair_mesh(V, np.where(flip[:, None], F, F[:, ::-1]), NO_REFINE)
    assert rep.faces_flipped == flip.sum() and rep.components_flipped_outward == 1
    assert outward_fraction(s) == 1.0 and signed_volume(s) > 0


def test_inward_sphere_flipped_outward():
    V, F = P.sphere(1.0, 0.2)
    s, rep = repair_mesh(V, F[:, ::-1], NO_REFINE)
    assert rep.components_flipped_outward == 1 and rep.faces_flipped == 0
    assert rep.components_closed == (True,)
    assert outward_fraction(s) == 1.0 and signed_volume(s) > 0
    s, rep = repair_mesh(V, F[:, ::-1], RepairConfig(refine=False, orient_outward=False))
    assert rep.components_flipped_outward == 0 and signed_volume(s) < 0


def test_open_inward_hemisphere_keeps_majority_winding():
    V, F = P.hemisphere(1.0, 0.2)
    s, rep = repair_mesh(V, F[:, ::-1], NO_REFINE)  # open: no volume to decide, winding kept
    assert rep.components_closed == (False,) and rep.components_flipped_outward == 0
    assert outward_fraction(s) == 0.0


def test_tiny_component_dropped_and_listed():
    V, F = P.sphere(1.0, 0.2)
    tiny = np.array([[5, 5, 5], [5.001, 5, 5], [5, 5.001, 5]], float)
    tiny_area = 0.5 * 0.001**2
    big_tri = np.array([[-5, -5, -5], [-4.5, -5, -5], [-5, -4.5, -5]], float)  # 0.125 m^2: kept
    V2 = np.concatenate([V, tiny, big_tri])
    F2 = np.concatenate([F, [[len(V), len(V) + 1, len(V) + 2]], [[len(V) + 3, len(V) + 4, len(V) + 5]]])
    s, rep = repair_mesh(V2, F2, NO_REFINE)
    assert rep.components_dropped == 1
    assert rep.dropped_component_areas_m2 == pytest.approx((tiny_area,), rel=1e-6)
    assert rep.faces_dropped_with_components == 1 and rep.vertices_dropped_with_components == 3
    assert s.n_components == 2 and s.n_vertices == len(V) + 3
    assert s.area == pytest.approx(Surface(V, F).area + 0.125, rel=1e-12)
    assert_clean(s, rep)
    s, rep = repair_mesh(V2, F2, RepairConfig(refine=False, min_component_area_fraction=0.0))
    assert rep.components_dropped == 0 and s.n_components == 3


def test_long_thin_strip_refined():
    # ten 1 m x 1 cm quads stacked in y: twenty needle triangles
    V, F = P.parametric_grid(lambda u, v: np.stack([u, v, np.zeros_like(u)], 1), 1, 10, (0, 1.0), (0, 0.1))
    s0 = Surface(V, F)
    target = 0.02
    s, rep = repair_mesh(V, F, RepairConfig(target_edge_length_m=target))
    assert rep.target_edge_length_m == target and not rep.refinement_capped
    assert s.edge_lengths.max() <= target
    assert abs(s.area - s0.area) <= 1e-12 * s0.area
    assert_clean(s, rep)
    # conforming: still one disk bounded by the rectangle (no T-junction slits), all facing +z
    assert s.n_components == 1 and s.euler_characteristic == 1 and len(s.boundary_loops) == 1
    be = s.boundary_edges
    assert np.linalg.norm(s.vertices[be[:, 0]] - s.vertices[be[:, 1]], axis=1).sum() == pytest.approx(2.2)
    assert np.all(s.face_normals[:, 2] > 0.999)
    assert rep.edges_split_by_refinement == s.n_vertices - len(V)
    assert_faces_inside_origins(s, V, F, rep.face_origin, 1e-12)
    assert np.allclose(np.bincount(rep.face_origin, weights=s.face_areas), s0.face_areas, rtol=1e-12)
    # longest-edge bisection never halves the smallest angle more than once (Rosenberg-Stenger)
    assert s.corner_angles.min() >= 0.5 * s0.corner_angles.min() * (1 - 1e-9)


def test_refinement_cap():
    V, F = P.plane(1.0, 1.0, 0.5)
    V0, F0 = V.copy(), F.copy()
    V2, F2, parent, n_split, capped = refine_long_edges(V, F, 0.01, max_faces=100)
    assert np.array_equal(V, V0) and np.array_equal(F, F0)  # inputs untouched
    assert capped and len(F2) <= 100 and n_split > 0
    assert np.array_equal(np.unique(parent), np.arange(len(F)))
    s = Surface(V2, F2)
    assert s.area == pytest.approx(1.0, rel=1e-12) and s.is_edge_manifold
    s, rep = repair_mesh(V, F, RepairConfig(target_edge_length_m=0.01, max_refined_faces=100))
    assert rep.refinement_capped and s.n_faces <= 100


def test_default_target_from_diagonal():
    V, F = P.plane(2.0, 1.0, 0.5)
    s, rep = repair_mesh(V, F)
    assert rep.target_edge_length_m == pytest.approx(math.hypot(2.0, 1.0) / 100)
    assert s.edge_lengths.max() <= rep.target_edge_length_m
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert rep.edges_split_by_refinement == 0 and s.n_faces == len(F)


def test_moebius_strip_left_and_reported():
    n = 40
    u = np.linspace(0, 2 * np.pi, n, endpoint=False)
    Va = np.stack([(1 + 0.3 * np.cos(u / 2)) * np.cos(u), (1 + 0.3 * np.cos(u / 2)) * np.sin(u), 0.3 * np.sin(u / 2)], 1)
    Vb = np.stack([(1 - 0.3 * np.cos(u / 2)) * np.cos(u), (1 - 0.3 * np.cos(u / 2)) * np.sin(u), -0.3 * np.sin(u / 2)], 1)
    V = np.concatenate([Va, Vb])
    i = np.arange(n)
    j = (i + 1) % n
    # across the seam (i = n-1 -> 0) the two rims swap: a half twist
    a, b = i, n + i
    c = np.where(j == 0, n + j, j)
    d = np.where(j == 0, j, n + j)
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([c, b, d], 1)])
    s, rep = repair_mesh(V, F, NO_REFINE)
    assert s.is_edge_manifold and s.euler_characteristic == 0
    # one boundary curve of 2n edges (it cannot follow a coherent winding on a Moebius strip)
    be = s.edges[s.edge_face_counts == 1]
    assert len(be) == 2 * n
    G = sp.coo_matrix((np.ones(len(be)), (be[:, 0], be[:, 1])), shape=(s.n_vertices,) * 2)
    assert connected_components(G, directed=False)[0] == 1
    assert rep.non_orientable_components == 1 and rep.components_orientable == (False,)
    assert rep.faces_flipped == 0 and np.array_equal(s.faces, F)


def test_random_soups_become_manifold():
    """Random triangle soups on few vertices: every kind of non-manifold configuration at once."""
    for seed in range(40):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(8, 30))
        V = rng.normal(size=(n, 3))
        F = np.array([rng.choice(n, 3, replace=False) for _ in range(int(rng.integers(10, 120)))])
        s, rep = repair_mesh(V, F, RepairConfig(refine=False, min_component_area_fraction=0.0))
        assert_clean(s, rep)
        assert s.area == pytest.approx(rep.area_before_m2 - rep.duplicate_faces_area_m2, rel=1e-9)
        V2, F2, info = make_manifold(V, np.unique(np.sort(F, axis=1), axis=0))
        assert len(non_manifold_vertices(F2, len(V2))) == 0 and Surface(V2, F2).is_edge_manifold


# ------------------------------------------------------------------ refusals/config
@pytest.mark.parametrize("V, F, words", [
    (np.zeros((0, 3)), np.zeros((0, 3), int), "no vertices"),
    (np.eye(3), np.zeros((0, 3), int), "no faces"),
    (np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]]), np.array([[0, 1, 2]]), "NaN"),
    (np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0]], float), np.array([[0, 1, 2], [0, 0, 1]]), "zero-area"),
    (np.eye(3), np.array([[0, 1, 5]]), "out of range"),
])
def test_bad_arrays_refused(V, F, words):
    with pytest.raises(InputError, match=words) as exc:
        repair_mesh(V, F)
    assert "\n" not in str(exc.value)


def test_package_exports():
    import autoseg_sim
    from autoseg_sim.geometry.load import load_surface

    assert autoseg_sim.repair is repair_mesh and autoseg_sim.load_surface is load_surface


def test_config_checked():
    with pytest.raises(InputError, match="merge_tolerance"):
        RepairConfig(merge_tolerance=-1.0)
    with pytest.raises(InputError, match="target_edge_length_m"):
        from_mapping(RepairConfig, {"target_edge_length_m": 0.0}, section="repair")
    with pytest.raises(InputError, match="unknown key"):
        from_mapping(RepairConfig, {"tolerance": 1e-3}, section="repair")
    cfg = from_mapping(RepairConfig, {"target_edge_length_m": 0.05, "refine": False}, section="repair")
    assert cfg.target_edge_length_m == 0.05 and cfg.refine is False and cfg.merge_tolerance == 1e-6
