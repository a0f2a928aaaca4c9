"""The length and area scales of the spray that the segmentation's thresholds are derived from.

A cell is painted by back-and-forth passes of a bell whose pattern has the
cut-off radius ``R`` (``[spray] pattern_radius_m``) and whose passes lie a
spacing ``s`` apart (the widest spacing that gives a uniform film on a plane,
:func:`autoseg_sim.paint.uniform_spacing.uniform_spacing`; it depends on the
profile only, not on the target film).  What the spray cannot resolve is not
worth a cell of its own:

* ``footprint_m2 = pi R^2``: the area a bell held still paints; a cell smaller
  than that is painted by the passes of its neighbours anyway (default of
  ``[geometric] min_cell_area_m2``, also used by the topological stage);
* ``spacing_m``: a cell narrower than one pass spacing gets at most one pass
  of its own (default of ``[topological] min_cell_width_m``);
* ``spacing_m / 2``: a critical-point pair of a height function less
  persistent than half a spacing changes no pass (default of ``[topological]
  prune_height_m``).

Example
-------
>>> from autoseg_sim.paint.spray_profiles import SprayConfig
>>> sc = spray_scales(SprayConfig())
>>> round(sc.pattern_radius_m, 3), round(sc.footprint_m2, 4), 0.05 < sc.spacing_m < 0.1
(0.15, 0.0707, True)
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from ..errors import InputError

__all__ = ["SprayScales", "spray_scales"]


@dataclass(frozen=True)
class SprayScales:
    """Pattern radius and pass spacing of a spray configuration (metres) and the derived footprint (m^2).

    source : ``"[spray]"`` when built from a given configuration, ``"[spray] defaults"`` otherwise
    """

    pattern_radius_m: float
    spacing_m: float
    source: str

    @property
    def footprint_m2(self) -> float:
        """Area of the pattern of a bell held still, ``pi R^2``."""
        return math.pi * self.pattern_radius_m ** 2

    def to_dict(self) -> dict:
        return {"pattern_radius_m": self.pattern_radius_m, "spacing_m": self.spacing_m,
                "footprint_m2": self.footprint_m2, "source": self.source}


@lru_cache(maxsize=16)
def _scales(spray) -> tuple[float, float]:
    from ..paint.uniform_spacing import uniform_spacing

    # the spacing depends on the profile only; the target film only sets the speed
    u = uniform_spacing(spray, 45.0)
    return float(spray.pattern_radius_m), float(u.spacing_m)


def spray_scales(spray_config=None) -> SprayScales:
    """The scales of ``spray_config`` (a ``paint.spray_profiles.SprayConfig``; None: the defaults)."""
    from ..paint.spray_profiles import SprayConfig

    if spray_config is None:
        spray, source = SprayConfig(), "[spray] defaults"
    elif isinstance(spray_config, SprayConfig):
        spray, source = spray_config, "[spray]"
    else:
        raise InputError(f"spray configuration must be a SprayConfig, got {type(spray_config).__name__}")
    r, s = _scales(spray)
    return SprayScales(pattern_radius_m=r, spacing_m=s, source=source)
