"""The program of each robot of a run: joint trajectory, tool path, spray and flow, and its base frame.

A run with robots writes ``program.npz`` beside ``joints.npz`` (``programs_to_arrays``): for each
robot, on its own timeline (seconds from its start), the samples it reached -- ``time_s (k,)``,
``q (k, dof)`` (the rail in metres, the arm joints in radians, URDF joint order),
``world_from_tool (k, 4, 4)`` (the tool centre point in the booth frame, metres, from the replay),
``spray_on (k,)``, ``flow_cm3_min (k,)`` (the paint flow of the segment that leaves the sample),
``cell (k,)``, ``pass_id (k,)`` -- and ``world_from_rail (4, 4)``, the robot's base frame.
``load_programs`` reads it back and refuses, with a one-line reason, what cannot be exported
(a run without robots, sprayed waypoints no robot reached) unless forced.

Example
-------
>>> import numpy as np
>>> T = np.tile(np.eye(4), (3, 1, 1)); T[:, 0, 3] = [0.0, 0.1, 0.2]
>>> prog = RobotProgram("left", ("rail_x", "joint_1"), np.array([0.0, 0.1, 0.2]), np.zeros((3, 2)), T,
...                     np.array([False, True, True]), np.array([0.0, 300.0, 300.0]), np.zeros(3, int),
...                     np.zeros(3, int), np.eye(4))
>>> prog.tcp_speed_m_s().round(3).tolist(), prog.spray_switches().tolist()
([1.0, 1.0, 0.0], [1])
>>> programs_from_arrays(programs_to_arrays([prog]))[0].name
'left'
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ..errors import InputError

PROGRAM_FILE = "program.npz"
FIELDS = ("time_s", "q", "world_from_tool", "spray_on", "flow_cm3_min", "cell", "pass_id")


@dataclass(frozen=True)
class RobotProgram:
    """One robot's program (shapes and units in the module docstring)."""

    name: str
    joint_names: tuple[str, ...]
    time_s: np.ndarray
    q: np.ndarray
    world_from_tool: np.ndarray
    spray_on: np.ndarray
    flow_cm3_min: np.ndarray
    cell: np.ndarray
    pass_id: np.ndarray
    world_from_rail: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    @property
    def positions_m(self) -> np.ndarray:
        """(k, 3) TCP positions in the booth frame, metres."""
        return self.world_from_tool[:, :3, 3]

    def tcp_speed_m_s(self) -> np.ndarray:
        """(k,) speed of the segment leaving each sample (0 at the last), m/s."""
        d = np.linalg.norm(np.diff(self.positions_m, axis=0), axis=1)
        dt = np.diff(self.time_s)
        v = np.divide(d, dt, out=np.zeros_like(d), where=dt > 0)
        return np.r_[v, 0.0] if len(self) else np.zeros(0)

    def spray_switches(self) -> np.ndarray:
        """Indices of the samples where the spray state changes (the new state holds from there)."""
        s = np.asarray(self.spray_on, bool)
        return np.flatnonzero(s[1:] != s[:-1]) + 1

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0]) if len(self) else 0.0

    def subset(self, rows: np.ndarray) -> "RobotProgram":
        """The program at the given sample rows (in order)."""
        rows = np.asarray(rows, np.int64)
        return RobotProgram(self.name, self.joint_names, self.time_s[rows], self.q[rows], self.world_from_tool[rows],
                            self.spray_on[rows], self.flow_cm3_min[rows], self.cell[rows], self.pass_id[rows],
                            self.world_from_rail)


def programs_to_arrays(programs: Sequence[RobotProgram], meta: Mapping | None = None) -> dict[str, np.ndarray]:
    """Arrays for ``program.npz``: ``<robot>/<field>`` per robot, ``robots``, ``joint_names``, ``meta`` (JSON)."""
    out: dict[str, np.ndarray] = {"robots": np.array([p.name for p in programs], dtype=str),
                                  "meta": np.array(json.dumps(dict(meta or {}), sort_keys=True))}
    if programs:
        out["joint_names"] = np.array(programs[0].joint_names, dtype=str)
    for p in programs:
        for f in FIELDS:
            out[f"{p.name}/{f}"] = np.asarray(getattr(p, f))
        out[f"{p.name}/world_from_rail"] = np.asarray(p.world_from_rail)
    return out


def programs_from_arrays(arrays: Mapping[str, np.ndarray]) -> list[RobotProgram]:
    """The programs stored by ``programs_to_arrays``."""
    names = [str(n) for n in np.asarray(arrays["robots"]).ravel()]
    joints = tuple(str(j) for j in np.asarray(arrays.get("joint_names", np.zeros(0, str))).ravel())
    return [RobotProgram(n, joints, *(np.asarray(arrays[f"{n}/{f}"]) for f in FIELDS),
                         np.asarray(arrays[f"{n}/world_from_rail"])) for n in names]


def programs_meta(arrays: Mapping[str, np.ndarray]) -> dict:
    return json.loads(str(arrays["meta"])) if "meta" in arrays else {}


def programs_from_replay(replay, world_from_rail: Mapping[str, np.ndarray], nominal_flow_cm3_min: float) -> list[RobotProgram]:
    """The programs of a ``sim.replay.ReplayResult``: each track's samples with the reached tool poses.

    ``world_from_rail`` maps robot name to its base frame (as the booth placed it);
    ``nominal_flow_cm3_min`` is the ``[spray]`` flow the trajectory's ``flow_scale`` refers to.
    """
    reached = replay.reached
    flow_scale = np.asarray(getattr(reached, "flow_scale", np.ones(len(reached.time_s))), float)
    out = []
    for tr in replay.tracks:
        idx = np.asarray(tr.reached_index, np.int64)
        spray = np.asarray(reached.spray_on, bool)[idx]
        out.append(RobotProgram(
            name=tr.name, joint_names=tuple(tr.joint_names), time_s=np.asarray(tr.time_s, float),
            q=np.asarray(tr.q, float), world_from_tool=np.asarray(reached.world_from_tool, float)[idx],
            spray_on=spray, flow_cm3_min=np.where(spray, flow_scale[idx] * float(nominal_flow_cm3_min), 0.0),
            cell=np.asarray(reached.cell_id, np.int64)[idx], pass_id=np.asarray(reached.pass_id, np.int64)[idx],
            world_from_rail=np.asarray(world_from_rail[tr.name], float)))
    return out


def load_programs(run_dir: str | Path, *, force: bool = False) -> tuple[list[RobotProgram], dict]:
    """The programs a run left in ``run_dir`` and their metadata.

    Refused (``InputError``) when the run had no robots, or when sprayed waypoints were not reached
    (the program would leave paint out), unless ``force``.
    """
    d = Path(run_dir)
    if not d.is_dir():
        raise InputError(f"run folder not found: {d}")
    f = d / PROGRAM_FILE
    if not f.is_file():
        if (d / "score.json").is_file():
            raise InputError(f"{d} holds a run without robots (--no-robot): there is no robot program to export; "
                             "run it with the robots")
        raise InputError(f"{d} holds no finished run (no score.json, no {PROGRAM_FILE})")
    try:
        with np.load(f) as z:
            arrays = {k: z[k] for k in z.files}
        programs = programs_from_arrays(arrays)
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"cannot read {f}: {exc}") from None
    meta = programs_meta(arrays)
    missed = int(meta.get("unreachable_spraying", 0))
    if missed and not force:
        raise InputError(f"{d}: {missed} sprayed waypoints were not reached by any robot, so the program would leave "
                         "paint out; fix the booth or pass --force to export what was reached")
    return programs, meta
