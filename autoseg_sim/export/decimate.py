"""Thin a tool path to a program a controller accepts, keeping what the paint depends on.

A sample is dropped when it lies within ``tolerance_m`` (0.5 mm) of the straight segment between the
samples kept around it and its tool axis within ``angle_tolerance_deg`` of the interpolated one
(Ramer-Douglas-Peucker, run between the samples that must stay).  Always kept: the first and last
sample, every spray switch, every change of flow, of cell or of pass, and every sample where the
speed of the leaving segment changes by more than ``speed_rtol`` -- so the spray switches stay where
they are and each kept motion has one speed.

Example
-------
>>> import numpy as np
>>> P = np.c_[np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)]
>>> P[50, 1] = 0.002                                # one sample 2 mm off the line
>>> keep_rows(P, np.tile([0.0, 0, 1], (101, 1)), np.r_[np.zeros(30, bool), np.ones(71, bool)]).tolist()
[0, 30, 49, 50, 51, 100]
"""
from __future__ import annotations

import numpy as np

TOLERANCE_M = 0.5e-3
ANGLE_TOLERANCE_DEG = 0.5
SPEED_RTOL = 0.01


def _must_keep(n: int, spray, flow, cell, pass_id, speed, speed_rtol: float) -> np.ndarray:
    keep = np.zeros(n, bool)
    if n:
        keep[[0, n - 1]] = True
    for a in (spray, flow, cell, pass_id):
        if a is not None:
            a = np.asarray(a)
            keep[1:] |= a[1:] != a[:-1]
    if speed is not None and n > 2:
        v = np.asarray(speed, float)[:-1]  # the leaving segment's speed
        ref = np.maximum(np.abs(v[:-1]), 1e-9)
        keep[1:-1] |= np.abs(v[1:] - v[:-1]) > speed_rtol * ref
    return keep


def _rdp(P: np.ndarray, A: np.ndarray, lo: int, hi: int, tol: float, cos_tol: float, keep: np.ndarray) -> None:
    stack = [(lo, hi)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        seg = P[b] - P[a]
        L2 = float(seg @ seg)
        X = P[a + 1:b] - P[a]
        t = np.clip(X @ seg / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(X))
        dist = np.linalg.norm(X - t[:, None] * seg, axis=1)
        axis = (1 - t)[:, None] * A[a] + t[:, None] * A[b]
        axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-12)
        cosang = np.einsum("ij,ij->i", axis, A[a + 1:b])
        bad = (dist > tol) | (cosang < cos_tol)
        if not bad.any():
            continue
        score = dist / tol + np.where(cosang < cos_tol, 1.0 + (cos_tol - cosang), 0.0)
        m = a + 1 + int(np.argmax(np.where(bad, score, -1.0)))
        keep[m] = True
        stack += [(a, m), (m, b)]


def keep_rows(positions_m: np.ndarray, tool_axes: np.ndarray, spray_on: np.ndarray, *, flow=None, cell=None,
              pass_id=None, speed_m_s=None, tolerance_m: float = TOLERANCE_M,
              angle_tolerance_deg: float = ANGLE_TOLERANCE_DEG, speed_rtol: float = SPEED_RTOL) -> np.ndarray:
    """Indices of the samples to keep, ascending.

    Parameters
    ----------
    positions_m : (k, 3) TCP positions, metres
    tool_axes : (k, 3) unit spray axes (the tool z axis)
    spray_on : (k,) bool; flow, cell, pass_id : (k,) optional, kept where they change
    speed_m_s : (k,) optional speed of the segment leaving each sample
    """
    P = np.asarray(positions_m, float)
    A = np.asarray(tool_axes, float)
    n = len(P)
    keep = _must_keep(n, spray_on, flow, cell, pass_id, speed_m_s, speed_rtol)
    cos_tol = float(np.cos(np.radians(angle_tolerance_deg)))
    anchors = np.flatnonzero(keep)
    for a, b in zip(anchors[:-1], anchors[1:]):
        _rdp(P, A, int(a), int(b), float(tolerance_m), cos_tol, keep)
    return np.flatnonzero(keep)


def decimate_program(program, **options):
    """``program`` (``export.program.RobotProgram``) at the rows ``keep_rows`` keeps."""
    rows = keep_rows(program.positions_m, program.world_from_tool[:, :3, 2], program.spray_on,
                     flow=program.flow_cm3_min, cell=program.cell, pass_id=program.pass_id,
                     speed_m_s=program.tcp_speed_m_s(), **options)
    return program.subset(rows)
