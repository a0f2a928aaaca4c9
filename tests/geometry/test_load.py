"""Tests of autoseg_sim.geometry.load: formats, units and refusals (files written into tmp_path)."""
import numpy as np
import pytest
import trimesh

from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.load import (
    MAX_EXTENT_M,
    MIN_EXTENT_M,
    UNITS,
    load_surface,
    load_surface_with_report,
    read_mesh,
)
from autoseg_sim.geometry.repair import RepairConfig
from autoseg_sim.geometry.surface import Surface

NO_REFINE = RepairConfig(refine=False)


def torus_mesh() -> trimesh.Trimesh:
    V, F = P.torus(1.0, 0.3, 0.15, jitter=0.2, seed=3)
    return trimesh.Trimesh(V, F, process=False)


@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "off", "glb", "gltf"])
def test_round_trip_each_format(tmp_path, ext):
    m = torus_mesh()
    path = tmp_path / f"torus.{ext}"
    m.export(path)
    V, F = read_mesh(path)
    assert F.shape[1] == 3 and len(F) == len(m.faces)
    tol = 1e-6 if ext == "stl" or ext.startswith("gl") else 1e-9  # STL and glTF store float32
    assert Surface(V, F).area == pytest.approx(m.area, rel=tol)
    s, rep = load_surface_with_report(path, config=NO_REFINE)
    # STL stores a triangle soup: merging restores the shared vertices
    assert s.n_vertices == len(m.vertices) and s.n_faces == len(m.faces)
    assert s.euler_characteristic == 0 and s.is_edge_manifold and rep.components_closed == (True,)
    assert s.area == pytest.approx(m.area, rel=tol) and s.name == "torus"
    if ext == "stl":
        assert rep.merged_vertices == 3 * len(m.faces) - len(m.vertices)


def test_ascii_stl(tmp_path):
    m = torus_mesh()
    path = tmp_path / "t.stl"
    path.write_text(trimesh.exchange.stl.export_stl_ascii(m))
    s = load_surface(path, config=NO_REFINE)
    assert s.n_faces == len(m.faces) and s.area == pytest.approx(m.area, rel=1e-6)


MIXED_V = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n2 0 0\n2 1 0\n1.5 2 0\n"


@pytest.mark.parametrize("ext, text", [
    ("obj", "".join(f"v {line}\n" for line in MIXED_V.splitlines()) + "f 1 2 3 4\nf 2 5 6 7 3\n"),
    ("off", "OFF\n7 2 0\n" + MIXED_V + "4 0 1 2 3\n5 1 4 5 6 2\n"),
    ("ply", "ply\nformat ascii 1.0\nelement vertex 7\nproperty float x\nproperty float y\nproperty float z\n"
            "element face 2\nproperty list uchar int vertex_indices\nend_header\n" + MIXED_V
            + "4 0 1 2 3\n5 1 4 5 6 2\n"),
])
def test_quads_and_polygons_triangulated(tmp_path, ext, text):
    path = tmp_path / f"mixed.{ext}"
    path.write_text(text)
    V, F = read_mesh(path)
    assert F.shape == (5, 3)  # a quad (2) and a pentagon (3)
    s = Surface(V, F)
    assert s.area == pytest.approx(2.5, rel=1e-12)  # 1 + 1.5
    assert np.all(s.face_normals[:, 2] > 0.999)  # winding kept


def test_glb_scene_transforms_and_all_components(tmp_path):
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    scene = trimesh.Scene()
    scene.add_geometry(a, node_name="box", transform=trimesh.transformations.translation_matrix([3, 0, 0]))
    scene.add_geometry(b, node_name="ball", transform=trimesh.transformations.translation_matrix([0, 2, 0]))
    scene.add_geometry(a, node_name="box2", transform=trimesh.transformations.rotation_matrix(np.pi / 4, [0, 0, 1]))
    path = tmp_path / "scene.glb"
    scene.export(path)
    V, F = read_mesh(path)
    assert len(F) == 2 * len(a.faces) + len(b.faces)
    s, rep = load_surface_with_report(path, config=NO_REFINE)
    assert s.n_components == 3 and all(rep.components_closed)
    assert s.area == pytest.approx(2 * a.area + b.area, rel=1e-6)
    cents = sorted(tuple(np.round(s.submesh(s.face_components == c).surface.vertices.mean(axis=0), 3))
                   for c in range(3))
    assert cents == [(0.0, 0.0, 0.0), (0.0, 2.0, 0.0), (3.0, 0.0, 0.0)]
    rotated = s.submesh([c for c in range(s.n_faces)
                         if np.allclose(s.face_centroids[c], 0, atol=0.6)]).surface
    assert rotated.extents[0] == pytest.approx(np.sqrt(2), rel=1e-6)  # box2 was turned 45 degrees


