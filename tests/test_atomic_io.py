import json

import numpy as np
import pytest

from autoseg_sim.atomic_io import atomic_path, dumps_json, write_json, write_npz


def test_json_is_deterministic_and_plain(tmp_path):
    obj = {"b": np.float64(0.1) + np.float64(0.2), "a": np.arange(3), "c": float("nan")}
    assert dumps_json(obj) == dumps_json(dict(reversed(list(obj.items()))))
    write_json(tmp_path / "x.json", obj)
    assert json.loads((tmp_path / "x.json").read_text()) == {"a": [0, 1, 2], "b": 0.3, "c": None}


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.npz"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_bytes(b"partial")
            raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []
    write_npz(target, {"x": np.arange(4)})
    with np.load(target) as z:
        assert z["x"].tolist() == [0, 1, 2, 3]
    assert [p.name for p in tmp_path.iterdir()] == ["out.npz"]


def test_npz_round_trip_is_byte_identical_and_compressed(tmp_path):
    rng = np.random.default_rng(5)
    arrays = {"labels": np.repeat(np.arange(50), 200), "x": rng.normal(size=(300, 3)), "flag": np.ones(7, bool)}
    write_npz(tmp_path / "a.npz", arrays)
    write_npz(tmp_path / "b.npz", arrays)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    with np.load(tmp_path / "a.npz") as z:
        assert sorted(z.files) == sorted(arrays)
        for k, v in arrays.items():
            assert z[k].dtype == v.dtype and np.array_equal(z[k], v)
    write_npz(tmp_path / "c.npz", arrays, compressed=False)
    assert (tmp_path / "a.npz").stat().st_size < 0.8 * (tmp_path / "c.npz").stat().st_size
    with pytest.raises(ValueError, match="compress_level"):
        write_npz(tmp_path / "d.npz", arrays, compress_level=12)
    assert not (tmp_path / "d.npz").exists()


def test_file_and_folder_are_flushed_to_disk_around_the_rename(tmp_path, monkeypatch):
    import os

    import autoseg_sim.atomic_io as aio

    events = []
    real_fsync, real_replace = os.fsync, os.replace
    monkeypatch.setattr(aio.os, "fsync", lambda fd: (events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}"))),
                                                      real_fsync(fd))[1])
    monkeypatch.setattr(aio.os, "replace", lambda a, b: (events.append(("replace", str(b))), real_replace(a, b))[1])
    write_json(tmp_path / "a.json", {"x": 1})
    kinds = [e[0] for e in events]
    assert kinds == ["fsync", "replace", "fsync"]
    assert ".tmp" in events[0][1]  # the temporary file's bytes before the rename
    assert events[2][1] == str(tmp_path)  # the folder (the new name) after it


def test_npz_records_its_fingerprint(tmp_path):
    write_npz(tmp_path / "a.npz", {"x": np.arange(3)}, fingerprint="abc-123")
    with np.load(tmp_path / "a.npz") as z:
        assert str(z["fingerprint"]) == "abc-123" and z["x"].tolist() == [0, 1, 2]


def test_remove_temporaries_removes_only_what_a_killed_writer_left(tmp_path):
    from autoseg_sim.atomic_io import remove_temporaries

    (tmp_path / ".plan.k2j3h4.tmp.json").write_text("{")
    (tmp_path / ".thickness.abc_9.tmp.npz").write_bytes(b"PK")
    (tmp_path / "plan.json").write_text("{}")
    (tmp_path / ".autoseg-sim.lock").write_text("")
    assert remove_temporaries(tmp_path) == [".plan.k2j3h4.tmp.json", ".thickness.abc_9.tmp.npz"]
    assert sorted(p.name for p in tmp_path.iterdir()) == [".autoseg-sim.lock", "plan.json"]
