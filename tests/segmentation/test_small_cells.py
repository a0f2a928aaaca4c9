"""Cells too small or too narrow for the spray join a neighbour."""
import math

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation.small_cells import face_gaussian_integral, merge_small_cells


def _slabs(edges, step=0.02):
    """A 1 x 1 m plate cut into horizontal slabs at the y values ``edges``."""
    V, F = P.plane(1.0, 1.0, step)
    y = V[F][:, :, 1].mean(axis=1)
    return V, F, np.digitize(y, edges)


def test_a_narrow_slab_joins_the_neighbour_it_shares_most_boundary_with():
    # slabs y < 0.3 (0), 0.3-0.34 (1: 4 cm, narrower than a 7.5 cm spacing), 0.34-1 (2)
    V, F, lab = _slabs([0.3, 0.34])
    y0 = V[:, 1].min()
    out = merge_small_cells(V, F, V[:, 1], lab, np.zeros(len(F)), min_area_m2=0.0, min_width_m=0.075)
    assert len(out.merges) == 1 and out.merges[0]["cell"] == 1 and out.merges[0]["disk"]
    assert "mean width" in out.merges[0]["reason"]
    assert out.merges[0]["width_m"] == pytest.approx(0.04, rel=0.15)  # 2A/P of a 1 m x 4 cm strip
    assert len(set(out.labels.tolist())) == 2 and not out.kept_small
    # the strip shares 1 m with each side; either is right, and every face of the strip moved
    assert np.all(np.isin(out.labels[lab == 1], [out.labels[lab == 0][0], out.labels[lab == 2][0]]))
    assert y0 == V[:, 1].min()  # inputs untouched


def test_the_neighbour_keeping_the_curvature_limit_is_preferred():
    """The same strip; the bottom slab carries (made-up) Gaussian curvature so that its union with
    the strip would bend passes beyond the limit: the strip joins the top slab."""
    V, F, lab = _slabs([0.3, 0.34])
    K = np.where(lab == 0, 0.02, 0.0) * np.ones(len(F))
    out = merge_small_cells(V, F, V[:, 1], lab, K, min_area_m2=0.0, min_width_m=0.075,
                            curvature_limit_per_m=0.5)
    (m,) = out.merges
    top = out.labels[lab == 2][0]
    assert np.all(out.labels[lab == 1] == top) and m["merged_curvature_per_m"] <= 0.5
    # the bottom union's estimate |K| H / 2A is above the limit
    kb = abs(K[lab == 0].sum()) * 0.34 / (2 * 0.34)
    assert kb > 0.5


def test_a_cell_that_would_close_a_ring_stays_and_says_why():
    """A frame around a window in two cells: a thin left bar and the rest (a U). The bar touches
    the U on both of its ends, so their union is an annulus: the bar is kept, flagged."""
    import triangle

    outer = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    hole = np.array([[0.06, 0.2], [0.8, 0.2], [0.8, 0.8], [0.06, 0.8]], float)
    t = triangle.triangulate({"vertices": np.r_[outer, hole],
                              "segments": np.array([[0, 1], [1, 2], [2, 3], [3, 0], [4, 5], [5, 6], [6, 7], [7, 4]]),
                              "holes": np.array([[0.4, 0.5]])}, "pq30a0.0005")
    V = np.c_[t["vertices"], np.zeros(len(t["vertices"]))]
    F = t["triangles"].astype(np.int64)
    c = V[F].mean(axis=1)
    lab = ((c[:, 0] < 0.06) & (c[:, 1] > 0.2) & (c[:, 1] < 0.8)).astype(np.int64)
    out = merge_small_cells(V, F, V[:, 1], lab, np.zeros(len(F)), min_area_m2=0.0, min_width_m=0.075)
    assert not out.merges and len(out.kept_small) == 1
    assert "not be a disk" in out.kept_small[0]["reason"]
    assert np.array_equal(out.labels, lab)


def test_area_threshold_and_lone_cells():
    V, F, lab = _slabs([0.9])  # a 0.1 m^2 slab on top
    out = merge_small_cells(V, F, V[:, 1], lab, np.zeros(len(F)), min_area_m2=0.2, min_width_m=0.0)
    assert len(out.merges) == 1 and "area" in out.merges[0]["reason"]
    assert len(set(out.labels.tolist())) == 1
    # one cell alone: nothing to join
    out = merge_small_cells(V, F, V[:, 1], np.zeros(len(F), np.int64), np.zeros(len(F)), min_area_m2=2.0,
                            min_width_m=0.0)
    assert not out.merges and "no neighbouring cell" in out.kept_small[0]["reason"]
    with pytest.raises(InputError):
        merge_small_cells(V, F, V[:, 1], lab[:-1], np.zeros(len(F)), min_area_m2=0.1, min_width_m=0.0)


def test_face_gaussian_integral_is_the_angle_defect_of_a_closed_sphere():
    s = Surface(*P.sphere(1.0, 0.1))
    assert face_gaussian_integral(s).sum() == pytest.approx(4 * math.pi, rel=1e-9)
