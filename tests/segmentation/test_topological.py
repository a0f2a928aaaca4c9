import json
import math

import numpy as np
import pytest

from autoseg_sim.config import from_mapping
from autoseg_sim.errors import InputError, StageError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation.result import Segmentation, StageResult
from autoseg_sim.segmentation.topological import (TopologicalConfig, TopologicalStage,
                                                  level_direction_error_deg)
from level_set_check import level_set_curves

triangle = pytest.importorskip("triangle")


# ----------------------------------------------------------------------------- helpers


def polygon_mesh(outer, holes=(), max_area=4e-4):
    """Quality planar mesh (Triangle, min angle 30 deg) of a polygon with polygonal holes, normal +z."""
    pts, segs, inside = [np.asarray(outer, float)], [], []
    off = 0
    for ring in [outer, *holes]:
        k = len(ring)
        segs.append(np.stack([off + np.arange(k), off + (np.arange(k) + 1) % k], 1))
        off += k
    for h in holes:
        pts.append(np.asarray(h, float))
        inside.append(np.asarray(h, float).mean(axis=0))
    geo = {"vertices": np.concatenate(pts), "segments": np.concatenate(segs)}
    if inside:
        geo["holes"] = np.asarray(inside)
    t = triangle.triangulate(geo, f"pq30a{max_area:.10f}")
    V = np.c_[t["vertices"], np.zeros(len(t["vertices"]))]
    F = t["triangles"].astype(np.int64)
    flip = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])[:, 2] < 0
    F[flip] = F[flip][:, ::-1]
    return V, F


def rect(x0, y0, x1, y1):
    return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]


def one_cell(s: Surface, min_cell_area_m2: float | None = None) -> Segmentation:
    """``s`` as one geometric cell; ``min_cell_area_m2`` given: the geometric stage's resolved smallest
    cell area, which the topological stage uses too (default: the spray footprint)."""
    params = {} if min_cell_area_m2 is None else {"min_cell_area_m2_used": float(min_cell_area_m2)}
    geo = StageResult.from_labels("geometric", s, np.zeros(s.n_faces, np.int64), np.arange(s.n_faces),
                                  parameters=params)
    return Segmentation(s, (geo,))


#: The decomposition alone: no small-cell merging, the pruning height of before the spray-derived
#: defaults (0.01 m).  Morse-theory counts are properties of the cut, not of the spray.
EXACT = TopologicalConfig(prune_height_m=0.01, min_cell_width_m=0.0)


def labelled(s: Surface, labels) -> Segmentation:
    _, lab = np.unique(np.asarray(labels), return_inverse=True)
    geo = StageResult.from_labels("geometric", s, lab.reshape(-1), np.arange(s.n_faces))
    return Segmentation(s, (geo,))


def assert_topological_result(seg_in: Segmentation, st: StageResult, *, stub=0.0, samples=12, seed=0,
                              merged_may_fail=False):
    """Cells are disks, monotone (level sets one curve; with ``stub > 0`` shorter extra pieces, i.e.
    pruned boundary wiggles, are tolerated), vertex-disjoint, and partition the input surface.
    ``merged_may_fail``: a cell flagged ``verified: false`` because small cells merged into it (the
    reason says so) must still be a disk, but need not be monotone."""
    s_in = seg_in.surface
    S = st.surface
    # partition: total area, and per input face the pieces add up to it
    assert S.area == pytest.approx(s_in.area, rel=1e-9)
    per_face = np.bincount(st.parent_face, weights=S.face_areas, minlength=s_in.n_faces)
    assert np.allclose(per_face, s_in.face_areas, rtol=1e-8, atol=1e-15)
    # parents: the geometric cell of the input face
    geo = seg_in.stage("geometric")
    for c in st.cells:
        faces = st.face_labels == c.id
        assert set(geo.face_labels[st.parent_face[faces]].tolist()) == {c.parent}
    # vertex-disjoint cells
    owner = np.full(S.n_vertices, -1)
    for k in range(3):
        owner[S.faces[:, k]] = st.face_labels
    for k in range(3):
        assert np.all(owner[S.faces[:, k]] == st.face_labels)
    h = np.asarray(st.vertex_fields["height"])
    rng = np.random.default_rng(seed)
    for c in st.cells:
        sub = S.submesh(st.face_labels == c.id).surface
        assert sub.euler_characteristic == 1 and len(sub.boundary_loops) == 1 and sub.n_components == 1, c
        Fc = S.faces[st.face_labels == c.id]
        used = np.unique(Fc)
        lo, hi = h[used].min(), h[used].max()
        assert hi - lo == pytest.approx(c.info["height_m"], rel=1e-9, abs=1e-12)
        if merged_may_fail and not c.info["verified"]:
            assert c.info["problem"].startswith("merged with") and c.info["absorbed_small_cells"] >= 1, c
            continue
        for t in rng.uniform(lo, hi, samples):
            curves = level_set_curves(S.vertices, Fc, h, t)
            if stub > 0:
                assert len(curves) >= 1 and np.all(curves[1:] < stub), (c.id, t, curves[:4])
            else:
                assert len(curves) == 1, (c.id, t, curves[:4])


