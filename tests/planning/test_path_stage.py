"""The path stage on the hemisphere (paper Fig. 8) against the analytic offsets of a great circle.

Offsets at geodesic distance d of a great circle on a sphere of radius R are small circles of
geodesic curvature tan(d / R) / R, so with the limit k the first split lies at R atan(k R).
"""
import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.planning.offset_passes import covered_faces
from autoseg_sim.planning.path_stage import PathDecomposer, single_cell_segmentation

R = 0.5
SPACING = 0.04


def _first_cell(dec):
    cells = [c for c in dec.stage.cells if c.info["generation"] == 0]
    assert len(cells) == 1
    return cells[0]


def _offset_distance(dec, cell, points):
    """Geodesic distance of points from the great circle through the cell's start curve."""
    P = dec.start_curves[cell.id]
    m = np.linalg.svd(P)[2][2]  # normal of the plane of the great circle (through the centre)
    return R * np.arcsin(np.clip(np.abs(points @ m) / R, 0, 1))


@pytest.mark.parametrize("kR", [0.5, 1.0, 2.0])
def test_first_split_at_R_atan_kR(cap_decompositions, kR):
    dec = cap_decompositions[kR]
    st = dec.stage
    c = _first_cell(dec)
    expected = R * np.arctan(kR)
    # the recorded split levels (signed distance from the start curve)
    assert abs(c.info["split_high_m"] - expected) <= SPACING
    assert abs(-c.info["split_low_m"] - expected) <= SPACING
    # and the geometry: the first cell's boundary off the rim lies on the offset curves there
    sub = st.surface.submesh(st.face_labels == c.id).surface
    bv = np.flatnonzero(sub.boundary_vertices)
    off_rim = bv[sub.vertices[bv, 2] > 0.02]
    d = _offset_distance(dec, c, sub.vertices[off_rim])
    assert len(off_rim) > 20
    assert np.abs(d - expected).max() <= SPACING
    # the start curve is the meridian that halves the integral of K: the plane x = 0
    m = np.linalg.svd(dec.start_curves[c.id])[2][2]
    assert abs(m[0]) > 0.999


def test_limit_one_over_R_gives_three_cells(cap_decompositions, cap):
    dec = cap_decompositions[1.0]
    st = dec.stage
    assert st.n_cells == 3  # paper Fig. 8
    assert [c.parent for c in st.cells] == [0, 0, 0]
    assert sorted(c.info["generation"] for c in st.cells) == [0, 1, 1]
    # the cells tile the cap: areas add up, every face lies in its parent face
    assert sum(c.area_m2 for c in st.cells) == pytest.approx(cap.area, rel=1e-9)
    assert np.bincount(st.parent_face, weights=st.surface.face_areas, minlength=cap.n_faces) == \
        pytest.approx(cap.face_areas, rel=1e-6, abs=1e-12)
    # vertex-disjoint cells
    owner = -np.ones(st.surface.n_vertices, np.int64)
    for k in range(3):
        v = np.unique(st.surface.faces[st.face_labels == k])
        assert np.all(owner[v] == -1)
        owner[v] = k
    # the side caps lie beyond the split on either side (x < 0 and x > 0)
    xs = sorted(float(st.surface.face_centroids[st.face_labels == k, 0].mean()) for k in range(3))
    assert xs[0] < -0.3 and abs(xs[1]) < 0.01 and xs[2] > 0.3


@pytest.mark.parametrize("kR", [0.5, 1.0, 2.0])
def test_passes_within_limit_and_cells_covered(cap_decompositions, kR):
    dec = cap_decompositions[kR]
    st = dec.stage
    limit = kR / R
    for p in dec.passes:
        if p.length_m >= SPACING:
            assert abs(p.mean_geodesic_curvature_per_m) <= limit
    for c in st.cells:
        faces = np.flatnonzero(st.face_labels == c.id)
        cov = covered_faces(st.surface, [p for p in dec.passes if p.cell == c.id], SPACING, SPACING / 5,
                            faces=faces)
        A = st.surface.face_areas[faces]
        assert A[cov].sum() >= 0.99 * A.sum()


