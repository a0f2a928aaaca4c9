"""The simplification thresholds keep a feature the spray cannot resolve from becoming a cell (issue #19).

A cuboid corner (``scenes.cuboid_corner``, 0.5 m facets at 1 cm edges: 18.8k faces) with a bump 2 cm
high and 10 cm across in the middle of its top facet (``primitives.bump``, cosine-squared).  A bell
with a 15 cm pattern radius paints across such a bump as across the flat facet, so it is no cell of
its own at the default thresholds; with every simplification threshold at zero it is one, which shows
that it is the thresholds, not the construction of the test, that keep it in the facet.

*Its own cell*: the share of the bump's footprint (the faces whose centroid lies within 5 cm of its
axis) that lies in cells having more than half of their own area in the footprint.  Measured when
this was written: 0 at the defaults, 0.63 (46 cells, the bump's curvature basin split by the mesh's
discrete minima) with the thresholds at zero, 0 for the same corner without the bump with the
thresholds at zero.  With 1.25 cm edges the share at zero thresholds is 0.49, at 8 mm 0.71: the
finer the mesh, the more of the bump's ring of least curvature (analytic RMS curvature: 39.5 1/m at
the top, 13.3 1/m at a radius of 3 cm, 28 1/m at the concave rim) it resolves as minima of the
watershed.

Checked on the *final* cells of ``segment()`` (the topological stage): they are what the path
stage lays passes in, so what a painter would paint separately; a bump the geometric stage
isolated could still be merged by the topological stage's small-cell step and the other way round
(the topological stage could cut a cell of its own from the bump's critical points).
"""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.scenes.cuboid_corner import cuboid_corner
from autoseg_sim.segmentation.pipeline import segment

SIZE_M = 0.5
EDGE_M = 0.01
BUMP_HEIGHT_M = 0.02
BUMP_DIAMETER_M = 0.10
TOP_Z_M = 1.5
CENTRE = np.array([-SIZE_M / 2, -SIZE_M / 2, TOP_Z_M])  # the middle of the top facet, 20 cm from its fillets

#: Every simplification threshold of the segmentation (docs/configuration.md), at zero:
#: [geometric] smoothing of the curvature (with it at its 3 cm default and the rest at zero the bump's
#: curvature is smoothed into one peak with no basin: no geometric cell lies on the bump, and the
#: final share below falls from 0.63 to 0.44, measured), the watershed's expansion and merge
#: tolerances and the smallest cell area (which the topological stage uses too);
#: [topological] the persistence / Reeb-branch prune height (both of its terms), the smallest cell
#: width and the tolerance that cuts close critical levels as one.
ZERO = {
    "geometric": {"smoothing_length_m": 0.0, "expansion_tolerance": 0.0, "merge_tolerance": 0.0,
                  "min_cell_area_m2": 0.0},
    "topological": {"prune_height_m": 0.0, "prune_edge_lengths": 0.0, "min_cell_width_m": 0.0,
                    "level_tolerance_m": 0.0},
}


def _corner(bump_height_m: float) -> Surface:
    V, F, _ = cuboid_corner(edge_length=EDGE_M, size=SIZE_M, height=TOP_Z_M)
    return Surface(P.bump(V, CENTRE, [0.0, 0.0, 1.0], bump_height_m, BUMP_DIAMETER_M), F)


def _in_footprint(S: Surface) -> np.ndarray:
    c = S.vertices[S.faces].mean(axis=1)
    return (np.hypot(c[:, 0] - CENTRE[0], c[:, 1] - CENTRE[1]) < BUMP_DIAMETER_M / 2) & (c[:, 2] > TOP_Z_M - 1e-6)


def bump_cell_share(stage) -> float:
    """Share of the bump's footprint area in cells of ``stage`` with more than half their area in it."""
    S = stage.surface
    inside = _in_footprint(S)
    area = np.bincount(stage.face_labels, weights=S.face_areas)
    on_bump = np.bincount(stage.face_labels, weights=S.face_areas * inside, minlength=len(area))
    own = on_bump > 0.5 * area
    return float(on_bump[own].sum() / on_bump.sum())


@pytest.fixture(scope="module")
def bumped():
    return _corner(BUMP_HEIGHT_M)


def test_the_bump_is_built_as_asked(bumped):
    z = bumped.vertices[:, 2]
    raised = z > TOP_Z_M + 1e-9
    r = np.hypot(*(bumped.vertices[raised, :2] - CENTRE[:2]).T)
    assert np.allclose(z[raised] - TOP_Z_M, BUMP_HEIGHT_M * np.cos(np.pi * r / BUMP_DIAMETER_M) ** 2, atol=1e-12)
    assert z.max() > TOP_Z_M + 0.95 * BUMP_HEIGHT_M  # a vertex near the top
    assert r.max() < BUMP_DIAMETER_M / 2 and r.max() > BUMP_DIAMETER_M / 2 - 2 * EDGE_M
    assert _in_footprint(bumped).sum() > 150  # resolved: about 10 edges across


def test_the_bump_is_not_its_own_cell_at_the_default_thresholds(bumped):
    final = segment(bumped).final
    assert final.name == "topological"
    assert bump_cell_share(final) == 0.0
    # the cells are those of the plain corner, one per facet, and the bump lies in one of them
    assert final.n_cells == 3
    inside = _in_footprint(final.surface)
    assert len(set(final.face_labels[inside].tolist())) == 1


def test_the_bump_is_its_own_cell_with_every_simplification_threshold_at_zero(bumped):
    seg = segment(bumped, ZERO)
    geo, final = seg.stage("geometric"), seg.final
    # the zeros reached the stages
    assert geo.parameters["min_cell_area_m2_used"] == 0.0 and geo.parameters["smoothing_steps_used"] == 0
    assert final.parameters["min_cell_area_m2_used"] == 0.0
    assert final.parameters["prune_height_m_used"] == 0.0 and final.parameters["min_cell_width_m_used"] == 0.0
    assert bump_cell_share(final) >= 0.5
    # ... because of the bump: without it the same thresholds put no cell on its footprint
    assert bump_cell_share(segment(_corner(0.0), ZERO).final) == 0.0
