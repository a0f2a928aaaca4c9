"""The lower bound of a plan's cycle time, and how far a plan is from it.

Passes a spacing ``s`` apart painted at the nominal speed ``v`` cover the
area ``s v`` per second, so no plan paints the area ``A`` faster than

    T_min = A / (s v)                (one tool; ``T_min / 2`` for two robots)

(turns, air moves and overshoot only add to it).  The ratio of the planned
duration to ``T_min`` says how much of the cycle goes to anything but
painting new area (1 would be one endless pass at the nominal speed).  The
painted area is the area of the surface planned.  Both planners report it in ``plan.json`` (``totals``).

Example
-------
>>> b = cycle_bound(painted_area_m2=12.0, spacing_m=0.075, speed_m_s=0.8, duration_s=400.0)
>>> b["cycle_time_lower_bound_s"], b["cycle_time_lower_bound_two_robots_s"], b["cycle_time_ratio"]
(200.0, 100.0, 2.0)
"""
from __future__ import annotations

import math

from ..errors import InputError

__all__ = ["cycle_time_lower_bound", "cycle_bound"]


def cycle_time_lower_bound(painted_area_m2: float, spacing_m: float, speed_m_s: float, robots: int = 1) -> float:
    """``A / (s v) / robots`` in seconds (area m^2, spacing m, speed m/s, robots sharing the work)."""
    vals = (painted_area_m2, spacing_m, speed_m_s)
    if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in vals):
        raise InputError(f"cycle bound needs finite numbers (area {painted_area_m2}, spacing {spacing_m}, "
                         f"speed {speed_m_s})")
    if painted_area_m2 < 0 or spacing_m <= 0 or speed_m_s <= 0 or not (isinstance(robots, int) and robots >= 1):
        raise InputError(f"cycle bound needs area >= 0, spacing > 0, speed > 0 and at least one robot (got "
                         f"{painted_area_m2} m^2, {spacing_m} m, {speed_m_s} m/s, {robots} robots)")
    return float(painted_area_m2) / (float(spacing_m) * float(speed_m_s)) / robots


def cycle_bound(painted_area_m2: float, spacing_m: float, speed_m_s: float, duration_s: float) -> dict:
    """The ``plan.json`` entries: ``painted_area_m2``, ``cycle_time_lower_bound_s`` (one tool),
    ``cycle_time_lower_bound_two_robots_s`` and ``cycle_time_ratio`` (the planned duration, one tool
    path, over the one-tool bound; None when the bound is 0)."""
    t1 = cycle_time_lower_bound(painted_area_m2, spacing_m, speed_m_s)
    return {
        "painted_area_m2": float(painted_area_m2),
        "cycle_time_lower_bound_s": t1,
        "cycle_time_lower_bound_two_robots_s": cycle_time_lower_bound(painted_area_m2, spacing_m, speed_m_s, 2),
        "cycle_time_ratio": float(duration_s) / t1 if t1 > 0 else None,
    }
