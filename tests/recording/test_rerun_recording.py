"""``write_recording``: read back with ``rerun.chunk.RrdReader`` and checked against the inputs."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from autoseg_sim.errors import InputError
from autoseg_sim.paint.film_target import FilmTarget
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.recording import (
    RecordingConfig,
    RecordingReader,
    cell_mesh,
    film_colors,
    film_keyframe_indices,
    film_statistics,
    unpack_rgba,
    write_recording,
)
from autoseg_sim.recording import rerun_recording as R

EXPECTED_ENTITIES = {
    "/world", "/world/surface", "/world/cells/geometric", "/world/cells/topological",
    "/world/bell", "/world/bell/cup", "/world/bell/cone", "/world/trajectory/spray", "/world/trajectory/air",
    "/world/robots/left/rail", "/world/robots/left/rail/shape_0",
    "/world/robots/left/links/carriage", "/world/robots/left/links/carriage/shape_0",
    "/world/robots/left/links/arm", "/world/robots/left/links/arm/shape_0", "/world/robots/left/links/arm/shape_3",
    "/scalars/film/mean_um", "/scalars/film/min_um", "/scalars/film/max_um", "/scalars/film/cv",
    "/scalars/film/in_spec_fraction", "/scalars/tcp/speed_m_s", "/scalars/tcp/spray_on", "/scalars/ik/error_mm",
    "/info/legend",
} | {f"/world/plan/passes/cell_{k}" for k in range(8)} | {f"/world/plan/start_curves/cell_{k}" for k in range(8)}


@pytest.fixture(scope="module")
def reader(recording):
    return RecordingReader(recording[0])


def test_entity_paths_exist_and_summary_lists_them(reader, recording):
    path, summary = recording
    assert EXPECTED_ENTITIES <= reader.entity_paths
    assert set(summary["entities"]) == reader.entity_paths
    assert summary["bytes"] == path.stat().st_size > 0
    assert reader.has_blueprint and len(reader.recordings) == 1
    # nothing but the recording is left in the folder (the temporary file was renamed)
    assert [p.name for p in path.parent.iterdir()] == ["recording.rrd"]


def test_surface_mesh_is_the_input_surface(reader, inputs):
    s = inputs.surface
    V = reader.static("/world/surface", "Mesh3D:vertex_positions")
    F = reader.static("/world/surface", "Mesh3D:triangle_indices")
    assert V.shape == (s.n_vertices, 3)
    np.testing.assert_allclose(V, s.vertices, atol=1e-6)   # float32 in the file
    np.testing.assert_array_equal(F, s.faces)


def test_film_keyframes_count_times_and_final_values(reader, inputs):
    cfg = inputs.config
    t, th = reader.temporal("/world/surface", "thickness_um")
    tc, col = reader.temporal("/world/surface", "Mesh3D:vertex_colors")
    assert len(th) == len(col) == cfg.film_keyframes == 6
    idx = film_keyframe_indices(len(inputs.film_time_s), cfg.film_keyframes)
    np.testing.assert_allclose(t, inputs.film_time_s[idx], atol=1e-9)
    np.testing.assert_allclose(tc, t, atol=1e-9)
    assert all(len(x) == inputs.surface.n_vertices for x in th + col)
    final = inputs.film_thickness_um[-1]
    assert th[-1].dtype == np.float32
    np.testing.assert_array_equal(th[-1], final.astype(np.float32))
    np.testing.assert_array_equal(th[0], inputs.film_thickness_um[0].astype(np.float32))
    # colours: the fixed map over 0 .. 2 x target, identical to film_colors
    lo, hi = inputs.config.thickness_range_um(inputs.film_target.target_thickness_um)
    assert (lo, hi) == (0.0, 40.0)
    np.testing.assert_array_equal(unpack_rgba(col[-1]), film_colors(final, lo, hi, inputs.config.colormap))


def test_per_frame_data_is_never_static(reader):
    for ent, comp in [("/world/surface", "Mesh3D:vertex_colors"), ("/world/surface", "thickness_um"),
                      ("/world/bell", "Transform3D:translation"),
                      ("/world/robots/left/links/arm", "Transform3D:translation"),
                      ("/scalars/tcp/speed_m_s", "Scalars:scalars")]:
        with pytest.raises(KeyError):
            reader.static(ent, comp)


@pytest.mark.parametrize("stage", ["geometric", "topological"])
def test_cell_class_ids_equal_face_labels(reader, inputs, stage):
    st = inputs.segmentation.stage(stage)
    ent = f"/world/cells/{stage}"
    V = reader.static(ent, "Mesh3D:vertex_positions")
    F = reader.static(ent, "Mesh3D:triangle_indices")
    cls = reader.static(ent, "Mesh3D:class_ids")
    if stage == "geometric":     # cells share vertices: the mesh is split, with each copy's parent vertex
        parent = reader.static(ent, "vertex_parent").astype(np.int64)
        assert len(V) > st.surface.n_vertices
    else:                        # a cut stage is vertex-disjoint already: logged as it is
        with pytest.raises(KeyError):
            reader.static(ent, "vertex_parent")
        parent = np.arange(st.surface.n_vertices)
    assert len(cls) == len(V) == len(parent)
    assert F.shape == (st.surface.n_faces, 3)
    # every corner of a face carries the face's cell: one class id per vertex
    np.testing.assert_array_equal(cls[F], np.repeat(st.face_labels[:, None], 3, axis=1))
    # mapped back through the split: the same triangles of the stage's surface
    np.testing.assert_array_equal(parent[F], st.surface.faces)
    np.testing.assert_allclose(V, st.surface.vertices[parent], atol=1e-6)
    ctx = reader.static(ent, "AnnotationContext:context")[0]   # one context: its class list
    assert sorted(c["class_id"] for c in ctx) == list(range(st.n_cells))
    assert all(c["class_description"]["info"]["label"].startswith(f"{stage} cell ") for c in ctx)
    colors = {c["class_description"]["info"]["color"] for c in ctx}
    assert len(colors) == st.n_cells   # a distinct colour per cell


def test_geometric_stage_mesh_is_split_along_cell_boundaries(inputs):
    st = inputs.segmentation.stage("geometric")
    V2, F2, cls, parent = cell_mesh(st)
    # the geometric cells share boundary vertices: the split adds one copy per extra cell
    Fv = st.surface.faces.ravel()
    labels = np.repeat(st.face_labels, 3)
    pairs = np.unique(np.stack([Fv, labels], axis=1), axis=0)
    assert len(V2) == len(pairs) > st.surface.n_vertices
    # the cut (topological) stage is vertex-disjoint already and kept as it is
    topo = inputs.segmentation.stage("topological")
    V3, F3, _, parent3 = cell_mesh(topo)
    np.testing.assert_array_equal(F3, topo.surface.faces)
    np.testing.assert_array_equal(parent3, np.arange(topo.surface.n_vertices))


def test_bell_and_robot_transforms_follow_the_inputs(reader, inputs):
    traj = inputs.trajectory
    t, tr = reader.temporal("/world/bell", "Transform3D:translation")
    _, q = reader.temporal("/world/bell", "Transform3D:quaternion")
    np.testing.assert_allclose(t, traj.time_s, atol=1e-9)
    np.testing.assert_allclose(np.vstack(tr), traj.positions, atol=1e-6)
    Rm = Rotation.from_quat(np.vstack(q)).as_matrix()
    np.testing.assert_allclose(Rm, traj.world_from_tool[:, :3, :3], atol=1e-6)
    robot = inputs.robots[0]
    for li, link in enumerate(robot.link_names):
        t, tr = reader.temporal(f"/world/robots/left/links/{link}", "Transform3D:translation")
        _, q = reader.temporal(f"/world/robots/left/links/{link}", "Transform3D:quaternion")
        np.testing.assert_allclose(t, robot.time_s, atol=1e-9)
        np.testing.assert_allclose(np.vstack(tr), robot.world_from_link[:, li, :3, 3], atol=1e-6)
        np.testing.assert_allclose(Rotation.from_quat(np.vstack(q)).as_matrix(),
                                   robot.world_from_link[:, li, :3, :3], atol=1e-6)
    # shapes: the arm's first box sits 0.3 m up its link, with its half sizes
    np.testing.assert_allclose(reader.static("/world/robots/left/links/arm/shape_0", "Transform3D:translation"),
                               [[0.0, 0.0, 0.3]], atol=1e-7)
    np.testing.assert_allclose(reader.static("/world/robots/left/links/arm/shape_0", "Boxes3D:half_sizes"),
                               [[0.1, 0.1, 0.3]], atol=1e-7)
    comps = [reader.components(f"/world/robots/left/links/arm/shape_{j}") for j in range(4)]
    assert ["Boxes3D:half_sizes" in comps[0], "Cylinders3D:radii" in comps[1], "Capsules3D:radii" in comps[2],
            "Ellipsoids3D:half_sizes" in comps[3]] == [True] * 4
    # capsule centred on its frame (rerun's runs from the origin along +z)
    np.testing.assert_allclose(reader.static("/world/robots/left/links/arm/shape_2", "Capsules3D:translations"),
                               [[0.0, 0.0, -0.15]], atol=1e-7)


def test_spray_cone_switches_with_the_spray(reader, inputs):
    traj = inputs.trajectory
    t, albedo = reader.temporal("/world/bell/cone", "Mesh3D:albedo_factor")
    on = traj.spray_on
    change = np.r_[0, np.flatnonzero(on[1:] != on[:-1]) + 1]
    np.testing.assert_allclose(t, traj.time_s[change], atol=1e-9)
    rgba = [tuple(unpack_rgba(a)[0]) for a in albedo]
    assert rgba == [R.CONE_ON if o else R.CONE_OFF for o in on[change]]
    V = reader.static("/world/bell/cone", "Mesh3D:vertex_positions")
    r, d = inputs.spray_cone
    assert np.isclose(V[:, 2].max(), d, atol=1e-7) and np.isclose(np.hypot(V[:, 0], V[:, 1]).max(), r, atol=1e-6)


def test_scalars_in_columns(reader, inputs):
    traj = inputs.trajectory
    t, v = reader.temporal("/scalars/tcp/speed_m_s", "Scalars:scalars")
    np.testing.assert_allclose(t, traj.time_s, atol=1e-9)
    np.testing.assert_allclose(np.concatenate(v), traj.speed_m_s)
    t, v = reader.temporal("/scalars/ik/error_mm", "Scalars:scalars")
    t_ik, ik = inputs.scalars["ik/error_mm"]
    keep = np.isfinite(ik)
    assert len(t) == keep.sum() == len(ik) - 2            # NaN rows left out
    np.testing.assert_allclose(np.concatenate(v), ik[keep])
    # film statistics at every film frame (not only the keyframes); the film grows linearly
    t, mean = reader.temporal("/scalars/film/mean_um", "Scalars:scalars")
    mean = np.concatenate(mean)
    assert len(t) == len(inputs.film_time_s)
    np.testing.assert_allclose(mean, mean[-1] * inputs.film_time_s / inputs.film_time_s[-1], atol=1e-9)
    s = inputs.surface  # area-weighted over the faces, as in score.json
    face = inputs.film_thickness_um[-1][s.faces].mean(axis=1)
    np.testing.assert_allclose(mean[-1], (s.face_areas * face).sum() / s.face_areas.sum())


def test_blueprint_has_3d_views_and_time_series(reader):
    views = reader.blueprint_views()
    by_name = {v["name"]: v for v in views}
    film = by_name["film and robots"]
    assert film["kind"] == "3D" and film["origin"] == "/world"
    assert "+ /world/**" in film["contents"] and "- /world/cells/**" in film["contents"]
    for stage in ("geometric", "topological"):
        v = by_name[f"{stage} cells"]
        assert v["kind"] == "3D" and f"+ /world/cells/{stage}/**" in v["contents"]
    assert "+ /world/plan/**" in by_name["topological cells"]["contents"]     # passes with the last stage
    series = {v["origin"] for v in views if v["kind"] == "TimeSeries"}
    assert series == {"/scalars/film", "/scalars/tcp", "/scalars/ik"}
    assert any(v["kind"] == "TextDocument" for v in views)


def test_passes_and_start_curves_as_line_strips(reader, inputs):
    strips = reader.static("/world/plan/passes/cell_0", "LineStrips3D:strips")
    lines = [p for p in inputs.passes if p.cell == 0 and p.kind == "pass"][0]
    assert [len(x) for x in strips] == [8, 9]            # the second line is closed: its first point again
    np.testing.assert_allclose(np.array(strips[1][-1]), lines.lines[1][0], atol=1e-6)
    np.testing.assert_allclose(np.array(strips[0]), lines.lines[0], atol=1e-6)
    assert len(reader.static("/world/plan/start_curves/cell_3", "LineStrips3D:strips")) == 1
    # tool path: spraying runs and air runs of the trajectory
    spray = reader.static("/world/trajectory/spray", "LineStrips3D:strips")
    assert [len(x) for x in spray] == [15, 17]            # waypoints 5..19 and 28..44


def test_legend_states_the_colour_range(reader):
    text = reader.static("/info/legend", "TextDocument:text")[0]
    assert "viridis" in text and "0 um to 40 um" in text and "target 20 um" in text


def test_rerun_rrd_verify_accepts_the_file(recording):
    exe = Path(sys.executable).parent / "rerun"
    exe = str(exe) if exe.exists() else shutil.which("rerun")
    if exe is None:
        pytest.skip("rerun executable not found")
    res = subprocess.run([exe, "rrd", "verify", str(recording[0])], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "verified without error" in (res.stdout + res.stderr)


def test_fewer_film_frames_than_keyframes_logs_them_all(tmp_path):
    s = Surface(*P.plane(1.0, 1.0, 0.25))
    film = np.outer([1.0, 2.0, 3.0], np.ones(s.n_vertices))
    info = write_recording(tmp_path / "r.rrd", surface=s, film_time_s=[0.0, 1.0, 2.0], film_thickness_um=film,
                           config=RecordingConfig(film_keyframes=20))
    assert info["film_keyframes"] == 3
    # no target: the colour range ends at the largest final thickness
    assert info["thickness_range_um"] == [0.0, 3.0]
    t, th = RecordingReader(tmp_path / "r.rrd").temporal("/world/surface", "thickness_um")
    assert t.tolist() == [0.0, 1.0, 2.0] and [float(x[0]) for x in th] == [1.0, 2.0, 3.0]


def test_film_keyframe_indices_are_even_and_end_at_the_last():
    for n, k in [(200, 20), (21, 20), (20, 20), (7, 3), (1, 5), (5, 1)]:
        idx = film_keyframe_indices(n, k)
        assert len(idx) == min(n, k) and idx[-1] == n - 1 and len(np.unique(idx)) == len(idx)
        if len(idx) > 2:
            gaps = np.diff(idx)
            assert gaps.max() - gaps.min() <= 1


def test_film_statistics_are_the_scores_statistics():
    from autoseg_sim.paint.score import score

    s = Surface(*P.plane(2.0, 1.0, 0.1))
    x = s.vertices[:, 0] - s.vertices[:, 0].mean()
    films = np.stack([np.full(s.n_vertices, 20.0), np.full(s.n_vertices, 40.0), 20.0 + 4.9 * x])
    mask = s.face_centroids[:, 1] < 0.6
    st = film_statistics(s, films, FilmTarget(target_thickness_um=20.0), face_mask=mask)
    np.testing.assert_allclose(st["film/mean_um"], [20.0, 40.0, 20.0], atol=1e-9)   # symmetric grid
    np.testing.assert_allclose(st["film/cv"][:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(st["film/in_spec_fraction"][:2], [1.0, 0.0], atol=1e-12)
    # one definition: every frame's statistics are the score of that film over the same faces
    for k, film in enumerate(films):
        r = score(s, film, target_thickness_um=20.0, tolerance_fraction=0.1, face_mask=mask)
        for key in ("mean_um", "min_um", "max_um", "cv", "in_spec_fraction"):
            assert st[f"film/{key}"][k] == pytest.approx(r[key], rel=1e-12, abs=1e-12), key
    # 20 + 4.9x: the face means are 20 + 4.9 x_centroid, in spec (18 .. 22 um) for |x| <= 0.408 m
    inside = np.abs(s.face_centroids[:, 0] - s.vertices[:, 0].mean()) <= 2.0 / 4.9
    A = s.face_areas
    np.testing.assert_allclose(st["film/in_spec_fraction"][2], A[inside & mask].sum() / A[mask].sum(), atol=1e-12)


def test_bad_inputs_are_input_errors_and_leave_no_file(tmp_path, inputs):
    s = inputs.surface
    bad = [
        dict(film_thickness_um=np.zeros((2, s.n_vertices + 1)), film_time_s=[0.0, 1.0]),
        dict(film_thickness_um=np.zeros((2, s.n_vertices)), film_time_s=[1.0, 0.0]),
        dict(film_thickness_um=np.zeros((2, s.n_vertices)), film_time_s=[0.0]),
        dict(scalars={"bad name!": ([0.0], [1.0])}),
        dict(scalars={"x": ([0.0, 1.0], [1.0])}),
        dict(spray_cone=(0.1, -0.2)),
        dict(film_target=20.0),
        dict(robots=[inputs.robots[0], inputs.robots[0]]),
    ]
    for kw in bad:
        with pytest.raises(InputError):
            write_recording(tmp_path / "recording.rrd", surface=s, **kw)
    assert list(tmp_path.iterdir()) == []


def test_failure_while_writing_leaves_no_half_written_file(tmp_path, inputs, monkeypatch):
    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(R, "_blueprint", boom)
    with pytest.raises(RuntimeError, match="disk full"):
        write_recording(tmp_path / "recording.rrd", **inputs.kwargs())
    assert list(tmp_path.iterdir()) == []


def test_config_table_is_checked():
    assert RecordingConfig.from_mapping({"film_keyframes": 7, "colormap": "turbo"}).film_keyframes == 7
    assert RecordingConfig.from_mapping(None) == RecordingConfig()
    assert RecordingConfig(thickness_max_um=60.0).thickness_range_um(20.0) == (0.0, 60.0)
    assert RecordingConfig(thickness_max_factor=1.5).thickness_range_um(20.0) == (0.0, 30.0)
    for table in ({"film_keyframes": 0}, {"colormap": "jet"}, {"tolerance_fraction": 1.0}, {"frames": 3},
                  {"thickness_max_um": -1.0}):
        with pytest.raises(InputError, match=r"\[recording\]"):
            RecordingConfig.from_mapping(table)


def test_nan_thickness_is_grey_and_left_out_of_the_statistics():
    s = Surface(*P.plane(1.0, 1.0, 0.25))
    th = np.full(s.n_vertices, 30.0)
    th[:3] = np.nan
    rgba = film_colors(th, 0.0, 40.0)
    assert (rgba[:3] == R.NAN_RGBA).all() and not (rgba[3:] == R.NAN_RGBA).all(axis=1).any()
    st = film_statistics(s, th[None, :], FilmTarget(target_thickness_um=30.0))
    np.testing.assert_allclose([st["film/mean_um"][0], st["film/min_um"][0], st["film/max_um"][0]], 30.0)
    np.testing.assert_allclose([st["film/cv"][0], st["film/in_spec_fraction"][0]], [0.0, 1.0], atol=1e-12)
    # out-of-range values take the end colours of the fixed map
    np.testing.assert_array_equal(film_colors(np.array([-5.0, 90.0]), 0.0, 40.0),
                                  film_colors(np.array([0.0, 40.0]), 0.0, 40.0))
