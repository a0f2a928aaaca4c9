"""``joint-trajectory``: a JSON file shaped like a ROS 2 ``trajectory_msgs/msg/JointTrajectory``:
``header`` (``frame_id``), ``joint_names`` as in the URDF, ``points`` with ``positions`` (m for the
rail, rad for the arm), ``velocities`` (m/s, rad/s) and ``time_from_start`` as ``sec`` / ``nanosec``.
Velocities are the central differences of the positions over the samples' times (zero at both ends,
where the robot stands)."""
from __future__ import annotations

import numpy as np

from ...atomic_io import write_json
from ..postprocessor import PostProcessor


def joint_velocities(time_s: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(k, dof) velocities: central differences inside, zero at the first and last sample."""
    v = np.zeros_like(q)
    if len(q) > 2:
        dt = time_s[2:] - time_s[:-2]
        v[1:-1] = np.divide(q[2:] - q[:-2], dt[:, None], out=np.zeros_like(q[1:-1]), where=dt[:, None] > 0)
    return v


def time_from_start(t: float) -> dict:
    ns = int(round(float(t) * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


class JointTrajectoryJson(PostProcessor):
    name = "joint-trajectory"
    suffix = ".json"

    def write(self, program, path, context) -> None:
        t = program.time_s - program.time_s[0]
        v = joint_velocities(t, program.q)
        doc = {
            "header": {"frame_id": "world", "stamp": {"sec": 0, "nanosec": 0}},
            "joint_names": list(program.joint_names),
            "points": [{"positions": [float(x) for x in program.q[k]], "velocities": [float(x) for x in v[k]],
                        "accelerations": [], "effort": [], "time_from_start": time_from_start(t[k])}
                       for k in range(len(program))],
        }
        write_json(path, doc)
