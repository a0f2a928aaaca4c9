"""Area shares across a seam: two flat cells meeting at a seam, passes perpendicular, film in spec."""
import numpy as np
import pytest

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import deposit
from autoseg_sim.planning.plan import PlanConfig, plan
from autoseg_sim.segmentation.result import Segmentation, StageResult


def _two_cells(x0: float, perpendicular: bool):
    """A 1.0 x 0.6 m plane cut at x = x0 into two vertex-disjoint cells; cell 0's passes run along y
    (parallel to the seam), cell 1's along x (ending on it) when ``perpendicular``."""
    V, F = plane(1.0, 0.6, edge_length=0.015)
    s = Surface(V, F)
    left = s.face_centroids[:, 0] < x0
    parts = [s.submesh(left), s.submesh(~left)]
    Vs = np.concatenate([q.surface.vertices for q in parts])
    off = parts[0].surface.n_vertices
    cut = Surface(Vs, np.concatenate([parts[0].surface.faces, parts[1].surface.faces + off]))
    labels = np.r_[np.zeros(parts[0].surface.n_faces, np.int64), np.ones(parts[1].surface.n_faces, np.int64)]
    parent = np.r_[parts[0].face_index, parts[1].face_index]
    h = Vs[:, 0].copy()
    if perpendicular:
        h[off:] = Vs[off:, 1]
    st = StageResult.from_labels("topological", cut, labels, parent, vertex_fields={"height": h},
                                 cell_info=[{}, {}], cuts_surface=True)
    return s, Segmentation(s, (st,), {})


@pytest.mark.slow
@pytest.mark.parametrize("x0, perpendicular", [(0.5, True), (0.53, True), (0.53, False)])
def test_the_seam_band_is_in_spec(x0, perpendicular):
    s, seg = _two_cells(x0, perpendicular)
    r = plan(s, seg, PlanConfig())
    assert r.modifiers["area_speeds"]["joint"]
    t = deposit(s, r.trajectory, occlusion=False).thickness_um[s.faces].mean(axis=1) / 40.0
    C = s.face_centroids
    d_free = np.minimum.reduce([C[:, 0], 1.0 - C[:, 0], C[:, 1], 0.6 - C[:, 1]])
    seam = (np.abs(C[:, 0] - x0) < 0.03) & (d_free > 0.15)
    assert seam.sum() > 100
    assert np.all(np.abs(t[seam] - 1.0) <= 0.1), (t[seam].min(), t[seam].max())


def test_joint_shares_split_the_strip_between_two_cells_by_distance():
    """Outer passes 1 cm and 6 cm from a seam: across the seam they split the 7 cm between them at
    its middle (8.5 cm each with the half spacing behind them: both 1.18 x faster), where each cell
    alone gives the near one 6 cm (1.67 x) and the far one 11 cm (1 x: it lays too little)."""
    from autoseg_sim.planning.offset_passes import PassExtractor
    from autoseg_sim.planning.pass_modifiers import PassContext
    from autoseg_sim.planning.pass_modifiers.area_speeds import AreaSpeeds

    s = Surface(*plane(1.0, 1.0, edge_length=0.01))
    lab = (s.face_centroids[:, 1] > 0.5).astype(np.int64)               # seam at y = 0.5
    levels = {0: [0.09, 0.19, 0.29, 0.39, 0.49], 1: [0.56, 0.66, 0.76, 0.86, 0.96]}
    ps = []
    for c, lv in levels.items():
        sub = s.submesh(lab == c).surface
        ps += [p.with_cell(c) for p in PassExtractor(sub, 0.02).passes(sub.vertices[:, 1], lv)]
    joint = AreaSpeeds(spacing_m=0.1, max_factor=3.0, joint=True).modify(ps, PassContext(s, s, lab, {}))
    f = {round(p.level_m, 2): p.speed_factor for p in joint}
    assert f[0.49] == pytest.approx(0.1 / 0.085, rel=0.03) and f[0.56] == pytest.approx(0.1 / 0.085, rel=0.03)
    assert f[0.29] == pytest.approx(1.0) and f[0.76] == pytest.approx(1.0)
    alone = AreaSpeeds(spacing_m=0.1, max_factor=3.0).modify(ps, PassContext(s, s, lab, {}))
    g = {round(p.level_m, 2): p.speed_factor for p in alone}
    assert g[0.49] == pytest.approx(0.1 / 0.06, rel=0.03) and g[0.56] == pytest.approx(1.0)
