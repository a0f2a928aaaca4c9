"""scene() / list_scenes(): built-in names, scene files, mesh files, caching and errors."""
from __future__ import annotations

import json

import numpy as np
import pytest

from autoseg_sim.atomic_io import dumps_json
from autoseg_sim.errors import InputError
from autoseg_sim.scenes import registry
from autoseg_sim.scenes.registry import Scene, list_scenes, scene


def test_list_scenes():
    rows = list_scenes()
    assert [n for n, _ in rows] == ["cuboid_corner", "extruded_hole", "focus", "sphere_cap"]
    assert all(isinstance(d, str) and len(d) > 10 for _, d in rows)


def test_builtin_scene_fields():
    sc = scene("sphere_cap", resolution=0.05)
    assert isinstance(sc, Scene) and sc.name == "sphere_cap" and sc.source == "sphere_cap"
    assert sc.resolution_m == 0.05 and sc.repair_report is None and sc.scene_file.endswith("sphere_cap.toml")
    assert sc.panel_labels.shape == (sc.surface.n_faces,) and not sc.panel_labels.flags.writeable
    assert sc.panels == ["cap"] and sc.panel_areas()["cap"] == pytest.approx(sc.surface.area)
    assert sc.stage_config["paint"] == {"target_thickness_um": 40.0, "tolerance_fraction": 0.1}
    assert sc.stage_config["paint_target"] == {"mode": "all"}  # a generated surface is all paint target
    assert set(sc.stage_config) == {"paint", "paint_target", "plan", "spray", "robot"}
    assert sc.stage_config["plan"]["geodesic_curvature_limit_per_m"] == pytest.approx(2.0)  # 1 / R
    d = json.loads(dumps_json(sc.to_dict()))
    assert d["surface"]["faces"] == sc.surface.n_faces and d["panels"]["cap"]["faces"] == sc.surface.n_faces
    assert d["stage_config"]["paint"] == {"target_thickness_um": 40.0, "tolerance_fraction": 0.1}


def test_default_resolution_comes_from_the_file():
    sc = scene("cuboid_corner")
    assert sc.resolution_m == 0.02
    assert sc.surface.mean_edge_length == pytest.approx(0.02, rel=0.05)


def test_generated_surfaces_are_cached_and_deterministic():
    a = scene("extruded_hole", resolution=0.06)
    b = scene("extruded_hole", resolution=0.06)
    assert a.surface is b.surface  # one Surface shared (and its cached properties)
    a.stage_config["spray"]["standoff_m"] = 9.0  # stage tables are fresh copies per call
    assert b.stage_config["spray"]["standoff_m"] == 0.2
    V, F = np.array(a.surface.vertices), np.array(a.surface.faces)
    registry.generated.cache_clear()
    c = scene("extruded_hole", resolution=0.06)
    assert c.surface is not a.surface
    assert np.array_equal(c.surface.vertices, V) and np.array_equal(c.surface.faces, F)


def test_resolution_override_changes_the_mesh():
    coarse = scene("sphere_cap", resolution=0.08).surface.n_faces
    fine = scene("sphere_cap", resolution=0.04).surface.n_faces
    assert fine / coarse == pytest.approx(4.0, rel=0.15)


def test_focus_scene_has_the_named_panels():
    sc = scene("focus", resolution=0.08)
    for p in ("hood", "roof", "tailgate", "front_fascia", "rear_fascia", "left_side", "right_side"):
        assert p in sc.panels and sc.panel_areas()[p] > 0.2


def test_scene_file_path_and_env_override(tmp_path, monkeypatch):
    p = tmp_path / "mydome.toml"
    p.write_text('description = "small dome"\n[surface]\ngenerator = "sphere_cap"\nresolution_m = 0.05\n'
                 '[surface.params]\nradius = 0.3\ncenter_height = 1.0\n')
    sc = scene(p)
    assert sc.name == "mydome" and sc.description == "small dome"
    assert sc.surface.bounds[1, 2] == pytest.approx(1.3) and sc.surface.extents[0] == pytest.approx(0.6, rel=1e-3)
    monkeypatch.setenv(registry.SCENES_ENV, str(tmp_path))
    assert list_scenes() == [("mydome", "small dome")]
    assert scene("mydome").surface is sc.surface


def test_mesh_scenes(tmp_path):
    pytest.importorskip("autoseg_sim.geometry.load")
    import trimesh

    V = scene("sphere_cap", resolution=0.05).surface
    mesh = trimesh.Trimesh(np.array(V.vertices) * 1000.0, np.array(V.faces), process=False)  # in millimetres
    path = tmp_path / "dome_mm.obj"
    mesh.export(path)
    sc = scene(path, units="mm")
    assert sc.name == "dome_mm" and sc.panel_labels is None and sc.panels == []
    assert sc.surface.extents[0] == pytest.approx(1.0, rel=1e-3)  # back in metres
    assert isinstance(sc.repair_report, dict) and sc.stage_config == {}
    json.loads(dumps_json(sc.to_dict()))
    # the same mesh through a scene file, units given there, relative path
    (tmp_path / "dome.toml").write_text('[surface]\nmesh = "dome_mm.obj"\nunits = "mm"\n[spray]\nstandoff_m = 0.2\n')
    sf = scene(tmp_path / "dome.toml")
    assert sf.surface.n_faces == sc.surface.n_faces and sf.stage_config == {"spray": {"standoff_m": 0.2}}
    assert sf.source == str(path)
    with pytest.raises(InputError, match="millimetres|units"):
        scene(path)  # 1000 m across: the loader refuses metres


@pytest.mark.parametrize("args, match", [
    (("nowhere",), "unknown scene 'nowhere'"),
    (("missing.obj",), "mesh file not found"),
    (("a/b/c.xyz",), "expected a built-in scene name"),
    (("sphere_cap", -0.1), "resolution"),
    (("sphere_cap", 0), "resolution"),
    (("sphere_cap", float("nan")), "resolution"),
    (("sphere_cap", "fine"), "resolution"),
    (("sphere_cap", None, "mm"), "mesh files only"),
    (("sphere_cap", None, "furlong"), "unknown unit"),
    (("missing.toml",), "not found"),
])
def test_bad_requests(args, match):
    with pytest.raises(InputError, match=match) as e:
        scene(*args)
    assert "\n" not in str(e.value)


def test_builtin_stage_tables_validate_with_the_stage_configs():
    """The [plan], [spray] and [robot] tables of every built-in scene are accepted by their stages."""
    from autoseg_sim.config import from_mapping
    from autoseg_sim.scenes.scene_file import read_scene_file

    checks = []
    try:
        from autoseg_sim.planning.plan import PlanConfig
        checks.append(("plan", lambda t: from_mapping(PlanConfig, t, section="plan")))
    except ImportError:
        pass
    try:
        from autoseg_sim.paint.spray_profiles import SprayConfig
        checks.append(("spray", SprayConfig.from_mapping))
    except ImportError:
        pass
    try:
        from autoseg_sim.sim.config import RobotConfig
        checks.append(("robot", lambda t: from_mapping(RobotConfig, t, section="robot")))
    except ImportError:
        pass
    if not checks:
        pytest.skip("no stage config classes available yet")
    for f in sorted(registry.scenes_dir().glob("*.toml")):
        sf = read_scene_file(f)
        for table, check in checks:
            check(sf.stage_config[table])
