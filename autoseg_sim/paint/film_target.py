"""The film specification: the target dry film thickness and its tolerance (the ``[paint]`` table).

The one definition of the target film and the in-spec band that the plan
(the speed for a uniform film), the score and the recording all use.  The
default is a clearcoat: 40 um dry, in spec within +-10 % (automotive
clearcoats are laid at about 40-50 um dry, basecoats at about 15 um, with a
tolerance of about +-10 %: typical OEM paint-shop specifications, e.g.
Ray and Henshaw, J. Coat. Technol. Res. 15(1), 2018, for the clearcoat
range).

Example
-------
>>> t = FilmTarget()
>>> t.target_thickness_um, t.in_spec_range_um()
(40.0, (36.0, 44.0))
>>> FilmTarget(target_thickness_um=15.0, tolerance_fraction=0.2).in_spec_range_um()
(12.0, 18.0)
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..config import ConfigTable


@dataclass(frozen=True)
class FilmTarget(ConfigTable):
    """The ``[paint]`` table: what film the job must lay."""

    section = "paint"

    target_thickness_um: float = field(default=40.0, metadata={
        "gt": 0.0, "max": 1000.0, "unit": "um",
        "doc": "dry film thickness to lay everywhere on the paint target (default: a 40 um clearcoat; "
               "basecoats are about 15 um)"})
    tolerance_fraction: float = field(default=0.1, metadata={
        "gt": 0.0, "lt": 1.0,
        "doc": "half width of the in-spec band as a fraction of the target (default +-10 %, a typical "
               "paint-shop tolerance)"})

    def in_spec_range_um(self) -> tuple[float, float]:
        """``(lowest, highest)`` film thickness in spec, um."""
        t, f = self.target_thickness_um, self.tolerance_fraction
        return t * (1.0 - f), t * (1.0 + f)
