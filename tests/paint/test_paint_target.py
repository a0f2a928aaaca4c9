import json

import numpy as np
import pytest
from paint_helpers import centered_plate

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import cylinder, sphere
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.paint_target import (PaintTargetConfig, bell_room, fibonacci_sphere, paint_target,
                                           paint_target_from_config)


def _merge(*surfaces):
    V, F, off = [], [], 0
    for s in surfaces:
        V.append(s.vertices)
        F.append(s.faces + off)
        off += s.n_vertices
    return Surface(np.concatenate(V), np.concatenate(F))


def test_fibonacci_sphere_is_even():
    P = fibonacci_sphere(500)
    assert np.allclose(np.linalg.norm(P, axis=1), 1)
    assert np.linalg.norm(P.mean(axis=0)) < 0.01


def test_a_body_inside_a_closed_shell_is_hidden():
    outer = Surface(*sphere(1.0, 0.25))
    inner = Surface(*sphere(0.4, 0.2))
    s = _merge(outer, inner)
    t = paint_target(s, "visible", views=24)
    assert t.face_mask[:outer.n_faces].all()
    assert not t.face_mask[outer.n_faces:].any()
    assert t.report["painted_area_fraction"] == pytest.approx(outer.area / s.area)
    assert t.report["target_faces"] == outer.n_faces and t.report["views"] == 24
    every = paint_target(s, "all")
    assert every.face_mask.all() and every.report["painted_area_fraction"] == 1.0


def test_plates_hidden_and_seen():
    big = centered_plate(1.0, 1.0, 0.1, z=0.0, jitter=0.0)
    under = centered_plate(0.4, 0.4, 0.05, z=-0.01, jitter=0.0)  # faces up, 1 cm under the big plate
    down = centered_plate(0.3, 0.3, 0.05, z=-0.4, jitter=0.0, flip=True)  # faces down: seen from below
    s = _merge(big, under, down)
    a, b = big.n_faces, big.n_faces + under.n_faces
    t = paint_target(s, "visible", views=200)
    assert t.face_mask[:a].all() and t.face_mask[b:].all()
    assert not t.face_mask[a:b].any()
    # the downward plate is the lowest part: with a floor there, nothing sees it from below
    on_floor = paint_target(s, "visible", views=200, floor=True)
    assert on_floor.face_mask[:a].all() and not on_floor.face_mask[a:].any()
    assert on_floor.report["floor"] and 0 < on_floor.report["views"] < 200
    # seen edge-on through the slit from some viewpoint: counts only if grazing views are allowed
    grazing = paint_target(s, "visible", views=1000, max_view_angle_deg=90.0)
    assert grazing.face_mask[a:b].mean() > 0.5
    # with two_sided the big plate's back hides nothing more, the downward plate stays seen
    both = paint_target(s, "visible", views=200, two_sided=True)
    assert both.face_mask[:a].all() and both.face_mask[b:].all()


def test_a_floor_hides_what_is_seen_only_from_below():
    s = Surface(*sphere(1.0, 0.2))
    n_z = s.face_normals[:, 2]
    free = paint_target(s, "visible")
    assert free.face_mask.all() and not free.report["floor"]
    t = paint_target(s, "visible", floor=True)
    # viewpoints at or above the sphere's lowest point see every face that looks sideways or up ...
    assert t.face_mask[n_z >= 0.0].all()
    # ... and none that looks down within 5.7 degrees of the vertical: from the floor's height at
    # most 0.1 of its normal points outwards, under the 80 degree view limit (cos 80 = 0.17)
    low = n_z < -0.995
    assert low.sum() >= 5 and not t.face_mask[low].any()
    assert t.report["target_area_m2"] < free.report["target_area_m2"]


def test_config_floor_is_on_by_default():
    down = centered_plate(0.4, 0.4, 0.05, z=0.0, jitter=0.0, flip=True)
    assert PaintTargetConfig().floor
    assert not paint_target_from_config(down, PaintTargetConfig(), 0.2).face_mask.any()
    assert paint_target_from_config(down, PaintTargetConfig.from_mapping({"floor": False}), 0.2).face_mask.all()


