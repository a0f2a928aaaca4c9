"""``tcp-csv``: the tool path in the booth frame: time (s), position (mm), orientation as a unit
quaternion (w, x, y, z), speed (mm/s), spray on/off, and a ``brush`` event column (``on`` / ``off``
at the sample where the spray switches, empty elsewhere)."""
from __future__ import annotations

import csv
import io

from scipy.spatial.transform import Rotation

from ...atomic_io import write_text
from ..postprocessor import PostProcessor


def quaternions_wxyz(world_from_tool):
    """(k, 4) unit quaternions (w, x, y, z) of the rotations, w >= 0."""
    xyzw = Rotation.from_matrix(world_from_tool[:, :3, :3]).as_quat()
    q = xyzw[:, [3, 0, 1, 2]]
    q[q[:, 0] < 0] *= -1.0
    return q


class TcpCsv(PostProcessor):
    name = "tcp-csv"
    suffix = ".csv"

    def write(self, program, path, context) -> None:
        P = program.positions_m * 1000.0
        Q = quaternions_wxyz(program.world_from_tool)
        v = program.tcp_speed_m_s() * 1000.0
        switches = set(program.spray_switches().tolist())
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["time_s", "x_mm", "y_mm", "z_mm", "qw", "qx", "qy", "qz", "speed_mm_s", "spray_on", "brush"])
        for k in range(len(program)):
            on = bool(program.spray_on[k])
            event = ("on" if on else "off") if k in switches or (k == 0 and on) else ""
            w.writerow([f"{program.time_s[k]:.6f}", *(f"{x:.4f}" for x in P[k]), *(f"{x:.8f}" for x in Q[k]),
                        f"{v[k]:.3f}", int(on), event])
        write_text(path, buf.getvalue())
