"""What a command works on: a scene plus its one run configuration, and the output folder it shares with other commands.

``load_job`` resolves ``SCENE_OR_MESH`` (a built-in scene name, a scene
``.toml`` or a mesh file) with the ``--resolution``, ``--units`` and
``--config`` options into a ``Job``: the scene, its ``RunConfig`` (the
scene file's tables overlaid by the ``--config`` file's, table by table and
key by key, parsed once; see ``run_config``) and a fingerprint of the
surface.  Precedence of the surface options: ``--resolution`` / ``--units``,
then the ``--config`` file's ``[surface]``, then the scene file's.

``RunDir`` names the files of an output folder and lets the single-stage
commands (``inspect``, ``segment``, ``plan``, ``simulate``) reuse what an
earlier stage left there: every output records the fingerprint of the
surface, of the configuration tables and of the code (a hash of the
package's sources) it was made with, and is reused only when all three match.
"""
from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

from .atomic_io import remove_temporaries
from .config import read_toml
from .errors import InputError

OUTPUT_FILES = (
    "surface_report.json",
    "segmentation.json",
    "segmentation.npz",
    "plan.json",
    "trajectory.npz",
    "joints.npz",
    "thickness.npz",
    "score.json",
    "recording.rrd",
    "thickness.png",
    "cells.png",
)


