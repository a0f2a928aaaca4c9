"""``rapid``: an ABB RAPID module per robot.

* ``CONST robtarget`` per kept sample: position in mm and orientation quaternion ``[q1, q2, q3, q4]``
  (w, x, y, z) of the tool in the work object ``wBooth`` (the booth frame), ``confdata
  [cf1, cf4, cf6, cfx]`` from the joint solution, and the rail as external axis ``eax_a`` (mm).
* ``PROC main()``: ``MoveAbsJ`` to the first sample's joints, then ``PaintL`` for each motion with the
  spray on and ``MoveL`` otherwise, with a ``speeddata`` per distinct speed (mm/s), zone ``z1`` while
  painting and ``z10`` in the air; a motion too short to have a speed (a pure reorientation) is timed
  with ``\\T``.  ``SetBrush n`` follows the motion at whose end the spray switches or the flow
  changes (brush 0 is off; the brush table in the header lists the flow of every other brush).
* The path is decimated (``export.decimate``): samples within 0.5 mm of the line between their
  neighbours go; spray switches, flow, cell and pass changes and speed changes stay.

What the user still sets on the controller: ``tBell`` (the bell's TCP and load; the value written is
the model robot's), ``wBooth`` (the booth frame in the robot's world), the track's calibration, and
the brush table (flow, shaping air, high voltage per brush number).
"""
from __future__ import annotations

import math

import numpy as np

from ...atomic_io import write_text
from ..motions import brush_of, brush_table, motions, number_text as _num
from ..postprocessor import PostProcessor
from .tcp_csv import quaternions_wxyz

def quadrant(angle_rad: float) -> int:
    """ABB ``confdata`` quadrant of an axis angle: floor(angle / 90 deg)."""
    return int(math.floor(angle_rad / (math.pi / 2) + 1e-12))


def confdata(q_arm: np.ndarray) -> tuple[int, int, int, int]:
    """``[cf1, cf4, cf6, cfx]`` of an arm solution (radians, axes 1-6).  ``cfx`` is taken from the
    signs of axis 5 (wrist flip, +1) and of axis 3 beyond its -90 deg (elbow, +2): check it against the
    controller's convention for your robot model."""
    j = np.asarray(q_arm, float)
    cfx = (1 if j[4] < 0 else 0) + (2 if j[2] < -math.pi / 2 else 0)
    return quadrant(j[0]), quadrant(j[3]), quadrant(j[5]), cfx


def robtarget(pos_mm, quat_wxyz, conf, rail_mm) -> str:
    p = ",".join(_num(v, 3) for v in pos_mm)
    q = ",".join(_num(v, 8) for v in quat_wxyz)
    c = ",".join(str(int(v)) for v in conf)
    return f"[[{p}],[{q}],[{c}],[{_num(rail_mm, 3)},9E+09,9E+09,9E+09,9E+09,9E+09]]"


class Rapid(PostProcessor):
    name = "rapid"
    suffix = ".mod"
    decimated = True

    def write(self, program, path, context) -> None:
        mod = f"{context.program_name}_{program.name}".replace("-", "_")
        P = program.positions_m * 1000.0
        Q = quaternions_wxyz(program.world_from_tool)
        table = brush_table(program)
        ms = motions(program)
        speeds = sorted({max(1, int(round(m.speed_m_s * 1000))) for m in ms if m.has_speed})
        L = [f"MODULE {mod}",
             f"  ! autoseg-sim robot program for robot '{program.name}' ({context.source})",
             f"  ! {len(program)} targets, {len(ms)} motions, {program.duration_s:.3f} s; units mm, mm/s, deg",
             "  ! Brush table (set it on the controller): 0 = spray off"]
        L += [f"  !   brush {b}: {flow:g} cc/min" for flow, b in sorted(table.items(), key=lambda kv: kv[1])]
        L += ["  ! SET: tBell (TCP and load of your bell) and wBooth (the booth frame) before running.",
              "  PERS tooldata tBell := [TRUE,[[330,0,0],[0.70710678,0,0.70710678,0]],[2,[100,0,50],[1,0,0,0],0,0,0]];",
              "  PERS wobjdata wBooth := [FALSE,TRUE,\"\",[[0,0,0],[1,0,0,0]],[[0,0,0],[1,0,0,0]]];"]
        L += [f"  CONST speeddata vS{v} := [{v},500,5000,1000];" for v in speeds]
        for k in range(len(program)):
            L.append(f"  CONST robtarget p{k} := {robtarget(P[k], Q[k], confdata(program.q[k, 1:]), program.q[k, 0] * 1000)};")
        q0 = program.q[0]
        joints = ",".join(_num(math.degrees(a), 4) for a in q0[1:])
        L += ["", "  PROC main()",
              f"    MoveAbsJ [[{joints}],[{_num(q0[0] * 1000, 3)},9E+09,9E+09,9E+09,9E+09,9E+09]]\\NoEOffs, v500, fine, tBell\\WObj:=wBooth;"]
        if program.spray_on[0]:
            L.append(f"    SetBrush {brush_of(program.flow_cm3_min[0], table)};")
        for m in ms:
            instr = "PaintL" if m.spray else "MoveL"
            zone = "z1" if m.spray else "z10"
            if m.has_speed:
                speed = f"vS{max(1, int(round(m.speed_m_s * 1000)))}"
            else:
                speed = f"v100\\T:={_num(max(m.time_s, 1e-3), 3)}"
            L.append(f"    {instr} p{m.target}, {speed}, {zone}, tBell\\WObj:=wBooth;")
            if m.event == "off":
                L.append("    SetBrush 0;")
            elif m.event in ("on", "flow"):
                L.append(f"    SetBrush {brush_of(m.flow_after_cm3_min, table)};")
        if program.spray_on[-1]:
            L.append("    SetBrush 0;")
        L += ["  ENDPROC", "ENDMODULE", ""]
        write_text(path, "\n".join(L))
