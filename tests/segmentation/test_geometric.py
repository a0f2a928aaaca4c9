"""The geometric stage: face rules, clean-up, one minimum per cell, and the expected results of issue 3
on analytic meshes and on the built-in scenes."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.config import from_mapping
from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation.geometric import (
    GeometricConfig,
    GeometricStage,
    cells_from_watershed,
    clean_up_cells,
    face_labels_from_vertices,
)
from autoseg_sim.segmentation.height_fields import surface_curvature
from autoseg_sim.segmentation.result import Segmentation
from autoseg_sim.segmentation.watershed import watershed


# ------------------------------------------------------------------ helpers
def run(surface, **kw):
    return GeometricStage(GeometricConfig(**kw)).segment(surface, Segmentation(surface, ()))


def boundary_faces(surface, labels):
    fa = surface.face_adjacency
    d = labels[fa[:, 0]] != labels[fa[:, 1]]
    out = np.zeros(surface.n_faces, dtype=bool)
    out[fa[d, 0]] = True
    out[fa[d, 1]] = True
    return out


def assert_cells_edge_connected(surface, labels):
    for c in np.unique(labels):
        sub = surface.submesh(labels == c).surface
        assert sub.n_components == 1, f"cell {c} has {sub.n_components} edge-connected pieces"


def assert_one_minimum_per_cell(st):
    """Each cell is the home (most of the surrounding face area) of exactly one surviving minimum,
    which is a lowest vertex of the smoothed height within the cell's own watershed region.  A vertex
    shared by several edge-connected components counts once per component (the stage splits it)."""
    s, lab = st.surface, st.face_labels
    h = st.vertex_fields["height"]
    mins = np.array([c.info["minimum_vertex"] for c in st.cells])
    vf = s.vertex_faces.tocsr()
    comp = s.face_components
    for c, v in enumerate(mins):
        faces = vf[v].indices
        cell_comp = np.unique(comp[lab == c])
        assert len(cell_comp) == 1  # a cell never spans two components
        faces = faces[comp[faces] == cell_comp[0]]
        w = np.bincount(lab[faces], weights=s.face_areas[faces], minlength=st.n_cells)
        assert int(np.argmax(w)) == c
        assert h[v] == pytest.approx(st.cells[c].info["minimum_height"])
    assert len(set(zip(mins.tolist(), [int(comp[lab == c][0]) for c in range(st.n_cells)]))) == st.n_cells


def sharp_box(size=(1.0, 0.8, 0.6), edge=0.04):
    import trimesh

    m = trimesh.creation.box(size)
    V, F = trimesh.remesh.subdivide_to_size(m.vertices, m.faces, edge)
    return Surface(V, F)


def facet_of_faces(s):
    n = s.face_normals
    ax = np.argmax(np.abs(n), axis=1)
    return ax * 2 + (n[np.arange(len(n)), ax] > 0)


# --------------------------------------------------------------- face rules
def test_face_rule_majority_then_lowest_vertex():
    F = np.array([[0, 1, 2], [1, 2, 3], [2, 3, 4], [3, 4, 5]])
    lab = np.array([0, 0, 1, 2, 2, 1])
    h = np.array([0.0, 1.0, 0.3, 0.2, 2.0, 0.2])
    out = face_labels_from_vertices(F, lab, h)
    # [0,0,1] -> 0; [0,1,2] all differ, lowest vertex is 3 (0.2) -> 2; [1,2,2] -> 2; [2,2,1] -> 2
    assert out.tolist() == [0, 2, 2, 2]
    # tie on the lowest height -> lower region id
    out = face_labels_from_vertices(np.array([[0, 1, 2]]), np.array([5, 3, 4]), np.array([1.0, 0.5, 0.5]))
    assert out.tolist() == [3]


def test_clean_up_keeps_largest_piece_and_moves_small_ones_to_most_shared_neighbour():
    # an 8 x 3 grid of quads (48 faces): cell 0 on x < 4 and an island of cell 0 (one quad) inside
    # cell 1; a strip of cell 2 on 7 < x with a one-face piece of cell 2 stuck to cell 0
    s = Surface(*P.plane(8.0, 3.0, 1.0))
    cx, cy = s.face_centroids[:, 0], s.face_centroids[:, 1]
    lab = np.where(cx < 4, 0, np.where(cx < 7, 1, 2))
    island = (cx > 5) & (cx < 6) & (cy > 1) & (cy < 2)
    lab[island] = 0
    stuck = np.flatnonzero((cx < 1) & (cy > 2))[:1]
    lab[stuck] = 2
    lab0 = lab.copy()
    out = clean_up_cells(s.face_adjacency, s.face_areas, lab)
    assert np.array_equal(lab, lab0)  # input untouched
    assert np.all(out[island] == 1) and np.all(out[stuck] == 0)
    expected = np.where(cx < 4, 0, np.where(cx < 7, 1, 2))
    assert np.array_equal(out, expected)
    assert_cells_edge_connected(s, out)


def test_cell_without_faces_is_merged_by_the_watershed_rule():
    # a hexagon fan: the centre is a deep minimum of its own region but owns no face
    ang = np.arange(6) * np.pi / 3
    ring1 = np.c_[np.cos(ang), np.sin(ang), 0 * ang]
    V = np.r_[[[0.0, 0, 0]], ring1, 2 * ring1]
    F = np.r_[[[0, 1 + i, 1 + (i + 1) % 6] for i in range(6)],
              [[1 + i, 7 + i, 7 + (i + 1) % 6] for i in range(6)],
              [[1 + i, 7 + (i + 1) % 6, 1 + (i + 1) % 6] for i in range(6)]]
    s = Surface(V, F)
    h = np.r_[0.5, np.ones(6), np.zeros(6)]
    ws = watershed(s.vertex_adjacency, h, merge_tolerance=0.2)
    assert ws.n_regions == 2 and ws.labels[0] == 1
    labels, ws2, rounds = cells_from_watershed(s.faces, s.face_areas, s.face_adjacency, s.vertex_adjacency, h, ws)
    assert ws2.n_regions == 1 and rounds == 2
    assert ws2.merge_forced.tolist() == [True]
    assert np.all(labels == 0)


# ------------------------------------------------------------ analytic meshes
def test_sharp_box_gives_one_cell_per_facet():
    s = sharp_box()
    st = run(s)
    assert st.n_cells == 6
    facet = facet_of_faces(s)
    cells = set()
    for f in range(6):
        vals, cnt = np.unique(st.face_labels[facet == f], return_counts=True)
        assert cnt.max() / (facet == f).sum() >= 0.95
        cells.add(int(vals[np.argmax(cnt)]))
    assert len(cells) == 6
    assert_cells_edge_connected(s, st.face_labels)
    assert_one_minimum_per_cell(st)
    assert np.array_equal(st.parent_face, np.arange(s.n_faces))
    assert len(st.adjacency) == 12  # the 12 edges of the box


def test_noisy_box_still_one_cell_per_facet_and_boundaries_carry_the_curvature():
    rng = np.random.default_rng(5)
    s0 = sharp_box(edge=0.03)
    s = Surface(s0.vertices + rng.normal(size=s0.vertices.shape) * 0.0005, s0.faces)
    st = run(s)
    assert st.n_cells == 6
    assert st.parameters["watershed"]["minima"] > 50  # the noise made many minima, merging removed them
    rms = surface_curvature(s).rms[s.faces].mean(axis=1)
    b = boundary_faces(s, st.face_labels)
    A = s.face_areas
    assert (rms[b] @ A[b] / A[b].sum()) >= 3 * (rms[~b] @ A[~b] / A[~b].sum())
    assert_cells_edge_connected(s, st.face_labels)
    assert_one_minimum_per_cell(st)


@pytest.mark.parametrize("height, options", [("rms", {}), ("abs_gaussian", {}),
                                             ("normal_covariance", {"merge_tolerance": 0.25})])
def test_sphere_is_one_cell_for_every_height(height, options):
    # the k-ring normal covariance follows the mesh: on an icosphere it is ~20% lower at the twelve
    # valence-5 vertices (smaller rings), so it needs a larger merge tolerance than the curvatures
    s = Surface(*P.sphere(0.8, 0.06))
    st = run(s, height=height, **options)
    assert st.n_cells == 1
    assert st.cells[0].face_count == s.n_faces
    assert st.cells[0].boundary_loops == 0
    assert st.cells[0].mean_rms_curvature_per_m == pytest.approx(1 / 0.8, rel=0.01)


def test_two_components_are_separate_cells_and_bowtie_vertex_is_split():
    V1, F1 = P.sphere(0.5, 0.1)
    V2, F2 = P.sphere(0.5, 0.1)
    s = Surface(np.r_[V1, V2 + [2.0, 0, 0]], np.r_[F1, F2 + len(V1)])
    st = run(s)
    assert st.n_cells == 2
    assert set(st.face_labels[: len(F1)].tolist()) != set(st.face_labels[len(F1):].tolist())
    # two planes touching at one vertex (a bow-tie): cells never span the two fans
    a = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    bow = Surface(a, [[0, 1, 2], [0, 3, 4]])
    st = run(bow)
    assert st.n_cells == 2 and st.face_labels.tolist() in ([0, 1], [1, 0])


def test_absolute_tolerances_and_parameters():
    s = sharp_box()
    st = run(s, tolerance_mode="absolute", merge_tolerance=1e6)
    assert st.n_cells == 1  # everything merges
    p = st.parameters
    assert p["merge_tolerance_abs"] == 1e6 and p["height"] == "rms" and p["height_unit"] == "1/m"
    st2 = run(s)
    assert st2.parameters["merge_tolerance_abs"] == pytest.approx(0.15 * st2.parameters["height_range"])
    info = st2.cells[0].info
    assert set(info) >= {"minimum_vertex", "minimum_height", "depth", "height"}
    assert info["depth"] >= st2.parameters["merge_tolerance_abs"]


def test_min_cell_area_merges_thin_facets_into_their_neighbours():
    # a slab 1 x 1 x 0.2 m: four side facets of 0.2 m^2 between two 1 m^2 faces
    s = sharp_box(size=(1.0, 1.0, 0.2), edge=0.025)
    assert run(s).n_cells == 6
    st = run(s, min_cell_area_m2=0.25)
    assert st.n_cells == 2
    assert all(c.area_m2 > 1.0 for c in st.cells)
    assert sum(c.area_m2 for c in st.cells) == pytest.approx(2.8)
    assert st.parameters["watershed"]["forced_merges"] == 4
    assert_cells_edge_connected(s, st.face_labels)
    assert_one_minimum_per_cell(st)
    # a component smaller than the limit stays (it has no neighbour to merge into)
    tiny = Surface(*P.sphere(0.05, 0.01))
    assert run(tiny, min_cell_area_m2=1.0).n_cells == 1


def test_smoothing_length_is_converted_to_steps_by_the_edge_length():
    coarse, fine = sharp_box(edge=0.06), sharp_box(edge=0.02)
    a, b = run(coarse), run(fine)
    assert a.parameters["smoothing_steps_used"] < b.parameters["smoothing_steps_used"]
    assert a.n_cells == b.n_cells == 6
    assert run(fine, smoothing_steps=0).parameters["smoothing_steps_used"] == 0


def test_config_from_mapping_checks_values():
    c = from_mapping(GeometricConfig, {"height": "normal_covariance", "rings": 3, "merge_tolerance": 0.2},
                     section="geometric")
    assert c.rings == 3 and c.height == "normal_covariance"
    with pytest.raises(InputError, match=r"\[geometric\] height"):
        from_mapping(GeometricConfig, {"height": "curly"}, section="geometric")
    with pytest.raises(InputError, match="merge_tolerance"):
        from_mapping(GeometricConfig, {"merge_tolerance": -1.0}, section="geometric")
    with pytest.raises(InputError, match="unknown key 'tolerance'"):
        from_mapping(GeometricConfig, {"tolerance": 0.1}, section="geometric")
    with pytest.raises(InputError, match="GeometricConfig"):
        GeometricStage({"height": "rms"})
    with pytest.raises(InputError, match="Surface"):
        GeometricStage().segment("not a surface")


def test_does_not_modify_the_surface_and_is_deterministic():
    s = sharp_box(edge=0.08)
    V0 = np.array(s.vertices)
    a = run(s)
    b = run(Surface(s.vertices, s.faces))
    assert np.array_equal(a.face_labels, b.face_labels)
    assert np.array_equal(np.asarray(s.vertices), V0)


# ----------------------------------------------------------------- the scenes
@pytest.fixture(scope="module")
def registry():
    return pytest.importorskip("autoseg_sim.scenes.registry")


def panel_match(st, labels, panel):
    A = st.surface.face_areas
    m = labels == panel
    w = np.bincount(st.face_labels[m], weights=A[m], minlength=st.n_cells)
    c = int(np.argmax(w))
    cover = w[c] / A[m].sum()
    cell_area = A[st.face_labels == c].sum()
    return c, cover, w[c] / cell_area


@pytest.mark.parametrize("resolution", [None, 0.04])
def test_cuboid_corner_three_cells_one_per_facet(registry, resolution):
    sc = registry.scene("cuboid_corner", resolution=resolution)
    st = run(sc.surface)
    assert st.n_cells == 3
    labels = np.asarray(sc.panel_labels)
    facets = np.unique(labels)
    assert len(facets) == 3
    cells = set()
    for f in facets:
        m = labels == f
        vals, cnt = np.unique(st.face_labels[m], return_counts=True)
        assert cnt.max() / m.sum() >= 0.95, f
        cells.add(int(vals[np.argmax(cnt)]))
    assert len(cells) == 3
    assert_cells_edge_connected(sc.surface, st.face_labels)
    assert_one_minimum_per_cell(st)


@pytest.mark.parametrize("name", ["sphere_cap", "extruded_hole"])
def test_sphere_cap_and_extruded_hole_are_one_cell(registry, name):
    sc = registry.scene(name)
    st = run(sc.surface)
    assert st.n_cells == 1
    assert_one_minimum_per_cell(st)


@pytest.mark.slow
def test_focus_panels(registry):
    """The curvature basins are the panels.  Checked with the footprint merge off: with the default
    (cells under the spray footprint, pi R^2 = 0.071 m^2, join a neighbour) a 0.09 m^2 piece of the
    rear window frame joins the tailgate, whose purity drops from 0.83 to 0.74, by design: a strip
    narrower than the spray is painted with its neighbour (checked below)."""
    sc = registry.scene("focus")
    s = sc.surface
    st = run(s, min_cell_area_m2=0.0)
    merged = run(s)
    assert merged.n_cells < st.n_cells
    assert all(c.area_m2 >= 0.0707 for c in merged.cells if not c.info.get("small"))
    labels = np.asarray(sc.panel_labels)
    assert 6 <= st.n_cells <= 14
    for panel in ("hood", "roof", "tailgate", "left_side", "right_side"):
        _, cover, purity = panel_match(st, labels, panel)
        assert cover >= 0.90, (panel, cover)
        assert purity >= 0.80, (panel, purity)
    rms = surface_curvature(s).rms[s.faces].mean(axis=1)
    b = boundary_faces(s, st.face_labels)
    A = s.face_areas
    assert (rms[b] @ A[b] / A[b].sum()) >= 3 * (rms[~b] @ A[~b] / A[~b].sum())
    assert_cells_edge_connected(s, st.face_labels)
    assert_one_minimum_per_cell(st)


# ------------------------------------------------------------ the race car
@pytest.mark.slow
def test_race_car_segments_without_error(shared_meshes):
    """The TORCS car (56 artist parts, 190 pieces glued by repair into 54 components) segments cleanly.

    How well the cells match the artist's parts is measured for the report, not asserted: the
    per-face labels file has one line per face of the OBJ in file order, but repair merges, drops
    duplicate faces and refines (no face map), so labels are compared on the unrepaired surface.
    """
    import trimesh

    from autoseg_sim.geometry.load import load_surface

    obj = shared_meshes / "torcs_car8-trb1_parts.obj"
    s = load_surface(obj)
    st = run(s)
    assert st.n_cells >= s.n_components
    assert_cells_edge_connected(s, st.face_labels)
    assert_one_minimum_per_cell(st)
    # unrepaired, in file order: the labels file maps one to one
    m = trimesh.load(obj, process=False, force="mesh")
    labels = np.loadtxt(shared_meshes / "torcs_car8-trb1_face_labels.txt", dtype=np.int64)
    assert labels.shape == (len(m.faces),)
    raw = Surface(m.vertices, m.faces)
    st_raw = run(raw)
    assert_one_minimum_per_cell(st_raw)
    W = np.zeros((st_raw.n_cells, labels.max() + 1))
    np.add.at(W, (st_raw.face_labels, labels), raw.face_areas)
    purity = W.max(axis=1).sum() / raw.area
    coverage = W.max(axis=0).sum() / raw.area
    assert 0 < purity <= 1 + 1e-12 and 0 < coverage <= 1 + 1e-12
