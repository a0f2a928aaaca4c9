"""``autoseg-sim segment``: output files, config files, stage lists and one-line errors (exit 2)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from autoseg_sim.cli import main

pytest.importorskip("autoseg_sim.scenes.registry")


@pytest.fixture(scope="module")
def box_obj(tmp_path_factory):
    """A sharp box (six facets) written as an OBJ file, in millimetres."""
    import trimesh

    m = trimesh.creation.box((1000.0, 800.0, 600.0))
    V, F = trimesh.remesh.subdivide_to_size(m.vertices, m.faces, 60.0)
    path = tmp_path_factory.mktemp("mesh") / "box.obj"
    trimesh.Trimesh(V, F, process=False).export(path)
    return path


def run_cli(args, capsys):
    rc = main(args)
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_segment_mesh_file_writes_json_and_npz(box_obj, tmp_path, capsys):
    out = tmp_path / "seg"
    rc, stdout, stderr = run_cli(["segment", str(box_obj), "--out", str(out), "--units", "mm",
                                  "--stages", "geometric"], capsys)
    assert rc == 0, stderr
    assert "geometric 6 cells" in stdout
    assert "geometric ..." in stderr and "geometric done" in stderr  # progress lines go to stderr
    doc = json.loads((out / "segmentation.json").read_text())
    arrays = np.load(out / "segmentation.npz")
    assert doc["stages"] == ["geometric"]
    assert doc["summary"]["geometric"]["cells"] == 6
    assert len([c for c in doc["cells"] if c["stage"] == "geometric"]) == 6
    assert doc["stages"] == ["geometric"]
    assert doc["config"]["geometric"]["height"] == "rms"
    assert doc["parameters"]["geometric"]["merge_tolerance_abs"] > 0
    labels = arrays["geometric"]
    assert labels.shape == (doc["surface"]["faces"],)
    assert set(np.unique(labels).tolist()) == set(range(6))
    assert arrays["geometric_height"].shape == (doc["surface"]["vertices"],)
    # the areas are in m^2 (the mm file was scaled): the box's area is 2 (1*0.8 + 1*0.6 + 0.8*0.6) = 3.76
    assert doc["surface"]["area_m2"] == pytest.approx(3.76, rel=1e-6)


def test_config_file_overrides_the_defaults(box_obj, tmp_path, capsys):
    cfg = tmp_path / "seg.toml"
    cfg.write_text("[geometric]\ntolerance_mode = \"absolute\"\nmerge_tolerance = 1e9\n\n[plan]\nspacing_m = 0.1\n")
    out = tmp_path / "seg"
    rc, stdout, stderr = run_cli(["segment", str(box_obj), "--out", str(out), "--units", "mm", "--quiet",
                                  "--stages", "geometric", "--config", str(cfg)], capsys)
    assert rc == 0, stderr
    assert stderr == ""
    doc = json.loads((out / "segmentation.json").read_text())
    assert doc["summary"]["geometric"]["cells"] == 1
    assert doc["config"]["geometric"]["merge_tolerance"] == 1e9


def test_scene_with_default_stages(tmp_path, capsys, monkeypatch):
    # the default is every available stage of geometric, topological; with only the geometric stage
    # registered (so that this test does not depend on the next stage) it runs alone
    from autoseg_sim.segmentation import pipeline

    monkeypatch.setattr(pipeline, "_REGISTRY", {"geometric": pipeline._REGISTRY["geometric"]})
    out = tmp_path / "cap"
    rc, stdout, stderr = run_cli(["segment", "sphere_cap", "--out", str(out)], capsys)
    assert rc == 0, stderr
    doc = json.loads((out / "segmentation.json").read_text())
    assert doc["stages"] == ["geometric"]
    assert doc["summary"]["geometric"]["cells"] == 1
    assert doc["scene"]["name"] == "sphere_cap"
    arrays = np.load(out / "segmentation.npz")
    assert set(doc["stages"]) <= set(arrays.files)


@pytest.mark.parametrize("args, message", [
    (["no_such_scene_or_file"], None),
    (["{box}", "--units", "furlong"], "unit"),
    (["{box}", "--units", "mm", "--stages", "watershed"], "unknown stage 'watershed'"),
    (["{box}", "--units", "mm", "--config", "{missing}"], "config file not found"),
    (["{box}", "--units", "mm", "--config", "{bad_toml}"], "not valid TOML"),
    (["{box}", "--units", "mm", "--config", "{bad_key}"], "unknown key 'merge'"),
    (["{box}", "--units", "mm", "--resolution", "-1"], "resolution"),
])
def test_bad_input_is_one_line_error_exit_2(box_obj, tmp_path, capsys, args, message):
    bad_toml = tmp_path / "bad.toml"
    bad_toml.write_text("[geometric\nx = 1\n")
    bad_key = tmp_path / "key.toml"
    bad_key.write_text("[geometric]\nmerge = 0.1\n")
    subs = {"box": str(box_obj), "missing": str(tmp_path / "nope.toml"), "bad_toml": str(bad_toml),
            "bad_key": str(bad_key)}
    argv = ["segment"] + [a.format(**subs) for a in args] + ["--out", str(tmp_path / "o")]
    rc, stdout, stderr = run_cli(argv, capsys)
    assert rc == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("autoseg-sim: error:")
    if message:
        assert message in lines[0]
    assert not (tmp_path / "o" / "segmentation.json").exists()
