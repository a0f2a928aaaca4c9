"""The ``[path]`` table: what the passes do where their cell ends (free edges and seams).

A planner lays passes inside cells; the pass modifiers (``pass_modifiers``)
then decide what happens at the cell borders.  ``PathConfig`` holds their
options; ``resolve_path_options`` fills the computed defaults from the spray
model (``paint.edge_film``) for the resolved spacing and the ``[paint]``
tolerance.

Example
-------
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> r = resolve_path_options(PathConfig(), SprayConfig(), spacing_m=0.0755, tolerance_fraction=0.1)
>>> round(r["free_edge_cross_m"], 3), r["free_edge_along_m"], round(r["free_edge_along_deviation"], 3), r["seams"]
(0.088, None, 0.09, True)
>>> PathConfig(free_edge_cross_m=-0.1)
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [path] free_edge_cross_m = -0.1: out of range; allowed: a number in [0, 0.5] m
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..config import ConfigTable


@dataclass(frozen=True)
class PathConfig(ConfigTable):
    """The ``[path]`` table: what the passes do where their cell ends -- painted past the free edges of
    the body, area shares taken across the seams between cells (``pass_modifiers``).  Lengths in metres."""

    section = "path"

    free_edges: bool = field(default=True, metadata={
        "doc": "paint past the free edges of the body (window openings, wheel arches, panel ends): passes "
               "crossing an edge keep spraying past it, a pass is added beyond an edge a raster runs along "
               "(pass_modifiers.free_edges)"})
    free_edge_cross_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 0.5, "unit": "m",
        "doc": "how far past a free edge, across it, a pass crossing it keeps spraying",
        "computed": "the spray model's distance for the film at the edge to reach 1 - tolerance/2 of the "
                    "target (paint.edge_film.crossing_distance_m: 8.8 cm for the default ring profile)"})
    free_edge_along_m: float | None = field(default=None, metadata={
        "min": 0.0, "max": 0.5, "unit": "m",
        "doc": "how far past a free edge the pass added beyond a raster running along it lies",
        "computed": "for each distance of the outermost pass inside the edge, the smallest offset at which "
                    "that pass and the added one, with fitted flows, keep the 1D film next to the edge within "
                    "0.9 x tolerance of the target (paint.edge_film.along_placement: 4.75 cm for a pass on the "
                    "edge to 2.75 cm for one 0.6 spacing inside, default ring profile and spacing); a value "
                    "puts the added pass that far past the edge whatever the distance"})
    seams: bool = field(default=True, metadata={
        "doc": "with [plan] pass_speed = area, the passes' area shares are taken across the seams between "
               "cells, so two cells' outer passes share the strip between them by distance "
               "(pass_modifiers.area_speeds); false: each cell as an island"})
    align_seams: bool = field(default=False, metadata={
        "doc": "hierarchical planner: a cell whose border runs along the passes of a cell planned before it "
               "(in one geometric cell) places its outermost pass one spacing from theirs across the seam, "
               "its other passes evenly spaced at most one spacing apart (planning.seam_levels). Off by "
               "default: it makes the ideal film more uniform (extruded_hole cv 0.022 -> 0.016, focus 0.019 "
               "-> 0.018; measured 2026-12-25) and focus with the robots too (cv 0.0208 -> 0.0188), but on "
               "sphere_cap the two robots' halves of the middle cell then touch (17 samples), so the replay "
               "paints it whole from one side: at 0.03 m cycle 41.6 -> 53.4 s, cv 0.018 -> 0.019 (the "
               "regression case +11.8 %, over its 10 % bound), and at 0.02 m 30 robot-robot samples"})


def resolve_path_options(config: PathConfig, spray_config, *, spacing_m: float,
                         tolerance_fraction: float) -> dict[str, Any]:
    """The ``[path]`` options with the computed defaults filled in (module doc)."""
    from ..paint.edge_film import crossing_distance_m

    prof = spray_config.make_profile()
    tol = float(tolerance_fraction)
    cross = config.free_edge_cross_m
    along = config.free_edge_along_m
    source = {"free_edge_cross_m": "config", "free_edge_along_m": "config"}
    if cross is None:
        cross = crossing_distance_m(prof, 1.0 - 0.5 * tol)
        source["free_edge_cross_m"] = "edge_film.crossing_distance_m"
    if along is None:
        source["free_edge_along_m"] = "edge_film.along_placement"
    return {"free_edges": bool(config.free_edges), "free_edge_cross_m": float(cross),
            "free_edge_along_m": None if along is None else float(along),
            "free_edge_along_deviation": 0.9 * tol, "seams": bool(config.seams),
            "align_seams": bool(config.align_seams), "path_source": source}