# ----------------------------------------------------------------------------- planar cells


def test_flat_rectangle_is_one_cell_swept_across_its_short_side():
    s = Surface(*polygon_mesh(rect(0, 0, 1.0, 0.6)))
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    assert st.n_cells == 1 and st.name == "topological" and st.cuts_surface
    info = st.cells[0].info
    assert info["height_function"] == "planar" and "planar" in info["reason"]
    assert info["height_m"] == pytest.approx(0.6, rel=1e-12)
    assert abs(info["level_direction"][1]) == pytest.approx(1.0, abs=1e-12)  # sweep along y
    assert info["height_sum_h1_m"] is None and info["height_sum_h2_m"] is None
    assert_topological_result(seg, st)


def test_flat_square_with_square_hole_is_four_cells():
    s = Surface(*polygon_mesh(rect(0, 0, 1, 1), [rect(0.35, 0.4, 0.6, 0.7)]))
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    assert st.n_cells == 4
    assert all(c.info["height_function"] == "planar" for c in st.cells)
    # sweep across the shorter total: along y gives 1 + 0.3, along x 1 + 0.25 -> along x
    assert abs(st.cells[0].info["level_direction"][0]) == pytest.approx(1.0, abs=1e-12)
    assert sum(c.info["height_m"] for c in st.cells) == pytest.approx(1.25, rel=1e-9)
    assert_topological_result(seg, st)


def _random_polygon_with_holes(rng, k):
    n = int(rng.integers(5, 12))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    rx, ry = rng.uniform(0.8, 1.2), rng.uniform(0.6, 1.0)
    outer = np.stack([rx * np.cos(ang), ry * np.sin(ang)], 1)  # vertices of an ellipse: convex
    holes, centres, radii = [], [], []
    tries = 0
    while len(holes) < k and tries < 500:
        tries += 1
        r = rng.uniform(0.06, 0.14)
        c = rng.uniform([-rx, -ry], [rx, ry])
        # inside the outer polygon with a margin: test against its edges' inward half-planes
        e = np.roll(outer, -1, 0) - outer
        nrm = np.stack([e[:, 1], -e[:, 0]], 1)
        nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
        if np.any(np.einsum("ij,ij->i", c - outer, nrm) > -(r + 0.08)):  # outward normals
            continue
        if any(np.linalg.norm(c - c2) < r + r2 + 0.08 for c2, r2 in zip(centres, radii)):
            continue
        m = int(rng.integers(3, 8))
        a = np.sort(rng.uniform(0, 2 * np.pi, m))
        if np.max(np.diff(np.r_[a, a[0] + 2 * np.pi])) >= np.pi:
            continue  # the hole must contain its centre (convex polygon around it)
        holes.append(c + r * np.stack([np.cos(a), np.sin(a)], 1))
        centres.append(c)
        radii.append(r)
    return outer, holes


@pytest.mark.parametrize("seed", range(8))
def test_convex_polygon_with_k_convex_holes_gives_3k_plus_1_cells(seed):
    """General position for the chosen sweep direction a: the 2k + 2 events (the lowest and highest
    point of the polygon and of each hole along a) are at distinct heights, more than the level
    tolerance apart, and the first and last hole events are more than the prune height from the
    polygon's ends (a shorter end cell would be pruned into its neighbour)."""
    rng = np.random.default_rng(1000 + seed)
    k = 1 + seed % 4
    outer, holes = _random_polygon_with_holes(rng, k)
    assert len(holes) == k
    s = Surface(*polygon_mesh(outer, holes, max_area=8e-4))
    seg = one_cell(s, min_cell_area_m2=0.0)
    stage = TopologicalStage(EXACT)
    st = stage.segment(s, seg)
    a = np.array(st.cells[0].info["level_direction"])[:2]
    ev_outer = outer @ a
    ev = np.sort(np.concatenate([[ev_outer.min(), ev_outer.max()]] + [[(h @ a).min(), (h @ a).max()] for h in holes]))
    prune = stage.prune_height(s)
    general = np.diff(ev).min() > 1e-3 and ev[1] - ev[0] > prune and ev[-1] - ev[-2] > prune
    if not general:
        pytest.skip("this random instance is not in general position for the chosen direction")
    assert st.n_cells == 3 * k + 1
    assert_topological_result(seg, st)
    # the chosen direction is the best of the candidates: no other tried direction does better
    best = st.cells[0].info["height_sum_m"]
    for ang in np.linspace(0, np.pi, 36, endpoint=False):
        d = np.array([math.cos(ang), math.sin(ang)])
        total = 0.5 * sum(np.abs(np.diff(np.r_[r @ d, (r @ d)[:1]])).sum() for r in [outer, *holes])
        assert best <= total + 1e-9


