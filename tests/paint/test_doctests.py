"""The runnable examples in the paint modules' docstrings stay true."""
import doctest
import importlib

import pytest

MODULES = ["spray_profiles", "spray_model", "raycast", "deposition", "uniform_spacing", "paint_target", "score",
           "edge_film"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    mod = importlib.import_module(f"autoseg_sim.paint.{name}")
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0
    assert result.failed == 0
