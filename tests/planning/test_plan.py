"""plan(): configuration, the plane under a rigid motion, tool poses on the cap, linking, raster, extruded panel."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.linking import BELL_ACCELERATION_M_S2, ClearanceChecker
from autoseg_sim.planning.path_stage import single_cell_segmentation
from autoseg_sim.planning.plan import PlanConfig, resolve_parameters
from autoseg_sim.planning.plan import plan as plan_with_modifiers
from autoseg_sim.planning.tool_poses import smooth_pass
from autoseg_sim.trajectory import Trajectory

CAP_RADIUS = 0.5  # the cap fixture (tests/planning/conftest.py)

SPEED = 0.8

#: These tests check the planners' own pass layout, tool poses and linking: cells as islands, no pass
#: painted past a free edge and per-cell area shares (the [path] modifiers are tested in
#: tests/planning/pass_modifiers and below, where asked for).
ISLAND = {"free_edges": False, "seams": False}


def plan(*args, **kwargs):
    kwargs.setdefault("path_config", ISLAND)
    return plan_with_modifiers(*args, **kwargs)


# ------------------------------------------------------------------ config
@pytest.mark.parametrize("table, key", [
    ({"spacing_m": -0.1}, "spacing_m"),
    ({"speed_m_s": 0}, "speed_m_s"),
    ({"standoff_m": "far"}, "standoff_m"),
    ({"overshoot_m": -1.0}, "overshoot_m"),
    ({"geodesic_curvature_limit_per_m": 0.0}, "geodesic_curvature_limit_per_m"),
    ({"planner": "zigzag"}, "planner"),
    ({"max_cells_per_cell": 0}, "max_cells_per_cell"),
    ({"sample_step_m": float("nan")}, "sample_step_m"),
    ({"spacing": 0.1}, "spacing"),
])
def test_bad_config_values_are_input_errors(table, key):
    with pytest.raises(InputError, match=key):
        PlanConfig.from_mapping(table)


def test_direct_construction_is_checked_too():
    with pytest.raises(InputError, match="retract_m"):
        PlanConfig(retract_m=-0.1)
    with pytest.raises(InputError, match="planner"):
        PlanConfig(planner="other")


def test_defaults_come_from_the_spray_model():
    from autoseg_sim.paint.spray_profiles import SprayConfig
    from autoseg_sim.paint.uniform_spacing import uniform_spacing

    sc = SprayConfig(standoff_m=0.25)
    p = resolve_parameters(PlanConfig(), sc, 30.0)
    u = uniform_spacing(sc, 30.0)
    assert p["spacing_m"] == pytest.approx(u.spacing_m) and p["speed_m_s"] == pytest.approx(u.speed_m_s)
    assert p["standoff_m"] == 0.25 and p["source"]["spacing_m"] == "uniform_spacing"
    q = resolve_parameters(PlanConfig(spacing_m=0.1, speed_m_s=1.2), SprayConfig(standoff_m=0.18))
    assert (q["spacing_m"], q["speed_m_s"], q["standoff_m"]) == (0.1, 1.2, 0.18)
    assert q["source"]["standoff_m"] == "spray"  # one standoff: the spray model's
    assert q["clearance_m"] == pytest.approx(0.09) and q["sample_step_m"] == pytest.approx(0.02)


# ------------------------------------------------------------------ plane
def _plane_plan(rigid_motion, seed, tilt):
    V, F = plane(1.0, 0.62, edge_length=0.02)
    T = rigid_motion(seed)
    s = Surface(V, F).transformed(T)
    across = np.array([math.sin(tilt), math.cos(tilt), 0.0])  # local direction across the passes
    seg = single_cell_segmentation(s, height=V @ across)
    r = plan(s, seg, PlanConfig(spacing_m=0.1, speed_m_s=SPEED, overshoot_m=0.08))
    return V, across, r


@pytest.mark.parametrize("seed", [7, 8])
def test_plane_passes_straight_spaced_and_counted(rigid_motion, seed):
    V, across, r = _plane_plan(rigid_motion, seed, 0.0)  # passes along the 1.0 m side
    width = np.ptp(V @ across)
    assert r.segmentation.stage("path").n_cells == 1
    assert all(abs(p.mean_geodesic_curvature_per_m) < 1e-3 for p in r.passes)
    n = len(r.passes)
    assert n in (math.ceil(width / 0.1), math.ceil(width / 0.1) + 1)
    levels = np.sort([p.level_m for p in r.passes])
    assert np.allclose(np.diff(levels), 0.1)
    # measured on the surface: each pass lies one spacing from the next
    by_level = sorted(r.passes, key=lambda p: p.level_m)
    for a, b in zip(by_level[:-1], by_level[1:]):
        P = a.points[len(a.points) // 4: 3 * len(a.points) // 4]
        # distance to the polyline b (dense resampling makes point distance ~ line distance)
        seg_pts = np.concatenate([b.points[i] + np.linspace(0, 1, 20)[:, None] * (b.points[i + 1] - b.points[i])
                                  for i in range(len(b.points) - 1)])
        d, _ = cKDTree(seg_pts).query(P)
        assert np.all(np.abs(d - 0.1) <= 0.002)


def test_plane_with_oblique_passes_is_covered_and_straight(rigid_motion):
    V, across, r = _plane_plan(rigid_motion, 9, 0.3)
    assert all(abs(p.mean_geodesic_curvature_per_m) < 1e-3 for p in r.passes if p.length_m >= 0.1)
    assert r.cells[0]["band_coverage"] >= 0.99


# ------------------------------------------------------------------ cap
def _cap_plan(cap, smoothing_m):
    seg = single_cell_segmentation(cap, height=cap.vertices[:, 0])
    return plan(cap, seg, PlanConfig(spacing_m=0.04, speed_m_s=SPEED, overshoot_m=0.06, pass_speed="area",
                                     geodesic_curvature_limit_per_m=2.0, path_smoothing_m=smoothing_m))


def _away_from_pass_ends(r) -> np.ndarray:
    """(len(trajectory) - 1,) bool: spray segments further than 4 smoothing sigmas (of the points or
    the normals, the longer) from the ends of their open pass (there the smoothing windows are cut,
    so the bell's speed is not exactly the surface speed scaled by (R + standoff) / R;
    ``tool_poses.smooth_pass``, ``surface_speed``)."""
    tr = r.trajectory
    sigma = max(r.parameters["path_smoothing_m"], r.parameters["axis_smoothing_m"])
    keep = tr.segment_spray.copy()
    for k, p in enumerate(r.passes):
        if p.closed or sigma == 0:
            continue
        idx = np.flatnonzero((tr.pass_id == k) & tr.spray_on)
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p.points, axis=0), axis=1))]
        near = np.minimum(s, s[-1] - s) < 4 * sigma
        bad = idx[:-1][near[:-1] | near[1:]]
        keep[bad] = False
    return keep


@pytest.fixture(scope="module")
def cap_plan(cap):
    return _cap_plan(cap, PlanConfig().path_smoothing_m)


@pytest.mark.parametrize("smoothing_m", [0.0, None])
def test_tool_poses_on_the_cap(cap_plan, cap, smoothing_m):
    r = cap_plan if smoothing_m is None else _cap_plan(cap, smoothing_m)
    sigma = r.parameters["path_smoothing_m"]
    sigma_n = r.parameters["axis_smoothing_m"]
    assert sigma == (PlanConfig().path_smoothing_m if smoothing_m is None else 0.0)
    assert sigma_n == 6 * sigma  # computed default
    tr = r.trajectory
    for k, p in enumerate(r.passes):
        idx = np.flatnonzero((tr.pass_id == k) & tr.spray_on)
        W = tr.world_from_tool[idx]
        assert len(idx) == len(p.points)
        bell = W[:, :3, 3]
        # the tool path is the pass smoothed along its arc length (unsmoothed: the pass itself),
        # the bell exactly at the standoff along its normal (smoothed over axis_smoothing_m)
        P, _ = smooth_pass(p.points, p.normals, sigma, p.closed)
        _, N = smooth_pass(p.points, p.normals, sigma_n, p.closed)
        assert np.allclose(np.linalg.norm(bell - P, axis=1), 0.2, atol=1e-6)
        assert np.allclose(bell, P + 0.2 * N, atol=1e-6)
        # the bell stays at the standoff from the sphere: exactly (up to the mesh's facets, 0.1 mm)
        # without smoothing; within k sigma^2 / 2 (0.4 mm) more with it
        off = np.abs(np.linalg.norm(bell, axis=1) - (CAP_RADIUS + 0.2))
        assert off.max() < 2e-4 + 0.5 * sigma ** 2 / CAP_RADIUS * 1.1
        # spray axis anti-parallel to the sphere's normal at the point within 0.5 degrees; within
        # 4 sigma_n of an open pass's ends the local linear fit follows the turning normal up to a
        # second-order error, at most (k sigma_n)^2 / 2 (1.6 degrees here), where an end held or
        # reflected would lag it by 0.8 k sigma_n (11 degrees; tool_poses.smooth_pass)
        n_exact = P / np.linalg.norm(P, axis=1, keepdims=True)
        cosang = -np.einsum("ij,ij->i", W[:, :3, 2], n_exact)
        err = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
        s = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1))]
        near_end = np.zeros(len(P), bool) if p.closed else np.minimum(s, s[-1] - s) < 4 * sigma_n
        # away from the ends the smoothed normal's error is second order too: sigma_n^2 / 2 times
        # the part of n'' normal to n, which on a sphere is the pass's geodesic curvature over R
        # (the passes near the rim bend in the surface; 0.8 degrees at 2 1/m)
        bias = np.degrees(0.5 * sigma_n ** 2 * abs(p.mean_geodesic_curvature_per_m) / CAP_RADIUS)
        assert err[~near_end].max(initial=0.0) < 0.5 + 1.5 * bias
        assert err.max() < max(0.5, np.degrees(0.5 * (sigma_n / CAP_RADIUS) ** 2)) + 1.5 * bias


def test_smoothing_removes_the_kinks_of_the_tool_path():
    # iso-lines bend at every edge of a faceted mesh (here a coarse cap, 6 cm edges); the smoothed
    # tool path turns far less from one waypoint to the next (what the joint accelerations see)
    from autoseg_sim.geometry.primitives import hemisphere

    cap = Surface(*hemisphere(CAP_RADIUS, 0.06))
    def turn_deg(r):
        out = []
        tr = r.trajectory
        for k in range(len(r.passes)):
            P = tr.world_from_tool[np.flatnonzero((tr.pass_id == k) & tr.spray_on), :3, 3]
            if len(P) < 3:
                continue
            u = np.diff(P, axis=0)
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            out.append(np.degrees(np.arccos(np.clip((u[1:] * u[:-1]).sum(axis=1), -1, 1))))
        return np.concatenate(out)

    raw, smooth = turn_deg(_cap_plan(cap, 0.0)), turn_deg(_cap_plan(cap, 0.02))
    assert np.percentile(smooth, 99) < 0.5 * np.percentile(raw, 99)
    assert smooth.max() < raw.max()


@pytest.mark.parametrize("smoothing_m", [None, 0.0])
def test_spray_speed_overshoot_and_turns(cap_plan, cap, smoothing_m):
    # unsmoothed, the bell-speed check below covers every sprayed segment (_away_from_pass_ends)
    r = cap_plan if smoothing_m is None else _cap_plan(cap, smoothing_m)
    if smoothing_m == 0.0:
        assert np.array_equal(_away_from_pass_ends(r), r.trajectory.segment_spray)
    tr = r.trajectory
    seg_speed = tr.segment_lengths_m / np.diff(tr.time_s)
    # the centre of the spray pattern (the pass point on the surface) moves at SPEED: the bell,
    # at R + standoff from the sphere's centre, moves faster by (R + standoff) / R
    # (times the pass's speed factor, 1 along the cap's rim, an opening)
    R = float(np.linalg.norm(cap.vertices, axis=1).max())
    factor = np.ones(len(tr) - 1)
    for k, p in enumerate(r.passes):
        assert 1.0 <= p.speed_factor <= r.parameters["max_speed_m_s"] / SPEED + 1e-12
        factor[tr.segment_spray & (tr.pass_id[:-1] == k)] = p.speed_factor
    away = _away_from_pass_ends(r)
    # (the normals' 12 cm windows leave about a third of the cap's sprayed length 4 sigma from an end)
    assert away.sum() > 0.2 * tr.segment_spray.sum()
    # (the smoothed points lie on a sphere smaller by sigma^2 / 2 R; each pass's ratio is scaled so
    # that it takes the time of its surface length, which the cut windows at its ends move by up to
    # 1 %: planning.surface_speed)
    Re = R * np.exp(-0.5 * (r.parameters["path_smoothing_m"] / R) ** 2)
    assert np.allclose(seg_speed[away], SPEED * factor[away] * (Re + 0.2) / Re, rtol=1e-2)
    for k, p in enumerate(r.passes):
        idx = np.flatnonzero((tr.pass_id == k) & tr.spray_on)
        P, _ = smooth_pass(p.points, p.normals, r.parameters["path_smoothing_m"], p.closed)  # the tool path's
        ls = np.linalg.norm(np.diff(P, axis=0), axis=1)
        # the surface point (pattern centre) moves at SPEED x factor over the whole pass exactly, and
        # segment by segment within 1 % on the sphere, where the bell's speed ratio is constant (the
        # ratio is taken over speed_smoothing_m, planning.surface_speed)
        assert tr.time_s[idx[-1]] - tr.time_s[idx[0]] == pytest.approx(ls.sum() / (SPEED * p.speed_factor), rel=1e-9)
        assert np.allclose(ls / np.diff(tr.time_s[idx]), SPEED * p.speed_factor, rtol=1e-2)
    # spray on exactly over pass points: every spray-on waypoint belongs to a pass
    assert np.all(tr.pass_id[tr.spray_on] >= 0)
    for k, p in enumerate(r.passes):
        idx = np.flatnonzero(tr.pass_id == k)
        if p.closed:
            continue
        # one overshoot waypoint before and after, spray off, overshoot_m beyond the pass ends, or
        # the braking distance v^2 / (2 a) of the pass end's speed where that is longer
        assert not tr.spray_on[idx[0]] and not tr.spray_on[idx[-1]]
        assert tr.spray_on[idx[1:-1]].all()
        for a, b in ((idx[0], idx[1]), (idx[-1], idx[-2])):
            v = seg_speed[min(a, b)]
            expected = max(0.06, v ** 2 / (2 * BELL_ACCELERATION_M_S2))
            assert np.linalg.norm(tr.positions[a] - tr.positions[b]) == pytest.approx(expected, abs=1e-9)
    # turns (cell >= 0, no pass) stay outside the cell: the middle cell's passes run from rim to
    # rim, so its turns are below the rim plane z = 0, beyond the overshoot
    first = [c["cell"] for c in r.cells if c["generation"] == 0][0]
    turn = (tr.cell_id == first) & (tr.pass_id < 0)
    assert turn.sum() >= 10
    assert np.all(tr.positions[turn, 2] < 0.0)
    assert np.all(~tr.spray_on[turn])
    # air moves keep the clearance from the surface
    ck = ClearanceChecker(cap, r.parameters["clearance_m"])
    air = tr.cell_id < 0
    assert np.all(ck.distance(tr.positions[air]) >= r.parameters["clearance_m"] - 1e-6)
    # per-cell summaries add up
    assert sum(c["passes"] for c in r.cells) == len(r.passes)
    assert sum(c["length_m"] for c in r.cells) == pytest.approx(tr.sprayed_length_m)


def test_trajectory_round_trip(cap_plan, tmp_path):
    tr = cap_plan.trajectory
    tr.save(tmp_path / "t.npz")
    back = Trajectory.load(tmp_path / "t.npz")
    assert np.array_equal(back.world_from_tool, tr.world_from_tool)
    assert np.array_equal(back.pass_id, tr.pass_id) and np.array_equal(back.spray_on, tr.spray_on)


def test_plan_json_lists_parameters_cells_and_passes(cap_plan):
    doc = cap_plan.to_json()
    for k in ("spacing_m", "speed_m_s", "standoff_m", "overshoot_m", "geodesic_curvature_limit_per_m"):
        assert k in doc["parameters"]
    assert len(doc["passes"]) == len(cap_plan.passes)
    assert all({"cell", "length_m", "mean_geodesic_curvature_per_m"} <= set(p) for p in doc["passes"])
    assert {c["cell"] for c in doc["cells"]} == {0, 1, 2}


# ------------------------------------------------------------------ raster and errors
@pytest.mark.parametrize("smoothing_m", [0.02, 0.0])
def test_raster_planner_on_the_cap(cap, smoothing_m):
    r = plan(cap, None, PlanConfig(planner="raster", spacing_m=0.05, speed_m_s=SPEED, pass_speed="constant",
                                   path_smoothing_m=smoothing_m))
    assert r.segmentation is None and r.planner == "raster"
    a = np.array(r.parameters["raster_axis"])
    for p in r.passes:
        assert np.allclose(p.points @ a, p.level_m, atol=1e-9)
    assert np.allclose(np.diff(sorted({round(p.level_m, 9) for p in r.passes})), 0.05)
    seg_speed = r.trajectory.segment_lengths_m / np.diff(r.trajectory.time_s)
    R = float(np.linalg.norm(cap.vertices, axis=1).max())  # same speed rule as the hierarchical planner
    away = _away_from_pass_ends(r)
    assert away.sum() > 0.2 * r.trajectory.segment_spray.sum()
    # as in test_spray_speed_overshoot_and_turns; the raster's passes are shorter at the rim, where
    # the windows cut at both ends move the rest of the pass by up to 2 % (1.1 % measured)
    Re = R * np.exp(-0.5 * (smoothing_m / R) ** 2)
    assert np.allclose(seg_speed[away], SPEED * (Re + 0.2) / Re, rtol=2e-2)


def test_segmentation_of_another_surface_is_refused(cap):
    other = Surface(*plane(1.0, 1.0, 0.25))
    seg = single_cell_segmentation(other, other.vertices[:, 0])
    with pytest.raises(InputError, match="another surface"):
        plan(cap, seg, PlanConfig(spacing_m=0.1, speed_m_s=1.0))


# ------------------------------------------------------------------ extruded panel with a hole
def test_extruded_hole_passes_run_along_the_extrusion():
    from autoseg_sim.scenes.extruded_hole import extruded_hole
    from autoseg_sim.segmentation.pipeline import segment

    V, F, _ = extruded_hole(edge_length=0.03)
    s = Surface(V, F)
    seg = segment(s)
    assert {c.info.get("height_function") for c in seg.stage("topological").cells} == {"h1"}
    r = plan(s, seg, PlanConfig(spacing_m=0.075, speed_m_s=1.0))
    long_passes = [p for p in r.passes if p.length_m >= 0.075]
    assert len(long_passes) >= 20
    for p in long_passes:
        d = np.diff(p.points, axis=0)
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        assert np.degrees(np.arccos(np.clip(np.abs(d[:, 0]), 0, 1))).max() < 2.0  # x: the extrusion
    assert min(c["band_coverage"] for c in r.cells) >= 0.99


def test_tool_speed_reference_keeps_the_bell_speed(cap):
    seg = single_cell_segmentation(cap, height=cap.vertices[:, 0])
    r = plan(cap, seg, PlanConfig(spacing_m=0.08, speed_m_s=SPEED, overshoot_m=0.06, pass_speed="area",
                                  geodesic_curvature_limit_per_m=2.0, speed_reference="tool"))
    tr = r.trajectory
    seg_speed = tr.segment_lengths_m / np.diff(tr.time_s)
    factor = np.ones(len(tr) - 1)
    for k, p in enumerate(r.passes):
        factor[tr.pass_id[:-1] == k] = p.speed_factor
    assert np.allclose(seg_speed[tr.segment_spray], SPEED * factor[tr.segment_spray], rtol=1e-9)
    c = plan(cap, seg, PlanConfig(spacing_m=0.08, speed_m_s=SPEED, overshoot_m=0.06,
                                  geodesic_curvature_limit_per_m=2.0, speed_reference="tool", pass_speed="constant"))
    seg_speed = c.trajectory.segment_lengths_m / np.diff(c.trajectory.time_s)
    assert np.allclose(seg_speed[c.trajectory.segment_spray], SPEED, rtol=1e-9)


# ------------------------------------------------------------------ pass speeds by area share
def _two_cell_plane(spacing):
    """A 1.0 x 0.5 m plane cut at x = 0.5 into two cells (vertex-disjoint, as stages are), passes
    along y (height x): each cell is 0.5 m wide, 10/3 spacings, so its 4 centred levels sit 0.025 m
    inside both edges and the two cells' outer passes at the cut are 0.05 m apart."""
    from autoseg_sim.geometry.primitives import plane
    from autoseg_sim.segmentation.result import Segmentation, StageResult

    V, F = plane(1.0, 0.5, edge_length=0.01)
    s = Surface(V, F)
    left = s.face_centroids[:, 0] < 0.5
    parts = [s.submesh(left), s.submesh(~left)]
    Vs = np.concatenate([q.surface.vertices for q in parts])
    off = parts[0].surface.n_vertices
    Fs = np.concatenate([parts[0].surface.faces, parts[1].surface.faces + off])
    cut = Surface(Vs, Fs)
    labels = np.r_[np.zeros(parts[0].surface.n_faces, np.int64), np.ones(parts[1].surface.n_faces, np.int64)]
    parent = np.r_[parts[0].face_index, parts[1].face_index]
    st = StageResult.from_labels("topological", cut, labels, parent, vertex_fields={"height": Vs[:, 0]},
                                 cell_info=[{}, {}], cuts_surface=True)
    return s, Segmentation(s, (st,), {})


