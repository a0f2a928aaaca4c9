"""A timed tool trajectory: what the planner produces and what the deposition integrates.

Waypoint ``i`` is the pose ``world_from_tool[i]`` (4x4; the tool frame's
origin is the bell cup, its z axis the spray axis pointing at the surface)
at time ``time_s[i]``.  The bell moves linearly in position and by slerp in
orientation between waypoints.  Segment ``i`` (from waypoint ``i`` to
``i + 1``) sprays when both ``spray_on[i]`` and ``spray_on[i + 1]`` are true,
so a pass painted from waypoint ``a`` to ``b`` sprays exactly over
``[time_s[a], time_s[b]]`` and the turn after it does not.

``cell_id`` and ``pass_id`` tag each waypoint with the planner's cell and pass
(-1 for air moves and turns).

``flow_scale`` is the paint flow at each waypoint relative to the ``[spray]``
flow rate (default 1): segment ``i`` sprays at ``flow_scale[i]`` times the
nominal flow (the value at its start, as a brush set at a waypoint holds until
the next one), so the film it lays scales with it.  A robot that must run a
pass slower than planned keeps the film by scaling the flow of that pass by
the same factor (a brush change per pass).

Example
-------
>>> import numpy as np
>>> T = np.tile(np.eye(4), (3, 1, 1)); T[:, 0, 3] = [0.0, 0.5, 1.0]
>>> traj = Trajectory.from_arrays([0.0, 0.5, 1.0], T, [True, True, True])
>>> traj.speed_m_s.tolist(), traj.sprayed_length_m
([1.0, 1.0, 1.0], 1.0)
"""
from __future__ import annotations

import os
from functools import cached_property
from pathlib import Path
from typing import Mapping

import numpy as np

from .atomic_io import write_npz
from .errors import InputError