def surface_fingerprint(V: np.ndarray, F: np.ndarray) -> str:
    """A short hash of the vertex and face arrays (identical surfaces, identical fingerprint)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(V, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(F, dtype=np.int64).tobytes())
    return h.hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """A short hash of the ``autoseg_sim`` package's Python sources (paths and contents).

    Part of every output fingerprint, so that outputs left by another version of the code are
    recomputed rather than reused.
    """
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(path.read_bytes())
    return h.hexdigest()[:12]


@dataclass(frozen=True)
class Job:
    """A resolved scene with its run configuration (``run_config.RunConfig``)."""

    scene: Any
    config: Any
    surface_fingerprint: str
    target: str
    config_path: str | None = None

    @property
    def surface(self):
        return self.scene.surface

    def fingerprint(self, *table_names: str) -> str:
        """Surface fingerprint combined with the named tables' values and the code version
        (``code_fingerprint``)."""
        return f"{self.surface_fingerprint}-{self.config.fingerprint(*table_names)}-{code_fingerprint()}"


def _config_layer(config: str | os.PathLike | Mapping[str, Any] | None) -> tuple[str, dict[str, Any]]:
    """``(where, tables)`` of a ``--config`` file or a mapping of tables."""
    if config is None:
        return "config", {}
    if isinstance(config, Mapping):
        return "config", {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in config.items()}
    return f"config file {config}", read_toml(config)


def load_job(target: str, resolution: float | None = None, units: str | None = None,
             config_path: str | os.PathLike | Mapping[str, Any] | None = None) -> Job:
    """Resolve a scene name / scene file / mesh path plus options into a ``Job``.

    ``config_path`` : a TOML file of run tables, or a mapping of tables (Python callers).
    Problems are ``InputError`` naming the file, the table and the key.
    """
    from .run_config import RunConfig, check_tables
    from .scenes.registry import scene as load_scene

    if resolution is not None and not (np.isfinite(resolution) and resolution > 0):
        raise InputError(f"--resolution must be a positive length in metres (got {resolution})")
    where, override = _config_layer(config_path)
    surface_opts = check_tables(override, where).get("surface", {})  # checked before the mesh is read
    if resolution is None:
        resolution = surface_opts.get("resolution_m")
    if units is None:
        units = surface_opts.get("units")
    sc = load_scene(target, resolution=resolution, units=units, cad_tolerance_m=surface_opts.get("cad_tolerance_m"))
    return job_from_scene(sc, config_path, target=str(target))


def job_from_scene(sc, config_path: str | os.PathLike | Mapping[str, Any] | None = None, *,
                   target: str | None = None) -> Job:
    """A ``Job`` of an already made ``scenes.registry.Scene`` (its tables overlaid by ``config_path``)."""
    from .run_config import RunConfig

    where, override = _config_layer(config_path)
    scene_where = f"scene file {sc.scene_file}" if sc.scene_file else f"scene {sc.name}"
    used = {"surface": {k: v for k, v in (("resolution_m", sc.resolution_m), ("units", sc.units)) if v is not None}}
    config = RunConfig.from_layers([(scene_where, dict(sc.stage_config)), (where, override), ("surface", used)])
    fp = surface_fingerprint(sc.surface.vertices, sc.surface.faces)
    return Job(scene=sc, config=config, surface_fingerprint=fp, target=str(target if target is not None else sc.name),
               config_path=None if config_path is None or isinstance(config_path, Mapping) else str(config_path))


#: The lock file that keeps two runs out of one output folder (``RunDir.locked``).
LOCK_FILE = ".autoseg-sim.lock"
#: The record of every output's fingerprint and checksum, rewritten after each file (``RunDir``).
MANIFEST = "manifest.json"


@dataclass(frozen=True)
class RunDir:
    """The output folder of a run: the names of its files, atomic writes that record each file's
    fingerprint (in the file and in ``manifest.json``), and a lock that keeps a second run out.

    Every JSON output holds a ``fingerprint`` key and every npz output a ``fingerprint`` array;
    ``matching_json`` / ``matching_npz`` return a file only when it records the fingerprint asked
    for, so outputs of two different runs are never paired.  ``manifest.json`` lists every file
    written (fingerprint, bytes, sha256), the pictures and the recording included.
    """

    path: Path
    extra: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def create(cls, path: str | os.PathLike) -> "RunDir":
        """The folder ``path``, made if missing (``InputError`` naming the problem otherwise)."""
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise InputError(f"--out {p} exists and is not a folder")
        for parent in p.parents:
            if parent.exists() and not parent.is_dir():
                raise InputError(f"--out {p} lies under {parent}, which is a file, not a folder")
        try:
            p.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError(f"cannot create the --out folder {p}: {exc.strerror or exc}") from None
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(f"cannot write to the --out folder {p}: permission denied")
        return cls(p)

    def file(self, name: str) -> Path:
        return self.path / name

    # ------------------------------------------------------------------ lock
    @contextlib.contextmanager
    def locked(self) -> Iterator["RunDir"]:
        """Hold the folder's lock for the duration of a run; ``InputError`` when another process
        holds it.  The lock is an ``flock`` on ``LOCK_FILE``: the system releases it when its holder
        ends, however it ends, so a killed run never leaves the folder locked.  Taking the lock
        removes the temporary files a killed run left behind."""
        import fcntl

        path = self.file(LOCK_FILE)
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise InputError(f"cannot lock the --out folder {self.path}: {exc.strerror or exc}") from None
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 200, 0).decode(errors="replace").strip() or "another process"
                raise InputError(f"the --out folder {self.path} is in use by another autoseg-sim run ({holder}); "
                                 "wait for it to finish or choose another --out") from None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}".encode(), 0)
            remove_temporaries(self.path)  # what a killed run left half-written
            try:
                yield self
            finally:
                os.ftruncate(fd, 0)
                fcntl.flock(fd, fcntl.LOCK_UN)
        finally:
            os.close(fd)

    # ------------------------------------------------------------------ read
    def read_json(self, name: str) -> dict[str, Any] | None:
        """The parsed JSON file, or None if absent or unreadable."""
        f = self.file(name)
        if not f.exists():
            return None
        try:
            return json.loads(f.read_text())
        except (OSError, ValueError):
            return None

    def matching_json(self, name: str, fingerprint: str) -> dict[str, Any] | None:
        """The JSON file if it records exactly this ``fingerprint``, else None."""
        doc = self.read_json(name)
        if doc is not None and doc.get("fingerprint") == fingerprint:
            self._ensure_recorded(name, fingerprint)
            return doc
        return None

    def matching_npz(self, name: str, fingerprint: str) -> dict[str, np.ndarray] | None:
        """The arrays of an npz file if it records exactly this ``fingerprint``, else None."""
        f = self.file(name)
        if not f.exists():
            return None
        try:
            with np.load(f) as z:
                if "fingerprint" not in z.files or str(z["fingerprint"]) != fingerprint:
                    return None
                arrays = {k: z[k] for k in z.files if k != "fingerprint"}
        except (OSError, ValueError, EOFError, zipfile.BadZipFile):
            return None
        self._ensure_recorded(name, fingerprint)
        return arrays

    def _ensure_recorded(self, name: str, fingerprint: str) -> None:
        """A reused output is in the manifest (a run killed between writing a file and recording
        it leaves the file without its entry)."""
        entry = ((self.read_json(MANIFEST) or {}).get("files") or {}).get(name)
        if entry is None or entry.get("fingerprint") != fingerprint or \
                entry.get("bytes") != self.file(name).stat().st_size:
            self.record(name, fingerprint)

    # ----------------------------------------------------------------- write
    def write_json(self, name: str, doc: Mapping[str, Any], fingerprint: str) -> None:
        """Write ``doc`` with its ``fingerprint`` atomically, and record it in the manifest."""
        from .atomic_io import write_json

        write_json(self.file(name), {**doc, "fingerprint": fingerprint})
        self.record(name, fingerprint)

    def write_npz(self, name: str, arrays: Mapping[str, np.ndarray], fingerprint: str) -> None:
        """Write ``arrays`` with a ``fingerprint`` array atomically, and record it in the manifest."""
        from .atomic_io import write_npz

        write_npz(self.file(name), arrays, fingerprint=fingerprint)
        self.record(name, fingerprint)

    def record(self, name: str, fingerprint: str) -> None:
        """Add (or renew) ``name``'s entry in ``manifest.json``: fingerprint, bytes and sha256 of the
        file as it is now (for the outputs written by others: pictures, the recording)."""
        from .atomic_io import write_json

        f = self.file(name)
        h = hashlib.sha256()
        with f.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
        doc = self.read_json(MANIFEST) or {}
        files = dict(doc.get("files", {}))
        files[name] = {"fingerprint": fingerprint, "bytes": f.stat().st_size, "sha256": h.hexdigest()}
        write_json(self.file(MANIFEST), {"files": files})

    def forget(self, name: str) -> None:
        """Remove an output that no longer belongs to the run, and its manifest entry."""
        from .atomic_io import write_json

        if self.file(name).exists():
            self.file(name).unlink()
        doc = self.read_json(MANIFEST)
        if doc and name in doc.get("files", {}):
            files = {k: v for k, v in doc["files"].items() if k != name}
            write_json(self.file(MANIFEST), {"files": files})


class MemoryRunDir(RunDir):
    """A ``RunDir`` that keeps its outputs in memory (``arrays`` and ``documents`` by file name) and
    writes nothing: what ``autoseg_sim.run(..., out=None)`` runs the steps with.  Pictures and the
    recording, which only exist as files, are not made with it."""

    def __init__(self):
        object.__setattr__(self, "path", Path("<memory>"))
        object.__setattr__(self, "extra", {})
        object.__setattr__(self, "documents", {})
        object.__setattr__(self, "arrays", {})

    @contextlib.contextmanager
    def locked(self) -> Iterator["MemoryRunDir"]:
        yield self

    def read_json(self, name: str) -> dict[str, Any] | None:
        doc = self.documents.get(name)
        return None if doc is None else json.loads(json.dumps(doc))

    def matching_npz(self, name: str, fingerprint: str) -> dict[str, np.ndarray] | None:
        got = self.arrays.get(name)
        if got is None or got[0] != fingerprint:
            return None
        return dict(got[1])

    def _ensure_recorded(self, name: str, fingerprint: str) -> None:
        pass

    def write_json(self, name: str, doc: Mapping[str, Any], fingerprint: str) -> None:
        from .atomic_io import dumps_json

        self.documents[name] = json.loads(dumps_json({**doc, "fingerprint": fingerprint}))

    def write_npz(self, name: str, arrays: Mapping[str, np.ndarray], fingerprint: str) -> None:
        self.arrays[name] = (fingerprint, {str(k): np.asarray(v) for k, v in arrays.items()})

    def record(self, name: str, fingerprint: str) -> None:
        pass

    def forget(self, name: str) -> None:
        self.documents.pop(name, None)
        self.arrays.pop(name, None)
