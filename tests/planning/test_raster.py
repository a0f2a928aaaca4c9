"""The raster baseline: passes are plane sections at the spacing, across the longest axis."""
import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import cylinder, hemisphere, plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.raster import longest_axis, raster_passes


def test_passes_are_plane_sections_at_the_spacing():
    s = Surface(*hemisphere(0.5, 0.03, jitter=0.1, seed=1)).transformed(np.diag([1.6, 1.0, 1.0, 1.0]))
    a = longest_axis(s)
    assert a.tolist() == [1.0, 0.0, 0.0]
    r = raster_passes(s, spacing_m=0.07, sample_step_m=0.01)
    for p in r.passes:
        assert np.allclose(p.points @ a, p.level_m, atol=1e-9)  # every point on its plane
    assert np.allclose(np.diff(r.levels), 0.07)
    lo, hi = s.bounds[0] @ a, s.bounds[1] @ a
    # centred: the outer planes lie within half a spacing of the extremes
    assert r.levels[0] - lo <= 0.035 + 1e-12 and hi - r.levels[-1] <= 0.035 + 1e-12
    assert len(r.levels) == int(np.ceil((hi - lo) / 0.07 - 1e-9))
    # on the surface the points of each pass are 'sample_step' apart at most
    for p in r.passes:
        assert np.linalg.norm(np.diff(p.points, axis=0), axis=1).max() <= 0.01 + 1e-12


def test_cylinder_slices_are_circles_with_components_as_cells():
    V1, F1 = cylinder(0.3, 2.0, 0.05)
    V2, F2 = cylinder(0.2, 2.0, 0.05)
    V2 = V2 + [1.0, 0.0, 0.0]
    s = Surface(np.r_[V1, V2], np.r_[F1, F2 + len(V1)])
    r = raster_passes(s, 0.25, 0.02)  # longest axis z: circular sections
    assert r.axis.tolist() == [0.0, 0.0, 1.0]
    assert {p.cell for p in r.passes} == {0, 1}
    for p in r.passes:
        assert p.closed
        rad = 0.3 if p.cell == 0 else 0.2
        centre = [0.0, 0.0] if p.cell == 0 else [1.0, 0.0]
        assert np.allclose(np.linalg.norm(p.points[:, :2] - centre, axis=1), rad, atol=2e-3)
        assert abs(p.mean_geodesic_curvature_per_m) < 0.05  # rings round a cylinder are geodesics


def test_plane_raster_count_and_straightness():
    s = Surface(*plane(1.3, 0.5, edge_length=0.05))
    r = raster_passes(s, 0.1, 0.02)
    assert len(r.passes) == 13 and all(abs(p.length_m - 0.5) < 1e-9 for p in r.passes)
    assert max(abs(p.mean_geodesic_curvature_per_m) for p in r.passes) < 1e-9
    with pytest.raises(InputError):
        raster_passes(s, 0.0, 0.02)


# ------------------------------------------------------------------ paint target
def _nested_spheres(edge=0.08):
    from autoseg_sim.geometry.primitives import sphere

    Vo, Fo = sphere(0.6, edge)
    Vi, Fi = sphere(0.3, edge)
    s = Surface(np.r_[Vo, Vi], np.r_[Fo, Fi + len(Vo)])
    target = np.r_[np.ones(len(Fo), bool), np.zeros(len(Fi), bool)]  # the inner sphere is hidden
    return s, target, Surface(Vo, Fo)


def test_target_faces_are_sliced_alone():
    """A body with a hidden part inside: the slices of the target are the slices of the outer sphere
    alone (the same planes, the same pieces), none lies on the inner one."""
    s, target, outer = _nested_spheres()
    r = raster_passes(s, spacing_m=0.1, sample_step_m=0.02, faces=target)
    alone = raster_passes(outer, spacing_m=0.1, sample_step_m=0.02)
    assert np.array_equal(r.levels, alone.levels)
    assert len(r.passes) == len(alone.passes) > 5
    for p, q in zip(r.passes, alone.passes):
        assert np.array_equal(p.points, q.points)
    radius = np.linalg.norm(np.concatenate([p.points for p in r.passes]), axis=1)
    assert radius.min() > 0.59  # chord sag of 8 cm edges on R = 0.6 m is < 2 mm
    assert {p.cell for p in r.passes} == {int(s.face_components[0])}


def test_every_face_target_is_the_whole_surface_slicer():
    s, _, _ = _nested_spheres()
    a = raster_passes(s, spacing_m=0.1, sample_step_m=0.02)
    b = raster_passes(s, spacing_m=0.1, sample_step_m=0.02, faces=np.ones(s.n_faces, bool))
    assert len(a.passes) == len(b.passes)
    assert all(np.array_equal(p.points, q.points) and p.cell == q.cell for p, q in zip(a.passes, b.passes))
    with pytest.raises(InputError):
        raster_passes(s, spacing_m=0.1, sample_step_m=0.02, faces=np.zeros(s.n_faces, bool))
