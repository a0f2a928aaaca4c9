"""``joints-csv``: one row per sample: time (s), rail (m), joint angles (deg), TCP speed (mm/s), spray
on/off, flow (cc/min), cell, pass.  The header names the units."""
from __future__ import annotations

import csv
import io

import numpy as np

from ...atomic_io import write_text
from ..postprocessor import PostProcessor


class JointsCsv(PostProcessor):
    name = "joints-csv"
    suffix = ".csv"

    def write(self, program, path, context) -> None:
        names = program.joint_names
        header = ["time_s"] + [f"{n}_m" if i == 0 else f"{n}_deg" for i, n in enumerate(names)] + \
            ["tcp_speed_mm_s", "spray_on", "flow_cc_min", "cell", "pass"]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(header)
        v = program.tcp_speed_m_s() * 1000.0
        deg = np.degrees(program.q[:, 1:])
        for k in range(len(program)):
            w.writerow([f"{program.time_s[k]:.6f}", f"{program.q[k, 0]:.6f}", *(f"{a:.6f}" for a in deg[k]),
                        f"{v[k]:.3f}", int(bool(program.spray_on[k])), f"{program.flow_cm3_min[k]:.3f}",
                        int(program.cell[k]), int(program.pass_id[k])])
        write_text(path, buf.getvalue())
