"""Which robot paints which part of a cell that lies across the booth: the near half each.

In a two-sided booth a cell that spans the body (a roof, a hood, a bumper) is reachable by
both robots, and given whole to one of them the arm stretches across the body to paint
its far half.  There the elbow works close to the end of its reach, where a steady bell
speed needs fast-changing joint speeds: the acceleration limits then slow the whole pass
(on ``focus`` with the robots, at the scene resolution: 41 % of the sprayed length was
run slower, most of it on roof, hood and bonnet passes painted from the far side, the
worst joint the elbow).  Painting each cell in halves, every robot on its own side of
the plane halfway between the rails, keeps both arms in the middle of their reach and
shares the cell's time between them.

``midplane_labels`` gives each waypoint of such a cell the robot on its side, with a
dead band about the plane (a waypoint inside it keeps the label of the one before, so
a pass that runs along the plane is not handed back and forth).  ``handover_copies``
finds the sprayed segments whose ends go to different robots: the robot that takes
over also paints to the shared waypoint, so no stretch of the pass is lost at the
hand-over.  ``balancing_offset`` moves the plane so that the two robots' planned times
come out even: on ``focus``, segmented a little asymmetrically, the right robot had 346 s
planned and the left 307 s with the plane halfway (measured 2026-12-25).

Pure functions on arrays, no PyBullet.

Example
-------
>>> import numpy as np
>>> x = np.linspace(-1.0, 1.0, 11)              # one pass across the booth, robots at x = -2 and x = +2
>>> d = np.stack([np.abs(x + 2.0), np.abs(x - 2.0)])
>>> lab = midplane_labels(d, band_m=0.05)
>>> lab.tolist()
[0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1]
>>> handover_copies(lab, np.ones(10, bool), np.zeros(11, int)).tolist()   # robot 1 also paints waypoint 5
[5]
"""
from __future__ import annotations

import numpy as np

from ..errors import InputError


def midplane_labels(distances: np.ndarray, band_m: float = 0.05, offset_m: float = 0.0) -> np.ndarray:
    """The robot on each waypoint's side of the booth's midplane, with a dead band.

    Parameters
    ----------
    distances : (2, n) float, m: each waypoint's distance from the two robots' turret lines
        (the rails), in the order the waypoints are painted
    band_m : half width of the dead band about the midplane, m: a waypoint less than this
        nearer to the other robot keeps the label of the waypoint before it (the first one
        takes the nearer robot)
    offset_m : the plane moved this far towards robot 1 (m; negative: towards robot 0), so that
        robot 0 paints more of the cell (``balancing_offset``)

    Returns
    -------
    (n,) int64, 0 or 1: the robot of each waypoint.
    """
    d = np.asarray(distances, float)
    if d.ndim != 2 or d.shape[0] != 2:
        raise InputError(f"midplane_labels needs distances of shape (2, n), got {d.shape}")
    if not (band_m >= 0.0):
        raise InputError(f"midplane band must be >= 0 m, got {band_m!r}")
    s = 0.5 * (d[1] - d[0]) + float(offset_m)  # > 0: robot 0's side (signed distance from the plane)
    n = d.shape[1]
    if n == 0:
        return np.zeros(0, np.int64)
    # a label changes only where the signed distance leaves the band on the other side: forward
    # fill of the decided labels, the first waypoint taking its nearer robot when undecided
    decided = np.where(s > band_m, 0, np.where(s < -band_m, 1, -1))
    decided[0] = 0 if s[0] >= 0.0 else 1 if decided[0] < 0 else decided[0]
    last = np.maximum.accumulate(np.where(decided >= 0, np.arange(n), 0))
    out = decided[last]
    return out.astype(np.int64)


def handover_copies(labels: np.ndarray, segment_spray: np.ndarray, pass_key: np.ndarray) -> np.ndarray:
    """Waypoints the robot taking over a pass also paints to: the start of each sprayed hand-over.

    Parameters
    ----------
    labels : (n,) int, the robot of each waypoint (``midplane_labels``)
    segment_spray : (n-1,) bool, the segment from waypoint ``i`` to ``i+1`` sprays
    pass_key : (n,) int, the pass of each waypoint (a hand-over only within one pass)

    Returns
    -------
    (k,) int64: the waypoints ``i`` with ``labels[i] != labels[i+1]`` on a sprayed segment of one
    pass.  The robot of ``i+1`` paints from ``i`` as well (a copy of ``i`` in its sequence), so the
    segment ``i -> i+1`` is painted by it and the pass loses nothing at the hand-over.
    """
    lab = np.asarray(labels)
    seg = np.asarray(segment_spray, bool)
    key = np.asarray(pass_key)
    if seg.shape != (max(len(lab) - 1, 0),) or key.shape != lab.shape:
        raise InputError(f"handover_copies: labels {lab.shape}, segment_spray {seg.shape} and pass_key "
                         f"{key.shape} do not match")
    if len(lab) < 2:
        return np.zeros(0, np.int64)
    return np.flatnonzero((lab[:-1] != lab[1:]) & seg & (key[:-1] == key[1:])).astype(np.int64)


def balancing_offset(cells, fixed_s, max_offset_m: float, band_m: float = 0.05) -> float:
    """The shift of the midplane (``midplane_labels``' ``offset_m``) within ``+-max_offset_m`` that shares
    the planned time most evenly between the two robots.

    Parameters
    ----------
    cells : sequence of ``(distances (2, n), seconds (n,))``: the cells painted in halves, each with its
        waypoints' distances from the two rails and the planned time that follows each waypoint
    fixed_s : (2,) float, s: the planned time each robot has in the cells it paints whole
    max_offset_m : largest shift either way, m (0: the plane halfway between the rails)

    Returns
    -------
    float, m.  Robot 0's share grows with the offset (a waypoint changes sides once, at most, as the
    plane sweeps over it), so the even share is found by bisection; where even the largest shift
    leaves one robot the longer time, it is the largest shift that way.

    >>> x = np.linspace(-1.0, 1.0, 201)                   # one cell across the booth, rails at x = -2, +2
    >>> d = np.stack([np.abs(x + 2.0), np.abs(x - 2.0)])
    >>> off = balancing_offset([(d, np.ones(201))], [0.0, 40.0], 0.5)      # robot 1 already has 40 s
    >>> round(off, 2), int((midplane_labels(d, 0.05, off) == 0).sum())   # the band: robot 0 on to x = 0.2
    (0.15, 121)
    """
    fixed = np.asarray(fixed_s, float).reshape(2)
    if not (max_offset_m >= 0.0):
        raise InputError(f"midplane balancing shift must be >= 0 m, got {max_offset_m!r}")

    def excess(offset: float) -> float:  # robot 0's time over robot 1's
        load = fixed.copy()
        for d, w in cells:
            lab = midplane_labels(d, band_m, offset)
            load += np.bincount(lab, weights=np.asarray(w, float), minlength=2)
        return float(load[0] - load[1])

    lo, hi = -float(max_offset_m), float(max_offset_m)
    if not cells or max_offset_m == 0.0:
        return 0.0
    if excess(0.0) == 0.0:
        return 0.0
    if excess(hi) <= 0.0:
        return hi
    if excess(lo) >= 0.0:
        return lo
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if excess(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
