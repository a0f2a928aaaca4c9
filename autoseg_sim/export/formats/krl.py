"""``krl``: a KUKA KRL program (``.src``) per robot.

* ``PTP`` to the first sample's axes (``E6AXIS``, degrees, the rail as ``E1`` in mm), then a ``LIN``
  per motion to an ``E6POS`` (``X Y Z`` in mm in the base ``$BASE`` = the booth frame, ``A B C`` the
  tool's Z-Y-X Euler angles in degrees, ``E1`` the rail in mm) with ``C_DIS`` approximation
  (``$APO.CDIS`` 1 mm while painting, 10 mm in the air).
* ``$VEL.CP`` (m/s) is set before every motion whose speed differs from the one before; a motion too
  short to have a speed (a pure reorientation) sets ``$VEL.ORI1`` (deg/s) from its rotation and time.
* The spray output ``$OUT[SPRAY_OUT]`` and the flow ``$ANOUT[FLOW_OUT]`` (flow / ``FLOW_FULL_SCALE``)
  switch with ``TRIGGER WHEN DISTANCE=1 DELAY=0`` on the motion at whose end they change, so they
  switch at the path's spray events, not when the interpreter reads ahead.
* The path is decimated as for RAPID (``export.decimate``).

What the user still sets: ``$TOOL`` / ``$BASE`` (``TOOL_DATA[1]``, ``BASE_DATA[1]``: the bell's TCP and
the booth frame), the output numbers and the flow full scale (the brush table of the paint controller).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from ...atomic_io import write_text
from ..motions import motions, number_text as _num
from ..postprocessor import PostProcessor

SPRAY_OUT = 1
FLOW_OUT = 1
FLOW_FULL_SCALE_CM3_MIN = 1000.0


def abc_deg(world_from_tool: np.ndarray) -> np.ndarray:
    """(k, 3) KUKA A, B, C (deg): R = Rz(A) Ry(B) Rx(C)."""
    return Rotation.from_matrix(world_from_tool[:, :3, :3]).as_euler("ZYX", degrees=True)


class Krl(PostProcessor):
    name = "krl"
    suffix = ".src"
    decimated = True

    def write(self, program, path, context) -> None:
        name = f"{context.program_name}_{program.name}".replace("-", "_")
        P = program.positions_m * 1000.0
        ABC = abc_deg(program.world_from_tool)
        E1 = program.q[:, 0] * 1000.0
        ms = motions(program)
        L = [f"&ACCESS RVP", f"DEF {name}()",
             f";autoseg-sim robot program for robot '{program.name}' ({context.source})",
             f";{len(program)} points, {len(ms)} motions, {program.duration_s:.3f} s; units mm, m/s, deg",
             f";SET: TOOL_DATA[1] (bell TCP), BASE_DATA[1] (booth frame), spray output {SPRAY_OUT}, "
             f"flow output {FLOW_OUT} ({FLOW_FULL_SCALE_CM3_MIN:g} cc/min = 1.0)",
             "DECL E6POS XP", "BAS(#INITMOV, 0)", "$TOOL = TOOL_DATA[1]", "$BASE = BASE_DATA[1]",
             f"$OUT[{SPRAY_OUT}] = FALSE", "$APO.CDIS = 10.0"]
        ax = ", ".join(f"A{i + 1} {_num(math.degrees(a), 4)}" for i, a in enumerate(program.q[0, 1:]))
        L.append(f"PTP {{E6AXIS: {ax}, E1 {_num(E1[0], 3)}}}")
        if program.spray_on[0]:
            L += [f"$ANOUT[{FLOW_OUT}] = {program.flow_cm3_min[0] / FLOW_FULL_SCALE_CM3_MIN:.4f}", f"$OUT[{SPRAY_OUT}] = TRUE"]
        vel, cdis = None, 10.0
        for m in ms:
            k = m.target
            want_cdis = 1.0 if m.spray else 10.0
            if want_cdis != cdis:
                L.append(f"$APO.CDIS = {want_cdis:.1f}")
                cdis = want_cdis
            if m.has_speed:
                v = round(m.speed_m_s, 4)
                if v != vel:
                    L.append(f"$VEL.CP = {v:.4f}")
                    vel = v
            else:
                L.append(f"$VEL.ORI1 = {max(m.rotation_deg / max(m.time_s, 1e-3), 1.0):.2f}")
            if m.event == "on":
                L.append(f"TRIGGER WHEN DISTANCE=1 DELAY=0 DO $ANOUT[{FLOW_OUT}]="
                         f"{m.flow_after_cm3_min / FLOW_FULL_SCALE_CM3_MIN:.4f} PRIO=-1")
                L.append(f"TRIGGER WHEN DISTANCE=1 DELAY=0 DO $OUT[{SPRAY_OUT}]=TRUE PRIO=-1")
            elif m.event == "off":
                L.append(f"TRIGGER WHEN DISTANCE=1 DELAY=0 DO $OUT[{SPRAY_OUT}]=FALSE PRIO=-1")
            elif m.event == "flow":
                L.append(f"TRIGGER WHEN DISTANCE=1 DELAY=0 DO $ANOUT[{FLOW_OUT}]="
                         f"{m.flow_after_cm3_min / FLOW_FULL_SCALE_CM3_MIN:.4f} PRIO=-1")
            x, y, z = (_num(c, 3) for c in P[k])
            a, b, c = (_num(e, 4) for e in ABC[k])
            L.append(f"LIN {{E6POS: X {x}, Y {y}, Z {z}, A {a}, B {b}, C {c}, E1 {_num(E1[k], 3)}}} C_DIS")
        L += [f"$OUT[{SPRAY_OUT}] = FALSE", "END", ""]
        write_text(path, "\n".join(L))
