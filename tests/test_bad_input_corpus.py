"""The bad-input corpus (``tests/corpus/files``, made by ``tests/corpus/make_corpus.py``), each case
through the command line.

A bad input exits with code 2 and one line on stderr that names the problem, without a traceback, and
leaves the output folder exactly as it was (no new file, no half-written file, the earlier outputs
untouched).  The valid oddities load (exit 0) and the report says what the repair did.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from autoseg_sim.cli import main

CORPUS = Path(__file__).resolve().parent / "corpus" / "files"


def snapshot(folder: Path) -> dict[str, tuple[int, int, bytes]]:
    """Every file under ``folder``: (size, mtime in ns, first bytes)."""
    out = {}
    for p in sorted(folder.rglob("*")):
        st = p.lstat()
        out[str(p.relative_to(folder))] = (st.st_size, st.st_mtime_ns, p.read_bytes()[:64] if p.is_file() else b"")
    return out


@pytest.fixture
def out_dir(tmp_path):
    """An output folder that already holds a finished run's outputs."""
    d = tmp_path / "out"
    d.mkdir()
    (d / "score.json").write_text('{"cv": 0.05, "fingerprint": "earlier run"}\n')
    (d / "thickness.npz").write_bytes(b"PK\x03\x04 an earlier run's film")
    return d


def _fs_case(kind: str, tmp: Path) -> str:
    if kind == "directory":
        (tmp / "body.obj").mkdir()
        return str(tmp / "body.obj")
    if kind == "missing":
        return str(tmp / "nowhere" / "car.stl")
    if kind == "symlink_loop":
        (tmp / "a.obj").symlink_to(tmp / "b.obj")
        (tmp / "b.obj").symlink_to(tmp / "a.obj")
        return str(tmp / "a.obj")
    raise AssertionError(kind)


#: (case, source or ``@kind`` for a file-system case, extra arguments, words the message must hold)
MESH_CASES = [
    ("empty file", "empty.obj", [], "is empty"),
    ("NaN coordinates", "nan_coordinates.obj", [], "NaN or inf"),
    ("infinite coordinates", "inf_coordinates.obj", [], "NaN or inf"),
    ("garbage bytes as STL", "garbage.stl", [], "as STL"),
    ("garbage bytes as PLY", "garbage.ply", [], "as PLY"),
    ("truncated binary STL", "truncated.stl", [], "truncated binary STL, its header says 12 triangles"),
    ("PLY point cloud", "point_cloud.ply", [], "4 vertices but no faces"),
    ("OBJ with only lines", "only_lines.obj", [], "no faces"),
    ("face index out of range", "index_out_of_range.obj", [], "out of bounds"),
    ("all faces of zero area", "zero_area.obj", [], "only zero-area faces"),
    ("car in millimetres", "car_in_millimetres.stl", [], "pass --units mm"),
    ("coordinates of 1e6", "huge_coordinates.obj", [], "1000000 m long"),
    ("components kilometres apart", "components_kilometres_apart.obj", [], "parts lie far apart"),
    ("unsupported format", "unsupported_format.xyz", [], "expected a built-in scene name"),
    ("a directory", "@directory", [], "is a directory"),
    ("a missing file", "@missing", [], "not found"),
    ("a symbolic-link loop", "@symlink_loop", [], "loop of symbolic links"),
    ("unknown scene name", "sphere_capp", [], "unknown scene 'sphere_capp'"),
    ("negative resolution", "sphere_cap", ["--resolution", "-0.05"], "--resolution must be a positive length"),
    ("unknown unit", "car_in_millimetres.stl", ["--units", "furlong"], "unknown unit 'furlong'"),
]

CONFIG_CASES = [
    ("unknown table", "config_unknown_table.toml", "unknown table [spary] (did you mean [spray]?)"),
    ("unknown key", "config_unknown_key.toml", "unknown key 'standof_m' (did you mean 'standoff_m'?)"),
    ("wrong type", "config_wrong_type.toml", "[plan] spacing_m = 'wide': wrong type; allowed: a number in (0, 5] m"),
    ("NaN", "config_nan.toml", "[spray] standoff_m = nan: not a finite number"),
    ("negative length", "config_negative_length.toml", "[plan] spacing_m = -0.05: out of range; allowed: a number in (0, 5] m"),
    ("out of range", "config_out_of_range.toml", "[paint] tolerance_fraction = 3.0: out of range; allowed: a number in (0, 1)"),
    ("moved key", "config_moved_key.toml", "[plan] standoff_m has moved to [spray] standoff_m"),
    ("not TOML", "config_not_toml.toml", "is not valid TOML"),
    ("missing config file", "@missing.toml", "config file not found"),
]


def run_cli(argv, capsys) -> tuple[int, str, str]:
    rc = main(argv)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def assert_refused(rc: int, err: str, words: str) -> None:
    line = err.strip()
    assert rc == 2, err
    assert "\n" not in line and "Traceback" not in line, err
    assert line.startswith("autoseg-sim: error: ") and words in line, line


@pytest.mark.parametrize("case,source,extra,words", MESH_CASES, ids=[c[0] for c in MESH_CASES])
def test_bad_mesh_or_option_is_refused(case, source, extra, words, tmp_path, out_dir, capsys):
    src = _fs_case(source[1:], tmp_path) if source.startswith("@") else \
        str(CORPUS / source) if (CORPUS / source).exists() or "." in source else source
    before = snapshot(out_dir)
    rc, _, err = run_cli(["run", src, "--out", str(out_dir), "--no-robot", "--quiet", *extra], capsys)
    assert_refused(rc, err, words)
    assert snapshot(out_dir) == before


