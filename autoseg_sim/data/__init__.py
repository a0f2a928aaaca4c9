"""Package data: the robot descriptions and the built-in scene files.

They live in the repository's top-level ``robots/`` and ``scenes/`` folders
and are installed with the package as ``autoseg_sim.data.robots`` and
``autoseg_sim.data.scenes`` (pyproject.toml maps the two folders), so a
normal, non-editable install finds them wherever it runs; they are located
with ``importlib.resources``.

Example
-------
>>> (robots_dir() / "painter7.urdf").is_file(), (scenes_dir() / "focus.toml").is_file()
(True, True)
"""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _folder(package: str) -> Path:
    # an installed or editable package is a folder on disk (the robot is loaded by PyBullet by path)
    return Path(str(files(package)))


def robots_dir() -> Path:
    """The folder of the packaged robot descriptions (URDF)."""
    return _folder("autoseg_sim.data.robots")


def scenes_dir() -> Path:
    """The folder of the built-in scene files (``*.toml``)."""
    return _folder("autoseg_sim.data.scenes")