def test_area_speeds_share_the_overlap_at_a_cut_and_keep_openings():
    spacing = 0.15
    s, seg = _two_cell_plane(spacing)
    r = plan(s, seg, PlanConfig(spacing_m=spacing, speed_m_s=0.5, max_speed_m_s=1.5, pass_speed="area"))
    assert len(r.passes) == 8
    x = np.array([p.points[:, 0].mean() for p in r.passes])
    f = np.array([p.speed_factor for p in r.passes])
    at_cut = np.abs(x - 0.5) < 0.05
    assert at_cut.sum() == 2
    # each outer pass at the cut owns 0.025 + 0.075 = 0.1 m of its cell: painted 1.5 x faster, so the
    # two lay the paint of the 0.2 m they share instead of 0.3 m
    assert np.allclose(f[at_cut], 1.5, rtol=0.03)
    # inner passes and the outer passes along the openings (x = 0, 1: nobody paints beyond) keep the speed
    assert np.allclose(f[~at_cut], 1.0, atol=0.02)
    # and the trajectory paints them so (surface speed = speed x factor)
    tr = r.trajectory
    for k, p in enumerate(r.passes):
        idx = np.flatnonzero((tr.pass_id == k) & tr.spray_on)
        P, _ = smooth_pass(p.points, p.normals, r.parameters["path_smoothing_m"], p.closed)
        v = np.linalg.norm(np.diff(P, axis=0), axis=1) / np.diff(tr.time_s[idx])
        assert np.allclose(v, 0.5 * p.speed_factor, rtol=1e-9)
    # "constant" keeps every pass at the planned speed; the top speed caps the factor
    c = plan(s, seg, PlanConfig(spacing_m=spacing, speed_m_s=0.5, pass_speed="constant"))
    assert all(p.speed_factor == 1.0 for p in c.passes)
    q = plan(s, seg, PlanConfig(spacing_m=spacing, speed_m_s=0.5, max_speed_m_s=0.6, pass_speed="area"))
    assert max(p.speed_factor for p in q.passes) == pytest.approx(1.2)


