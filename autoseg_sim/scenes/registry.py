"""Scenes: a surface with its paint target and process parameters, by name or by file.

``scene(name_or_path)`` accepts

* a built-in scene name: ``<name>.toml`` in the scenes folder (the
  repository's ``scenes/``, installed with the package as
  ``autoseg_sim.data.scenes``, or the folder named by the environment
  variable ``AUTOSEG_SIM_SCENES``);
* a path to a scene file (``.toml``, see ``autoseg_sim.scenes.scene_file``);
* a path to a mesh file (OBJ, STL, PLY, OFF, GLB/GLTF): a scene with default
  parameters, loaded and repaired by ``autoseg_sim.geometry.load``.

Generated surfaces are deterministic (the same resolution gives identical
arrays) and cached in-process by generator, resolution and parameters, so
stages and tests asking for the same scene share one ``Surface`` (and its
cached curvature etc.).

Example
-------
>>> sc = scene("sphere_cap", resolution=0.1)
>>> sc.name, sc.source, sc.surface.n_faces == len(sc.panel_labels), sc.stage_config["paint"]
('sphere_cap', 'sphere_cap', True, {'target_thickness_um': 40.0, 'tolerance_fraction': 0.1})
>>> [name for name, _ in list_scenes()]
['cuboid_corner', 'extruded_hole', 'focus', 'sphere_cap']
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from ..geometry.load import check_mesh_path
from . import generators
from .scene_file import MESH_SUFFIXES, MESH_UNITS, SceneFile, read_scene_file

#: Environment variable naming another folder of built-in scene files.
SCENES_ENV = "AUTOSEG_SIM_SCENES"


@dataclass(frozen=True)
class Scene:
    """A surface to paint with everything the pipeline needs to know about it.

    Attributes
    ----------
    name, description : str
    surface : Surface (metres)
    panel_labels : (m,) read-only numpy str array, one ground-truth panel per face
        of ``surface`` (generated scenes; mesh scenes with a part label file,
        ``geometry.face_labels``), or None
    stage_config : the scene's run tables ([paint], [plan], [spray], [robot], ...) as plain dicts,
        checked (``run_config.check_tables``); a generated scene's paint target is every face
        (``[paint_target] mode = "all"``) unless its file says otherwise
    resolution_m : target edge length used, metres (None for a mesh scene without one)
    source : generator name, or the mesh file's path
    repair_report : dict of the repairs done when loading a mesh, or None for generated scenes
    scene_file : path of the scene file, or None for a bare mesh
    """

    name: str
    description: str
    surface: Surface
    panel_labels: np.ndarray | None
    stage_config: Mapping[str, Mapping[str, Any]]
    resolution_m: float | None
    source: str
    repair_report: dict | None = None
    scene_file: str | None = None
    units: str | None = None

    @property
    def panels(self) -> list[str]:
        """Panel names in order of first appearance (empty for a mesh scene)."""
        if self.panel_labels is None:
            return []
        _, first = np.unique(self.panel_labels, return_index=True)
        return [str(self.panel_labels[i]) for i in np.sort(first)]

    def panel_areas(self) -> dict[str, float]:
        """Area of each ground-truth panel, m^2 (empty for a mesh scene)."""
        if self.panel_labels is None:
            return {}
        A = self.surface.face_areas
        return {p: float(A[self.panel_labels == p].sum()) for p in self.panels}

    def to_dict(self) -> dict[str, Any]:
        """Plain-data summary for reports (no per-face arrays)."""
        s = self.surface
        panels = None
        if self.panel_labels is not None:
            counts = {p: int((self.panel_labels == p).sum()) for p in self.panels}
            panels = {p: {"faces": counts[p], "area_m2": a} for p, a in self.panel_areas().items()}
        return {
            "name": self.name,
            "description": self.description,
            "source": self.source,
            "scene_file": self.scene_file,
            "resolution_m": self.resolution_m,
            "surface": {
                "vertices": s.n_vertices,
                "faces": s.n_faces,
                "area_m2": s.area,
                "bounds_m": s.bounds.tolist(),
                "extents_m": s.extents.tolist(),
            },
            "stage_config": {k: dict(v) for k, v in self.stage_config.items()},
            "panels": panels,
            "repair_report": self.repair_report,
        }


def scenes_dir() -> Path:
    """The folder of built-in scene files (``AUTOSEG_SIM_SCENES``, else the packaged scene files,
    the repository's ``scenes/``)."""
    env = os.environ.get(SCENES_ENV)
    if env:
        return Path(env)
    from ..data import scenes_dir as packaged

    return packaged()


def list_scenes() -> list[tuple[str, str]]:
    """(name, description) of every built-in scene, sorted by name."""
    folder = scenes_dir()
    if not folder.is_dir():
        raise InputError(f"scenes folder not found: {folder} (set {SCENES_ENV})")
    out = []
    for path in sorted(folder.glob("*.toml")):
        sf = read_scene_file(path)
        out.append((path.stem, sf.description))
    return out


def scene(name_or_path: str | os.PathLike, resolution: float | None = None, units: str | None = None,
          cad_tolerance_m: float | None = None) -> Scene:
    """A built-in scene, a scene file or a mesh file as a ``Scene``.

    Parameters
    ----------
    name_or_path : built-in name, path to a ``.toml`` scene file, or path to a mesh file
    resolution : target edge length in metres; overrides the scene's ``resolution_m``
        (for a mesh: the repair's refinement target)
    units : unit of a mesh file's coordinates (m, cm, mm, in, ft); overrides the scene file's.
        Generated scenes are in metres and accept only None or "m"; STEP files carry their own unit.
    cad_tolerance_m : chord tolerance of a STEP file's tessellation, metres (default 1 mm)

    Raises
    ------
    InputError
        Unknown scene, missing or invalid file, bad resolution or units.

    Example
    -------
    >>> sc = scene("sphere_cap", resolution=0.1)
    >>> sc.name, sc.surface.n_faces > 100, round(float(sc.surface.extents.max()), 2) > 0.5
    ('sphere_cap', True, True)
    """
    if resolution is not None:
        if isinstance(resolution, bool) or not isinstance(resolution, (int, float, np.integer, np.floating)) \
                or not math.isfinite(float(resolution)) or not float(resolution) > 0:
            raise InputError(f"resolution must be a positive number of metres (got {resolution!r})")
        resolution = float(resolution)
    if units is not None and (not isinstance(units, str) or units.strip().lower() not in MESH_UNITS):
        raise InputError(f"unknown unit {units!r} (allowed: {', '.join(MESH_UNITS)})")
    text = os.fspath(name_or_path)
    path = Path(text)
    suffix = path.suffix.lower()
    if suffix == ".toml":
        return _from_scene_file(read_scene_file(path), resolution, units, cad_tolerance_m)
    if suffix in MESH_SUFFIXES:
        check_mesh_path(path)
        return _mesh_scene(path, name=path.stem, description=f"mesh file {path.name}",
                           stage_config={}, resolution=resolution, units=units or "m", scene_file=None,
                           cad_tolerance_m=cad_tolerance_m)
    if suffix or os.sep in text or (os.altsep and os.altsep in text):
        raise InputError(f"cannot read scene {text!r}: expected a built-in scene name, a .toml scene file or a "
                         f"mesh file ({', '.join(MESH_SUFFIXES)})")
    builtin = scenes_dir() / f"{text}.toml"
    if not builtin.is_file():
        known = [n for n, _ in list_scenes()] if scenes_dir().is_dir() else []
        raise InputError(f"unknown scene '{text}' (built-in: {', '.join(known) or 'none'}; "
                         "or give a .toml scene file or a mesh file)")
    return _from_scene_file(read_scene_file(builtin), resolution, units, cad_tolerance_m)


def _from_scene_file(sf: SceneFile, resolution: float | None, units: str | None,
                     cad_tolerance_m: float | None = None) -> Scene:
    stage_config = {k: dict(v) for k, v in sf.stage_config.items()}
    where = str(sf.path) if sf.path is not None else None
    spec = sf.surface
    if spec.mesh is not None:
        return _mesh_scene(spec.mesh, name=sf.name, description=sf.description,
                           stage_config=stage_config, resolution=resolution or spec.resolution_m,
                           units=units or spec.units, scene_file=where,
                           cad_tolerance_m=cad_tolerance_m or spec.cad_tolerance_m)
    if units is not None and units.strip().lower() != "m":
        raise InputError(f"scene '{sf.name}' is generated in metres: --units {units} applies to mesh files only")
    res = resolution if resolution is not None else spec.resolution_m
    if res is None:
        res = generators.default_edge_length(spec.generator)
    surface, labels = generated(spec.generator, res, tuple(sorted(spec.params.items())))
    target = stage_config.setdefault("paint_target", {})
    target.setdefault("mode", "all")  # a generated surface is all paint target
    return Scene(name=sf.name, description=sf.description, surface=surface, panel_labels=labels,
                 stage_config=stage_config, resolution_m=res, source=spec.generator, repair_report=None,
                 scene_file=where)


@lru_cache(maxsize=8)
def generated(generator: str, resolution_m: float, params: tuple = ()) -> tuple[Surface, np.ndarray]:
    """The surface and read-only panel labels made by ``generator`` at ``resolution_m`` (cached).

    ``params`` is a sorted tuple of (name, value) keyword parameters.
    """
    fn = generators.get(generator)
    V, F, labels = fn(resolution_m, **dict(params))
    surface = Surface(V, F, name=generator)
    labels = np.asarray(labels).astype(str)
    labels.setflags(write=False)
    return surface, labels


def _mesh_scene(path: Path, *, name: str, description: str, stage_config: dict,
                resolution: float | None, units: str, scene_file: str | None,
                cad_tolerance_m: float | None = None) -> Scene:
    from ..geometry.load import CAD_TOLERANCE_M, SUPPORTED_FORMATS, load_surface_with_report, step_part_labels

    config = None
    if resolution is not None:
        from ..geometry.repair import RepairConfig

        config = RepairConfig(target_edge_length_m=float(resolution))
    tol = CAD_TOLERANCE_M if cad_tolerance_m is None else float(cad_tolerance_m)
    surface, report = load_surface_with_report(path, units=units.strip().lower(), config=config, cad_tolerance_m=tol)
    rep = report.to_dict() if hasattr(report, "to_dict") else dict(report)
    from ..geometry.face_labels import mesh_part_labels

    if SUPPORTED_FORMATS.get(Path(path).suffix.lower()) == "step":  # each CAD body is a part label
        parts = step_part_labels(path, report, tol)
    else:
        parts = mesh_part_labels(path, report)  # an artist's part per face, when the mesh has a label file
    if parts is not None:
        parts.setflags(write=False)
    return Scene(name=name, description=description, surface=surface, panel_labels=parts,
                 stage_config=stage_config, resolution_m=resolution, source=str(path), repair_report=rep,
                 scene_file=scene_file, units=units.strip().lower())