def test_config_table_and_bad_values():
    cfg = PaintTargetConfig.from_mapping({"mode": "all"})
    s = centered_plate(0.2, 0.2, 0.1)
    assert paint_target_from_config(s, cfg, 0.2).face_mask.all()
    with pytest.raises(InputError, match="mode"):
        PaintTargetConfig.from_mapping({"mode": "outside"})
    with pytest.raises(InputError, match="views"):
        PaintTargetConfig.from_mapping({"views": 0})
    with pytest.raises(InputError, match="mode"):
        paint_target(s, "outside")
    with pytest.raises(InputError, match="distance_factor"):
        paint_target(s, "visible", distance_factor=0.5)
    with pytest.raises(InputError, match="max_view_angle_deg"):
        PaintTargetConfig.from_mapping({"max_view_angle_deg": 120})


@pytest.mark.parametrize("gap, length, room", [(0.6, 0.25, True), (0.5, 0.25, False), (0.5, 0.0, True),
                                               (0.25, 0.0, False)])
def test_bell_room_under_a_parallel_plate(gap, length, room):
    # the lower plate's bell stands 0.2 m above it and its housing reaches `length` further up; the
    # upper plate `gap` above leaves gap - 0.2 - length of air at the back end (room needs 0.1)
    low = centered_plate(0.6, 0.6, 0.1, z=0.0, jitter=0.0)
    high = centered_plate(0.6, 0.6, 0.1, z=gap, jitter=0.0)
    s = _merge(low, high)
    ok = bell_room(s, np.arange(s.n_faces), 0.2, 0.1, length)
    assert ok[low.n_faces:].all()  # nothing above the upper plate
    assert ok[:low.n_faces].all() == room and ok[:low.n_faces].any() == room


@pytest.mark.parametrize("radius, room", [(0.3, True), (0.26, False)])
def test_bell_room_inside_a_tube(radius, room):
    # a bell inside a tube of radius R, square to its wall: at depth t along the inward normal the
    # wall is R - |R - t| away; over t in [0.2, 0.45] that is least at t = 0.45: 2 R - 0.45,
    # so the bell has 0.1 m of room when R >= 0.275
    V, F = cylinder(radius, 1.0, 0.03)
    s = Surface(V, F)
    C, N = s.face_centroids, s.face_normals
    outward = np.einsum("ij,ij->i", N[:, :2], C[:, :2]) > 0
    inside = bell_room(s, np.arange(s.n_faces), 0.2, 0.1, 0.25, back=bool(outward.mean() > 0.5))
    assert inside.all() == room and inside.any() == room
    # the far side of a tube's mouth does not count: only the length along the axis
    assert bell_room(s, np.arange(s.n_faces), 0.2, 0.1, 0.0, back=bool(outward.mean() > 0.5)).all()


def test_paint_target_leaves_out_faces_without_bell_room():
    low = centered_plate(0.6, 0.6, 0.1, z=0.0, jitter=0.0)
    high = centered_plate(0.6, 0.6, 0.1, z=0.3, jitter=0.0)
    s = _merge(low, high)
    plain = paint_target(s, "all")
    assert plain.face_mask.all() and plain.report["no_room_faces"] == 0 and plain.report["bell_room_m"] == 0.0
    t = paint_target(s, "all", standoff_m=0.2, bell_room_m=0.1)
    assert t.face_mask[low.n_faces:].all() and not t.face_mask[:low.n_faces].any()
    assert t.no_room[:low.n_faces].all() and not t.no_room[low.n_faces:].any()
    assert t.report["no_room_faces"] == low.n_faces
    assert t.report["no_room_area_m2"] == pytest.approx(0.36)
    assert t.report["target_area_m2"] == pytest.approx(0.36)
    labels = np.array(["LOW"] * low.n_faces + ["HIGH"] * high.n_faces)
    assert t.no_room_by_panel(labels, s.face_areas) == {"LOW": pytest.approx(0.36)}
    # the table's default is on, and needs a room below the standoff
    assert PaintTargetConfig().bell_room_m == 0.1
    assert not paint_target_from_config(s, PaintTargetConfig.from_mapping({"mode": "all"}), 0.2).face_mask[
        :low.n_faces].any()
    off = PaintTargetConfig.from_mapping({"mode": "all", "bell_room_m": 0.0})
    assert paint_target_from_config(s, off, 0.2).face_mask.all()
    with pytest.raises(InputError, match="bell_room_m must be smaller than .spray. standoff_m"):
        paint_target_from_config(s, PaintTargetConfig.from_mapping({"bell_room_m": 0.3}), 0.2)
    with pytest.raises(InputError, match="bell_room_m"):
        PaintTargetConfig.from_mapping({"bell_room_m": -0.1})
    with pytest.raises(InputError, match="standoff"):
        paint_target(s, "all", bell_room_m=0.1)


