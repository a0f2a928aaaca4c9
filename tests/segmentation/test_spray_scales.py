"""The spray's scales behind the segmentation's thresholds, and [spray] in the segmentation fingerprint."""
import dataclasses
import math

import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.paint.uniform_spacing import uniform_spacing
from autoseg_sim.segmentation.spray_scales import spray_scales


def test_scales_are_the_footprint_and_the_uniform_spacing():
    sc = spray_scales(SprayConfig())
    assert sc.footprint_m2 == pytest.approx(math.pi * SprayConfig().pattern_radius_m ** 2)
    assert sc.spacing_m == pytest.approx(uniform_spacing(SprayConfig(), 40.0).spacing_m, rel=1e-12)
    wide = dataclasses.replace(SprayConfig(), pattern_radius_m=0.3)
    sw = spray_scales(wide)
    assert sw.footprint_m2 == pytest.approx(4 * sc.footprint_m2) and sw.spacing_m > 1.5 * sc.spacing_m
    assert spray_scales(None).source == "[spray] defaults" and sc.to_dict()["footprint_m2"] == sc.footprint_m2
    with pytest.raises(InputError):
        spray_scales({"pattern_radius_m": 0.1})


def test_stage_thresholds_follow_the_spray_and_spray_is_in_the_fingerprint():
    from autoseg_sim.job import load_job
    from autoseg_sim.segmentation.geometric import GeometricStage
    from autoseg_sim.segmentation.topological import TopologicalStage
    from autoseg_sim.workflow import segmentation_fingerprint

    wide = dataclasses.replace(SprayConfig(), pattern_radius_m=0.3)
    assert GeometricStage(spray=wide).min_cell_area_m2[0] == pytest.approx(math.pi * 0.09)
    r = TopologicalStage(spray=wide).resolved()
    assert r["min_cell_width_m_used"] == pytest.approx(spray_scales(wide).spacing_m)
    assert r["prune_height_m_used"] == pytest.approx(0.5 * spray_scales(wide).spacing_m)
    a = load_job("sphere_cap", resolution=0.1)
    b = load_job("sphere_cap", resolution=0.1, config_path={"spray": {"pattern_radius_m": 0.3}})
    assert segmentation_fingerprint(a, ["geometric"]) != segmentation_fingerprint(b, ["geometric"])