def test_free_edge_strip_only_beyond_openings():
    from autoseg_sim.planning.offset_passes import free_edge_strip

    s, seg = _two_cell_plane(0.15)
    st = seg.stage("topological")
    P, a, c = free_edge_strip(st.surface, st.face_labels, 0.05, body=s)
    # the perimeter of the plane (3 m) x 0.05 m; the cut at x = 0.5 is no opening
    assert a.sum() == pytest.approx(3.0 * 0.05, rel=1e-9)
    inside = (P[:, 0] > 0) & (P[:, 0] < 1) & (P[:, 1] > 0) & (P[:, 1] < 0.5)
    assert not inside.any()
    assert set(np.unique(c).tolist()) == {0, 1}


# ------------------------------------------------------------------ coverage of tapering cells
def _fork():
    """A U-shaped strip: two 0.8 m arms along x joined by a half ring of radius 0.15 m; 0.1 m wide at
    the bend, tapering to 3 mm at both arm tips (like the fork-shaped cells of focus)."""
    from autoseg_sim.geometry.primitives import parametric_grid

    La, Rb = 0.8, 0.15
    total = 2 * La + np.pi * Rb

    def f(u, v):
        t = u * total
        w = 0.003 + 0.097 * np.clip(1 - np.abs(t - total / 2) / (total / 2), 0, 1) ** 0.5
        bend = (t >= La) & (t <= La + np.pi * Rb)
        th = np.clip((t - La) / Rb, 0, np.pi)
        cx = np.where(bend, -Rb * np.sin(th), np.where(t < La, La - t, t - La - np.pi * Rb))
        cy = np.where(bend, -Rb * np.cos(th), np.where(t < La, -Rb, Rb))
        nx = np.where(bend, -np.sin(th), 0.0)
        ny = np.where(bend, -np.cos(th), np.where(t < La, -1.0, 1.0))
        off = (v - 0.5) * w
        return np.stack([cx + off * nx, cy + off * ny, np.zeros_like(u)], axis=-1)

    return Surface(*parametric_grid(f, 160, 6, jitter=0.2, seed=5))


