import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.job import RunDir, load_job, merge_tables


def test_merge_tables_key_by_key():
    base = {"plan": {"a": 1, "b": 2}, "spray": {"x": 1}}
    out = merge_tables(base, {"plan": {"b": 3}, "robot": {"y": 2}})
    assert out == {"plan": {"a": 1, "b": 3}, "spray": {"x": 1}, "robot": {"y": 2}}
    assert base["plan"]["b"] == 2


def test_config_file_overrides_scene_and_fingerprint_follows(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[plan]\nstandoff_m = 0.25\n")
    a = load_job("sphere_cap", resolution=0.08)
    b = load_job("sphere_cap", resolution=0.08, config_path=cfg)
    assert b.table("plan")["standoff_m"] == 0.25
    assert a.surface_fingerprint == b.surface_fingerprint
    assert a.fingerprint("geometric") == b.fingerprint("geometric")
    assert a.fingerprint("plan") != b.fingerprint("plan")


@pytest.mark.parametrize("text,msg", [("[bogus]\nx = 1\n", "unknown table"), ("plan = 3\n", "must be a table"),
                                      ("[plan\n", "not valid TOML")])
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
