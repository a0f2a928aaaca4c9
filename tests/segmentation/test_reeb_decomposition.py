import numpy as np
import pytest

from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.segmentation.critical_points import critical_points, higher_than
from autoseg_sim.segmentation.reeb_decomposition import (check_cells, cluster_levels, reeb_decomposition,
                                                         snap_to_levels)
from level_set_check import level_set_curves


def level_set_components(V, F, h, t):
    return len(level_set_curves(V, F, h, t))


def assert_cells_monotone(V, F, h, labels, samples=15, seed=0, margin=1e-7):
    rng = np.random.default_rng(seed)
    for c in np.unique(labels):
        Fc = F[labels == c]
        used = np.unique(Fc)
        lo, hi = h[used].min(), h[used].max()
        if hi - lo <= 2 * margin:
            continue
        for t in rng.uniform(lo + margin, hi - margin, samples):
            if np.any(h[used] == t):
                continue
            assert level_set_components(V, Fc, h, t) == 1, f"cell {c}: level {t} is not one curve"


def square_with_hole(el=0.05, jitter=0.0):
    V, F = P.plane(1.0, 1.0, el, jitter=jitter, seed=8)
    keep = np.abs(V[F][:, :, :2] - 0.5).max(axis=(1, 2)) > 0.2 + 1e-9
    return V, F[keep]


def test_cluster_levels_and_snapping_keep_the_vertex_order():
    lv, r = cluster_levels([0.0, 1e-4, 2e-4, 0.3, 0.7, 0.7000001], 2e-4)
    assert len(lv) == 3 and np.all(np.diff(lv) > 2 * 2e-4)
    assert lv[0] == pytest.approx(1e-4) and r[0] == pytest.approx(1e-4)
    rng = np.random.default_rng(1)
    h = rng.uniform(0, 1, 3000)
    crit = rng.choice(h, 40)
    crit = np.concatenate([crit, crit + rng.uniform(-1e-3, 1e-3, 40)])
    lv, r = cluster_levels(crit, 1e-3)
    hs = snap_to_levels(h, lv, r)
    assert np.all(np.isin(crit, crit))  # sanity
    snapped = hs != h
    # every critical value is on a level after snapping
    assert np.all(np.isin(snap_to_levels(crit, lv, r), lv))
    # the order between a snapped and an unsnapped vertex never changes
    i = rng.integers(0, len(h), 20000)
    j = rng.integers(0, len(h), 20000)
    mixed = snapped[i] != snapped[j]
    assert mixed.sum() > 100
    assert np.all(np.sign(h[i] - h[j])[mixed] == np.sign(hs[i] - hs[j])[mixed])


def square_with_extra_levels(jitter=0.0):
    """The square with a hole, ``h = y + 0.1 x``, and its critical levels plus 17 levels that
    bound no cell."""
    V, F = square_with_hole(jitter=jitter)
    h = V[:, 1] + 0.1 * V[:, 0]
    cp = critical_points(Surface(V, F), h)
    return V, F, h, np.concatenate([cp.levels, np.linspace(0.05, 1.0, 17)])


def test_square_with_hole_gives_four_monotone_disks():
    V, F = square_with_hole()
    h = V[:, 1] + 0.1 * V[:, 0]
    cp = critical_points(Surface(V, F), h)
    d = reeb_decomposition(V, F, h, cp.levels)
    assert d.n_cells == 4 and d.checks.ok.all()
    assert np.all(d.checks.euler == 1) and np.all(d.checks.loops == 1)
    assert_cells_monotone(d.cut.vertices, d.cut.faces, d.cut.values, d.labels)
    # the cells partition the square minus the hole
    a = Surface(d.cut.vertices, d.cut.faces).face_areas
    assert a.sum() == pytest.approx(Surface(V, F).area, rel=1e-12)
    # the sum of cell heights equals half the boundary variation (hole: 0.44 tall along h)
    assert d.checks.height.sum() == pytest.approx(1.1 + 0.44, rel=1e-9)


def test_extra_cut_levels_are_merged_away():
    V, F, h, extra = square_with_extra_levels()
    d = reeb_decomposition(V, F, h, extra)
    assert d.n_cells == 4 and d.checks.ok.all() and d.n_pieces > 20


def test_missing_a_critical_level_is_caught_by_the_checks():
    V, F = square_with_hole()
    h = V[:, 1] + 0.1 * V[:, 0]
    cp = critical_points(Surface(V, F), h)
    split = np.min(h[cp.vertex[cp.kind == "boundary_saddle"]])
    d = reeb_decomposition(V, F, h, cp.levels[cp.levels != split])  # forget the bottom of the hole
    assert not d.checks.ok.all()
    assert any("not a disk" in p or "not monotone" in p for p in d.checks.problems())


