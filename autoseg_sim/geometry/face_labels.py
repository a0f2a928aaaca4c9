"""An artist's part labels of a mesh file, carried onto the repaired, refined surface.

A mesh export may come with one part label per triangle of the file (the
order of ``load.read_mesh``, which is the file's face order): a text file of
one integer per line next to the mesh, ``<stem>_face_labels.txt`` (for a
mesh named ``<base>_parts.<ext>`` also ``<base>_face_labels.txt``), with the
part names, when there are any, in ``<base>_parts.json`` (``{"0": "DOOR",
...}``).  The loader's repair drops, splits and refines faces; its report's
``face_origin`` gives the input face of every output face (a refined face
lies inside the face it was cut from), so the label of an output face is
the label of its origin.

Example
-------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "quad.obj").write_text("v 0 0 0\\nv 1 0 0\\nv 1 1 0\\nv 0 1 0\\nf 1 2 3\\nf 1 3 4\\n")
>>> _ = (d / "quad_face_labels.txt").write_text("0\\n1\\n")
>>> _ = (d / "quad_parts.json").write_text('{"0": "LEFT", "1": "RIGHT"}')
>>> from autoseg_sim.geometry.load import load_surface_with_report
>>> from autoseg_sim.geometry.repair import RepairConfig
>>> s, rep = load_surface_with_report(d / "quad.obj", config=RepairConfig(target_edge_length_m=0.25))
>>> names = mesh_part_labels(d / "quad.obj", rep)
>>> s.n_faces > 2, len(names) == s.n_faces, sorted(set(names.tolist()))
(True, True, ['LEFT', 'RIGHT'])
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["face_labels_path", "read_face_labels", "carry_face_labels", "mesh_part_labels"]


def face_labels_path(mesh_path: str | os.PathLike) -> Path | None:
    """The per-face label file of a mesh file, or None when there is none (see the module docstring)."""
    p = Path(mesh_path)
    stems = [p.stem] + ([p.stem[: -len("_parts")]] if p.stem.endswith("_parts") else [])
    for stem in stems:
        q = p.with_name(f"{stem}_face_labels.txt")
        if q.is_file():
            return q
    return None


def read_face_labels(path: str | os.PathLike, n_faces: int) -> np.ndarray:
    """(n_faces,) int64 labels from a file of one integer per line (``InputError`` when the file is
    not that, or holds another number of labels)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8").split()
        lab = np.array([int(t) for t in text], dtype=np.int64)
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read face labels {p}: {exc}") from None
    except ValueError:
        raise InputError(f"face labels {p}: every line must be one integer") from None
    if len(lab) != n_faces:
        raise InputError(f"face labels {p} has {len(lab)} labels for {n_faces} faces of the mesh")
    return lab


def carry_face_labels(labels: np.ndarray, face_origin: np.ndarray) -> np.ndarray:
    """Labels of the input faces ``(m_in,)`` carried to the output faces: ``labels[face_origin]``
    (a new array; ``face_origin (m_out,)`` from ``RepairReport.face_origin``)."""
    labels = np.asarray(labels)
    origin = np.asarray(face_origin, dtype=np.int64)
    if origin.ndim != 1 or (len(origin) and (origin.min() < 0 or origin.max() >= len(labels))):
        raise InputError(f"face_origin must index the {len(labels)} input faces")
    return labels[origin].copy()


def mesh_part_labels(mesh_path: str | os.PathLike, report) -> np.ndarray | None:
    """(m,) str part name of every face of the surface loaded from ``mesh_path`` with ``report``
    (its ``RepairReport``), or None when the mesh has no label file.  Names come from
    ``<base>_parts.json`` where it names a label, else the label number as text."""
    lp = face_labels_path(mesh_path)
    if lp is None or getattr(report, "face_origin", None) is None:
        return None
    from .load import read_mesh

    n_in = len(read_mesh(mesh_path)[1])
    lab = read_face_labels(lp, n_in)
    names: dict[str, str] = {}
    jp = lp.with_name(lp.name[: -len("_face_labels.txt")] + "_parts.json")
    if jp.is_file():
        try:
            names = {str(k): str(v) for k, v in json.loads(jp.read_text(encoding="utf-8")).items()}
        except (OSError, ValueError, AttributeError) as exc:
            raise InputError(f"part names {jp}: not a JSON object of label -> name ({exc})") from None
    table = np.array([names.get(str(v), str(v)) for v in range(int(lab.max()) + 1)] if len(lab) else [])
    return carry_face_labels(table[lab], report.face_origin)