# ----------------------------------------------------------------------------- curved cells


def extruded_panel_with_hole(W=0.8, L=1.2, R=0.6, hole=(0.3, 0.4, 0.55, 0.8), max_area=6e-4):
    """A cylinder panel: arc length u in [0, W] around, v in [0, L] along the axis (the extrusion),
    with a rectangular window along the principal directions."""
    UV, F = polygon_mesh(rect(0, 0, W, L), [rect(*hole)], max_area)
    u, v = UV[:, 0] - W / 2, UV[:, 1]
    return np.stack([R * np.sin(u / R), v, R * np.cos(u / R)], 1), F


def test_extruded_panel_with_window_picks_h1_and_gives_four_cells():
    s = Surface(*extruded_panel_with_hole())
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    assert st.n_cells == 4
    info = st.cells[0].info
    assert info["height_function"] == "h1" and "smaller sum" in info["reason"]
    # analytic sums: h1 sweeps across the rulings (0.8 + window 0.25), h2 along them (1.2 + 0.4)
    assert info["height_sum_h1_m"] == pytest.approx(1.05, rel=0.01)
    assert info["height_sum_h2_m"] == pytest.approx(1.60, rel=0.01)
    assert sum(c.info["height_m"] for c in st.cells) == pytest.approx(info["height_sum_h1_m"], rel=1e-3)
    assert_topological_result(seg, st)


def test_cylinder_panel_level_sets_follow_dir_min():
    R = 0.5
    V, F = P.cylinder(R, 1.2, 0.03, angle=1.4, jitter=0.3, seed=4)
    s = Surface(V, F)
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    assert st.n_cells == 1
    info = st.cells[0].info
    assert info["height_function"] == "h1"
    S = st.surface
    h = np.asarray(st.vertex_fields["height"])
    axis = np.tile([0.0, 0.0, 1.0], (S.n_faces, 1))  # dir_min of the cylinder: the rulings
    err = level_direction_error_deg(S, h, axis)
    c = S.face_centroids
    theta = np.arctan2(c[:, 1], c[:, 0])
    away = (np.minimum(theta, 1.4 - theta) * R > 0.1) & (np.minimum(c[:, 2], 1.2 - c[:, 2]) > 0.1)
    assert away.sum() > 100
    assert np.nanmax(err[away]) < 5.0
    # h reads in metres across the passes: the arc length
    assert info["height_m"] == pytest.approx(R * 1.4, rel=0.01)


def test_forcing_h2_sweeps_along_the_rulings():
    V, F = P.cylinder(0.5, 1.2, 0.04, angle=1.4, jitter=0.3, seed=5)
    s = Surface(V, F)
    st = TopologicalStage(TopologicalConfig(height_function="h2")).segment(s, one_cell(s))
    assert st.n_cells == 1 and st.cells[0].info["height_function"] == "h2"
    assert st.cells[0].info["height_m"] == pytest.approx(1.2, rel=0.01)


def test_hemisphere_gets_the_single_orientation_and_one_cell():
    s = Surface(*P.hemisphere(1.0, 0.06))
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    assert st.n_cells == 1
    info = st.cells[0].info
    assert info["height_function"] == "single" and "single orientation" in info["reason"]
    a = np.array(info["level_direction"])
    assert abs(a[2]) < 1e-12  # orthogonal to the mean normal (+z): planes containing the normal
    assert_topological_result(seg, st)


# ----------------------------------------------------------------------------- scenes


@pytest.fixture(scope="module")
def scene_fn():
    registry = pytest.importorskip("autoseg_sim.scenes.registry")
    return registry.scene


def test_scene_extruded_hole_gives_four_cells_with_h1(scene_fn):
    sc = scene_fn("extruded_hole", resolution=0.04)
    seg = labelled(sc.surface, sc.panel_labels)
    st = TopologicalStage().segment(sc.surface, seg)
    assert st.n_cells == 4
    assert {c.info["height_function"] for c in st.cells} == {"h1"}
    assert_topological_result(seg, st)


