"""Scene files: TOML descriptions of a surface, its paint target and the process parameters.

Schema (every table but ``[surface]`` optional; unknown keys are refused)::

    name = "focus"                    # default: the file's stem
    description = "..."
    [surface]
    generator = "focus"               # a built-in generator (see autoseg_sim.scenes.generators) ...
    # mesh = "parts/door.obj"         # ... or a mesh file, relative to the scene file
    # units = "mm"                    # mesh files only: m, cm, mm, in, ft (default m)
    resolution_m = 0.03               # target edge length, metres (generators; for meshes the repair's
                                      # refinement target)
    [surface.params]                  # optional keyword parameters of the generator
    [paint]
    target_thickness_um = 40.0        # dry film target, micrometres
    tolerance_fraction = 0.10         # in-spec band: target +- this fraction
    [plan]  [spray]  [robot]  ...     # any table of the run configuration (run_config.TABLES)

``read_scene_file(path)`` returns a ``SceneFile``; every problem is an
``InputError`` whose one-line message names the file, the table and the key.
The run tables are checked here (``run_config.check_tables``: unknown tables
and keys with the nearest valid name, moved keys, bad values) and kept as
plain dicts; the run's one ``RunConfig`` is built from them, overlaid by
``--config``, when a job is loaded.

Example
-------
>>> import tempfile, pathlib
>>> p = pathlib.Path(tempfile.mkdtemp()) / "dome.toml"
>>> _ = p.write_text('[surface]\\ngenerator = "sphere_cap"\\nresolution_m = 0.05\\n[spray]\\nstandoff_m = 0.2\\n')
>>> sf = read_scene_file(p)
>>> sf.name, sf.surface.generator, sf.surface.resolution_m, sf.stage_config["spray"]
('dome', 'sphere_cap', 0.05, {'standoff_m': 0.2})
>>> _ = p.write_text('[surface]\\ngenerator = "sphere_cap"\\nresolution_m = -1\\n')
>>> read_scene_file(p)  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: scene file .../dome.toml: [surface] resolution_m = -1: out of range; allowed: a number in [0.0001, 1] m
"""
from __future__ import annotations

import copy
import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from ..config import unknown_message
from ..geometry.units import UNITS
from ..errors import InputError
from . import generators

#: Keys of a scene file besides the run tables.
TOP_KEYS = ("name", "description", "surface")
SURFACE_KEYS = ("generator", "mesh", "units", "resolution_m", "params", "cad_tolerance_m")
#: Units accepted for mesh files (metres per unit are in autoseg_sim.geometry.load).
MESH_UNITS = tuple(UNITS)
#: Mesh file extensions a scene may name.
MESH_SUFFIXES = (".obj", ".stl", ".ply", ".off", ".glb", ".gltf", ".step", ".stp")


@dataclass(frozen=True)
class SurfaceSpec:
    """Where a scene's surface comes from: a generator (with parameters) or a mesh file."""

    generator: str | None = None
    mesh: Path | None = None
    units: str = "m"
    resolution_m: float | None = None
    params: Mapping[str, Any] = field(default_factory=dict)
    cad_tolerance_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"generator": self.generator, "mesh": None if self.mesh is None else str(self.mesh),
                "units": self.units, "resolution_m": self.resolution_m, "params": dict(self.params),
                "cad_tolerance_m": self.cad_tolerance_m}


@dataclass(frozen=True)
class SceneFile:
    """A parsed, validated scene file."""

    name: str
    description: str
    surface: SurfaceSpec
    stage_config: Mapping[str, Mapping[str, Any]]
    path: Path | None = None


def read_scene_file(path: str | os.PathLike) -> SceneFile:
    """Read and validate a scene file (``InputError`` naming the file and key on any problem)."""
    path = Path(path)
    where = f"scene file {path}"
    if not path.is_file():
        raise InputError(f"{where} not found")
    try:
        with path.open("rb") as f:
            data = tomllib.load(f)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{where} is not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{where} is not valid TOML: not UTF-8 text") from None
    return parse_scene(data, base_dir=path.parent, where=where, default_name=path.stem, path=path)


