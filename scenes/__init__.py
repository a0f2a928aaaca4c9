"""The built-in scene files, installed as the package data ``autoseg_sim.data.scenes`` (see pyproject.toml)."""
