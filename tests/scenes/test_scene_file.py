"""Scene-file validation: every bad value is a one-line InputError naming the file and key."""
from __future__ import annotations

from pathlib import Path

import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.scenes.scene_file import read_scene_file

GOOD = '''name = "dome"
description = "a test dome"
[surface]
generator = "sphere_cap"
resolution_m = 0.05
[paint]
target_thickness_um = 15.0
tolerance_fraction = 0.1
[spray]
standoff_m = 0.2
[robot]
sides = "left"
'''


def write(tmp_path: Path, text: str, name: str = "scene.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_file(tmp_path):
    sf = read_scene_file(write(tmp_path, GOOD))
    assert sf.name == "dome" and sf.description == "a test dome"
    assert sf.surface.generator == "sphere_cap" and sf.surface.resolution_m == 0.05 and sf.surface.mesh is None
    assert sf.stage_config == {"paint": {"target_thickness_um": 15.0, "tolerance_fraction": 0.1},
                               "spray": {"standoff_m": 0.2}, "robot": {"sides": "left"}}


def test_defaults(tmp_path):
    sf = read_scene_file(write(tmp_path, '[surface]\ngenerator = "focus"\n', "car.toml"))
    assert sf.name == "car" and sf.description == "" and sf.surface.resolution_m is None
    assert sf.stage_config == {}


@pytest.mark.parametrize("text, words", [
    ('[surface]\ngenerator = "sphere_cap"\nresolution_m = "fine"\n', ["resolution_m", "wrong type", "a number"]),
    ('[surface]\ngenerator = "sphere_cap"\nresolution_m = -0.02\n', ["resolution_m", "out of range", "[0.0001, 1] m"]),
    ('[surface]\ngenerator = "sphere_cap"\nresolution_m = 0\n', ["resolution_m", "out of range"]),
    ('[surface]\ngenerator = "sphere_cap"\nresolution_m = 5.0\n', ["resolution_m", "out of range"]),
    ('[surface]\ngenerator = "sphere_cap"\n[plan]\nstandoff_m = 0.2\n', ["[plan] standoff_m", "moved to [spray]"]),
    ('[surface]\ngenerator = "sphere_cap"\n[pain]\nx = 1\n', ["unknown key 'pain'", "did you mean 'paint'"]),
    ('colour = "red"\n[surface]\ngenerator = "sphere_cap"\n', ["unknown key", "colour"]),
    ('[surface]\ngenerator = "sphere_cap"\nsize = 2\n', ["[surface]", "unknown key", "size"]),
    ('[surface]\ngenerator = "teapot"\n', ["unknown generator", "teapot", "focus"]),
    ('[surface]\ngenerator = 3\n', ["generator", "string"]),
    ('name = "x"\n', ["missing", "[surface]"]),
    ('[surface]\nresolution_m = 0.1\n', ["exactly one of"]),
    ('[surface]\ngenerator = "focus"\nmesh = "a.obj"\n', ["exactly one of"]),
    ('[surface]\nmesh = "missing.obj"\n', ["mesh file not found", "missing.obj"]),
    ('[surface]\nmesh = "part.iges"\n', ["unsupported format"]),
    ('[surface]\ngenerator = "focus"\nunits = "mm"\n', ["units", "mesh files only"]),
    ('[surface]\ngenerator = "sphere_cap"\n[surface.params]\nradius = "big"\n', ["radius", "number"]),
    ('[surface]\ngenerator = "sphere_cap"\n[surface.params]\nwheels = 4\n', ["unknown key", "wheels"]),
    ('[surface]\ngenerator = "extruded_hole"\n[surface.params]\nhole_center = [1]\n', ["hole_center", "2 numbers"]),
    ('[surface]\ngenerator = "sphere_cap"\n[paint]\ntarget_thickness_um = -5\n', ["[paint]", "target_thickness_um"]),
    ('[surface]\ngenerator = "sphere_cap"\n[paint]\ntolerance_fraction = 1.5\n', ["tolerance_fraction"]),
    ('[surface]\ngenerator = "sphere_cap"\n[paint]\ntarget_thickness_um = "thick"\n', ["target_thickness_um"]),
    ('[surface]\ngenerator = "sphere_cap"\n[paint]\ncolour = 1\n', ["[paint]", "colour"]),
    ('plan = 3\n[surface]\ngenerator = "sphere_cap"\n', ["plan", "table"]),
    ('name = 7\n[surface]\ngenerator = "sphere_cap"\n', ["name", "string"]),
    ('[surface\ngenerator = "sphere_cap"\n', ["not valid TOML"]),
])
def test_bad_values_are_one_line_input_errors(tmp_path, text, words):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as e:
        read_scene_file(path)
    msg = str(e.value)
    assert "\n" not in msg
    assert str(path) in msg
    for w in words:
        assert w in msg, (w, msg)


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match="not found"):
        read_scene_file(tmp_path / "nope.toml")


def test_mesh_surface_relative_to_the_file(tmp_path):
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "door.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    sf = read_scene_file(write(tmp_path, '[surface]\nmesh = "parts/door.obj"\nunits = "MM"\n'))
    assert sf.surface.mesh == tmp_path / "parts" / "door.obj" and sf.surface.units == "mm"
    assert sf.surface.generator is None


def test_generator_params_are_kept(tmp_path):
    sf = read_scene_file(write(tmp_path, '[surface]\ngenerator = "extruded_hole"\n[surface.params]\n'
                                         'hole_center = [0.0, 0.1]\nlength = 3\n'))
    assert sf.surface.params == {"hole_center": (0.0, 0.1), "length": 3.0}


def test_builtin_scene_files_are_valid():
    from autoseg_sim.scenes.registry import scenes_dir

    files = sorted(scenes_dir().glob("*.toml"))
    assert [f.stem for f in files] == ["cuboid_corner", "extruded_hole", "focus", "sphere_cap"]
    for f in files:
        sf = read_scene_file(f)
        assert sf.name == f.stem and sf.description
        assert sf.surface.generator == f.stem
        assert 0.15 <= sf.stage_config["spray"]["standoff_m"] <= 0.25  # bells: 150-250 mm
        assert sf.stage_config["paint"]["tolerance_fraction"] == pytest.approx(0.10)
