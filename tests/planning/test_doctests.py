"""The runnable examples in the planning modules' docstrings stay true."""
import doctest
import importlib

import pytest

MODULES = ["isolines", "geodesic_curvature", "geodesic_distance", "start_curve", "offset_passes", "path_stage",
           "tool_poses", "linking", "raster", "plan", "path_config", "cell_boundaries", "closest_points",
           "target_pieces", "pass_modifiers.free_edges", "pass_modifiers.area_speeds"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(f"autoseg_sim.planning.{name}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0