@pytest.mark.parametrize("axis", [0, 1])
def test_tapering_fork_is_covered_within_the_limit(axis):
    """Offsets leave the tapering arm tips outside every band (level sets cross them in pieces too
    short to paint, or leave the cell before reaching them): the coverage-driven fill passes cover
    every cell to >= 99 % (the planner before them: 93 % and 98 %) within the curvature limit."""
    from autoseg_sim.planning.linking import ClearanceChecker

    s = _fork()
    seg = single_cell_segmentation(s, height=s.vertices[:, axis])
    r = plan(s, seg, PlanConfig(spacing_m=0.075, speed_m_s=1.0))
    assert min(c["band_coverage"] for c in r.cells) >= 0.99
    limit = r.parameters["geodesic_curvature_limit_per_m"]
    assert max(abs(p.mean_geodesic_curvature_per_m) for p in r.passes if p.length_m >= 0.075) <= limit
    P = np.concatenate([p.points for p in r.passes])
    assert ClearanceChecker(s, 0.1).distance(P).max() < 1e-6  # on the strip, never off its edge
    assert any(p.fill for p in r.passes)


# ------------------------------------------------------------------ paint target
@pytest.fixture(scope="module")
def nested_body():
    """A closed body with a hidden closed part inside (two nested spheres), the outer one the
    paint target, and its segmentation."""
    from autoseg_sim.geometry.primitives import sphere
    from autoseg_sim.segmentation.pipeline import segment

    Vo, Fo = sphere(0.6, 0.1)
    Vi, Fi = sphere(0.3, 0.1)
    s = Surface(np.r_[Vo, Vi], np.r_[Fo, Fi + len(Vo)])
    target = np.r_[np.ones(len(Fo), bool), np.zeros(len(Fi), bool)]
    return s, target, segment(s)


