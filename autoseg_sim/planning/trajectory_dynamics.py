"""Bell acceleration and spray-axis turning rates of a timed trajectory, as a robot must realise them.

The bell moves linearly between waypoints (``autoseg_sim.trajectory``), so
segment ``i`` (waypoint ``i`` to ``i + 1``, duration ``dt_i``) has the
constant velocity ``v_i = (p[i+1] - p[i]) / dt_i``.  At an inner waypoint
``i`` the velocity changes from ``v_(i-1)`` to ``v_i``; the acceleration is
that change over the half segments on either side,

    a_i = (v_i - v_(i-1)) / ((dt_(i-1) + dt_i) / 2),

the same discretisation as the robots' time scaling uses for the joints
(``sim.time_scaling``: ``|v_i - v_(i-1)| <= amax (dt_(i-1) + dt_i) / 2``), so a
plan whose Cartesian accelerations stay within what the arm allows can be held
at its speed.  ``a_i`` is split into its *tangential* part (the change of
speed, ``(|v_i| - |v_(i-1)|)`` over the same time: what jitter in the speed
profile makes) and its *normal* part (``sqrt(|a|^2 - a_t^2)``, the centripetal
part: what bends in the path make; ``v^2 / R`` on a circle of radius ``R``).

The spray axis (tool z) is all that matters of the orientation of a rotary bell
(the robots leave the roll free, ``sim.ik``).  Segment ``i`` turns it by the
angle between ``z_i`` and ``z_(i+1)`` about ``z_i x z_(i+1)``: its angular
velocity ``w_i`` is that rotation vector over ``dt_i``, and its angular
acceleration at waypoint ``i`` is ``(w_i - w_(i-1))`` over the half segments.

A waypoint is *sprayed* when both its segments spray (inside a pass; the pass
ends, where the overshoots start, are not).

Example
-------
A bell on a circle of radius 0.5 m at 1 m/s, spray axis pointing at the centre:
centripetal acceleration v^2 / R = 2 m/s^2, no tangential part, the axis turns at
v / R = 2 rad/s without angular acceleration.

>>> import numpy as np
>>> th = np.linspace(0.0, 1.0, 201); t = 0.5 * th          # 0.5 m x 1 rad in 0.5 s
>>> P = 0.5 * np.c_[np.cos(th), np.sin(th), 0 * th]
>>> Z = -P / 0.5
>>> d = bell_dynamics(t, P, Z, np.ones(201, bool))
>>> bool(np.allclose(d.acceleration_m_s2[1:-1], 2.0, rtol=1e-4)), float(np.abs(d.tangential_m_s2).max()) < 1e-9
(True, True)
>>> bool(np.allclose(d.axis_rate_rad_s, 2.0, rtol=1e-4)), float(np.abs(d.axis_acceleration_rad_s2).max()) < 1e-6
(True, True)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class BellDynamics:
    """What ``bell_dynamics`` returns; waypoint arrays are ``(n,)`` with 0 at the first and last waypoint.

    acceleration_m_s2 : |a_i|, m/s^2
    tangential_m_s2 : signed rate of change of the speed at each waypoint, m/s^2
    normal_m_s2 : the part of |a_i| normal to the path, m/s^2
    axis_rate_rad_s : (n-1,) angular speed of the spray axis over each segment, rad/s
    axis_acceleration_rad_s2 : |dw_i| / ((dt_(i-1) + dt_i) / 2) at each waypoint, rad/s^2
    sprayed : (n,) bool, inner waypoints whose two segments spray
    sprayed_segments : (n-1,) bool, segments that spray
    """

    acceleration_m_s2: np.ndarray
    tangential_m_s2: np.ndarray
    normal_m_s2: np.ndarray
    axis_rate_rad_s: np.ndarray
    axis_acceleration_rad_s2: np.ndarray
    sprayed: np.ndarray
    sprayed_segments: np.ndarray

    def sprayed_percentiles(self, q=(50, 90, 99, 100)) -> dict[str, dict[str, float]]:
        """Percentiles ``q`` of each quantity over the sprayed waypoints (segments for the axis rate),
        as ``{name: {"p50": ..., ..., "max": ...}}`` (100 is named ``max``; NaN when nothing sprays)."""
        def stats(x):
            x = np.abs(np.asarray(x, float))
            names = ["max" if v == 100 else f"p{v:g}" for v in q]
            if len(x) == 0:
                return {k: float("nan") for k in names}
            return {k: float(v) for k, v in zip(names, np.percentile(x, q))}

        m, ms = self.sprayed, self.sprayed_segments
        return {"acceleration_m_s2": stats(self.acceleration_m_s2[m]),
                "tangential_m_s2": stats(self.tangential_m_s2[m]),
                "normal_m_s2": stats(self.normal_m_s2[m]),
                "axis_rate_rad_s": stats(self.axis_rate_rad_s[ms]),
                "axis_acceleration_rad_s2": stats(self.axis_acceleration_rad_s2[m])}


def _axis_rotation_vectors(Z: np.ndarray) -> np.ndarray:
    """(n-1, 3) rotation vector taking unit axis ``Z[i]`` to ``Z[i+1]`` by the shortest turn."""
    a, b = Z[:-1], Z[1:]
    c = np.cross(a, b)
    s = np.linalg.norm(c, axis=1)
    ang = np.arctan2(s, np.einsum("ij,ij->i", a, b))
    return np.divide(c * ang[:, None], s[:, None], out=np.zeros_like(c), where=s[:, None] > 1e-15)


def bell_dynamics(time_s, positions, spray_axes, spray_on) -> BellDynamics:
    """Bell acceleration and spray-axis turning rates at every waypoint (module doc).

    Parameters
    ----------
    time_s : (n,) seconds, strictly increasing
    positions : (n, 3) bell positions, metres
    spray_axes : (n, 3) spray axes (normalised here)
    spray_on : (n,) bool; segment i sprays when both its ends do

    Returns
    -------
    BellDynamics (SI units).
    """
    t = np.asarray(time_s, float).reshape(-1)
    P = np.asarray(positions, float)
    Z = np.asarray(spray_axes, float)
    s = np.asarray(spray_on, bool).reshape(-1)
    n = len(t)
    if P.shape != (n, 3) or Z.shape != (n, 3) or s.shape != (n,):
        raise InputError("bell_dynamics needs time_s (n,), positions (n, 3), spray_axes (n, 3), spray_on (n,)")
    if n > 1 and np.any(np.diff(t) <= 0):
        raise InputError("bell_dynamics: time_s must be strictly increasing")
    Z = Z / np.maximum(np.linalg.norm(Z, axis=1, keepdims=True), 1e-300)
    acc, tan, nor, alpha = (np.zeros(n) for _ in range(4))
    seg_spray = s[:-1] & s[1:] if n > 1 else np.zeros(0, bool)
    sprayed = np.zeros(n, bool)
    if n < 2:
        return BellDynamics(acc, tan, nor, np.zeros(0), alpha, sprayed, seg_spray)
    dt = np.diff(t)
    v = np.diff(P, axis=0) / dt[:, None]
    w = _axis_rotation_vectors(Z) / dt[:, None]
    if n > 2:
        half = 0.5 * (dt[:-1] + dt[1:])
        a = (v[1:] - v[:-1]) / half[:, None]
        acc[1:-1] = np.linalg.norm(a, axis=1)
        sp = np.linalg.norm(v, axis=1)
        tan[1:-1] = (sp[1:] - sp[:-1]) / half
        nor[1:-1] = np.sqrt(np.maximum(acc[1:-1] ** 2 - tan[1:-1] ** 2, 0.0))
        alpha[1:-1] = np.linalg.norm(w[1:] - w[:-1], axis=1) / half
        sprayed[1:-1] = seg_spray[:-1] & seg_spray[1:]
    return BellDynamics(acc, tan, nor, np.linalg.norm(w, axis=1), alpha, sprayed, seg_spray)


def trajectory_dynamics(trajectory) -> BellDynamics:
    """``bell_dynamics`` of a ``Trajectory`` (its times, bell positions, spray axes and spray state).

    Example
    -------
    >>> from autoseg_sim.trajectory import Trajectory
    >>> T = np.tile(np.eye(4), (4, 1, 1)); T[:, 0, 3] = [0.0, 0.1, 0.2, 0.3]
    >>> d = trajectory_dynamics(Trajectory.from_arrays([0.0, 0.1, 0.2, 0.3], T, [True] * 4))
    >>> d.acceleration_m_s2.tolist(), d.sprayed.tolist()
    ([0.0, 0.0, 0.0, 0.0], [False, True, True, False])
    """
    return bell_dynamics(trajectory.time_s, trajectory.positions, trajectory.spray_axes, trajectory.spray_on)
