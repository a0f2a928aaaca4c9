"""The ``[recording]`` table: what goes into ``DIR/recording.rrd`` and how the film is coloured.

``RecordingConfig`` is a frozen ``ConfigTable``
(unknown keys, wrong types and out-of-range values raise ``InputError``).  This module
does not import rerun, so a run can read and check its configuration without it.

Film colours
------------
The film is coloured with a fixed colour map over a fixed range, the same for every
keyframe, so that colours compare across time and across runs: from ``0`` um to
``thickness_max_factor x target`` um (default 0 .. 2 x target: the target sits in the
middle of the map), or to ``thickness_max_um`` when that is given.  Thicker film is
drawn in the top colour.  Without a target and without ``thickness_max_um`` the range
ends at the largest final thickness (stated in the recording's summary).

Example
-------
>>> cfg = RecordingConfig.from_mapping({"film_keyframes": 10})
>>> cfg.film_keyframes, cfg.thickness_range_um(45.0)
(10, (0.0, 90.0))
>>> RecordingConfig.from_mapping({"colormap": "rainbow"})
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [recording] colormap = 'rainbow': not a valid choice; allowed: one of 'viridis', 'inferno', ..., 'turbo'

"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ..config import ConfigTable
from ..errors import InputError

#: Perceptually ordered colour maps offered for the film (matplotlib names).
COLORMAPS = ("viridis", "inferno", "magma", "plasma", "cividis", "turbo")


@dataclass(frozen=True)
class RecordingConfig(ConfigTable):
    """The ``[recording]`` table: what the Rerun recording holds and how the film is coloured.

    SI units, film in um; the in-spec band of the film statistics is the ``[paint]`` table's."""

    section = "recording"

    film_keyframes: int = field(default=20, metadata={
        "min": 1, "max": 1000, "doc": "film snapshots logged over the run as vertex colours and raw thickness_um "
                                      "values (20 keyframes of a 200k-vertex mesh stay near 10 MB)"})
    thickness_max_factor: float = field(default=2.0, metadata={
        "gt": 0.0, "max": 100.0, "doc": "the film colour range is 0 .. this factor x the target film"})
    thickness_max_um: float | None = field(default=None, metadata={
        "gt": 0.0, "max": 100000.0, "unit": "um", "doc": "explicit end of the film colour range",
        "computed": "thickness_max_factor x the target film"})
    colormap: str = field(default="viridis", metadata={
        "choices": COLORMAPS, "doc": "colour map of the film (a perceptually ordered matplotlib map)"})
    line_radius_m: float = field(default=0.004, metadata={
        "gt": 0.0, "max": 1.0, "unit": "m", "doc": "radius of the drawn pass and start-curve lines"})
    tool_path: bool = field(default=True, metadata={
        "doc": "log the planned tool path (spraying and air segments) as static line strips"})

    def thickness_range_um(self, target_thickness_um: float | None, final_max_um: float | None = None
                           ) -> tuple[float, float]:
        """The film colour range ``(0, top)`` in um (see the module docstring)."""
        if self.thickness_max_um is not None:
            return 0.0, float(self.thickness_max_um)
        if target_thickness_um is not None and target_thickness_um > 0:
            return 0.0, float(self.thickness_max_factor * target_thickness_um)
        if final_max_um is not None and np.isfinite(final_max_um) and final_max_um > 0:
            return 0.0, float(final_max_um)
        return 0.0, 1.0