@pytest.mark.parametrize("planner", ["hierarchical", "raster"])
def test_no_pass_lies_on_a_hidden_part(nested_body, planner):
    s, target, seg = nested_body
    r = plan_with_modifiers(s, seg if planner == "hierarchical" else None, PlanConfig(planner=planner),
                            target_faces=target)
    pts = np.concatenate([p.points for p in r.passes])
    assert np.linalg.norm(pts, axis=1).min() > 0.58  # all on the outer sphere (chord sag < 1 cm)
    tr = r.trajectory
    sprayed = np.linalg.norm(tr.world_from_tool[tr.spray_on][:, :3, 3], axis=1)
    assert sprayed.min() > 0.6  # the bell sprays from outside the body
    outer_area = float(s.face_areas[target].sum())
    assert abs(r.stats["painted_area_m2"] - outer_area) < 1e-9
    assert abs(sum(c["area_m2"] for c in r.cells) - outer_area) < 1e-6 * outer_area
    left = r.stats["not_paint_target"]
    assert abs(left["area_m2"] - float(s.face_areas[~target].sum())) < 1e-6
    if planner == "hierarchical":
        labels = r.segmentation.final.labels_on_input(s.n_faces)
        assert (labels[~target] == -1).all() and (labels[target] >= 0).all()
        topo = seg.stage("topological")
        inner_cells = {int(c) for c in np.unique(topo.face_labels[~target[topo.parent_face]])}
        outer_cells = {int(c) for c in np.unique(topo.face_labels[target[topo.parent_face]])}
        assert inner_cells.isdisjoint(outer_cells)
        assert set(r.segmentation.final.parameters["not_paint_target"]["cells"]) == inner_cells
        assert {c.parent for c in r.segmentation.final.cells} <= outer_cells


@pytest.mark.parametrize("planner", ["hierarchical", "raster"])
def test_every_face_target_plans_as_before(planner):
    """A generated scene is paint target everywhere: its plan is the plan without a target."""
    from autoseg_sim.geometry.primitives import hemisphere

    cap = Surface(*hemisphere(CAP_RADIUS, 0.04, jitter=0.1, seed=5))
    seg = single_cell_segmentation(cap, height=cap.vertices[:, 0])
    cfg = PlanConfig(planner=planner, spacing_m=0.08, speed_m_s=SPEED)
    a = plan(cap, seg, cfg)
    b = plan(cap, seg, cfg, target_faces=np.ones(cap.n_faces, bool))
    assert a.to_json() == b.to_json()
    assert np.array_equal(a.trajectory.time_s, b.trajectory.time_s)
    assert np.array_equal(a.trajectory.world_from_tool, b.trajectory.world_from_tool)
