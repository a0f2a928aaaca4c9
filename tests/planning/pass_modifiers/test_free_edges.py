"""Free edges: a flat plate under a random rigid motion is painted in spec up to its edges."""
import numpy as np
import pytest

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.deposition import deposit
from autoseg_sim.planning.path_stage import single_cell_segmentation
from autoseg_sim.planning.plan import PlanConfig, plan

W, H = 0.9, 0.6
TARGET = 40.0  # um, FilmTarget's default, which plan() lays by default


@pytest.fixture(scope="module")
def plate(rigid_motion):
    V, F = plane(W, H, edge_length=0.02)
    s = Surface(V, F).transformed(rigid_motion(11))
    seg = single_cell_segmentation(s, height=V[:, 1])          # passes along the long side
    C = Surface(V, F).face_centroids                             # local frame of the plate
    return s, seg, C


def _film(s, seg, path_config):
    r = plan(s, seg, PlanConfig(), path_config=path_config)
    d = deposit(s, r.trajectory, occlusion=False)
    return r, d.thickness_um[s.faces].mean(axis=1) / TARGET, d


@pytest.mark.slow
def test_the_film_within_1cm_of_every_edge_is_in_spec_only_with_the_edge_treatment(plate):
    s, seg, C = plate
    dx = np.minimum(C[:, 0], W - C[:, 0])        # distance from the short edges (the passes cross them)
    dy = np.minimum(C[:, 1], H - C[:, 1])        # from the long edges (the passes run along them)
    crossing = (dx < 0.01) & (dy > 0.15)
    along = (dy < 0.01) & (dx > 0.15)
    r, t, d = _film(s, seg, None)
    for band in (crossing, along):
        assert band.sum() > 10
        assert np.all(np.abs(t[band] - 1.0) <= 0.1), (t[band].min(), t[band].max())
    interior = (dx > 0.2) & (dy > 0.2)
    assert np.all(np.abs(t[interior] - 1.0) <= 0.05)
    fe = r.modifiers["free_edges"]
    assert fe["edge_passes"] == 2 and fe["ends_extended"] == 2 * len([p for p in r.passes if not p.edge])
    assert fe["free_edge_length_m"] == pytest.approx(2 * (W + H), rel=1e-6)
    # the paint added past the edges (as area at the target film) bounds what the transfer efficiency
    # loses more; most of it is lost (the rest lands on the strip next to the edge)
    lost = (1.0 - d.transfer_efficiency) * d.solids_volume_m3 / (TARGET * 1e-6)
    r0, t0, d0 = _film(s, seg, {"free_edges": False})
    lost0 = (1.0 - d0.transfer_efficiency) * d0.solids_volume_m3 / (TARGET * 1e-6)
    assert 0.5 * fe["added_paint_m2"] <= lost - lost0 <= fe["added_paint_m2"]
    # without it the edges get about half the film
    for band in (crossing, along):
        assert t0[band].mean() < 0.75


@pytest.mark.parametrize("delta", [0.003, 0.02, 0.0377])
def test_the_pass_along_an_edge_lies_as_far_past_it_as_the_placement_says(delta):
    """Passes along the long side of a plate, the outermost ``delta`` inside the edge y = 0: the pass
    added past that edge lies at along_table's offset for that distance (4.75 cm for a pass on the edge,
    3 cm half a spacing inside), with its flows."""
    from autoseg_sim.paint.spray_profiles import SprayConfig
    from autoseg_sim.planning.offset_passes import PassExtractor
    from autoseg_sim.planning.pass_modifiers import PassContext
    from autoseg_sim.planning.pass_modifiers.free_edges import FreeEdgeExtension, along_table

    s = Surface(*plane(0.6, 0.4, edge_length=0.02))
    spacing = 0.0755
    levels = delta + spacing * np.arange(4)
    ps = [p.with_cell(0) for p in PassExtractor(s, 0.015).passes(s.vertices[:, 1], levels)]
    ctx = PassContext(s, s, np.zeros(s.n_faces, np.int64), {"sample_step_m": 0.015}, SprayConfig())
    out = FreeEdgeExtension(spacing_m=spacing, step_m=0.015).modify(ps, ctx)
    edge = [p for p in out if p.edge and p.points[:, 1].mean() < 0]
    assert len(edge) == 1
    deltas, offsets, flows, _ = along_table(SprayConfig(), spacing, None, 0.09)
    mid = np.abs(edge[0].points[:, 0] - 0.3) < 0.2
    assert -edge[0].points[mid, 1].mean() == pytest.approx(np.interp(delta, deltas, offsets), abs=2e-3)
    assert np.median(edge[0].flow[mid]) == pytest.approx(np.interp(delta, deltas, flows[:, 0]), abs=0.02)
    assert ctx.report["free_edges"]["along_offsets_m"] == [offsets.min(), offsets.max()]
