"""What a command works on: a scene plus the stage tables, and the output folder it shares with other commands.

``load_job`` resolves ``SCENE_OR_MESH`` (a built-in scene name, a scene
``.toml`` or a mesh file) with the ``--resolution``, ``--units`` and
``--config`` options into a ``Job``: the scene, the merged stage tables
(scene file tables overlaid by the ``--config`` file, table by table and key
by key) and a fingerprint of the surface.

``RunDir`` names the files of an output folder and lets the single-stage
commands (``inspect``, ``segment``, ``plan``, ``simulate``) reuse what an
earlier stage left there: every output records the fingerprint of the
surface, of the stage tables and of the code (a hash of the package's
sources) it was made with, and is reused only when all three match.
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

from .atomic_io import dumps_json
from .config import read_toml
from .errors import InputError

#: Stage tables a config file may contain (besides ``[paint]``).
STAGE_TABLES = ("surface", "paint", "geometric", "topological", "path", "plan", "spray", "robot", "score",
                "recording", "paint_target")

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


def merge_tables(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """Overlay ``override`` on ``base``: tables merge key by key, other values replace."""
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in base.items()}
    for k, v in override.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge_tables(out[k], v)
        else:
            out[k] = dict(v) if isinstance(v, Mapping) else v
    return out


def surface_fingerprint(V: np.ndarray, F: np.ndarray) -> str:
    """A short hash of the vertex and face arrays (identical surfaces, identical fingerprint)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(V, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(F, dtype=np.int64).tobytes())
    return h.hexdigest()[:16]


def tables_fingerprint(tables: Mapping[str, Any], names: Sequence[str]) -> str:
    """A short hash of the named tables (missing tables count as empty)."""
    sub = {n: tables.get(n, {}) for n in names}
    return hashlib.sha256(dumps_json(sub).encode()).hexdigest()[:16]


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
    """A resolved scene with its merged stage tables."""

    scene: Any
    tables: Mapping[str, Any]
    surface_fingerprint: str
    target: str
    config_path: str | None = None

    @property
    def surface(self):
        return self.scene.surface

    def table(self, name: str) -> dict[str, Any]:
        """The merged TOML table ``[name]`` (empty if absent)."""
        return dict(self.tables.get(name, {}))

    def fingerprint(self, *table_names: str) -> str:
        """Surface fingerprint combined with the named tables and the code version
        (``code_fingerprint``)."""
        return f"{self.surface_fingerprint}-{tables_fingerprint(self.tables, table_names)}-{code_fingerprint()}"


def load_job(target: str, resolution: float | None = None, units: str | None = None,
             config_path: str | os.PathLike | None = None) -> Job:
    """Resolve a scene name / scene file / mesh path plus options into a ``Job``."""
    from .scenes.registry import scene as load_scene

    if resolution is not None and not (np.isfinite(resolution) and resolution > 0):
        raise InputError(f"--resolution must be a positive length in metres (got {resolution})")
    override: dict[str, Any] = {}
    if config_path is not None:
        override = read_toml(config_path)
        unknown = sorted(set(override) - set(STAGE_TABLES))
        if unknown:
            raise InputError(f"config file {config_path}: unknown table [{unknown[0]}] "
                             f"(known: {', '.join(STAGE_TABLES)})")
        bad = [k for k, v in override.items() if not isinstance(v, Mapping)]
        if bad:
            raise InputError(f"config file {config_path}: '{bad[0]}' must be a table")
    sc = load_scene(target, resolution=resolution, units=units)
    tables = merge_tables(dict(getattr(sc, "stage_config", {}) or {}), override)
    paint = getattr(sc, "paint", None)
    if paint is not None:
        tables = merge_tables({"paint": {"target_thickness_um": paint.target_thickness_um,
                                         "tolerance_fraction": paint.tolerance_fraction}}, tables)
    fp = surface_fingerprint(sc.surface.vertices, sc.surface.faces)
    return Job(scene=sc, tables=tables, surface_fingerprint=fp, target=str(target),
               config_path=str(config_path) if config_path else None)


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
