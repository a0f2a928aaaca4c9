"""A (decimated) robot program as a list of motions, the form line-by-line robot languages need.

Motion ``i`` goes from sample ``i - 1`` to sample ``i`` of the program: its length (m), its time (s),
its speed (length / time, m/s), the rotation of the tool (deg), whether the spray is on during it
(the state of its start sample), and the events at its end (the spray switching on or off, the flow
changing while on).  Times are kept: a controller that moves each motion at its speed takes the
program's duration.

Example
-------
>>> import numpy as np
>>> from autoseg_sim.export.program import RobotProgram
>>> T = np.tile(np.eye(4), (3, 1, 1)); T[:, 0, 3] = [0.0, 0.1, 0.3]
>>> prog = RobotProgram("left", ("rail_x",), np.array([0.0, 0.1, 0.3]), np.zeros((3, 1)), T,
...                     np.array([False, True, True]), np.array([0.0, 300.0, 300.0]), np.zeros(3, int),
...                     np.zeros(3, int), np.eye(4))
>>> [(m.target, round(m.speed_m_s, 3), m.spray, m.event) for m in motions(prog)]
[(1, 1.0, False, 'on'), (2, 1.0, True, '')]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


#: Below this length (m), or with no time, a motion is timed rather than given a speed.
MIN_LENGTH_M = 1e-4


def number_text(x: float, digits: int = 3) -> str:
    """``x`` with at most ``digits`` decimals, trailing zeros dropped, no negative zero (robot languages)."""
    s = f"{x:.{digits}f}"
    return "0" if s in (f"-{0:.{digits}f}", f"{0:.{digits}f}") else s.rstrip("0").rstrip(".")


@dataclass(frozen=True)
class Motion:
    target: int          # program sample the motion ends at
    length_m: float
    time_s: float
    speed_m_s: float
    rotation_deg: float
    spray: bool          # spray state during the motion
    event: str           # "on", "off", "flow" (flow change while on) or "" at the end of the motion
    flow_after_cm3_min: float

    @property
    def has_speed(self) -> bool:
        """Long enough and with time to be programmed by its speed (else by its time)."""
        return self.length_m >= MIN_LENGTH_M and self.time_s > 0


def motions(program) -> list[Motion]:
    P = program.positions_m
    R = program.world_from_tool[:, :3, :3]
    out = []
    s = np.asarray(program.spray_on, bool)
    f = np.asarray(program.flow_cm3_min, float)
    for i in range(1, len(program)):
        L = float(np.linalg.norm(P[i] - P[i - 1]))
        dt = float(program.time_s[i] - program.time_s[i - 1])
        c = (np.trace(R[i - 1].T @ R[i]) - 1.0) / 2.0
        rot = float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
        if s[i] != s[i - 1]:
            event = "on" if s[i] else "off"
        elif s[i] and abs(f[i] - f[i - 1]) > 1e-9:
            event = "flow"
        else:
            event = ""
        out.append(Motion(i, L, dt, L / dt if dt > 0 else 0.0, rot, bool(s[i - 1]), event, float(f[i])))
    return out


def brush_table(program, step_cm3_min: float = 1.0) -> dict[float, int]:
    """Brush number of each flow the program sprays at (rounded to ``step``), 1, 2, ... by flow; 0 is off."""
    flows = np.unique(np.round(np.asarray(program.flow_cm3_min)[np.asarray(program.spray_on, bool)] / step_cm3_min)
                      * step_cm3_min)
    return {float(v): k + 1 for k, v in enumerate(flows)}


def brush_of(flow_cm3_min: float, table: dict[float, int], step_cm3_min: float = 1.0) -> int:
    return table[float(np.round(flow_cm3_min / step_cm3_min) * step_cm3_min)]
