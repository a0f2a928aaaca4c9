import json
import os

import numpy as np
import pytest

import autoseg_sim
from autoseg_sim.errors import InputError

COARSE = {"surface": {"resolution_m": 0.1}}


def test_run_in_memory_writes_nothing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = autoseg_sim.run("sphere_cap", robots=False, config=COARSE)
    assert os.listdir(tmp_path) == [] and r.files == {}
    assert 0 < r.score["cv"] < 0.5 and r.score["robot"] is None and r.replay is None
    assert r.plan["totals"]["passes"] == r.score["passes"]
    assert r.thickness_um.shape == (r.surface.n_vertices,) and np.isfinite(r.thickness_um).all()
    assert r.segmentation is not None and len(r.trajectory.time_s) > 10


def test_run_into_a_folder_matches_its_files(tmp_path):
    r = autoseg_sim.run("sphere_cap", out=tmp_path / "o", robots=False, config=COARSE, planner="raster",
                        recording=False)
    assert {"score.json", "plan.json", "thickness.npz", "manifest.json", "thickness.png"} <= set(r.files)
    assert json.loads(r.files["score.json"].read_text()) == r.score
    assert r.segmentation is None and r.plan["planner"] == "raster"
    with np.load(r.files["thickness.npz"]) as z:
        assert np.array_equal(z["thickness_um"], r.thickness_um)


def test_memory_and_folder_runs_give_the_same_score(tmp_path):
    a = autoseg_sim.run("sphere_cap", robots=False, config=COARSE)
    b = autoseg_sim.run("sphere_cap", out=tmp_path, robots=False, config=COARSE, recording=False)
    assert a.score == b.score


def test_a_surface_from_python_and_a_config_mapping():
    from autoseg_sim.geometry import primitives as P

    s = autoseg_sim.Surface(*P.hemisphere(0.5, 0.05), name="dome")
    wide = autoseg_sim.run(s, robots=False, config={"plan": {"spacing_m": 0.12}, "paint_target": {"mode": "all"}})
    narrow = autoseg_sim.run(s, robots=False, config={"plan": {"spacing_m": 0.06}, "paint_target": {"mode": "all"}})
    assert wide.score["passes"] < narrow.score["passes"]
    assert wide.score["scene"]["name"] == "dome"


def test_bad_input_is_an_input_error():
    with pytest.raises(InputError, match=r"\[plan\] spacing_m = -1: out of range"):
        autoseg_sim.run("sphere_cap", robots=False, config={"plan": {"spacing_m": -1}})
    with pytest.raises(InputError, match="unknown scene"):
        autoseg_sim.run("no_such_scene", robots=False)


def test_show_recording_in_a_notebook(tmp_path):
    r = autoseg_sim.run("sphere_cap", out=tmp_path, robots=False, config=COARSE)
    pytest.importorskip("rerun_notebook")
    from rerun.notebook import Viewer

    assert isinstance(r.show_recording(width=400, height=300), Viewer)
    with pytest.raises(InputError, match="wrote no recording"):
        autoseg_sim.run("sphere_cap", robots=False, config=COARSE).show_recording()
