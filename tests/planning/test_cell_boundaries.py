"""cell_boundaries: free edges, seams and open borders of cells, also where the two sides do not match."""
import numpy as np
import pytest

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.cell_boundaries import FREE, OPEN, SEAM, cell_boundaries


def _two_parts(edge_b: float):
    """Two 0.5 x 0.5 m squares side by side at x = 0.5, meshed apart (edge lengths 0.05 and
    ``edge_b``): an export whose parts meet without sharing edges."""
    Va, Fa = plane(0.5, 0.5, edge_length=0.05)
    Vb, Fb = plane(0.5, 0.5, edge_length=edge_b)
    Vb = Vb + [0.5, 0.0, 0.0]
    s = Surface(np.concatenate([Va, Vb]), np.concatenate([Fa, Fb + len(Va)]))
    labels = np.r_[np.zeros(len(Fa), np.int64), np.ones(len(Fb), np.int64)]
    return s, labels


@pytest.mark.parametrize("edge_b", [0.05, 0.033])
def test_parts_meeting_without_shared_edges_are_seams_not_free_edges(edge_b):
    s, labels = _two_parts(edge_b)
    b = cell_boundaries(s, labels, step_m=0.01)
    L = {k: float(b.length_m[b.kind == k].sum()) for k in (FREE, SEAM, OPEN)}
    assert L[FREE] == pytest.approx(3.0, rel=1e-6)            # the outer border of the 1.0 x 0.5 m union
    assert L[SEAM] == pytest.approx(1.0, rel=1e-6)            # 0.5 m, once from each side
    i = np.flatnonzero((b.kind == SEAM) & (b.cell == 0))
    assert np.allclose(b.conormal[i], [1.0, 0.0, 0.0]) and set(b.neighbour[i].tolist()) == {1}
    # without the probe the unmatched side is taken for a free edge
    if edge_b != 0.05:
        nb = cell_boundaries(s, labels, step_m=0.01, probe_m=None)
        assert float(nb.length_m[nb.kind == FREE].sum()) == pytest.approx(4.0, rel=1e-6)


def test_a_border_to_a_cell_without_passes_is_open_and_one_part_is_no_border():
    s, labels = _two_parts(0.033)
    b = cell_boundaries(s, labels, painted_cells=[0], step_m=0.01)
    assert float(b.length_m[b.kind == OPEN].sum()) == pytest.approx(0.5, rel=1e-6)
    one = cell_boundaries(s, np.zeros(s.n_faces, np.int64), step_m=0.01)   # both parts one cell
    assert set(one.kind.tolist()) == {FREE}
    assert float(one.length_m.sum()) == pytest.approx(3.0, rel=1e-6)
