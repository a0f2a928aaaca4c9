"""Read a mesh file into a repaired ``Surface`` in metres.

``read_mesh`` reads OBJ, STL, PLY, OFF, glTF 2 (GLB or GLTF) and, with the ``cad`` extra, STEP
(``read_step``: OpenCASCADE through trimesh and cascadio, in the file's own unit) with trimesh
(``process=False``, so nothing is merged or dropped behind our back), keeps
every component, applies scene transforms, and triangulates quads and
polygons.  ``load_surface`` scales by the file's unit, refuses input that is
clearly wrong with a one-line ``InputError``, and repairs the mesh with
``autoseg_sim.geometry.repair.repair_mesh``.

Refusals: a missing file (or a loop of symbolic links), an unsupported format (by extension, or content
trimesh cannot parse), an empty file, no vertices, no faces, NaN/inf
coordinates, a truncated binary STL, only zero-area faces, an unknown unit, parts that lie kilometres
apart, and a surface whose
largest extent is above ``MAX_EXTENT_M`` or below ``MIN_EXTENT_M`` after
scaling (with a hint at the unit that would make it about ``REFERENCE_SIZE_M``
long, e.g. ``surface is 4600 m long: is it in millimetres? pass --units mm``).

Self-intersecting faces are kept, not refused: in real exports parts pass through each other (a
mirror through a door skin, a bumper through a wing) and each is still a surface to paint; the film
is computed on every face as sprayed, and the occlusion test of the deposition shades whatever lies
behind another face.  (Finding every intersecting pair would also cost more than the whole load: the
all-pairs test of Open3D takes 13 s on 82k faces here.)

Example
-------
>>> import tempfile, pathlib, trimesh
>>> path = pathlib.Path(tempfile.mkdtemp()) / "box.stl"
>>> _ = trimesh.creation.box(extents=(4300, 1800, 1450)).export(path)   # a car-sized box in mm
>>> s = load_surface(path, units="mm")
>>> [round(float(x), 3) for x in s.extents], s.is_edge_manifold
([4.3, 1.8, 1.45], True)
>>> load_surface(path)
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: surface is 4300 m long: is it in millimetres? pass --units mm
"""
from __future__ import annotations

import errno
import functools
import math
import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from .repair import RepairConfig, RepairReport, _check_arrays, repair_mesh
from .surface import Surface
from .units import UNIT_NAMES, UNITS, unit_scale

#: File extensions read, and the trimesh file type of each.
SUPPORTED_FORMATS = {".obj": "obj", ".stl": "stl", ".ply": "ply", ".off": "off", ".glb": "glb", ".gltf": "gltf",
                     ".step": "step", ".stp": "step"}

#: Default chord tolerance of a STEP file's tessellation, metres (OpenCASCADE's linear deflection).
CAD_TOLERANCE_M = 1e-3
#: Default angular tolerance of a STEP file's tessellation, radians (OpenCASCADE's angular deflection).
CAD_ANGULAR_TOLERANCE_RAD = 0.2
#: STEP length units (the ``SI_UNIT`` prefix or ``CONVERSION_BASED_UNIT`` name) in metres.
STEP_UNITS_M = {"": 1.0, "MILLI": 1e-3, "CENTI": 1e-2, "DECI": 1e-1, "KILO": 1e3, "MICRO": 1e-6,
                "INCH": 0.0254, "FOOT": 0.3048}

#: A surface whose largest extent (after scaling) is above this is refused as being in the wrong unit.
MAX_EXTENT_M = 50.0

#: A surface whose largest extent (after scaling) is below this (1 mm) is refused as being in the wrong unit.
MIN_EXTENT_M = 1e-3

#: The unit hint picks the unit that makes the largest extent closest (in ratio) to this size (a car body).
REFERENCE_SIZE_M = 4.0


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0][:200]


