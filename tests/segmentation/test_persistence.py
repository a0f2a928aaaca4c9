"""Persistence pairs of a height on a mesh and their cancellation (noise is not topology)."""
import numpy as np
import pytest
import scipy.sparse as sp

from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation.persistence import local_extrema, persistence_pairs, simplify_height


def _elder_persistence(A, h):
    """Brute force (elder rule, by definition): for each local minimum m, the lowest level (in the
    (h, index) order) at which the sublevel component of m reaches a vertex lower than m."""
    n = len(h)
    order = np.lexsort((np.arange(n), h))
    rank = np.empty(n, int)
    rank[order] = np.arange(n)
    A = sp.csr_matrix(A)
    out = {}
    for m in range(n):
        nb = A.indices[A.indptr[m]:A.indptr[m + 1]]
        if np.any(rank[nb] < rank[m]):
            continue  # not a minimum
        for t in range(rank[m], n):
            keep = rank <= t
            sub = A[keep][:, keep]
            _, comp = sp.csgraph.connected_components(sub, directed=False)
            idx = np.flatnonzero(keep)
            cm = comp[np.searchsorted(idx, m)]
            members = idx[comp == cm]
            if np.any(rank[members] < rank[m]):
                out[m] = h[order[t]] - h[m]
                break
        else:
            out[m] = None  # essential
    return out


@pytest.mark.parametrize("seed", range(4))
def test_pairs_follow_the_elder_rule_on_random_heights(seed):
    s = Surface(*P.plane(1.0, 1.0, 0.2))
    rng = np.random.default_rng(seed)
    h = rng.normal(size=s.n_vertices)
    p = persistence_pairs(s.vertex_adjacency, h)
    want = _elder_persistence(s.vertex_adjacency, h)
    got = dict(zip(p.minima.tolist(), p.min_persistence.tolist()))
    assert set(got) | set(p.essential_minima.tolist()) == set(want)
    for m, per in want.items():
        if per is None:
            assert m in p.essential_minima
        else:
            assert got[m] == pytest.approx(per, abs=1e-12)
    # maxima are the minima of -h (ties the same way round)
    q = persistence_pairs(s.vertex_adjacency, -h)
    assert sorted(q.minima.tolist()) == sorted(p.maxima.tolist())


@pytest.mark.parametrize("seed", range(3))
def test_simplification_keeps_exactly_the_persistent_extrema_and_moves_values_less_than_tau(seed):
    s = Surface(*P.plane(1.0, 1.0, 0.05))
    rng = np.random.default_rng(seed)
    x, y = s.vertices[:, 0], s.vertices[:, 1]
    h = 0.3 * np.sin(2 * np.pi * x) * np.cos(2 * np.pi * y) + rng.normal(0, 0.01, s.n_vertices)
    tau = 0.05
    p = persistence_pairs(s.vertex_adjacency, h)
    g, rep = simplify_height(s.vertex_adjacency, h, tau)
    assert rep.converged and rep.cancelled_minima + rep.cancelled_maxima > 10
    A = sp.csr_matrix(s.vertex_adjacency)
    is_min, is_max = local_extrema(A.indptr, A.indices, g)
    keep_min = set(p.essential_minima.tolist()) | set(p.minima[p.min_persistence >= tau].tolist())
    keep_max = set(p.essential_maxima.tolist()) | set(p.maxima[p.max_persistence >= tau].tolist())
    assert set(np.flatnonzero(is_min).tolist()) == keep_min
    assert set(np.flatnonzero(is_max).tolist()) == keep_max
    assert np.abs(g - h).max() < tau
    assert rep.max_cancelled_persistence < tau
    # the persistent structure of the sine is kept: its 2 x 2 lobes each keep one extremum inside
    assert len(keep_max) >= 2 and len(keep_min) >= 2
    g0, rep0 = simplify_height(s.vertex_adjacency, h, 0.0)
    assert np.array_equal(g0, h) and rep0.cancelled_minima == 0


def test_an_inside_extremum_a_hair_above_the_boundary_is_cancelled():
    """A linear height on a plate, one inside vertex lifted 1 mm above the top edge: with the
    boundary given the lift is noise (the top of the plate is its maximum); without it the lifted
    vertex is the essential maximum and stays."""
    s = Surface(*P.plane(1.0, 1.0, 0.1))
    h = s.vertices[:, 1].copy()
    b = np.asarray(s.boundary_vertices)
    inside_top = np.flatnonzero(~b)[np.argmax(h[~b])]
    h[inside_top] = h.max() + 0.001
    g, rep = simplify_height(s.vertex_adjacency, h, 0.01)
    A = sp.csr_matrix(s.vertex_adjacency)
    assert local_extrema(A.indptr, A.indices, g)[1][inside_top]  # kept without the boundary
    g, rep = simplify_height(s.vertex_adjacency, h, 0.01, boundary=b)
    is_min, is_max = local_extrema(A.indptr, A.indices, g)
    assert rep.converged and not is_max[inside_top] and np.all(b[is_max | is_min])
    assert np.abs(g - h).max() < 0.01 + 1e-6


def test_bad_input():
    s = Surface(*P.plane(1.0, 1.0, 0.5))
    with pytest.raises(InputError, match="threshold"):
        simplify_height(s.vertex_adjacency, s.vertices[:, 0], -1.0)
    with pytest.raises(InputError, match="NaN"):
        persistence_pairs(s.vertex_adjacency, np.full(s.n_vertices, np.nan))
    with pytest.raises(InputError, match="shape"):
        persistence_pairs(s.vertex_adjacency, np.zeros(s.n_vertices + 1))
