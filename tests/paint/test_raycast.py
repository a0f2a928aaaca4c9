"""Occlusion queries against a surface (Open3D) on analytic cases."""
import numpy as np

from autoseg_sim.geometry.primitives import plane, torus
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.raycast import RayCaster


def _plate():
    V, F = plane(1.0, 1.0, edge_length=0.1)
    return Surface(V - [0.5, 0.5, 0.0], F)  # z = 0, |x|, |y| <= 0.5


def test_segments_through_a_plate_are_blocked_and_others_not():
    rc = RayCaster(_plate())
    rng = np.random.default_rng(7)
    k = 2000
    starts = np.c_[rng.uniform(-0.4, 0.4, (k, 2)), rng.uniform(0.05, 0.5, k)]
    ends = np.c_[rng.uniform(-0.4, 0.4, (k, 2)), rng.uniform(-0.5, 0.5, k)]
    crosses = ends[:, 2] < -1e-3  # from above the plate to below it, both ends over it
    clear = ends[:, 2] > 1e-3
    got = rc.segment_blocked(starts, ends)
    assert np.all(got[crosses]) and not np.any(got[clear])
    # a segment ending on the plate is not hidden by the plate itself (the end gap)
    on = ends.copy()
    on[:, 2] = 0.0
    assert not np.any(rc.segment_blocked(starts, on))


def test_indexed_pairs_equal_gathered_segments():
    V, F = torus(0.4, 0.15, 0.05)
    s = Surface(V, F)
    rc = RayCaster(s)
    rng = np.random.default_rng(11)
    bells = rng.normal(scale=0.6, size=(40, 3))
    si = rng.integers(0, len(bells), 5000)
    vi = rng.integers(0, len(V), 5000)
    a = rc.segment_blocked(bells[si], V[vi], 1e-4)
    b = rc.pairs_blocked(bells, V, si, vi, 1e-4)
    assert 0 < a.sum() < len(a)
    assert np.array_equal(a, b)
    assert rc.rays_cast == 10_000
    assert rc.pairs_blocked(bells, V, si[:0], vi[:0]).shape == (0,)