def _read_off_polygons(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """A plain OFF reader for files trimesh refuses (mixed polygon sizes); fan-triangulates polygons."""
    tokens_lines = []
    with path.open("r", errors="replace") as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if line:
                tokens_lines.append(line.split())
    if not tokens_lines or not tokens_lines[0][0].upper().endswith("OFF"):
        raise ValueError("missing OFF header")
    head = tokens_lines[0][1:] or tokens_lines[1]
    body = tokens_lines[1:] if tokens_lines[0][1:] else tokens_lines[2:]
    nv, nf = int(head[0]), int(head[1])
    if len(body) < nv + nf:
        raise ValueError(f"expected {nv} vertices and {nf} faces, file has {len(body)} data lines")
    V = np.array([[float(t) for t in row[:3]] for row in body[:nv]], dtype=np.float64).reshape(nv, 3)
    tris = []
    for row in body[nv:nv + nf]:
        k = int(row[0])
        idx = [int(t) for t in row[1:1 + k]]
        if len(idx) != k or k < 3:
            raise ValueError(f"bad face line: {' '.join(row)}")
        tris.extend((idx[0], idx[j], idx[j + 1]) for j in range(1, k - 1))
    F = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    if len(F) and (F.min() < 0 or F.max() >= nv):
        raise ValueError("face index outside the range of its vertices")
    return V, F


def _collect(loaded) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """Triangle meshes (with scene transforms applied) and the number of loose points in a trimesh result."""
    import trimesh

    meshes: list[tuple[np.ndarray, np.ndarray]] = []
    points = 0

    def add(geom, T=None):
        nonlocal points
        if isinstance(geom, trimesh.Trimesh):
            V = np.asarray(geom.vertices, dtype=np.float64)
            F = np.asarray(geom.faces, dtype=np.int64).reshape(-1, 3)
            if T is not None:
                V = V @ T[:3, :3].T + T[:3, 3]
                if np.linalg.det(T[:3, :3]) < 0:
                    F = F[:, ::-1]
            if len(F):
                meshes.append((V, F))
            else:
                points += len(V)
        elif hasattr(geom, "vertices"):
            points += len(np.asarray(geom.vertices))

    if isinstance(loaded, trimesh.Scene):
        for node in loaded.graph.nodes_geometry:
            T, name = loaded.graph[node]
            geom = loaded.geometry.get(name)
            if geom is not None:
                add(geom, np.asarray(T, dtype=np.float64))
    else:
        add(loaded)
    return meshes, points


def read_mesh(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Read the triangles of a mesh file, unrepaired, in the file's own unit.

    Parameters
    ----------
    path : str or path-like, an OBJ, STL, PLY, OFF, GLB or GLTF file

    Returns
    -------
    V (n, 3) float64 and F (m, 3) int64: every mesh of the file (scene
    transforms applied, quads and polygons fan-triangulated) concatenated.

    Raises
    ------
    InputError
        Missing file, unsupported or unreadable format, empty file, no vertices or no faces.

    Example
    -------
    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "quad.obj"
    >>> _ = p.write_text("v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\nf 1 2 3 4\\n")
    >>> V, F = read_mesh(p)
    >>> V.shape, F.shape
    ((4, 3), (2, 3))
    """
    import trimesh

    p = Path(path)
    check_mesh_path(p)
    ext = p.suffix.lower()
    if ext not in SUPPORTED_FORMATS:
        raise InputError(f"unsupported mesh format '{ext or p.name}' of {p} (supported: {', '.join(SUPPORTED_FORMATS)})")
    fmt = SUPPORTED_FORMATS[ext]
    if p.stat().st_size == 0:
        raise InputError(f"mesh file is empty: {p}")
    if fmt == "stl":
        _check_binary_stl_size(p)
    if fmt == "step":
        V, F, _, _ = read_step(p)
        return V, F
    try:
        loaded = trimesh.load(str(p), file_type=fmt, process=False)
        meshes, points = _collect(loaded)
    except Exception as exc:  # trimesh raises many types on malformed files
        if fmt != "off":
            raise InputError(f"cannot read {p} as {fmt.upper()}: {_first_line(exc)}") from None
        try:
            V, F = _read_off_polygons(p)
        except Exception:
            raise InputError(f"cannot read {p} as OFF: {_first_line(exc)}") from None
        meshes, points = ([(V, F)], 0) if len(F) else ([], len(V))
    if not meshes:
        if points:
            raise InputError(f"mesh file {p} has {points} vertices but no faces")
        raise InputError(f"mesh file {p} has no vertices (is it a valid {fmt.upper()} file?)")
    offsets = np.cumsum([0] + [len(V) for V, _ in meshes[:-1]])
    V = np.concatenate([V for V, _ in meshes])
    F = np.concatenate([F + o for (_, F), o in zip(meshes, offsets)])
    return V, F


def step_length_unit_m(path: str | os.PathLike) -> float:
    """The length unit of a STEP file in metres, from its ``LENGTH_UNIT`` entity (mm when it names none)."""
    import re

    text = Path(path).read_text(errors="replace")
    m = re.search(r"LENGTH_UNIT\(\)[^;]*?SI_UNIT\(\s*(\.\w+\.|\$)\s*,\s*\.METRE\.\s*\)", text)
    if m:
        return STEP_UNITS_M.get(m.group(1).strip(".").replace("$", ""), 1.0)
    m = re.search(r"CONVERSION_BASED_UNIT\(\s*'(\w+)'", text)
    if m and m.group(1).upper() in STEP_UNITS_M:
        return STEP_UNITS_M[m.group(1).upper()]
    return 1e-3


def read_step(path: str | os.PathLike, tolerance_m: float = CAD_TOLERANCE_M,
              angular_tolerance_rad: float = CAD_ANGULAR_TOLERANCE_RAD):
    """Tessellate a STEP file with OpenCASCADE (trimesh's STEP loader, the ``cascadio`` package).

    Returns ``V (n, 3)`` in metres (the file's own unit converted), ``F (m, 3)``, ``body (m,)`` the
    CAD body each face belongs to and ``names`` (one per body).  ``tolerance_m`` is the chord error
    of the tessellation, ``angular_tolerance_rad`` its angular deflection.  ``InputError`` when the
    ``cad`` extra (cascadio) is missing or the file cannot be read.  Results are cached per file
    (path, size, modification time) and tolerances, so the loader's part labels cost no second read.
    """
    p = Path(path)
    st = p.stat()
    return _read_step_cached(str(p.resolve()), st.st_size, st.st_mtime_ns, float(tolerance_m),
                             float(angular_tolerance_rad))


@functools.lru_cache(maxsize=2)
def _read_step_cached(path: str, size: int, mtime_ns: int, tolerance_m: float, angular_tolerance_rad: float):
    import importlib.util

    import trimesh

    if importlib.util.find_spec("cascadio") is None:
        raise InputError(f"reading STEP files needs the cad extra: pip install 'autoseg-sim[cad]' (or cascadio); "
                         f"cannot read {path}")
    if not (math.isfinite(tolerance_m) and tolerance_m > 0):
        raise InputError(f"the STEP tessellation tolerance must be a positive length in metres (got {tolerance_m})")
    unit = step_length_unit_m(path)
    try:
        loaded = trimesh.load(path, file_type="step", tol_linear=tolerance_m / unit,
                              tol_angular=float(angular_tolerance_rad), merge_primitives=True)
    except Exception as exc:  # OpenCASCADE and trimesh raise many types on malformed files
        raise InputError(f"cannot read {path} as STEP: {_first_line(exc)}") from None
    meshes, body, names = [], [], []
    if isinstance(loaded, trimesh.Scene):
        for node in sorted(loaded.graph.nodes_geometry, key=str):
            T, geom_name = loaded.graph[node]
            part, _ = _collect(loaded.geometry[geom_name].copy().apply_transform(np.asarray(T, float)))
            for V, F in part:
                body.append(np.full(len(F), len(names), np.int64))
                meshes.append((V, F))
            if part:
                names.append(str(node))
    else:
        part, _ = _collect(loaded)
        meshes, names = part, ["body 0"] * bool(part)
        body = [np.zeros(len(F), np.int64) for _, F in part]
    if not meshes:
        raise InputError(f"STEP file {path} has no surfaces to tessellate (is it a wireframe or an empty model?)")
    offsets = np.cumsum([0] + [len(V) for V, _ in meshes[:-1]])
    V = np.concatenate([V for V, _ in meshes])
    F = np.concatenate([F + o for (_, F), o in zip(meshes, offsets)])
    for a in (V, F):
        a.setflags(write=False)
    return V, F, np.concatenate(body), tuple(names)


def step_part_labels(path: str | os.PathLike, report, tolerance_m: float = CAD_TOLERANCE_M,
                     angular_tolerance_rad: float = CAD_ANGULAR_TOLERANCE_RAD) -> np.ndarray:
    """(m,) str: the CAD body of every face of the surface loaded from a STEP file (its repair
    ``report``'s ``face_origin`` carries the tessellation's bodies through the repair)."""
    _, _, body, names = read_step(path, tolerance_m, angular_tolerance_rad)
    names = np.array([f"body {k}: {n}" for k, n in enumerate(names)])
    return names[body[np.asarray(report.face_origin, np.int64)]]


def check_mesh_path(path: str | os.PathLike) -> None:
    """``InputError`` unless ``path`` names an existing file: a missing file, a loop of symbolic
    links, a folder and an unreadable path each get their own message."""
    p = Path(path)
    try:
        os.stat(p)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise InputError(f"mesh path {p} is a loop of symbolic links") from None
        if exc.errno == errno.ENOENT:
            raise InputError(f"mesh file not found: {p}") from None
        raise InputError(f"cannot read mesh file {p}: {exc.strerror or exc}") from None
    if p.is_dir():
        raise InputError(f"mesh path is a directory, not a file: {p}")


def _check_binary_stl_size(p: Path) -> None:
    """Refuse a binary STL whose size disagrees with the triangle count in its header (a truncated or
    garbled file; trimesh would read it as an empty mesh).  An ASCII STL (``solid ...`` with a
    ``facet``) is left to trimesh."""
    size = p.stat().st_size
    with p.open("rb") as fh:
        head = fh.read(84)
        rest = fh.read(512)
    if head[:5].lower() == b"solid" and b"facet" in (head + rest).lower():
        return
    if size < 84:
        raise InputError(f"cannot read {p} as STL: {size} bytes is shorter than a binary STL header (84 bytes)")
    n = int.from_bytes(head[80:84], "little")
    if size != 84 + 50 * n:
        held = (size - 84) // 50
        if size < 84 + 50 * n:
            raise InputError(f"cannot read {p} as STL: truncated binary STL, its header says {n} triangles "
                             f"but the file holds {held}")
        raise InputError(f"cannot read {p} as STL: not a binary STL (its header says {n} triangles, "
                         f"{84 + 50 * n} bytes, but the file has {size} bytes) and not an ASCII one")


def _stray_parts_message(V: np.ndarray, F: np.ndarray, largest: float) -> str | None:
    """When the surface is too large only because its parts lie far apart, say so (not a unit hint):
    ``V`` in metres, ``F`` its faces, ``largest`` its extent.  None when one part alone is too large."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    n = len(V)
    rows = np.repeat(F[:, 0], 2)
    cols = F[:, 1:].ravel()
    g = sp.coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(n, n))
    k, lab = connected_components(g, directed=False)
    if k < 2:
        return None
    used = np.unique(F.ravel())
    lab_used = lab[used]
    lo = np.full((k, 3), np.inf)
    hi = np.full((k, 3), -np.inf)
    np.minimum.at(lo, lab_used, V[used])
    np.maximum.at(hi, lab_used, V[used])
    ok = np.isfinite(lo).all(axis=1)
    part = (hi[ok] - lo[ok]).max(axis=1)
    if part.max() > MAX_EXTENT_M:
        return None
    return (f"surface is {largest:.0f} m long because its {int(ok.sum())} parts lie far apart "
            f"(the largest part is {part.max():.3g} m long): remove the stray parts or export the body alone")


def _unit_hint(largest_m: float, units: str) -> str:
    raw = largest_m / UNITS[units]
    best, best_err = None, math.inf
    for u, f in UNITS.items():
        size = raw * f
        if u == units or not (MIN_EXTENT_M <= size <= MAX_EXTENT_M):
            continue
        err = abs(math.log(size / REFERENCE_SIZE_M))
        if err < best_err:
            best, best_err = u, err
    if best is None:
        return "check its unit (--units)"
    return f"is it in {UNIT_NAMES[best]}? pass --units {best}"


def load_surface_with_report(path: str | os.PathLike, units: str = "m",
                             config: RepairConfig | None = None,
                             cad_tolerance_m: float = CAD_TOLERANCE_M) -> tuple[Surface, RepairReport]:
    """Read, scale to metres, check and repair a mesh file.

    Parameters
    ----------
    path : str or path-like (see ``read_mesh`` for the formats)
    units : one of ``UNITS`` ("m", "cm", "mm", "in", "ft"), the unit of the file's coordinates
    config : RepairConfig, optional (defaults: ``RepairConfig()``)
    cad_tolerance_m : chord tolerance of a STEP file's tessellation (``read_step``), metres

    Returns
    -------
    (Surface named after the file's stem, RepairReport)

    Raises
    ------
    InputError
        Everything ``read_mesh`` refuses, an unknown unit, NaN/inf coordinates, a size that
        suggests the wrong unit, and what ``repair_mesh`` refuses (only zero-area faces).
    """
    scale = unit_scale(units)
    key = units.strip().lower()
    p = Path(path)
    if SUPPORTED_FORMATS.get(p.suffix.lower()) == "step":
        if key != "m":
            raise InputError(f"{p} is a STEP file, which carries its own unit; --units is for mesh files")
        check_mesh_path(p)
        V, F, _, _ = read_step(p, cad_tolerance_m)
    else:
        V, F = read_mesh(p)
    bad = int((~np.isfinite(V)).any(axis=1).sum())
    if bad:
        raise InputError(f"mesh file {p} has {bad} {'vertex' if bad == 1 else 'vertices'} with NaN or inf coordinates")
    V, F = _check_arrays(V, F)
    V = V * scale
    referenced = np.zeros(len(V), dtype=bool)
    referenced[F.ravel()] = True
    used = V[referenced]
    largest = float((used.max(axis=0) - used.min(axis=0)).max())
    if largest > MAX_EXTENT_M:
        raise InputError(_stray_parts_message(V, F, largest) or f"surface is {largest:.0f} m long: {_unit_hint(largest, key)}")
    if largest < MIN_EXTENT_M:
        raise InputError(f"surface is only {largest:.3g} m long: {_unit_hint(largest, key)}")
    return repair_mesh(V, F, config, name=p.stem)


def load_surface(path: str | os.PathLike, units: str = "m", config: RepairConfig | None = None) -> Surface:
    """``load_surface_with_report`` without the report: a repaired ``Surface`` in metres.

    Example
    -------
    >>> import tempfile, pathlib, trimesh
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "hood.stl"
    >>> _ = trimesh.creation.box(extents=(1200, 1500, 40)).export(path)
    >>> s = load_surface(path, units="mm")
    >>> round(s.area, 3), s.is_edge_manifold
    (3.816, True)
    """
    return load_surface_with_report(path, units, config)[0]
