"""Packaging: every package is listed, the package data travels with a normal (non-editable) install."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((REPO / "pyproject.toml").read_text())


def test_every_package_of_the_source_tree_is_listed():
    tool = _pyproject()["tool"]["setuptools"]
    listed = set(tool["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "autoseg_sim").rglob("__init__.py")
             if "__pycache__" not in p.parts}
    mapped = set(tool["package-dir"])
    assert found | mapped == listed
    for package, folder in tool["package-dir"].items():
        assert (REPO / folder / "__init__.py").is_file(), (package, folder)


def test_the_version_has_one_definition():
    import autoseg_sim

    assert _pyproject()["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "autoseg_sim.__version__"}
    assert "version" in _pyproject()["project"]["dynamic"] and autoseg_sim.__version__


def test_declared_dependencies_are_the_imported_ones():
    # every third-party module the package imports is declared (by its distribution name)
    declared = {r.split("=")[0].split(">")[0].split("<")[0].strip().lower() for r in _pyproject()["project"]["dependencies"]}
    modules = {"numpy": "numpy", "scipy": "scipy", "trimesh": "trimesh", "open3d": "open3d-cpu",
               "pybullet": "pybullet", "rerun": "rerun-sdk", "pyarrow": "pyarrow", "potpourri3d": "potpourri3d",
               "matplotlib": "matplotlib", "skimage": "scikit-image", "numba": "numba",
               "dask": "dask", "distributed": "distributed", "osqp": "osqp"}
    imported = set()
    for path in (REPO / "autoseg_sim").rglob("*.py"):
        for line in path.read_text().splitlines():
            words = line.strip().split()
            if len(words) >= 2 and words[0] in ("import", "from"):
                top = words[1].split(".")[0]
                if top in modules:
                    imported.add(modules[top])
    assert imported == {d for d in declared if d in set(modules.values())}
    assert declared <= set(modules.values()), declared - set(modules.values())


def test_constraints_pin_every_dependency():
    lines = [ln for ln in (REPO / "constraints.txt").read_text().splitlines() if ln and not ln.startswith("#")]
    pins = {ln.split("==")[0].lower() for ln in lines}
    assert all("==" in ln for ln in lines)
    for dep in _pyproject()["project"]["dependencies"]:
        name = dep.split("=")[0].split(">")[0].split("<")[0].strip().lower()
        assert name in pins, name


@pytest.mark.slow
def test_a_non_editable_install_runs_from_another_folder(tmp_path):
    """Build the wheel, install it (not editable) into a fresh virtual environment and run a scene
    from an unrelated folder: the robot and the built-in scenes must come with the package.

    The third-party dependencies are taken from this test's own environment (a path file in the new
    environment's site-packages), so the test does not download 400 MB of wheels; the autoseg_sim
    package itself comes only from the wheel."""
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(wheels), str(REPO)],
                   check=True, capture_output=True)
    wheel = next(wheels.glob("autoseg_sim-*.whl"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                               check=True, capture_output=True, text=True).stdout.strip())
    ours = Path(sysconfig.get_paths()["purelib"])
    (site / "zz_dependencies.pth").write_text(str(ours) + "\n")
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "-q", "--no-deps", str(wheel)],
                   check=True, capture_output=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "AUTOSEG_SIM_SCENES")}
    where = subprocess.run([str(py), "-c", "import autoseg_sim.data as d, autoseg_sim as a; "
                            "print(a.__file__); print(d.robots_dir()); print(d.scenes_dir())"],
                           cwd=elsewhere, env=env, check=True, capture_output=True, text=True).stdout.split()
    assert all(str(site) in w for w in where), where  # the installed copy, not the source tree
    run = subprocess.run([str(venv / "bin" / "autoseg-sim"), "run", "sphere_cap", "--no-robot", "--resolution",
                          "0.06", "--out", "out", "--quiet"], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    score = json.loads((elsewhere / "out" / "score.json").read_text())
    assert score["cv"] is not None and score["coverage_fraction"] > 0.9
    # the robot description is found too (its links are read without pybullet)
    links = subprocess.run([str(py), "-c", "from autoseg_sim.recording.data import link_shapes_from_urdf; "
                            "from autoseg_sim.sim.robot_model import DEFAULT_URDF; "
                            "print(len(link_shapes_from_urdf(DEFAULT_URDF)))"], cwd=elsewhere, env=env,
                           capture_output=True, text=True)
    assert links.returncode == 0 and int(links.stdout) > 3, links.stderr