def test_passes_of_the_first_cell_are_the_small_circles(cap_decompositions):
    dec = cap_decompositions[1.0]
    c = _first_cell(dec)
    for p in dec.passes:
        if p.cell != c.id or p.fill:
            continue
        d = _offset_distance(dec, c, p.points)
        assert np.abs(d - abs(p.level_m)).max() < 0.01 * R  # a pass is the offset at its level
        if p.length_m > 0.5:
            k = np.tan(abs(p.level_m) / R) / R
            assert abs(p.mean_geodesic_curvature_per_m) == pytest.approx(k, abs=0.05 / R)


def test_distance_field_is_the_signed_offset(cap_decompositions):
    dec = cap_decompositions[1.0]
    st = dec.stage
    c = _first_cell(dec)
    v = np.unique(st.surface.faces[st.face_labels == c.id])
    d = st.vertex_fields["distance"][v]
    exact = _offset_distance(dec, c, st.surface.vertices[v])
    assert np.abs(np.abs(d) - exact).mean() < 2e-3 * R


def test_bad_options():
    with pytest.raises(InputError):
        PathDecomposer(0.0, 1.0)
    with pytest.raises(InputError):
        PathDecomposer(0.1, -1.0)
    from autoseg_sim.geometry.primitives import plane
    from autoseg_sim.geometry.surface import Surface

    s = Surface(*plane(1.0, 1.0, 0.25))
    with pytest.raises(InputError):
        single_cell_segmentation(s, height=np.zeros(3))


def test_piece_without_a_usable_split_is_planned_along_another_direction():
    # cuboid_corner at 3 cm: on one facet the first offset beyond the start curve already
    # bends past the limit near the rounded corner, so the split keeps nothing; the piece must
    # then be planned along another direction rather than accepted with passes over the limit
    from autoseg_sim.planning.plan import PlanConfig, plan
    from autoseg_sim.scenes.registry import scene
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    sc = scene("cuboid_corner", resolution=0.03)
    seg = segment(sc.surface, SegmentConfig.from_tables(sc.stage_config))
    r = plan(sc.surface, seg, PlanConfig.from_mapping(sc.stage_config["plan"]))
    limit = r.parameters["geodesic_curvature_limit_per_m"]
    # the level-set passes (not the passes added beyond free edges, which follow the edge)
    long_passes = [p for p in r.passes if p.length_m >= r.parameters["min_pass_length_m"] and not p.edge]
    assert long_passes and max(abs(p.mean_geodesic_curvature_per_m) for p in long_passes) <= limit
    assert min(c["band_coverage"] for c in r.cells) >= 0.99


def test_fill_passes_do_not_repeat_each_other():
    # extruded_hole at 2 cm: the strip between the last pass beside the window and the cell edge
    # is left uncovered as a row of specks one face apart; it must get one fill pass along the
    # row, not one overlapping piece per speck (which painted the strip many times over)
    from scipy.spatial import cKDTree

    from autoseg_sim.planning.plan import PlanConfig, plan
    from autoseg_sim.scenes.registry import scene
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    sc = scene("extruded_hole", resolution=0.02)
    seg = segment(sc.surface, SegmentConfig.from_tables(sc.stage_config))
    r = plan(sc.surface, seg, PlanConfig.from_mapping(sc.stage_config["plan"]))
    tol = 0.25 * r.parameters["spacing_m"]
    fills = [p for p in r.passes if p.fill]
    assert min(c["band_coverage"] for c in r.cells) >= 0.99
    for i, p in enumerate(fills):
        for j, q in enumerate(r.passes):
            if q is p:
                continue
            d, _ = cKDTree(q.points).query(p.points)
            assert np.mean(d <= tol) < 0.8, f"fill pass {i} repeats pass {j} of cell {q.cell}"
    assert len(fills) <= 20


