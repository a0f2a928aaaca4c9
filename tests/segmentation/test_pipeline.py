"""segment(): the stage registry, configs from TOML tables, order, progress and error wrapping."""
from __future__ import annotations

import sys
import types
from dataclasses import dataclass, field

import numpy as np
import pytest

from autoseg_sim.errors import InputError, StageError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation import pipeline
from autoseg_sim.segmentation.geometric import GeometricConfig
from autoseg_sim.segmentation.pipeline import SegmentConfig, available_stages, register_stage, segment
from autoseg_sim.segmentation.result import StageResult


@pytest.fixture(scope="module")
def box():
    import trimesh

    m = trimesh.creation.box((1.0, 0.8, 0.6))
    V, F = trimesh.remesh.subdivide_to_size(m.vertices, m.faces, 0.08)
    return Surface(V, F)


@pytest.fixture
def fake_stage(monkeypatch):
    """A registered stage 'fake' (module built in memory) that halves a previous stage's cells or fails."""
    mod = types.ModuleType("autoseg_fake_stage")

    @dataclass(frozen=True)
    class FakeConfig:
        mode: str = field(default="split", metadata={"choices": ("split", "crash", "input", "misnamed")})

    class FakeStage:
        def __init__(self, config):
            self.config = config

        def segment(self, surface, segmentation):
            prev = segmentation.final  # needs the geometric stage before it
            if self.config.mode == "crash":
                err = ZeroDivisionError("division by zero in cell 3")
                err.cell = 3
                raise err
            if self.config.mode == "input":
                raise InputError("the fake stage refuses this surface")
            name = "other" if self.config.mode == "misnamed" else "fake"
            x = surface.face_centroids[:, 0]
            labels = prev.face_labels * 2 + (x > np.median(x))
            return StageResult.from_labels(name, surface, labels, np.arange(surface.n_faces),
                                           parent_labels=prev.face_labels)

    mod.FakeConfig, mod.FakeStage = FakeConfig, FakeStage
    monkeypatch.setitem(sys.modules, "autoseg_fake_stage", mod)
    monkeypatch.setattr(pipeline, "_REGISTRY", dict(pipeline._REGISTRY))
    register_stage("fake", "autoseg_fake_stage", "FakeConfig", "FakeStage")
    return mod


def test_default_is_the_available_stages_of_the_default_list(box, monkeypatch):
    expected = tuple(n for n in ("geometric", "topological") if n in available_stages())
    assert expected[0] == "geometric"
    assert pipeline._stage_list(None) == expected
    # with only the geometric stage registered, the default runs it alone
    monkeypatch.setattr(pipeline, "_REGISTRY", {"geometric": pipeline._REGISTRY["geometric"]})
    seg = segment(box)
    assert seg.stage_names == ("geometric",)
    assert seg.stage("geometric").n_cells == 6
    assert seg.parameters["stages"] == ["geometric"]
    assert seg.parameters["config"]["geometric"]["merge_tolerance"] == GeometricConfig().merge_tolerance


def test_config_tables_reach_the_stage_and_other_tables_are_ignored(box):
    cfg = SegmentConfig.from_tables({"geometric": {"tolerance_mode": "absolute", "merge_tolerance": 1e9},
                                     "plan": {"spacing_m": 0.1}})
    assert "plan" not in cfg.stages
    seg = segment(box, cfg, stages="geometric")
    assert seg.final.n_cells == 1
    assert seg.final.parameters["merge_tolerance_abs"] == 1e9
    # a plain mapping works as well
    assert segment(box, {"geometric": {"merge_tolerance": 5.0}}, stages=["geometric"]).final.n_cells == 1


def test_bad_config_and_stage_names_are_input_errors(box):
    with pytest.raises(InputError, match=r"config \[geometric\]: unknown key 'smoothing'"):
        SegmentConfig.from_tables({"geometric": {"smoothing": 2}})
    with pytest.raises(InputError, match=r"\[geometric\] must be a table"):
        SegmentConfig.from_tables({"geometric": 3})
    with pytest.raises(InputError, match=r"unknown stage 'watershed' \(available: geometric"):
        segment(box, stages="watershed")
    with pytest.raises(InputError, match="repeat"):
        segment(box, stages="geometric,geometric")
    with pytest.raises(InputError, match="no stages"):
        segment(box, stages="")
    with pytest.raises(InputError, match="segment needs a Surface"):
        segment("box.obj")


def test_registered_stage_runs_after_geometric_with_progress(box, fake_stage):
    seen = []
    seg = segment(box, stages="geometric,fake", progress=lambda n, f: seen.append((n, f)))
    assert seg.stage_names == ("geometric", "fake")
    assert seen == [("geometric", 0.0), ("geometric", 1.0), ("fake", 0.0), ("fake", 1.0)]
    g, f = seg.stage("geometric"), seg.stage("fake")
    assert f.n_cells > g.n_cells
    assert all(c.parent is not None for c in f.cells)
    assert "fake" in available_stages()
    with pytest.raises(InputError, match="pipeline order"):
        segment(box, stages="fake,geometric")


def test_unexpected_exception_becomes_stage_error_with_cell(box, fake_stage):
    with pytest.raises(StageError) as ei:
        segment(box, {"fake": {"mode": "crash"}}, stages="geometric,fake")
    assert ei.value.stage == "fake" and ei.value.cell == 3
    assert "ZeroDivisionError" in str(ei.value) and "cell 3" in str(ei.value)
    # InputError passes through unchanged
    with pytest.raises(InputError, match="refuses"):
        segment(box, {"fake": {"mode": "input"}}, stages="geometric,fake")
    with pytest.raises(StageError, match="named 'other'"):
        segment(box, {"fake": {"mode": "misnamed"}}, stages="geometric,fake")
    with pytest.raises(InputError, match=r"config \[fake\] mode"):
        SegmentConfig.from_tables({"fake": {"mode": "nonsense"}})


def test_stage_whose_module_is_missing_is_not_available(box, monkeypatch):
    monkeypatch.setattr(pipeline, "_REGISTRY", dict(pipeline._REGISTRY))
    register_stage("ghost", "autoseg_sim.segmentation.no_such_module", "GhostConfig", "GhostStage")
    assert "ghost" in pipeline.known_stages() and "ghost" not in available_stages()
    with pytest.raises(InputError, match="unknown stage 'ghost'"):
        segment(box, stages="geometric,ghost")
    # its table is kept raw (not checked) until the stage can be run
    assert SegmentConfig.from_tables({"ghost": {"anything": 1}}).stages["ghost"] == {"anything": 1}
    with pytest.raises(InputError, match="already registered"):
        register_stage("geometric", "x", "y", "z")


def test_segmentation_files_round_trip(box, tmp_path):
    from autoseg_sim.atomic_io import write_json, write_npz
    from autoseg_sim.segmentation.result import Segmentation
    import json

    seg = segment(box, stages="geometric")
    write_json(tmp_path / "s.json", seg.to_json())
    write_npz(tmp_path / "s.npz", seg.to_npz_arrays())
    doc = json.loads((tmp_path / "s.json").read_text())
    arrays = dict(np.load(tmp_path / "s.npz"))
    back = Segmentation.from_files(box, doc, arrays)
    assert np.array_equal(back.stage("geometric").face_labels, seg.stage("geometric").face_labels)
    assert np.allclose(back.stage("geometric").vertex_fields["height"], seg.stage("geometric").vertex_fields["height"])
    assert [c.face_count for c in back.final.cells] == [c.face_count for c in seg.final.cells]
