"""Length units of mesh files: metres per unit, their names, and the scale of a unit.

Example
-------
>>> unit_scale("mm"), UNIT_NAMES["in"]
(0.001, 'inches')
"""
from __future__ import annotations

from ..errors import InputError

#: Length units accepted for mesh files: metres per unit.
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}

UNIT_NAMES = {"m": "metres", "cm": "centimetres", "mm": "millimetres", "in": "inches", "ft": "feet"}


def unit_scale(units: str) -> float:
    """Metres per unit for ``units`` in ``UNITS``; anything else is an ``InputError`` listing them."""
    key = str(units).strip().lower() if isinstance(units, str) else units
    if key not in UNITS:
        raise InputError(f"unknown unit {units!r} (allowed: {', '.join(UNITS)})")
    return UNITS[key]