def test_dedupe_and_radius_components():
    from scipy.spatial import cKDTree

    from autoseg_sim.planning.offset_passes import make_pass
    from autoseg_sim.planning.path_stage import _dedupe, _radius_components

    x = np.linspace(0.0, 0.3, 31)
    line = lambda y, x0=0.0: make_pass(np.c_[x + x0, np.full_like(x, y), np.zeros_like(x)],  # noqa: E731
                                       np.tile([0.0, 0.0, 1.0], (len(x), 1)), y, False, 0.01, 0.02, fill=True)
    a, shifted, near, apart = line(0.0), line(0.0, 0.02), line(0.004), line(0.05)
    kept = _dedupe([a, shifted, near, apart], 0.01)
    assert kept == [a, apart]
    assert _dedupe([apart], 0.01, existing=[a]) == [apart] and _dedupe([near], 0.01, existing=[a]) == []
    pts = np.array([[0.0, 0, 0], [0.03, 0, 0], [0.06, 0, 0], [0.5, 0, 0]])
    comp = _radius_components(cKDTree(pts), 0.035)
    assert comp[0] == comp[1] == comp[2] != comp[3]


def test_pinched_cells_are_split_before_the_geodesic_solvers():
    # two squares touching at one corner: the geodesic solvers refuse a vertex on two boundary
    # loops, so the path stage splits it first; the copy maps back to the shared vertex
    from autoseg_sim.geometry.surface import Surface
    from autoseg_sim.planning.path_stage import _unpinched

    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [2, 1, 0], [2, 2, 0], [1, 2, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [2, 4, 5], [2, 5, 6]])
    s2, vmap = _unpinched(Surface(V, F))
    assert s2.n_vertices == 8 and s2.n_faces == 4
    assert np.array_equal(s2.vertices[vmap], s2.vertices) and vmap[7] == 2
    plain = Surface(*__import__("autoseg_sim.geometry.primitives", fromlist=["plane"]).plane(1.0, 1.0, 0.25))
    same, ident = _unpinched(plain)
    assert same is plain and np.array_equal(ident, np.arange(plain.n_vertices))


@pytest.mark.slow
def test_hierarchical_plan_of_the_torcs_car(shared_meshes):
    # the messy real export (tiny faces, cells touching themselves at vertices): every cell gets a
    # start curve and passes, and the film band covers almost all of it.  The passes' speeds are
    # not what this is about: "area" speeds spare the film-speed optimisation over the whole car,
    # every face a target (80 % of the plan's time, 250 s of this test on a loaded machine)
    import dataclasses

    from autoseg_sim.job import load_job
    from autoseg_sim.planning.plan import plan
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    job = load_job(str(shared_meshes / "torcs_car8-trb1_parts.obj"))
    cfg = job.config
    seg = segment(job.surface, SegmentConfig({"geometric": cfg.geometric, "topological": cfg.topological}))
    r = plan(job.surface, seg, dataclasses.replace(cfg.plan, pass_speed="area"), spray_config=cfg.spray)
    assert len(r.passes) > 100
    area = np.array([c["area_m2"] for c in r.cells])
    cov = np.array([c["band_coverage"] for c in r.cells])
    assert (area * cov).sum() / area.sum() > 0.9


# ------------------------------------------------------------------ small path cells
def test_small_side_caps_join_the_middle_or_are_flagged(cap, cap_decompositions):
    """k R = 1: the side caps beyond the split at R atan(k R) are half spherical caps of area
    pi R^2 (1 - sin(atan(k R))) = 0.230 m^2 (within a spacing of the split).  With a smallest cell
    of 0.3 m^2 each joins the middle cell (they are cut along the middle cell's distance, so a
    field continues across the cut); the merged cell's passes stay within the limit and cover it
    as well as the two did; no face is lost."""
    from autoseg_sim.planning.path_stage import SMALL_MERGE_COVERAGE_LOSS

    limit = 1.0 / R
    before = cap_decompositions[1.0]
    areas = sorted(c.area_m2 for c in before.stage.cells)
    lo = np.pi * R ** 2 * (1 - np.sin(np.arctan(1.0) + SPACING / R))
    hi = np.pi * R ** 2 * (1 - np.sin(np.arctan(1.0) - SPACING / R))
    assert len(areas) == 3 and all(lo <= a <= hi for a in areas[:2]) and areas[2] > 0.3
    seg = single_cell_segmentation(cap, height=cap.vertices[:, 0])
    dec = PathDecomposer(SPACING, limit, min_cell_area_m2=0.3).decompose(seg)
    st = dec.stage
    assert abs(st.surface.area - cap.area) < 1e-9 * cap.area
    merged = sum(c.info.get("absorbed_small_cells", 0) for c in st.cells)
    assert merged == 2 and st.n_cells == 1
    for c in st.cells:
        if c.area_m2 < 0.3:
            assert c.info["verified"] is False and c.info["small"].startswith("area ")
        else:
            assert "small" not in c.info
    for p in dec.passes:
        if p.length_m >= SPACING:
            assert abs(p.mean_geodesic_curvature_per_m) <= limit + 1e-9
    cov_before = sum(c.info["band_coverage"] * c.area_m2 for c in before.stage.cells) / cap.area
    cov_after = sum(c.info["band_coverage"] * c.area_m2 for c in st.cells) / cap.area
    assert cov_after >= cov_before - SMALL_MERGE_COVERAGE_LOSS


