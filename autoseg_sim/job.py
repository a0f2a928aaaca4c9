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

import functools
import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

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
    sc = load_scene(target, resolution=resolution, units=units)
    scene_where = f"scene file {sc.scene_file}" if sc.scene_file else f"scene {sc.name}"
    used = {"surface": {k: v for k, v in (("resolution_m", sc.resolution_m), ("units", sc.units)) if v is not None}}
    config = RunConfig.from_layers([(scene_where, dict(sc.stage_config)), (where, override), ("surface", used)])
    fp = surface_fingerprint(sc.surface.vertices, sc.surface.faces)
    return Job(scene=sc, config=config, surface_fingerprint=fp, target=str(target),
               config_path=None if config_path is None or isinstance(config_path, Mapping) else str(config_path))


@dataclass(frozen=True)
class RunDir:
    """The output folder of a run and the names of its files."""

    path: Path
    extra: Mapping[str, Any] = field(default_factory=dict)

    @classmethod
    def create(cls, path: str | os.PathLike) -> "RunDir":
        p = Path(path)
        if p.exists() and not p.is_dir():
            raise InputError(f"--out {p} exists and is not a folder")
        p.mkdir(parents=True, exist_ok=True)
        return cls(p)

    def file(self, name: str) -> Path:
        return self.path / name

    def read_json(self, name: str) -> dict[str, Any] | None:
        """The parsed JSON file, or None if absent or unreadable."""
        f = self.file(name)
        if not f.exists():
            return None
        try:
            return json.loads(f.read_text())
        except (OSError, json.JSONDecodeError):
            return None

    def matching_json(self, name: str, fingerprint: str) -> dict[str, Any] | None:
        """The JSON file if it records exactly this ``fingerprint``, else None."""
        doc = self.read_json(name)
        if doc is not None and doc.get("fingerprint") == fingerprint:
            return doc
        return None
