import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import plane, sphere
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.geometry.surface_samples import surface_samples


def test_the_sample_count_follows_the_spacing_not_the_mesh():
    a = surface_samples(Surface(*sphere(0.5, 0.02)), 0.03)
    b = surface_samples(Surface(*sphere(0.5, 0.01)), 0.03)      # 4x the faces
    assert abs(len(a) - len(b)) < 0.15 * len(a)
    assert 1.0 < len(b) / (np.pi / 0.03 ** 2) < 2.0            # area / spacing^2, cut cubes a little more
    for smp, s in ((a, Surface(*sphere(0.5, 0.02))), (b, Surface(*sphere(0.5, 0.01)))):
        assert smp.areas.sum() == pytest.approx(s.area, rel=1e-12)
        # on the surface, normals outward
        assert np.allclose(np.linalg.norm(smp.points, axis=1), 0.5, atol=0.002)
        assert np.all(np.einsum("ij,ij->i", smp.normals, smp.points) > 0)


def test_two_sides_of_a_thin_sheet_stay_apart_and_the_mask_is_honoured():
    V, F = plane(0.4, 0.4, edge_length=0.01)
    top = Surface(np.r_[V, V + [0, 0, 0.002]], np.r_[F[:, ::-1], F + len(V)])   # a 2 mm sheet, both sides
    smp = surface_samples(top, 0.02)
    up = smp.normals[:, 2] > 0
    assert up.sum() == (~up).sum() == 400
    mask = np.r_[np.zeros(len(F), bool), np.ones(len(F), bool)]
    only = surface_samples(top, 0.02, mask)
    assert len(only) == 400 and np.all(only.normals[:, 2] > 0) and np.all(only.faces >= len(F))


def test_bad_spacing_is_refused():
    with pytest.raises(InputError, match="spacing"):
        surface_samples(Surface(*plane(0.1, 0.1, 0.05)), 0.0)