def test_small_cell_merge_is_off_by_default(cap_decompositions):
    assert "min_cell_area_m2" not in cap_decompositions[1.0].stage.parameters
    assert not any("small" in c.info for c in cap_decompositions[1.0].stage.cells)


def test_a_piece_wanted_within_the_limit_stops_before_its_gaps_are_filled(cap):
    """``_piece(within_limit=True)`` (a union planned anew, ``_replanned_union``): over the limit
    it raises with the curvature the finished piece's passes have; within the limit it gives the
    finished piece itself."""
    from autoseg_sim.planning.path_stage import _PassesOverLimit, _Piece
    from autoseg_sim.planning.start_curve import face_gaussian_curvature

    C = cap.face_centroids  # the cap cut obliquely: passes along x bend up to about 2.9 1/m
    s = cap.submesh(C[:, 2] > 0.1 + 0.4 * np.abs(C[:, 0] + C[:, 1])).surface
    K = face_gaussian_curvature(s)
    piece = _Piece(s, np.arange(s.n_faces), s.vertices[:, 0], 0, 0)
    raised = []
    for limit in (1.0, 4.0):
        dec = PathDecomposer(SPACING, limit)
        (whole,), rest = dec._piece(piece, K, allow_split=False)
        assert not rest
        worst = max(abs(p.mean_geodesic_curvature_per_m) for p in whole.passes if p.length_m >= dec.min_pass_length_m)
        try:
            (again,), _ = dec._piece(piece, K, allow_split=False, within_limit=True)
        except _PassesOverLimit as exc:
            assert worst > limit and exc.worst == worst
            raised.append(limit)
            continue
        assert worst <= limit
        assert [p.level_m for p in again.passes] == [p.level_m for p in whole.passes] and again.info == whole.info
    assert raised == [1.0]


def test_one_distance_solver_per_piece_while_its_cell_is_planned(cap, monkeypatch):
    """Each piece's solver is built once (start curve distance, boundary distance, replanning)
    and none outlives the topological cell's planning; the cells are those of fresh solvers."""
    from autoseg_sim.planning import path_stage

    built = []

    class Counted(path_stage.CurveDistanceSolver):
        def __init__(self, surface, *args, **kwargs):
            built.append(surface)
            super().__init__(surface, *args, **kwargs)

    seg = single_cell_segmentation(cap, height=cap.vertices[:, 0])
    with monkeypatch.context() as m:  # a fresh solver for every query
        m.setattr(PathDecomposer, "_distance_solver", lambda self, s: Counted(s))
        fresh = PathDecomposer(SPACING, 1.0 / R).decompose(seg)
    assert len({id(b) for b in built}) < len(built)  # the boundary distance of a piece asks again
    built.clear()
    monkeypatch.setattr(path_stage, "CurveDistanceSolver", Counted)
    dec = PathDecomposer(SPACING, 1.0 / R)
    out = dec.decompose(seg)
    assert built and len({id(b) for b in built}) == len(built) and dec._solvers == {}
    assert [c.info for c in out.stage.cells] == [c.info for c in fresh.stage.cells]
    assert np.array_equal(out.stage.face_labels, fresh.stage.face_labels)
