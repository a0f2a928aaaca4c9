"""Every module's docstring examples run (``doctest``), so the examples in the documentation work."""
from __future__ import annotations

import doctest
import importlib
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "autoseg_sim"
MODULES = sorted(
    ".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__")
    for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts and p.name != "__main__.py"
)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in finder.find(module, name, module=module):
        runner.run(test, out=lambda s: None)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} docstring examples of {name} fail " \
                               f"(run: python -m pytest --doctest-modules {PACKAGE.name}/{name.split('.', 1)[-1].replace('.', '/')}.py)"


def test_the_main_modules_have_examples():
    """The kernels a user calls first document themselves with examples."""
    with_examples = set()
    for name in MODULES:
        module = importlib.import_module(name)
        if any(t.examples for t in doctest.DocTestFinder().find(module, name, module=module)):
            with_examples.add(name)
    for name in ("autoseg_sim.geometry.curvature", "autoseg_sim.geometry.load", "autoseg_sim.run_config",
                 "autoseg_sim.geometry.vertex_measures", "autoseg_sim.geometry.soa"):
        assert name in with_examples, name


def test_docstrings_cite_sources_a_reader_has():
    """Facts carry their source in the docstring; the team's private notes file is not one."""
    for p in PACKAGE.rglob("*.py"):
        assert "NOTES.md" not in p.read_text(), p
