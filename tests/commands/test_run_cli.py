"""``autoseg-sim run`` / ``simulate`` end to end on a coarse hemisphere: every output, reuse of
earlier stages, byte-identical JSON, the recording read back against the files, and bad input."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from autoseg_sim.cli import main

OUTPUTS = ("surface_report.json", "segmentation.json", "segmentation.npz", "plan.json", "trajectory.npz",
           "thickness.npz", "score.json", "recording.rrd", "thickness.png", "cells.png")
ARGS = ["sphere_cap", "--resolution", "0.06", "--quiet"]


@pytest.fixture(scope="module")
def ideal_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    assert main(["run", *ARGS, "--out", str(out), "--no-robot"]) == 0
    return out


def test_run_writes_every_output(ideal_run):
    for name in OUTPUTS:
        assert (ideal_run / name).stat().st_size > 0, name
    assert not (ideal_run / "joints.npz").exists()  # no robots in this run
    score = json.loads((ideal_run / "score.json").read_text())
    plan = json.loads((ideal_run / "plan.json").read_text())
    seg = json.loads((ideal_run / "segmentation.json").read_text())
    assert seg["stages"] == ["geometric", "topological", "path"]
    assert score["cells"] == seg["summary"]["path"]["cells"] == 3  # the paper's Fig. 8
    assert score["passes"] == len(plan["passes"])
    assert score["robot"] is None
    # the film is close to its target on the hemisphere (the speed is referred to the surface)
    assert abs(score["mean_um"] / score["target"]["thickness_um"] - 1) < 0.15
    assert score["coverage_fraction"] > 0.98
    th = np.load(ideal_run / "thickness.npz")
    assert th["thickness_um"].shape == (json.loads((ideal_run / "surface_report.json").read_text())
                                        ["surface"]["vertices"],)


def test_same_input_gives_byte_identical_json(ideal_run, tmp_path):
    assert main(["run", *ARGS, "--out", str(tmp_path), "--no-robot"]) == 0
    for name in ("surface_report.json", "segmentation.json", "plan.json", "score.json"):
        assert (tmp_path / name).read_bytes() == (ideal_run / name).read_bytes(), name


def test_simulate_reuses_the_plan_left_in_the_folder(ideal_run, tmp_path, capsys):
    import shutil

    run = tmp_path / "copy"
    shutil.copytree(ideal_run, run)
    before = (run / "trajectory.npz").read_bytes()
    assert main(["simulate", "sphere_cap", "--resolution", "0.06", "--out", str(run), "--no-robot"]) == 0
    err = capsys.readouterr().err
    assert "reusing" in err and "plan.json" in err
    assert (run / "trajectory.npz").read_bytes() == before
    # a different plan table invalidates it
    cfg = tmp_path / "spacing.toml"
    cfg.write_text("[plan]\nspacing_m = 0.1\n")
    assert main(["plan", *ARGS, "--out", str(run), "--config", str(cfg)]) == 0
    assert json.loads((run / "plan.json").read_text())["parameters"]["spacing_m"] == 0.1


def test_recording_matches_the_files(ideal_run):
    from autoseg_sim.recording import RecordingConfig, RecordingReader

    r = RecordingReader(ideal_run / "recording.rrd")
    th = np.load(ideal_run / "thickness.npz")["thickness_um"]
    t, frames = r.temporal("/world/surface", "thickness_um")
    assert len(frames) == RecordingConfig().film_keyframes
    np.testing.assert_array_equal(frames[-1], th.astype(np.float32))
    seg = np.load(ideal_run / "segmentation.npz")
    for stage in ("topological", "path"):  # cut stages are logged as they are
        cls = r.static(f"/world/cells/{stage}", "Mesh3D:class_ids")
        F = r.static(f"/world/cells/{stage}", "Mesh3D:triangle_indices")
        np.testing.assert_array_equal(F, seg[f"{stage}_faces"])
        np.testing.assert_array_equal(cls[F[:, 0]], seg[stage])
    rerun = Path(sys.executable).with_name("rerun")
    rc = subprocess.run([str(rerun), "rrd", "verify", str(ideal_run / "recording.rrd")], capture_output=True)
    assert rc.returncode == 0, rc.stderr.decode()[-500:]


@pytest.mark.slow
def test_run_with_robots_writes_joints_and_robot_score(tmp_path):
    assert main(["run", *ARGS, "--out", str(tmp_path)]) == 0
    score = json.loads((tmp_path / "score.json").read_text())
    rob = score["robot"]
    for key in ("waypoints", "unreachable", "max_position_error_mm", "p95_position_error_mm",
                "max_angle_error_deg", "collisions", "time_scaling", "cycle_time_s"):
        assert key in rob, key
    assert score["cycle_time_s"] == rob["cycle_time_s"]
    j = np.load(tmp_path / "joints.npz")
    assert j["q"].shape[1] == len(j["joint_names"]) == 7
    assert set(j["robot_names"].tolist()) <= {"left", "right"}
    from autoseg_sim.recording import RecordingReader

    reader = RecordingReader(tmp_path / "recording.rrd")
    paths = reader.entity_paths
    assert any(p.startswith("/world/robots/") for p in paths)
    # the clearance over time, per robot, never above what the checker sees and its least the report's
    least = []
    for name in set(j["robot_names"].tolist()):
        t, v = reader.temporal(f"/scalars/robots/{name}/clearance_m", "Scalars:scalars")
        v = np.concatenate(v)
        assert len(t) > 0 and np.all(v <= rob["clearance_checked_m"] + 1e-12)
        least.append(v.min())
    assert min(least) == pytest.approx(rob["min_clearance_m"])


@pytest.mark.parametrize("argv,msg", [
    (["run", "no_such_scene", "--out", "{out}"], "no_such_scene"),
    (["run", "sphere_cap", "--out", "{out}", "--resolution", "0"], "resolution"),
    (["simulate", "sphere_cap", "--out", "{out}", "--config", "{bad}"], "did you mean 'flow_rate_cm3_min'"),
])
def test_bad_input_exit_2_one_line_and_no_outputs(tmp_path, capsys, argv, msg):
    bad = tmp_path / "bad.toml"
    bad.write_text("[spray]\nflow = 3\n")
    out = tmp_path / "o"
    rc = main([a.format(out=out, bad=bad) for a in argv])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and err.startswith("autoseg-sim: error:") and msg in err
    assert not any((out / n).exists() for n in OUTPUTS)