@pytest.mark.parametrize("case,config,words", CONFIG_CASES, ids=[c[0] for c in CONFIG_CASES])
def test_bad_config_is_refused(case, config, words, tmp_path, out_dir, capsys):
    path = tmp_path / config[1:] if config.startswith("@") else CORPUS / config
    before = snapshot(out_dir)
    rc, _, err = run_cli(["run", "sphere_cap", "--out", str(out_dir), "--no-robot", "--quiet",
                          "--config", str(path)], capsys)
    assert_refused(rc, err, words)
    assert snapshot(out_dir) == before


def test_out_is_an_existing_file(tmp_path, capsys):
    f = tmp_path / "score.json"
    f.write_text("{}")
    rc, _, err = run_cli(["run", "sphere_cap", "--out", str(f), "--no-robot", "--quiet"], capsys)
    assert_refused(rc, err, "exists and is not a folder")
    assert f.read_text() == "{}" and sorted(os.listdir(tmp_path)) == ["score.json"]


def test_out_under_an_existing_file(tmp_path, capsys):
    f = tmp_path / "notes.txt"
    f.write_text("x")
    rc, _, err = run_cli(["run", "sphere_cap", "--out", str(f / "run1"), "--no-robot", "--quiet"], capsys)
    assert_refused(rc, err, "which is a file, not a folder")
    assert f.read_text() == "x" and sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_out_in_use_by_another_run(out_dir, capsys):
    from autoseg_sim.job import RunDir

    with RunDir.create(out_dir).locked():
        before = snapshot(out_dir)
        rc, _, err = run_cli(["segment", "sphere_cap", "--out", str(out_dir), "--resolution", "0.1", "--quiet"],
                             capsys)
        assert_refused(rc, err, "is in use by another autoseg-sim run (pid")
        assert snapshot(out_dir) == before


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0 or shutil.which("setpriv") is None,
                    reason="needs root and setpriv to run the command as an unprivileged user")
def test_out_not_writable_for_an_unprivileged_user():
    """As root (tests and CI run so) the permission case is real only for another user: ``nobody``
    runs the command on a folder it may read but not write."""
    import tempfile

    base = Path(tempfile.mkdtemp(prefix="autoseg-perm-", dir="/tmp"))
    try:
        _refused_for_nobody(base)
    finally:
        shutil.rmtree(base, ignore_errors=True)


def _refused_for_nobody(base: Path) -> None:
    os.chmod(base, 0o755)
    out = base / "readonly"
    out.mkdir()
    os.chmod(out, 0o755)
    (out / "score.json").write_text("{}")
    before = snapshot(out)
    env = {**os.environ, "HOME": "/tmp", "NUMBA_CACHE_DIR": "/tmp/numba-nobody", "MPLCONFIGDIR": "/tmp/mpl-nobody"}
    p = subprocess.run(["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", sys.executable, "-m",
                        "autoseg_sim", "segment", "sphere_cap", "--out", str(out), "--resolution", "0.1", "--quiet"],
                       capture_output=True, text=True, env=env, timeout=300)
    if "Permission denied" in p.stderr and "autoseg-sim" not in p.stderr:
        pytest.skip("the Python environment is not readable by an unprivileged user")
    assert_refused(p.returncode, p.stderr, "cannot write to the --out folder")
    assert snapshot(out) == before


def test_refusal_through_the_installed_command_has_no_traceback(out_dir):
    """The same contract through a real process (the console script's entry point)."""
    before = snapshot(out_dir)
    p = subprocess.run([sys.executable, "-m", "autoseg_sim", "run", str(CORPUS / "truncated.stl"),
                        "--out", str(out_dir)], capture_output=True, text=True, timeout=300)
    assert_refused(p.returncode, p.stderr, "truncated binary STL")
    assert p.stdout == "" and snapshot(out_dir) == before


#: (file, words the report must hold): valid oddities that must load, with the repair reported.
VALID_ODDITIES = [
    ("negative_indices.obj", ["1 component(s), 1 boundary loop(s), Euler characteristic 1, edge-manifold"]),
    ("ngons.obj", ["1 component(s), 1 boundary loop(s), Euler characteristic 1, edge-manifold", "area 1.15 m^2"]),
    ("half_faces_flipped.obj", ["0 boundary loop(s), Euler characteristic 2", "faces_flipped 6"]),
    ("two_stacked_copies.obj", ["0 boundary loop(s), Euler characteristic 2", "duplicate_faces_dropped 12",
                                "merged_vertices 8", "area 2.48 m^2"]),
    ("self_intersecting.obj", ["2 component(s), 2 boundary loop(s)", "area 2 m^2"]),
]


@pytest.mark.parametrize("name,words", VALID_ODDITIES, ids=[v[0] for v in VALID_ODDITIES])
def test_valid_oddities_load_with_the_repair_reported(name, words, tmp_path, capsys):
    rc, out, err = run_cli(["inspect", str(CORPUS / name), "--resolution", "0.1", "--out", str(tmp_path)], capsys)
    assert rc == 0, err
    for w in words:
        assert w in out, out
    assert (tmp_path / "surface_report.json").exists()


def test_corpus_files_are_what_the_generator_makes(tmp_path):
    """The committed corpus is the generator's output (so it can be reviewed and regenerated)."""
    sys.path.insert(0, str(CORPUS.parent))
    try:
        import make_corpus
    finally:
        sys.path.pop(0)
    made = make_corpus.write_all(tmp_path)
    assert sorted(p.name for p in made) == sorted(p.name for p in CORPUS.iterdir())
    for p in made:
        assert p.read_bytes() == (CORPUS / p.name).read_bytes(), p.name

