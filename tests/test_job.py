import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.job import RunDir, load_job


def test_config_file_overrides_scene_and_fingerprint_follows(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[plan]\nspacing_m = 0.09\n[spray]\nstandoff_m = 0.25\n")
    a = load_job("sphere_cap", resolution=0.08)
    b = load_job("sphere_cap", resolution=0.08, config_path=cfg)
    assert b.config.spray.standoff_m == 0.25 and b.config.plan.spacing_m == 0.09
    # the scene's own keys stay where the config file does not override them
    assert b.config.plan.geodesic_curvature_limit_per_m == a.config.plan.geodesic_curvature_limit_per_m == 2.0
    assert a.surface_fingerprint == b.surface_fingerprint
    assert a.fingerprint("geometric") == b.fingerprint("geometric")
    assert a.fingerprint("plan") != b.fingerprint("plan")


def test_explicit_defaults_give_the_same_fingerprint(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[plan]\npath_smoothing_m = 0.02\n")
    a = load_job("sphere_cap", resolution=0.08)
    b = load_job("sphere_cap", resolution=0.08, config_path=cfg)
    assert a.fingerprint("plan", "spray") == b.fingerprint("plan", "spray")


def test_surface_table_of_a_config_file_sets_the_resolution(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[surface]\nresolution_m = 0.1\n")
    job = load_job("sphere_cap", config_path=cfg)
    assert job.scene.resolution_m == 0.1 and job.config.surface.resolution_m == 0.1
    # --resolution wins over the config file
    assert load_job("sphere_cap", resolution=0.08, config_path=cfg).scene.resolution_m == 0.08
    cfg.write_text('[surface]\ngenerator = "focus"\n')
    with pytest.raises(InputError, match="chosen by SCENE_OR_MESH"):
        load_job("sphere_cap", config_path=cfg)


def test_a_mapping_of_tables_configures_a_job_from_python():
    job = load_job("sphere_cap", resolution=0.1, config_path={"paint": {"target_thickness_um": 15.0}})
    assert job.config.paint.target_thickness_um == 15.0 and job.config_path is None


@pytest.mark.parametrize("text,msg", [("[bogus]\nx = 1\n", "unknown table"), ("plan = 3\n", "must be a table"),
                                      ("[plan\n", "not valid TOML"),
                                      ("[plam]\nx = 1\n", r"unknown table \[plam\] \(did you mean \[plan\]\?\)"),
                                      ("[plan]\nspacing = 1\n", "did you mean 'spacing_m'"),
                                      ("[plan]\nstandoff_m = 0.2\n", r"moved to \[spray\] standoff_m"),
                                      ("[score]\ntarget_thickness_um = 20\n", r"moved to \[paint\]"),
                                      ("[plan]\nspacing_m = nan\n", "spacing_m = nan: not a finite number"),
                                      ("[plan]\nspacing_m = -1\n", r"out of range; allowed: a number in \(0, 5\] m"),
                                      ("[plan]\nspacing_m = 'x'\n", "wrong type")])
def test_bad_config_file(tmp_path, text, msg):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    with pytest.raises(InputError, match=msg):
        load_job("sphere_cap", resolution=0.08, config_path=cfg)


def test_bad_resolution_and_out(tmp_path):
    with pytest.raises(InputError, match="resolution"):
        load_job("sphere_cap", resolution=-1.0)
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="not a folder"):
        RunDir.create(f)


def test_fingerprint_includes_the_code_version(monkeypatch):
    import autoseg_sim.job as J

    job = J.load_job("sphere_cap", resolution=0.1)
    before = job.fingerprint("plan")
    assert before.endswith("-" + J.code_fingerprint())
    monkeypatch.setattr(J, "code_fingerprint", lambda: "another00000")
    assert job.fingerprint("plan") != before


def test_code_fingerprint_hashes_the_package_sources(tmp_path, monkeypatch):
    import autoseg_sim.job as J

    fp = J.code_fingerprint()
    assert len(fp) == 12 and fp == J.code_fingerprint()
    # the same hash from a copy of the sources, a different one after an edit
    import shutil
    from pathlib import Path
    pkg = tmp_path / "autoseg_sim"
    shutil.copytree(Path(J.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))

    def fingerprint_of(root):
        monkeypatch.setattr(J, "__file__", str(root / "job.py"))
        J.code_fingerprint.cache_clear()
        try:
            return J.code_fingerprint()
        finally:
            monkeypatch.undo()
            J.code_fingerprint.cache_clear()

    assert fingerprint_of(pkg) == fp
    (pkg / "planning" / "plan.py").write_text((pkg / "planning" / "plan.py").read_text() + "\n# edited\n")
    assert fingerprint_of(pkg) != fp


def test_a_second_run_into_a_locked_folder_is_refused(tmp_path):
    rd = RunDir.create(tmp_path / "out")
    with rd.locked():
        with pytest.raises(InputError, match=r"in use by another autoseg-sim run \(pid \d+\)"):
            with RunDir.create(tmp_path / "out").locked():
                pass
    with rd.locked():  # released on exit
        pass


def test_a_killed_holder_does_not_leave_the_folder_locked(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "out"
    code = ("import sys, time; from autoseg_sim.job import RunDir\n"
            f"with RunDir.create({str(out)!r}).locked():\n    print('locked', flush=True); time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "locked"
        with pytest.raises(InputError, match=f"pid {proc.pid}"):
            with RunDir(out).locked():
                pass
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    t0 = time.monotonic()
    with RunDir(out).locked():
        assert time.monotonic() - t0 < 30


def test_manifest_records_every_output_and_matching_checks_fingerprints(tmp_path):
    import hashlib
    import json

    import numpy as np

    rd = RunDir.create(tmp_path)
    rd.write_json("a.json", {"x": 1}, "fp1")
    rd.write_npz("b.npz", {"y": np.ones(4)}, "fp1")
    man = json.loads((tmp_path / "manifest.json").read_text())["files"]
    assert set(man) == {"a.json", "b.npz"}
    for name, e in man.items():
        data = (tmp_path / name).read_bytes()
        assert e == {"fingerprint": "fp1", "bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    assert rd.matching_json("a.json", "fp1") == {"x": 1, "fingerprint": "fp1"}
    assert rd.matching_json("a.json", "fp2") is None
    assert rd.matching_npz("b.npz", "fp1")["y"].tolist() == [1.0] * 4
    assert rd.matching_npz("b.npz", "fp2") is None
    (tmp_path / "b.npz").write_bytes(b"PK\x03\x04 truncated")
    assert rd.matching_npz("b.npz", "fp1") is None
    rd.forget("a.json")
    assert not (tmp_path / "a.json").exists()
    assert set(json.loads((tmp_path / "manifest.json").read_text())["files"]) == {"b.npz"}


def test_out_folder_problems_are_one_line_input_errors(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(InputError, match="lies under .*which is a file"):
        RunDir.create(tmp_path / "f" / "g" / "h")