@pytest.mark.parametrize("unit", sorted(UNITS))
def test_units_scale_to_metres(tmp_path, unit):
    m = trimesh.creation.box(extents=(4.3, 1.8, 1.45))
    m.apply_scale(1.0 / UNITS[unit])  # the same car-sized box written in that unit
    path = tmp_path / "box.obj"
    m.export(path)
    s = load_surface(path, units=unit, config=NO_REFINE)
    assert s.extents == pytest.approx([4.3, 1.8, 1.45], rel=1e-7)  # OBJ keeps about 8 digits


def test_mm_file_in_metres(tmp_path):
    m = trimesh.creation.box(extents=(4600, 1800, 1450))
    path = tmp_path / "car.stl"
    m.export(path)
    s, rep = load_surface_with_report(path, units="mm")
    assert s.extents == pytest.approx([4.6, 1.8, 1.45], rel=1e-6)
    assert rep.target_edge_length_m == pytest.approx(np.linalg.norm([4.6, 1.8, 1.45]) / 100, rel=1e-6)
    assert s.edge_lengths.max() <= rep.target_edge_length_m


def test_shared_mesh_loads(shared_meshes):
    s, rep = load_surface_with_report(shared_meshes / "cgal_holes.obj", config=NO_REFINE)
    assert s.name == "cgal_holes" and s.n_faces == rep.faces_before and s.is_edge_manifold


# ------------------------------------------------------------------ refusals
def write(path, text):
    path.write_text(text)
    return path


REFUSALS = {
    "missing": (lambda d: d / "nope.obj", "not found"),
    "directory": (lambda d: d, "directory"),
    "extension": (lambda d: write(d / "mesh.xyz", "1 2 3\n"), "unsupported mesh format '.xyz'"),
    "empty": (lambda d: write(d / "e.obj", ""), "empty"),
    "no vertices": (lambda d: write(d / "c.obj", "# only a comment\n"), "no vertices"),
    "garbage stl": (lambda d: write(d / "g.stl", "this is not an stl file\n"), "shorter than a binary STL header"),
    "garbage ply": (lambda d: write(d / "g.ply", "this is not a ply file\n"), "cannot read"),
    "garbage off": (lambda d: write(d / "g.off", "nonsense\n"), "cannot read"),
    "garbage glb": (lambda d: write(d / "g.glb", "not binary gltf"), "cannot read"),
    "no faces obj": (lambda d: write(d / "p.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"), "3 vertices but no faces"),
    "no faces ply": (lambda d: write(d / "p.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                     "property float y\nproperty float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n"),
                     "no faces"),
    "nan": (lambda d: write(d / "n.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n"), "1 vertex with NaN or inf"),
    "inf": (lambda d: write(d / "i.off", "OFF\n3 1 0\n0 0 0\n1 0 0\ninf 1 0\n3 0 1 2\n"), "NaN or inf"),
    "zero area": (lambda d: write(d / "z.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\nf 1 1 2\n"),
                  "only zero-area faces"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_refusals_one_line(tmp_path, case):
    make, words = REFUSALS[case]
    path = make(tmp_path)
    with pytest.raises(InputError) as exc:
        load_surface(path)
    msg = str(exc.value)
    assert words in msg and "\n" not in msg


def test_unknown_unit(tmp_path):
    path = tmp_path / "b.obj"
    trimesh.creation.box().export(path)
    with pytest.raises(InputError) as exc:
        load_surface(path, units="furlong")
    assert "unknown unit 'furlong'" in str(exc.value) and "m, cm, mm, in, ft" in str(exc.value)


def test_wrong_unit_hints(tmp_path):
    path = tmp_path / "car.stl"
    trimesh.creation.box(extents=(4600, 1800, 1450)).export(path)
    with pytest.raises(InputError) as exc:
        load_surface(path)
    assert str(exc.value) == "surface is 4600 m long: is it in millimetres? pass --units mm"
    trimesh.creation.box(extents=(460, 180, 145)).export(path)
    with pytest.raises(InputError, match="is it in centimetres\\? pass --units cm"):
        load_surface(path)
    trimesh.creation.box(extents=(181, 71, 57)).export(path)
    with pytest.raises(InputError, match="is it in inches\\? pass --units in"):
        load_surface(path)
    # a 0.5 m part read as millimetres is only 0.5 mm long
    trimesh.creation.box(extents=(0.5, 0.2, 0.1)).export(path)
    with pytest.raises(InputError) as exc:
        load_surface(path, units="mm")
    assert str(exc.value) == "surface is only 0.0005 m long: is it in metres? pass --units m"
    # just inside the limits is accepted
    trimesh.creation.box(extents=(0.99 * MAX_EXTENT_M, 1, 1)).export(path)
    assert load_surface(path, config=NO_REFINE).extents[0] == pytest.approx(0.99 * MAX_EXTENT_M)
    trimesh.creation.box(extents=(1.5 * MIN_EXTENT_M,) * 3).export(path)
    assert load_surface(path, config=NO_REFINE).n_faces == 12
