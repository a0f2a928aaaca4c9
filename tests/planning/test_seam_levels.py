"""Pass levels continued across seams (planning.seam_levels) and their use by the path stage."""
import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.offset_passes import PassExtractor, centred_levels
from autoseg_sim.planning.seam_levels import (PlannedPasses, border_tangents, isoline_seam_vertices,
                                              pinned_levels, seam_pins)

S = 0.0755


def test_pinned_levels_keep_the_pin_and_never_exceed_the_spacing():
    rng = np.random.default_rng(3)
    for _ in range(200):
        lo, w = rng.uniform(-1, 1), rng.uniform(0.05, 1.5)
        hi = lo + w
        pin = lo + rng.uniform(0.01, min(S, w))
        L = pinned_levels(lo, hi, S, lo_pin=pin)
        assert L[0] == pytest.approx(pin)
        assert np.all(np.diff(L) <= S * (1 + 1e-9))
        # the free side: its outermost band reaches it (half a spacing), no level outside the cell
        assert L[-1] + 0.5 * np.diff(L).max(initial=S) >= hi - 0.5 * S - 1e-9
        assert L[-1] <= max(hi - 0.5 * S, pin) + 1e-12
        # fewest levels: one fewer would need a spacing wider than S
        if len(L) > 2:
            assert (L[-1] - L[0]) / (len(L) - 2) > S
        H = pinned_levels(lo, hi, S, hi_pin=hi - (pin - lo))
        assert np.allclose(H, (lo + hi) - L[::-1])


def test_pinned_levels_both_sides_and_without_pins():
    L = pinned_levels(0.0, 1.0, S, lo_pin=0.05, hi_pin=0.93)
    assert L[0] == pytest.approx(0.05) and L[-1] == pytest.approx(0.93)
    assert np.allclose(np.diff(L), np.diff(L)[0]) and np.diff(L)[0] <= S
    assert np.array_equal(pinned_levels(0.0, 1.0, S), centred_levels(0.0, 1.0, S))
    with pytest.raises(InputError, match="spacing"):
        pinned_levels(0.0, 1.0, 0.0, lo_pin=0.1)


def _strip(y0: float, y1: float):
    V, F = plane(1.0, y1 - y0, edge_length=0.02)
    V = V + np.array([0.0, y0, 0.0])
    return Surface(V, F)


def _two_strips(levels, across: bool = False, group: int = 0):
    """Two strips side by side, seam at y = 0.3: the one above (the cell to plan), its distance from
    the seam, and the passes planned on the one below (group ``group``) at ``levels`` of y, or of x
    (passes crossing the seam) with ``across``."""
    below, above = _strip(0.0, 0.3), _strip(0.3, 0.6)
    planned = PlannedPasses()
    ex = PassExtractor(below, 0.015)
    planned.add([p.with_cell(0) for p in ex.passes(below.vertices[:, 0 if across else 1], levels)], group)
    return above, above.vertices[:, 1] - 0.3, planned


def _pins(above, d, planned, group=None):
    along, tan = isoline_seam_vertices(above.vertices, above.boundary_edges, d)
    return seam_pins(above.vertices, d, along, tan, planned, S, 0.02, group=group)


def _cover(above, planned, group=None):
    bv = np.unique(above.boundary_edges)
    t = border_tangents(above.vertices, above.boundary_edges)
    return planned.near_along(above.vertices[bv], t[bv], S, group=group)


def test_a_cell_continues_the_parallel_passes_of_its_neighbour_across_the_seam():
    # the first cell's outermost pass 1.2 cm from the seam: the second cell's first pass lies one
    # spacing from it, so 6.35 cm past the seam
    above, d, planned = _two_strips([0.288 - S, 0.288])
    along, _ = isoline_seam_vertices(above.vertices, above.boundary_edges, d)
    assert along[np.isclose(above.vertices[:, 1], 0.3)].all()
    lo_pin, hi_pin = _pins(above, d, planned)
    assert hi_pin is None
    assert lo_pin == pytest.approx(S - 0.012, abs=1e-9)


def test_parallel_neighbour_passes_near_the_border_cover_it():
    # the outermost pass 1.2 cm from the seam counts as covering the strip next to it; the next one
    # (8.7 cm away) does not
    above, _, planned = _two_strips([0.288 - S, 0.288])
    pts = _cover(above, planned)
    assert len(pts) > 10
    assert np.allclose(pts[:, 1], 0.288, atol=1e-6)


def test_only_passes_of_the_same_group_pin_and_cover():
    # the neighbour in another geometric cell: nothing pinned, nothing covering
    above, d, planned = _two_strips([0.288 - S, 0.288], group=1)
    assert _pins(above, d, planned, group=0) == (None, None)
    assert len(_cover(above, planned, group=0)) == 0
    assert _pins(above, d, planned, group=1)[0] == pytest.approx(S - 0.012, abs=1e-9)


def test_passes_crossing_the_seam_pin_nothing():
    above, d, planned = _two_strips(np.arange(0.04, 1.0, S), across=True)
    assert _pins(above, d, planned) == (None, None)
    # and they do not count as covering the strip next to the seam
    assert len(_cover(above, planned)) == 0


def test_nothing_planned_pins_nothing():
    above = _strip(0.3, 0.6)
    d = above.vertices[:, 1] - 0.3
    along, tan = isoline_seam_vertices(above.vertices, above.boundary_edges, d)
    assert seam_pins(above.vertices, d, along, tan, PlannedPasses(), S, 0.02) == (None, None)


def test_extruded_hole_seams_continue_the_passes():
    # the four cells around the turned window: every seam the passes run along is crossed at one
    # spacing (the gap between the outermost passes of two cells); with the option off the cells are
    # centred independently (gaps down to 1.7 cm)
    from autoseg_sim.planning.path_stage import PathDecomposer
    from autoseg_sim.scenes.registry import scene
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    sc = scene("extruded_hole", resolution=0.02)
    seg = segment(sc.surface, SegmentConfig.from_tables(sc.stage_config))

    def gaps(align: bool):
        dec = PathDecomposer(S, 0.5, align_seams=align).decompose(seg)
        # passes along x: their mean arc angle about the axis of the panel (x, centre at z = 0.2)
        arcs = {}
        for p in dec.passes:
            if p.fill or np.ptp(p.points[:, 0]) < 0.5:
                continue
            a = np.arctan2(p.points[:, 1], p.points[:, 2] - 0.2).mean()
            arcs.setdefault(p.cell, []).append(a)
        lines = sorted(a for v in arcs.values() for a in v)
        return np.diff(lines)

    g = gaps(True)
    g = g[g > 0.01]  # the two cells beside the window run at the same levels
    assert np.all(g <= S * 1.001) and g.min() > 0.8 * S
    g0 = gaps(False)
    assert (g0 < 0.8 * S).any()


@pytest.mark.slow
def test_extruded_hole_film_with_the_seams_aligned():
    # the ideal film of the four cells around the window: the seam band and the whole panel more
    # uniform with the passes continued across the seams (cv 0.022 -> 0.017 at the scene resolution)
    import autoseg_sim

    off = autoseg_sim.run("extruded_hole", robots=False).score
    on = autoseg_sim.run("extruded_hole", robots=False, config={"path": {"align_seams": True}}).score
    assert on["cv"] < off["cv"] - 0.003
    assert on["bands"]["seam"]["cv"] < off["bands"]["seam"]["cv"]
    assert on["in_spec_fraction"] >= 0.99 and on["coverage_fraction"] >= 0.999
