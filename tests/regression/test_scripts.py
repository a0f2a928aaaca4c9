"""The scripts of issue 9: --help, one-line errors with exit code 2, and tiny end-to-end runs."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = ("run_paper_scenes.py", "compare_planners.py", "regenerate_baselines.py", "bench_pipeline.py",
           "bench_deposition.py")


def _run(script: str, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(REPO / "scripts" / script), *args], capture_output=True, text=True,
                          cwd=REPO, timeout=timeout)


@pytest.mark.parametrize("script", SCRIPTS)
def test_help(script):
    r = _run(script, "--help")
    assert r.returncode == 0 and "usage:" in r.stdout and "Exit codes" in r.stdout


@pytest.mark.parametrize("script, args", [
    ("run_paper_scenes.py", ["--resolution", "-1"]),
    ("run_paper_scenes.py", ["--scenes", "no_such_scene"]),
    ("run_paper_scenes.py", ["--planner", "spiral"]),
    ("compare_planners.py", ["--scenes", "no_such_scene"]),
    ("compare_planners.py", ["--resolution", "abc"]),
    ("regenerate_baselines.py", ["--scenes", "no_such_scene"]),
    ("regenerate_baselines.py", ["--bogus"]),
    ("bench_pipeline.py", ["--resolutions", "0"]),
    ("bench_pipeline.py", ["--scene", "no_such_scene"]),
    ("bench_pipeline.py", ["--config", "no_such_config.toml"]),
    ("bench_deposition.py", ["--resolution", "0"]),
    ("bench_deposition.py", ["--stretch-steps", "0"]),
    ("bench_deposition.py", ["--pybullet-budget-s", "nan"]),
    ("bench_deposition.py", ["--pybullet-threads", "-1"]),
])
def test_bad_arguments_exit_2_with_one_line(script, args):
    r = _run(script, *args)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert len(lines) == 1 and "error:" in lines[0], r.stderr


@pytest.mark.slow
def test_run_paper_scenes_runs_a_scene(tmp_path):
    r = _run("run_paper_scenes.py", "--out", str(tmp_path), "--scenes", "sphere_cap", "--resolution", "0.08",
             "--no-robot")
    assert r.returncode == 0, r.stderr
    lines = [ln for ln in r.stdout.splitlines() if ln.startswith("sphere_cap")]
    assert len(lines) == 1 and "cv" in lines[0] and "ideal path" in lines[0]
    doc = json.loads((tmp_path / "sphere_cap" / "score.json").read_text())
    assert doc["scene"]["name"] == "sphere_cap" and doc["robot"] is None
    assert f"{doc['passes']} passes" in lines[0]
    assert (tmp_path / "sphere_cap" / "recording.rrd").exists()


@pytest.mark.slow
def test_compare_planners_writes_both_tables(tmp_path):
    out = tmp_path / "cmp.md"
    r = _run("compare_planners.py", "--out", str(out), "--runs", str(tmp_path / "runs"), "--scenes", "sphere_cap",
             "--resolution", "0.08", "--no-robot", "--no-meshes")
    assert r.returncode == 0, r.stderr
    text = out.read_text()
    assert "## Summary" in text and "### sphere_cap" in text and "| | hierarchical | raster | better |" in text
    for planner in ("hierarchical", "raster"):
        doc = json.loads((tmp_path / "runs" / "sphere_cap" / planner / "score.json").read_text())
        assert doc["planner"] == planner
        # the table shows the run's cv
        assert f"{doc['cv']:.3f}" in text
    assert "robots:" not in text  # no robot rows without robots


@pytest.mark.slow
def test_bench_pipeline_writes_stage_times(tmp_path):
    out = tmp_path / "bench.json"
    r = _run("bench_pipeline.py", "--out", str(out), "--scene", "sphere_cap", "--resolutions", "0.08", "--no-robot")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    (run,) = doc["runs"]
    assert "error" not in run, run
    assert run["faces"] > 0 and run["peak_rss_mb"] > 0
    assert run["stage_order"] == ["scene", "inspect", "geometric", "topological", "plan", "film", "recording",
                                  "pictures", "other"]
    assert all(run["stages_s"][s] >= 0.0 for s in run["stage_order"]) and "robots" not in run["stages_s"]
    assert sum(run["stages_s"].values()) <= run["total_s"] * (1 + 1e-6) + 1e-6
    # the peak memory so far never decreases from one stage to the next
    peaks = [run["peak_rss_mb_after"][s] for s in run["stage_order"]]
    assert peaks == sorted(peaks) and peaks[-1] <= run["peak_rss_mb"] + 1e-6


@pytest.mark.slow
def test_bench_deposition_times_the_pybullet_way(tmp_path):
    out = tmp_path / "dep.json"
    r = _run("bench_deposition.py", "--out", str(out), "--resolution", "0.06", "--plan-resolution", "0.08",
             "--stretch-steps", "20")
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    pyb, stretch, n = doc["pybullet"], doc["stretch"], doc["surface"]["vertices"]
    assert pyb["steps"] == stretch["steps"] == 20 and not pyb["sub_stretch"]
    # one ray per pair with a positive rate: exactly the pairs the culled build tests for occlusion
    assert pyb["rays"] == pyb["culled_occlusion_rays"] == stretch["occlusion_rays_culled"] > 0
    assert pyb["vertex_samples"] == n * 20 and pyb["time_s"] > 0 and pyb["culled_time_s"] > 0
    # the same film up to rays grazing the surface (their rate is nearly 0)
    assert pyb["max_abs_diff_relative"] < 1e-5 and pyb["painted_vertices"] > 0
    assert "PyBullet way on 20 of those steps" in r.stdout
