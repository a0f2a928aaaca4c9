"""The robot descriptions, installed as the package data ``autoseg_sim.data.robots`` (see pyproject.toml)."""
