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