def test_check_cells_rejects_annulus_and_u_shape():
    V, F = square_with_hole()
    h = V[:, 1]
    chk = check_cells(V, F, h, np.zeros(len(F), int))
    assert not chk.disk[0] and chk.loops[0] == 2 and chk.euler[0] == 0
    # a U shape (the square minus its upper middle) is a disk but its high level sets are two curves
    V2, F2 = P.plane(1.0, 1.0, 0.05, jitter=0.2, seed=2)
    c = V2[F2].mean(axis=1)
    keep = ~((np.abs(c[:, 0] - 0.5) < 0.2) & (c[:, 1] > 0.4))
    chk = check_cells(V2, F2[keep], V2[:, 1], np.zeros(int(keep.sum()), int))
    assert chk.disk[0] and not chk.monotone[0]


def test_staircase_boundary_is_pruned_to_one_cell():
    # a disk made of whole grid faces: its boundary is a staircase along mesh edges
    V, F = P.plane(1.0, 1.0, 0.04, jitter=0.3, seed=6)
    c = V[F].mean(axis=1)
    F = F[np.linalg.norm(c[:, :2] - 0.5, axis=1) < 0.4]
    h = V @ np.array([0.3, 1.0, 0.0])
    cp = critical_points(Surface(V, F), h)
    exact = reeb_decomposition(V, F, h, cp.levels)
    assert exact.n_cells > 5 and exact.checks.ok.all()  # every stair is a Reeb-graph arc
    pruned = reeb_decomposition(V, F, h, cp.levels, prune_height=0.1)
    assert pruned.n_cells == 1 and pruned.checks.ok.all()
    # each level set is one long curve across the disk; anything else is a stub inside a pruned
    # stair, shorter than the prune height
    hv = pruned.cut.values
    used = np.unique(pruned.cut.faces)
    lo, hi = hv[used].min(), hv[used].max()
    for t in np.linspace(lo, hi, 23)[1:-1] + 1.234e-5:
        curves = level_set_curves(pruned.cut.vertices, pruned.cut.faces, hv, t)
        assert np.all(curves[1:] < 0.1)
        if lo + 0.2 < t < hi - 0.2:
            assert curves[0] > 0.3


def test_higher_than_is_a_strict_total_order():
    h = np.array([0.0, 1.0, 1.0, 0.5])
    w = np.array([1, 2, 2, 0])
    v = np.array([2, 1, 2, 3])
    assert higher_than(h, w, v).tolist() == [False, True, False, False]


def test_coarsened_cut_keeps_the_cells_with_only_their_boundary_levels():
    V, F, h, extra = square_with_extra_levels(jitter=0.2)
    fine = reeb_decomposition(V, F, h, extra, coarsen=False)
    d = reeb_decomposition(V, F, h, extra, coarsen=True)
    assert d.n_cells == fine.n_cells and d.n_cells >= 4 and d.checks.ok.all()
    assert len(d.cut.faces) < 0.8 * len(fine.cut.faces)
    assert len(d.cut.levels) < len(fine.cut.levels)
    # the same cells: equal areas and boundary lengths, same parent faces
    a_f = np.bincount(fine.labels, Surface(fine.cut.vertices, fine.cut.faces).face_areas)
    a_c = np.bincount(d.labels, Surface(d.cut.vertices, d.cut.faces).face_areas)
    assert np.allclose(a_c, a_f, rtol=1e-12)
    for c in range(d.n_cells):
        pf = np.unique(fine.cut.parent_face[fine.labels == c])
        pc = np.unique(d.cut.parent_face[d.labels == c])
        assert np.array_equal(pf, pc)

    def boundary_length(dec):
        S = Surface(dec.split_vertices, dec.split_faces)
        E = S.edges[S.edge_faces[:, 1] < 0]
        return np.linalg.norm(S.vertices[E[:, 0]] - S.vertices[E[:, 1]], axis=1).sum()

    assert boundary_length(d) == pytest.approx(boundary_length(fine), rel=1e-12)
    assert_cells_monotone(d.cut.vertices, d.cut.faces, d.cut.values, d.labels)
    # every kept level carries a boundary between two cells
    from autoseg_sim.segmentation.reeb_decomposition import boundary_levels
    assert boundary_levels(Surface(d.cut.vertices, d.cut.faces), d.cut, d.labels).all()


def test_coarsening_falls_back_to_the_full_cut_when_cells_do_not_transfer():
    from autoseg_sim.segmentation.reeb_decomposition import coarsen_cut, coarsened

    V, F, h, extra = square_with_extra_levels()
    fine = reeb_decomposition(V, F, h, extra)
    assert coarsen_cut(V, F, h, fine.cut, fine.labels, fine.pieces) is not None
    # labels that change between two faces of one strip (one input face, between two consecutive
    # levels, triangulated into several faces) cannot be carried over
    key = fine.cut.parent_face * (len(fine.cut.levels) + 1) + fine.cut.band
    shared = np.flatnonzero(np.bincount(key) >= 2)[0]
    face = np.flatnonzero(key == shared)[0]
    bad = fine.labels.copy()
    bad[face] = (bad[face] + 1) % fine.n_cells
    assert coarsen_cut(V, F, h, fine.cut, bad, fine.pieces) is None
    # a decomposition cut only along its cell boundaries is returned as it is
    once = coarsened(V, F, fine)
    assert once is not fine and coarsened(V, F, once) is once