def parse_scene(data: Mapping[str, Any], base_dir: str | os.PathLike, where: str = "scene",
                default_name: str = "scene", path: Path | None = None) -> SceneFile:
    """Validate the mapping of a scene file (see the module docstring for the schema)."""
    from ..run_config import TABLES, check_tables

    if not isinstance(data, Mapping):
        raise InputError(f"{where}: must be a table of keys")
    for k in data:
        if k not in TOP_KEYS and k not in TABLES:
            known = sorted(set(TOP_KEYS) | set(TABLES))
            raise InputError(unknown_message(where, "key", k, known))
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise InputError(f"{where}: name = {name!r}: must be a non-empty string")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError(f"{where}: description = {description!r}: must be a string")
    if "surface" not in data:
        raise InputError(f"{where}: missing table [surface] (with generator = ... or mesh = ...)")
    surface = _parse_surface(data["surface"], Path(base_dir), where)
    tables = {k: copy.deepcopy(dict(v)) if isinstance(v, Mapping) else v for k, v in data.items()
              if k in TABLES and k != "surface"}
    check_tables(tables, where)
    return SceneFile(name=name.strip(), description=description.strip(), surface=surface,
                     stage_config=tables, path=path)


def _parse_surface(table: Any, base_dir: Path, where: str) -> SurfaceSpec:
    if not isinstance(table, Mapping):
        raise InputError(f"{where}: surface = {table!r}: must be a table [surface]")
    from ..run_config import check_tables

    for k in table:
        if k not in SURFACE_KEYS:
            raise InputError(unknown_message(f"{where}: [surface]", "key", k, SURFACE_KEYS))
    gen, mesh = table.get("generator"), table.get("mesh")
    if (gen is None) == (mesh is None):
        raise InputError(f"{where}: [surface] needs exactly one of generator = ... or mesh = ...")
    # resolution and units are checked like the [surface] options of a --config file
    given = {k: table[k] for k in ("resolution_m", "units", "cad_tolerance_m") if k in table}
    if isinstance(given.get("units"), str):
        given["units"] = given["units"].strip().lower()
    opts = check_tables({"surface": given}, where)
    res = opts["surface"].get("resolution_m")
    params = table.get("params", {})
    if not isinstance(params, Mapping):
        raise InputError(f"{where}: [surface] params = {params!r}: must be a table [surface.params]")
    if gen is not None:
        if not isinstance(gen, str):
            raise InputError(f"{where}: [surface] generator = {gen!r}: must be a string")
        if gen not in generators.GENERATORS:
            raise InputError(f"{where}: [surface] unknown generator '{gen}' "
                             f"(known: {', '.join(sorted(generators.GENERATORS))})")
        for key in ("units", "cad_tolerance_m"):
            if key in table:
                raise InputError(f"{where}: [surface] {key} applies to mesh files only (generators are in metres)")
        return SurfaceSpec(generator=gen, resolution_m=res, params=generators.check_params(gen, params, where))
    if not isinstance(mesh, str) or not mesh.strip():
        raise InputError(f"{where}: [surface] mesh = {mesh!r}: must be a file path")
    if params:
        raise InputError(f"{where}: [surface.params] applies to generators only")
    units = opts["surface"].get("units") or "m"
    mesh_path = Path(mesh)
    if not mesh_path.is_absolute():
        mesh_path = base_dir / mesh_path
    if mesh_path.suffix.lower() not in MESH_SUFFIXES:
        raise InputError(f"{where}: [surface] mesh = {mesh!r}: unsupported format "
                         f"(use {', '.join(MESH_SUFFIXES)})")
    if not mesh_path.is_file():
        raise InputError(f"{where}: [surface] mesh file not found: {mesh_path}")
    return SurfaceSpec(mesh=mesh_path, units=units, resolution_m=res,
                       cad_tolerance_m=opts["surface"].get("cad_tolerance_m"))