def test_the_bell_does_not_go_under_the_floor():
    # a unit sphere on its floor (z = -1): the bell square to the face of normal n stands at
    # (1 + t) n for t in [0.2, 0.45] (standoff and housing); it stays above the floor, z >= -1,
    # while n_z >= -1 / 1.45 = -0.690.  Faces seen from above the floor look down to n_z = -0.98
    s = Surface(*sphere(1.0, 0.1))
    n_z = s.face_normals[:, 2]
    seen = paint_target(s, "visible", floor=True)
    t = paint_target(s, "visible", floor=True, standoff_m=0.2, bell_room_m=0.1)
    assert seen.face_mask[n_z > -0.9].all()
    assert t.face_mask[n_z > -0.66].all() and not t.face_mask[n_z < -0.72].any()
    assert t.no_room[seen.face_mask & (n_z < -0.72)].all()
    # without a floor the sphere has room everywhere
    free = paint_target(s, "visible", standoff_m=0.2, bell_room_m=0.1)
    assert free.face_mask.all() and free.report["no_room_faces"] == 0


def test_torcs_car_interior_is_not_paint_target(shared_meshes):
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.load(shared_meshes / "torcs_car8-trb1_parts.obj", process=False, force="mesh")
    labels = np.loadtxt(shared_meshes / "torcs_car8-trb1_face_labels.txt", dtype=np.int64)
    names = json.loads((shared_meshes / "torcs_car8-trb1_parts.json").read_text())
    s = Surface(m.vertices, m.faces)
    assert len(labels) == s.n_faces
    t = paint_target(s, "visible")
    A = s.face_areas

    def seen(part):
        k = [int(i) for i, n in names.items() if n == part]
        sel = np.isin(labels, k)
        return A[sel & t.face_mask].sum() / A[sel].sum()

    assert seen("MAINBODY") > 0.95 and seen("CARBOTTOM") > 0.95
    for inside in ("STEERINGWHEEL", "SEATLEFT", "DRIVERPART2HELMET", "COCKPITINSIDEFLOOR", "ROOFINSIDE"):
        assert seen(inside) < 0.05, inside
    assert 0.3 < t.report["painted_area_fraction"] < 0.9
    # on the floor (the [paint_target] default) the flat car bottom is seen only at its rim
    t = paint_target(s, "visible", floor=True)
    assert seen("MAINBODY") > 0.95 and seen("WIFRONT") > 0.95 and seen("CARBOTTOM") < 0.2
    for inside in ("STEERINGWHEEL", "SEATLEFT", "COCKPITINSIDEFLOOR"):
        assert seen(inside) < 0.05, inside
    # with the bell's room (the [paint_target] default) the diffuser under the tail, the grille's inside
    # and the rear wing's underside, a hand's width above the deck, are left out; the body stays
    t = paint_target(s, "visible", floor=True, standoff_m=0.2, bell_room_m=0.1)
    assert seen("MAINBODY") > 0.85 and seen("WIFRONT") > 0.95 and seen("REARWINGTOP") > 0.95
    for tight in ("REARWINGBOTTOM", "FRONTGRILLINSIDEFACES", "DIFFUSORPLATE"):
        assert seen(tight) < 0.05, tight
    by_part = t.no_room_by_panel(np.array([names[str(i)] for i in labels]), A)
    assert list(by_part.values()) == sorted(by_part.values(), reverse=True)
    assert sum(by_part.values()) == pytest.approx(t.report["no_room_area_m2"])
