"""Atomic, durable output files: write to a temporary file beside the target, then rename.

The temporary file is flushed to disk (``fsync``) before the rename and the
folder after it, so an interrupted run -- a crash, a kill, a power cut --
leaves either the old file or the new one, never a truncated output.  JSON is written with
sorted keys and a fixed float format so that the same input gives
byte-identical files.

Example
-------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> write_json(d / "a.json", {"b": 1.0, "a": [1, 2]})
>>> (d / "a.json").read_text()
'{\\n  "a": [\\n    1,\\n    2\\n  ],\\n  "b": 1.0\\n}\\n'
"""
from __future__ import annotations

import contextlib
import io
import json
import math
import os
import re
import tempfile
import zipfile
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np


#: The names of ``atomic_path``'s temporary files (``.<stem>.<random>.tmp<suffix>``).
TEMPORARY_GLOB = ".*.*.tmp*"


def remove_temporaries(folder: str | os.PathLike) -> list[str]:
    """Remove the temporary files that a killed writer left in ``folder`` (a SIGKILL or a power cut
    gives no chance to clean up).  Call it only while no other writer uses the folder (for a run
    folder: holding its lock).  Returns the names removed."""
    removed = []
    for p in Path(folder).glob(TEMPORARY_GLOB):
        if p.is_file() and re.fullmatch(r"\..+\.[A-Za-z0-9_]+\.tmp(\.\w+)?", p.name):
            with contextlib.suppress(FileNotFoundError):
                p.unlink()
                removed.append(p.name)
    return sorted(removed)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path in the target's folder; rename it onto ``path`` on success.

    The temporary file keeps the target's suffix, so libraries that pick a
    format by extension (numpy, matplotlib, trimesh) write the right one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{path.suffix}", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual permissions
    try:
        yield tmp_path
        fsync_path(tmp_path)  # the bytes are on disk before the name points at them
        os.replace(tmp_path, path)
        fsync_path(path.parent)  # and the new name is on disk too
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def fsync_path(path: str | os.PathLike) -> None:
    """Flush a file or a folder to disk (``os.fsync`` on a read-only descriptor)."""
    flags = os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) if Path(path).is_dir() else os.O_RDONLY
    fd = os.open(path, flags)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    write_bytes(path, text.encode("utf-8"))


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, paths and tuples to plain JSON types.

    Floats are rounded to 12 significant digits so that results that differ
    only in the last bits of floating point (summation order) still give
    identical files; NaN and infinities become ``None``.
    """
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        f = float(obj)
        if not math.isfinite(f):
            return None
        return float(f"{f:.12g}")
    if isinstance(obj, os.PathLike):
        return str(obj)
    if obj is None or isinstance(obj, str):
        return obj
    if hasattr(obj, "to_dict"):
        return to_jsonable(obj.to_dict())
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def dumps_json(obj: Any) -> str:
    """Deterministic JSON text (sorted keys, two-space indent, trailing newline)."""
    return json.dumps(to_jsonable(obj), indent=2, sort_keys=True, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike, obj: Any) -> None:
    """Write ``obj`` as deterministic JSON to ``path`` atomically."""
    write_text(path, dumps_json(obj))


def write_npz(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], compressed: bool = True,
              compress_level: int = 1, fingerprint: str | None = None) -> None:
    """Write a mapping of arrays as ``.npz`` atomically (readable by ``np.load``).

    ``compress_level`` is the zlib level when ``compressed`` (default 1: the
    arrays are mostly floats, which level 6, numpy's default, shrinks only
    about 1 % further at 2.5 times the time).  The zip entries carry a fixed
    timestamp, so the same arrays give byte-identical files.  ``fingerprint``, when
    given, is stored as the array ``fingerprint`` (what made the file, see ``job.RunDir``).
    """
    arrays = {str(k): np.asarray(v) for k, v in arrays.items()}
    if fingerprint is not None:
        arrays["fingerprint"] = np.array(str(fingerprint))
    if not 0 <= int(compress_level) <= 9:
        raise ValueError(f"compress_level must be in 0..9, got {compress_level!r}")
    method = zipfile.ZIP_DEFLATED if compressed else zipfile.ZIP_STORED
    with atomic_path(path) as tmp:
        with zipfile.ZipFile(tmp, "w", compression=method, compresslevel=int(compress_level) if compressed else None,
                             allowZip64=True) as zf:
            for name, a in arrays.items():
                buf = io.BytesIO()
                np.lib.format.write_array(buf, a, allow_pickle=False)
                info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
                zf.writestr(info, buf.getbuffer(), compress_type=method,
                            compresslevel=int(compress_level) if compressed else None)