def test_scene_sphere_cap_is_one_cell(scene_fn):
    sc = scene_fn("sphere_cap", resolution=0.05)
    seg = labelled(sc.surface, sc.panel_labels)
    st = TopologicalStage().segment(sc.surface, seg)
    assert st.n_cells == 1
    assert_topological_result(seg, st)


def test_scene_cuboid_corner_facets_are_one_cell_each(scene_fn):
    sc = scene_fn("cuboid_corner", resolution=0.05)
    seg = labelled(sc.surface, sc.panel_labels)
    st = TopologicalStage().segment(sc.surface, seg)
    geo = seg.stage("geometric")
    assert geo.n_cells == 3 and st.n_cells == 3
    assert sorted(c.parent for c in st.cells) == [0, 1, 2]
    assert_topological_result(seg, st)


@pytest.mark.parametrize("spray_thresholds", [False, True])
def test_scene_focus_cells_are_monotone_disks_partitioning_the_surface(scene_fn, spray_thresholds):
    """Without the spray-derived thresholds every cell is a verified monotone disk; with them (the
    defaults) too, except cells that absorbed small cells and say so (still disks)."""
    from autoseg_sim.segmentation.pipeline import segment

    sc = scene_fn("focus", resolution=0.05)
    seg = segment(sc.surface, None if spray_thresholds else {"geometric": {"min_cell_area_m2": 0.0}},
                  stages=["geometric"])
    stage = TopologicalStage(None if spray_thresholds else EXACT)
    st = stage.segment(sc.surface, seg)
    assert st.n_cells >= seg.stage("geometric").n_cells
    prune = stage.prune_height(sc.surface)
    # cells whose boundary is a staircase (watershed cells are whole faces) keep stubs of level set in
    # pruned stairs, each shorter than a few prune heights
    assert_topological_result(seg, st, stub=4 * prune, samples=6, merged_may_fail=spray_thresholds)
    assert (st.parameters["unverified_cells"] > 0) <= spray_thresholds
    for c in st.cells:
        assert c.info["height_function"] in ("h1", "h2", "planar", "single")
        assert c.info["height_sum_m"] > 0


def test_coarsened_cuts_give_the_same_cells_with_fewer_faces_on_focus(scene_fn):
    from autoseg_sim.segmentation.pipeline import segment

    sc = scene_fn("focus", resolution=0.05)
    seg = segment(sc.surface, {"geometric": {"min_cell_area_m2": 0.0}}, stages=["geometric"])
    full = TopologicalStage(EXACT).segment(sc.surface, seg)
    stage = TopologicalStage(TopologicalConfig(coarsen_cuts=True, prune_height_m=0.01, min_cell_width_m=0.0))
    coarse = stage.segment(sc.surface, seg)
    assert coarse.n_cells == full.n_cells
    # the persistence simplification has already removed the noise levels that coarsening used to
    # save most of (focus at 0.05 m: 40 % fewer faces before it, 5 % now)
    assert coarse.surface.n_faces < full.surface.n_faces
    a_full = np.bincount(full.face_labels, full.surface.face_areas)
    a_coarse = np.bincount(coarse.face_labels, coarse.surface.face_areas)
    assert np.allclose(a_coarse, a_full, rtol=1e-9)
    for cf, cc in zip(full.cells, coarse.cells):
        assert cf.info == cc.info  # same height function, heights, verification
    prune = stage.prune_height(sc.surface)
    assert_topological_result(seg, coarse, stub=4 * prune, samples=6)
    with pytest.raises(InputError, match="coarsen_cuts"):
        TopologicalConfig(coarsen_cuts="yes").validate()


# ----------------------------------------------------------------------------- output, config, errors


def test_output_fields_and_json():
    s = Surface(*polygon_mesh(rect(0, 0, 1, 1), [rect(0.35, 0.4, 0.6, 0.7)]))
    seg = one_cell(s)
    st = TopologicalStage().segment(s, seg)
    full = seg.with_stage(st)
    doc = json.loads(json.dumps(full.to_json(), default=lambda o: o.tolist()))
    cells = [c for c in doc["cells"] if c["stage"] == "topological"]
    assert len(cells) == 4
    for c in cells:
        for key in ("height_function", "reason", "height_m", "height_sum_h1_m", "height_sum_h2_m",
                    "height_sum_m", "geometric_cell", "level_direction"):
            assert key in c["info"]
    arrays = full.to_npz_arrays()
    for key in ("topological", "topological_vertices", "topological_faces", "topological_parent_face",
                "topological_height"):
        assert key in arrays
    assert st.parameters["cells"] == 4 and st.parameters["height_functions"]["planar"] == 4
    # deterministic
    st2 = TopologicalStage().segment(s, seg)
    assert np.array_equal(st.face_labels, st2.face_labels)
    assert np.array_equal(st.surface.vertices, st2.surface.vertices)


