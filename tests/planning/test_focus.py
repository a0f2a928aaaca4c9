"""The car body (focus scene at 0.04 and at its default resolution 0.03): curvature limit, coverage bands and
holes, through the whole pipeline."""
import numpy as np
import pytest

from autoseg_sim.planning.linking import ClearanceChecker
from autoseg_sim.planning.plan import plan

RESOLUTIONS = (0.04, 0.03)


@pytest.fixture(scope="module", params=RESOLUTIONS, ids=lambda r: f"res{r}")
def focus_plan(request):
    from autoseg_sim.job import load_job
    from autoseg_sim.segmentation.pipeline import SegmentConfig, segment

    job = load_job("focus", resolution=request.param)
    sc, cfg = job.scene, job.config
    seg = segment(sc.surface, SegmentConfig({"geometric": cfg.geometric, "topological": cfg.topological}))
    r = plan(sc.surface, seg, cfg.plan, spray_config=cfg.spray, target_thickness_um=cfg.paint.target_thickness_um)
    return sc, r


@pytest.mark.slow
def test_focus_passes_within_the_limit_and_off_the_holes(focus_plan):
    sc, r = focus_plan
    limit = r.parameters["geodesic_curvature_limit_per_m"]
    assert limit == 0.5
    # the level-set passes; the passes added beyond free edges follow the edge off the surface
    long_passes = [p for p in r.passes if p.length_m >= r.parameters["min_pass_length_m"] and not p.edge]
    assert len(long_passes) > 100
    assert max(abs(p.mean_geodesic_curvature_per_m) for p in long_passes) <= limit
    # no pass enters a hole except where it paints past a free edge on purpose: every point of a
    # pass's own stretch on the surface, every chord within a sagitta of it; the extensions and the
    # passes beyond free edges stay within their planned distance of the surface
    ck = ClearanceChecker(sc.surface, 0.2)
    own, extra = [], []
    for p in r.passes:
        if p.edge:
            extra.append(p.points)
            continue
        s_ = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p.points, axis=0), axis=1))]
        e0, e1 = (p.extension_m if p.extension_m is not None else (0.0, 0.0))
        inside = (s_ >= e0 - 1e-9) & (s_ <= s_[-1] - e1 + 1e-9)
        own.append(p.points[inside])
        extra.append(p.points[~inside])
    P = np.concatenate(own)
    assert ck.distance(P).max() < 1e-5
    mid = np.concatenate([0.5 * (q[1:] + q[:-1]) for q in own if len(q) > 1])
    assert ck.distance(mid).max() < 3e-3
    along = r.parameters["free_edge_along_m"] or r.modifiers["free_edges"]["along_offsets_m"][1]
    bound = r.parameters["free_edge_cross_m"] + along  # an edge pass, extended
    assert ck.distance(np.concatenate(extra)).max() <= bound + 0.01
    # the cells tile the body
    st = r.segmentation.stage("path")
    assert sum(c.area_m2 for c in st.cells) == pytest.approx(sc.surface.area, rel=1e-6)


@pytest.mark.slow
def test_focus_band_coverage_overall(focus_plan):
    _, r = focus_plan
    A = np.array([c["area_m2"] for c in r.cells])
    cov = np.array([c["band_coverage"] for c in r.cells])
    assert (A * cov).sum() / A.sum() >= 0.99


@pytest.mark.slow
def test_focus_band_coverage_every_cell(focus_plan):
    """Issue 5: the half-spacing band of each cell's own passes covers >= 99 % of that cell, also the
    fork-shaped cells whose arms taper to a point and the slivers (coverage-driven fill passes)."""
    _, r = focus_plan
    assert all(c["passes"] > 0 for c in r.cells)
    worst = min(r.cells, key=lambda c: c["band_coverage"])
    assert worst["band_coverage"] >= 0.99, worst
