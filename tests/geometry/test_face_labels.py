"""Part labels of a mesh file carried through the loader's repair and refinement."""
from pathlib import Path

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.face_labels import (carry_face_labels, face_labels_path, mesh_part_labels,
                                              read_face_labels)
from autoseg_sim.geometry.load import load_surface_with_report, read_mesh
from autoseg_sim.geometry.repair import RepairConfig

TORCS = Path("/work/shared/data/meshes/torcs_car8-trb1_parts.obj")


def _two_part_strip(tmp_path):
    """A 2 x 1 m strip of two unit squares (two triangles each), parts 0 (x < 1) and 1 (x > 1)."""
    obj = tmp_path / "strip_parts.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nv 1 1 0\nv 2 1 0\n"
                   "f 1 2 5\nf 1 5 4\nf 2 3 6\nf 2 6 5\n")
    (tmp_path / "strip_face_labels.txt").write_text("0\n0\n1\n1\n")
    return obj


def test_refined_faces_keep_the_part_of_the_face_they_lie_in(tmp_path):
    obj = _two_part_strip(tmp_path)
    assert face_labels_path(obj) == tmp_path / "strip_face_labels.txt"
    s, rep = load_surface_with_report(obj, config=RepairConfig(target_edge_length_m=0.1))
    assert s.n_faces > 100
    parts = mesh_part_labels(obj, rep)
    assert parts.shape == (s.n_faces,)
    x = s.vertices[s.faces].mean(axis=1)[:, 0]
    assert np.all((parts == "0") == (x < 1.0))  # no name file: the label number as text
    A = s.face_areas
    assert A[parts == "0"].sum() == pytest.approx(1.0, rel=1e-12)
    assert A[parts == "1"].sum() == pytest.approx(1.0, rel=1e-12)


def test_bad_label_files_are_one_line_errors(tmp_path):
    obj = _two_part_strip(tmp_path)
    lp = tmp_path / "strip_face_labels.txt"
    lp.write_text("0\n1\n")
    with pytest.raises(InputError, match="2 labels for 4 faces"):
        read_face_labels(lp, 4)
    lp.write_text("0\nx\n0\n1\n")
    with pytest.raises(InputError, match="one integer"):
        read_face_labels(lp, 4)
    with pytest.raises(InputError, match="face_origin"):
        carry_face_labels(np.zeros(3), np.array([0, 3]))
    assert face_labels_path(tmp_path / "other.obj") is None


@pytest.mark.skipif(not TORCS.exists(), reason="shared TORCS mesh not present")
def test_torcs_parts_survive_refinement_with_their_areas():
    s, rep = load_surface_with_report(TORCS, config=RepairConfig(target_edge_length_m=0.05))
    parts = mesh_part_labels(TORCS, rep)
    V, F = read_mesh(TORCS)
    lab = read_face_labels(face_labels_path(TORCS), len(F))
    a_in = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1)
    assert "MAINBODY" in set(parts.tolist()) and len(set(parts.tolist())) >= 50
    # every output face has the part of its input face; kept input faces are covered exactly (the
    # repair drops duplicate faces, so compare over the input faces that were kept)
    kept = np.unique(rep.face_origin)
    body = kept[lab[kept] == 16]  # label 16 is MAINBODY in the parts file
    assert s.face_areas[parts == "MAINBODY"].sum() == pytest.approx(a_in[body].sum(), rel=1e-5)  # vertex merging moves corners a hair