def test_config_from_toml_table_checks_values():
    cfg = from_mapping(TopologicalConfig, {"candidate_directions": 72, "height_function": "h1"}, section="topological")
    assert cfg.candidate_directions == 72 and cfg.height_function == "h1"
    with pytest.raises(InputError, match="candidate_directions"):
        from_mapping(TopologicalConfig, {"candidate_directions": 12}, section="topological")
    with pytest.raises(InputError, match="height_function"):
        from_mapping(TopologicalConfig, {"height_function": "h3"}, section="topological")
    with pytest.raises(InputError, match="unknown key"):
        from_mapping(TopologicalConfig, {"nonsense": 1}, section="topological")
    with pytest.raises(InputError, match="planar_max_normal_angle_deg"):
        TopologicalStage(TopologicalConfig(planar_max_normal_angle_deg=-1.0))


def test_bad_input_and_impossible_cells():
    s = Surface(*P.plane(1.0, 1.0, 0.25))
    with pytest.raises(InputError, match="Surface"):
        TopologicalStage().segment("not a surface", None)
    with pytest.raises(InputError, match="no stage 'geometric'"):
        TopologicalStage().segment(s, Segmentation(s, ()))
    with pytest.raises(InputError, match="another surface"):
        TopologicalStage().segment(s, one_cell(s), curvature=object())
    # a closed sphere can never be cut into disks by level sets of one height: with
    # require_verified a loud StageError naming the cell ...
    sphere = Surface(*P.sphere(1.0, 0.3))
    with pytest.raises(StageError, match="cell 0.*not a disk"):
        TopologicalStage(TopologicalConfig(require_verified=True)).segment(sphere, one_cell(sphere))
    with pytest.raises(InputError, match="require_verified"):
        TopologicalConfig(require_verified="yes").validate()


def test_cells_that_cannot_be_verified_are_kept_and_flagged():
    # ... and by default the best attempt is kept, its failing cell flagged with the problem,
    # the surface still partitioned (every face in one cell, area preserved)
    sphere = Surface(*P.sphere(1.0, 0.3))
    res = TopologicalStage().segment(sphere, one_cell(sphere))
    assert res.parameters["unverified_cells"] == res.n_cells == 1
    (info,) = [c.info for c in res.cells]
    assert info["verified"] is False and "not a disk" in info["problem"] and "unverified" in info["reason"]
    assert np.isclose(res.surface.area, sphere.area, rtol=1e-9)
    assert np.all(res.face_labels == 0)
    # a cell that verifies says so
    plane = Surface(*P.plane(1.0, 1.0, 0.25))
    ok = TopologicalStage().segment(plane, one_cell(plane))
    assert ok.parameters["unverified_cells"] == 0 and all(c.info["verified"] for c in ok.cells)


# ----------------------------------------------------------------------------- noise is not topology


def _cells_and_areas(s: Surface):
    st = TopologicalStage().segment(s, one_cell(s))
    return st, np.sort(np.bincount(st.face_labels, weights=st.surface.face_areas))


@pytest.mark.parametrize("surface", ["plate_with_window", "sphere_cap"])
def test_vertex_noise_of_a_fifth_of_a_millimetre_changes_no_cell(surface):
    """Seeded vertex noise of 0.2 mm (isotropic, per coordinate): the same number of cells, each as
    large within 2 %, all verified.  Without the spray-derived simplification the noisy plate picks
    noisy principal directions, the noisy cap an inside maximum (found while building this)."""
    from autoseg_sim.scenes.sphere_cap import sphere_cap

    if surface == "plate_with_window":
        V, F = polygon_mesh(rect(0, 0, 1.2, 0.8), [rect(0.45, 0.3, 0.75, 0.5)])
    else:
        V, F = sphere_cap(0.02)[:2]
    clean, a_clean = _cells_and_areas(Surface(V, F))
    rng = np.random.default_rng(7)
    noisy, a_noisy = _cells_and_areas(Surface(V + rng.normal(0.0, 2e-4, V.shape), F))
    assert noisy.n_cells == clean.n_cells >= 1
    assert np.allclose(a_noisy, a_clean, rtol=0.02)
    assert noisy.parameters["unverified_cells"] == clean.parameters["unverified_cells"] == 0
    assert noisy.parameters["persistence_simplification"]["cancelled_extrema"] > 0