def _ro(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


class Trajectory:
    """Immutable timed sequence of tool poses with spray state and cell/pass tags.

    Parameters
    ----------
    time_s : (n,) float, seconds, strictly increasing
    world_from_tool : (n, 4, 4) float, rigid transforms (metres)
    spray_on : (n,) bool
    cell_id, pass_id : (n,) int, optional (default -1)
    flow_scale : (n,) float >= 0, optional (default 1): flow relative to the nominal flow rate
    """

    def __init__(self, time_s, world_from_tool, spray_on, cell_id=None, pass_id=None, flow_scale=None):
        t = np.array(time_s, dtype=np.float64).reshape(-1)
        T = np.array(world_from_tool, dtype=np.float64)
        s = np.array(spray_on, dtype=bool).reshape(-1)
        n = len(t)
        if n < 1:
            raise InputError("trajectory has no waypoints")
        if T.shape != (n, 4, 4):
            raise InputError(f"world_from_tool must have shape ({n}, 4, 4), got {T.shape}")
        if s.shape != (n,):
            raise InputError(f"spray_on must have shape ({n},), got {s.shape}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(T))):
            raise InputError("trajectory has NaN or inf values")
        if n > 1 and np.any(np.diff(t) <= 0):
            k = int(np.flatnonzero(np.diff(t) <= 0)[0])
            raise InputError(f"trajectory time_s must be strictly increasing (waypoint {k + 1})")
        R = T[:, :3, :3]
        err = np.abs(np.einsum("nji,njk->nik", R, R) - np.eye(3)).max(axis=(1, 2))
        if np.any(err > 1e-6) or np.any(np.linalg.det(R) < 0):
            k = int(np.flatnonzero((err > 1e-6) | (np.linalg.det(R) < 0))[0])
            raise InputError(f"world_from_tool[{k}] is not a rigid transform")
        if np.any(np.abs(T[:, 3, :] - [0, 0, 0, 1]) > 1e-9):
            raise InputError("world_from_tool last row must be [0, 0, 0, 1]")
        c = -np.ones(n, np.int64) if cell_id is None else np.array(cell_id, dtype=np.int64).reshape(-1)
        p = -np.ones(n, np.int64) if pass_id is None else np.array(pass_id, dtype=np.int64).reshape(-1)
        if c.shape != (n,) or p.shape != (n,):
            raise InputError("cell_id and pass_id must have one entry per waypoint")
        f = np.ones(n) if flow_scale is None else np.array(flow_scale, dtype=np.float64).reshape(-1)
        if f.shape != (n,):
            raise InputError(f"flow_scale must have shape ({n},), got {f.shape}")
        if not np.all(np.isfinite(f)) or np.any(f < 0):
            raise InputError("flow_scale must be finite and >= 0")
        object.__setattr__(self, "time_s", _ro(t))
        object.__setattr__(self, "world_from_tool", _ro(T))
        object.__setattr__(self, "spray_on", _ro(s))
        object.__setattr__(self, "cell_id", _ro(c))
        object.__setattr__(self, "pass_id", _ro(p))
        object.__setattr__(self, "flow_scale", _ro(f))

    def __setattr__(self, key, value):
        raise AttributeError("Trajectory is immutable")

    def __len__(self) -> int:
        return len(self.time_s)

    def __repr__(self) -> str:
        return f"Trajectory(waypoints={len(self)}, duration_s={self.duration_s:.3f})"

    @classmethod
    def from_arrays(cls, time_s, world_from_tool, spray_on, cell_id=None, pass_id=None,
                    flow_scale=None) -> "Trajectory":
        """Build a trajectory from plain arrays (so users can score their own paths)."""
        return cls(time_s, world_from_tool, spray_on, cell_id, pass_id, flow_scale)

    # ---------------------------------------------------------------- derived
    @cached_property
    def positions(self) -> np.ndarray:
        """(n, 3) bell positions in the world frame, metres."""
        return _ro(np.ascontiguousarray(self.world_from_tool[:, :3, 3]))

    @cached_property
    def spray_axes(self) -> np.ndarray:
        """(n, 3) unit spray axes (tool z) in the world frame."""
        return _ro(np.ascontiguousarray(self.world_from_tool[:, :3, 2]))

    @cached_property
    def segment_lengths_m(self) -> np.ndarray:
        """(n-1,) straight-line length of each segment, metres."""
        return _ro(np.linalg.norm(np.diff(self.positions, axis=0), axis=1))

    @cached_property
    def segment_spray(self) -> np.ndarray:
        """(n-1,) bool, segments that spray (both ends on)."""
        return _ro(self.spray_on[:-1] & self.spray_on[1:])

    @cached_property
    def segment_flow_scale(self) -> np.ndarray:
        """(n-1,) relative flow of each segment (``flow_scale`` at its start; 0 where it does not spray)."""
        return _ro(np.where(self.segment_spray, self.flow_scale[:-1], 0.0))

    @cached_property
    def speed_m_s(self) -> np.ndarray:
        """(n,) TCP speed: segment speed of the segment starting at each waypoint (last: previous)."""
        if len(self) == 1:
            return _ro(np.zeros(1))
        v = self.segment_lengths_m / np.diff(self.time_s)
        return _ro(np.r_[v, v[-1]])

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0])

    @property
    def path_length_m(self) -> float:
        """Total TCP path length including air moves, metres."""
        return float(self.segment_lengths_m.sum())

    @property
    def sprayed_length_m(self) -> float:
        """TCP path length with the spray on, metres."""
        return float(self.segment_lengths_m[self.segment_spray].sum())

    @property
    def spray_time_s(self) -> float:
        """Time with the spray on, seconds."""
        return float(np.diff(self.time_s)[self.segment_spray].sum())

    @property
    def nominal_spray_time_s(self) -> float:
        """Spray time weighted by the relative flow (the time at nominal flow that sprays as much), s."""
        if len(self) < 2:
            return 0.0
        return float(np.dot(np.diff(self.time_s), self.segment_flow_scale))

    def interpolate(self, t) -> np.ndarray:
        """(k, 4, 4) poses at times ``t`` (clamped to the trajectory), lerp position, slerp rotation."""
        from scipy.spatial.transform import Rotation, Slerp

        t = np.clip(np.asarray(t, dtype=np.float64).reshape(-1), self.time_s[0], self.time_s[-1])
        out = np.tile(np.eye(4), (len(t), 1, 1))
        if len(self) == 1:
            out[:] = self.world_from_tool[0]
            return out
        for k in range(3):
            out[:, k, 3] = np.interp(t, self.time_s, self.positions[:, k])
        rots = Rotation.from_matrix(self.world_from_tool[:, :3, :3])
        out[:, :3, :3] = Slerp(self.time_s, rots)(t).as_matrix()
        return out

    def summaries(self) -> dict[int, dict[str, float]]:
        """Per-cell summary keyed by cell id: passes, turns, sprayed length (m) and time (s)."""
        out: dict[int, dict[str, float]] = {}
        seg_cell = np.where(self.cell_id[:-1] == self.cell_id[1:], self.cell_id[:-1], -1)
        dt = np.diff(self.time_s)
        for c in np.unique(self.cell_id[self.cell_id >= 0]):
            passes = np.unique(self.pass_id[(self.cell_id == c) & (self.pass_id >= 0)])
            m = (seg_cell == c) & self.segment_spray
            out[int(c)] = {
                "passes": int(len(passes)),
                "turns": int(max(len(passes) - 1, 0)),
                "length_m": float(self.segment_lengths_m[m].sum()),
                "time_s": float(dt[m].sum()),
            }
        return out

    # -------------------------------------------------------------- file I/O
    def to_arrays(self) -> dict[str, np.ndarray]:
        return {
            "time_s": np.array(self.time_s),
            "world_from_tool": np.array(self.world_from_tool),
            "spray_on": np.array(self.spray_on),
            "speed_m_s": np.array(self.speed_m_s),
            "cell_id": np.array(self.cell_id),
            "pass_id": np.array(self.pass_id),
            "flow_scale": np.array(self.flow_scale),
        }

    def save(self, path: str | os.PathLike) -> None:
        """Write ``trajectory.npz`` atomically."""
        write_npz(path, self.to_arrays())

    @classmethod
    def from_mapping(cls, arrays: Mapping[str, np.ndarray]) -> "Trajectory":
        missing = [k for k in ("time_s", "world_from_tool", "spray_on") if k not in arrays]
        if missing:
            raise InputError(f"trajectory arrays lack {', '.join(missing)}")
        return cls(arrays["time_s"], arrays["world_from_tool"], arrays["spray_on"],
                   arrays.get("cell_id"), arrays.get("pass_id"), arrays.get("flow_scale"))

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Trajectory":
        """Read a trajectory written by ``save``."""
        path = Path(path)
        if not path.exists():
            raise InputError(f"trajectory file not found: {path}")
        try:
            with np.load(path) as z:
                return cls.from_mapping({k: z[k] for k in z.files})
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read trajectory {path}: {exc}") from None
