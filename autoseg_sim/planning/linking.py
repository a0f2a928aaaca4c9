"""Linking passes into one timed trajectory: overshoot, turns, air moves and the order of cells.

Within a cell (``cell_sequence``):

* passes are painted in order of their level (offset distance), back and
  forth: each pass starts at the end nearer to where the previous one
  finished;
* the fill passes (``Pass.fill``, the path stage's gap filling) are then
  moved, one at a time and either way round, to the place in the sequence
  where they add the least estimated link time (``shorter_pass_order`` with
  only them movable), starting from the level order and from the regular
  passes back and forth among themselves with the fill passes after them;
  the fastest in waypoint time of those and the level order is kept.  By
  level, a fill pass at a cell's tip or edge sits between two regular
  passes that end elsewhere, so it cost an air move or a long turn in and
  out: 0.7-1.0 s for 0.1 s of spraying.  Measured when this was written
  (``plan``, ideal trajectory, the film the same since no sprayed pose
  changes): cycle time CGAL sheet 1229 -> 973 s, Utah teapot 2007 ->
  1699 s, the TORCS car 1591 -> 1319 s, focus 658 -> 564 s.  Linking the
  three orders costs time: ``scripts/bench_plan.py`` on focus at 1.15M
  faces, side by side with the strict level order, linking 2.2 -> 4.0 s,
  the plan step 60.0 -> 60.9 s (49.9 s run alone).  Keeping only the
  start whose estimate is faster saves one of the three but gives away
  3-6 s of cycle (CGAL sheet 976 s, teapot 1706 s).
  ``pass_order = "strict_level"`` keeps every pass in the level order;
* with ``[plan] pass_order = "shortest"`` that order is then shortened
  (``shorter_pass_order``): moving one pass
  (either way round) elsewhere in the sequence or reversing a run of passes,
  whenever the estimated time of the moves between them (``link_time_s``: a
  turn where the ends are at most ``turn_max_m`` apart, else an air move)
  falls; the shortened sequence is kept when its waypoints really take less
  time than the level order's (turns that are not clear become air moves).
  Fill passes, ordered by the level of whichever family they come from,
  were the most air moves (CGAL sheet, ideal trajectory: 268 of the 317 air
  moves inside cells touched a fill pass, 393 s of a 1338 s cycle).  Measured
  when this was written (``simulate --no-robot``, same machine): cycle time
  CGAL sheet 1338 -> 918 s (air moves 353 -> 66), Utah teapot 2318 -> 1770 s,
  focus 670 -> 516 s, extruded_hole 98.8 -> 88.7 s, the film the same to
  the last digit (the order of passes changes no sprayed pose).  The raster
  planner links its passes here too and gains more: CGAL sheet 967 -> 468 s
  (air moves 115 -> 6), teapot 1098 -> 1017 s, focus 526 -> 317 s,
  extruded_hole 121 -> 76 s.  It is not the default: the robots follow the
  shortened order worse (regression cases with the robots: sphere_cap cv
  0.046 -> 0.113 with 98.4 -> 93.9 % of the waypoints reached, focus
  0.047 -> 0.058), so the order a robot can paint wins over the ideal cycle;
* a pass moves at ``speed_m_s`` times its ``Pass.speed_factor`` (1 unless
  the planner raised it, see ``offset_passes.area_speed_factors``);
* each open pass is extended at both ends by ``overshoot_m`` along its end
  tangent (in the tangent plane there, at the standoff), at the pass speed
  with the spray off, so that the speed is constant wherever the spray is
  on; the spray is on exactly over the pass (over the cell).  An extension
  that would bring the bell closer than ``clearance_m`` to the surface is
  shortened (bisection) until it does not.  Closed passes (loops) have no
  extension;
* consecutive passes are joined by a turn outside the cell: a cubic
  Hermite curve from the end of one extension, leaving along the pass
  direction, to the start of the next, arriving along its direction, with
  the spray off, at the pass speed, when the two ends are at most
  ``turn_max_m`` apart and the turn keeps ``clearance_m`` from the surface;
  otherwise an air move.

Air moves (``AirMover``): retract ``retract_m`` against the spray axis, move
in a straight line, approach; when the straight move would come closer than
``clearance_m`` to the surface, the move goes over the bounding box instead
(lift to ``retract_m`` beyond the box face along one of the six axis
directions, cross, come back), choosing the shortest such route that is
clear; if none is, the straight move is kept and counted as unclear.

Cells are ordered to keep air moves short (``order_sequences``): nearest
neighbour from every possible first cell, each cell painted forwards or
backwards, then 2-opt (reversing a run of cells also reverses each cell's
painting order).

Example
-------
>>> import numpy as np
>>> entries = np.array([[0.0, 0, 0], [5.0, 0, 0], [1.0, 0, 0]])   # three runs along x,
>>> exits = entries + [0.5, 0, 0]                                   # each 0.5 m long
>>> order_sequences(entries, exits)                                # 0, then 2, then 1: 0.5 + 3.5 m of moves
([0, 2, 1], [False, False, False])
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from .offset_passes import Pass
from .surface_speed import surface_speed_ratio
from .tool_poses import pass_tool_frames

#: Turning rate used to time pure re-orientations (rad/s).
ANGULAR_SPEED_RAD_S = math.pi


@dataclass
class Waypoints:
    """A run of waypoints: poses (k, 4, 4), spray (k,), cell (k,), pass (k,), the speed of each of
    the k - 1 segments (m/s), whether a segment keeps its speed exactly (passes and their
    overshoots; other segments also wait for the tool to turn, see ``times_for``) and the relative
    paint flow of each segment (``Pass.flow``; 1 where nothing else is set)."""

    W: np.ndarray
    spray: np.ndarray
    cell: np.ndarray
    pass_: np.ndarray
    seg_speed: np.ndarray
    seg_exact: np.ndarray = None
    seg_flow: np.ndarray = None

    def __post_init__(self):
        if self.seg_exact is None:
            self.seg_exact = np.zeros(max(len(self.W) - 1, 0), dtype=bool)
        if self.seg_flow is None:
            self.seg_flow = np.ones(max(len(self.W) - 1, 0))

    @property
    def flow_scale(self) -> np.ndarray:
        """(k,) relative flow per waypoint for ``Trajectory.flow_scale`` (segment i at waypoint i)."""
        return np.r_[self.seg_flow, 1.0] if len(self.W) else np.zeros(0)

    def __len__(self) -> int:
        return len(self.W)

    def reversed(self) -> "Waypoints":
        return Waypoints(self.W[::-1].copy(), self.spray[::-1].copy(), self.cell[::-1].copy(),
                         self.pass_[::-1].copy(), self.seg_speed[::-1].copy(), self.seg_exact[::-1].copy(),
                         self.seg_flow[::-1].copy())

    @staticmethod
    def join(parts: list["Waypoints"], link_speeds: list[float]) -> "Waypoints":
        """Concatenate runs; the segment from the end of part i to the start of part i+1 has
        ``link_speeds[i]``."""
        W = np.concatenate([p.W for p in parts])
        spray = np.concatenate([p.spray for p in parts])
        cell = np.concatenate([p.cell for p in parts])
        pid = np.concatenate([p.pass_ for p in parts])
        sp, ex, fl = [], [], []
        for i, p in enumerate(parts):
            sp.append(p.seg_speed)
            ex.append(p.seg_exact)
            fl.append(p.seg_flow)
            if i + 1 < len(parts):
                sp.append(np.array([link_speeds[i]]))
                ex.append(np.zeros(1, dtype=bool))
                fl.append(np.ones(1))
        return Waypoints(W, spray, cell, pid, np.concatenate(sp) if sp else np.zeros(0),
                         np.concatenate(ex) if ex else np.zeros(0, dtype=bool),
                         np.concatenate(fl) if fl else np.zeros(0))


def _unit(v):
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


def _slerp_rotations(R0: np.ndarray, R1: np.ndarray, u: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation, Slerp

    rots = Rotation.from_matrix(np.stack([R0, R1]))
    return Slerp([0.0, 1.0], rots)(np.clip(u, 0.0, 1.0)).as_matrix()


def _poses(P: np.ndarray, R: np.ndarray) -> np.ndarray:
    W = np.tile(np.eye(4), (len(P), 1, 1))
    W[:, :3, :3] = R
    W[:, :3, 3] = P
    return W


class ClearanceChecker:
    """Distance of points and straight moves to a surface (Open3D ``RaycastingScene``).

    Parameters
    ----------
    surface : Surface
    clearance_m : the smallest allowed distance, metres
    """

    def __init__(self, surface: Surface, clearance_m: float):
        import open3d as o3d

        self.clearance_m = float(clearance_m)
        self._o3d = o3d
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor(np.asarray(surface.vertices, dtype=np.float32)),
                                  o3d.core.Tensor(np.asarray(surface.faces, dtype=np.uint32)))
        self.bounds = np.asarray(surface.bounds, dtype=np.float64)

    def distance(self, points) -> np.ndarray:
        P = np.asarray(points, dtype=np.float32).reshape(-1, 3)
        if len(P) == 0:
            return np.zeros(0)
        return self._scene.compute_distance(self._o3d.core.Tensor(P)).numpy().astype(np.float64)

    def points_clear(self, points) -> bool:
        return bool(np.all(self.distance(points) >= self.clearance_m - 1e-9))

    def segment_samples(self, a, b) -> np.ndarray:
        a, b = np.asarray(a, float), np.asarray(b, float)
        L = float(np.linalg.norm(b - a))
        n = max(2, int(math.ceil(L / max(0.5 * self.clearance_m, 1e-3))) + 1)
        u = np.linspace(0.0, 1.0, n)[:, None]
        return a + u * (b - a)

    def polyline_clear(self, points) -> bool:
        P = np.asarray(points, float)
        if len(P) < 2:
            return self.points_clear(P)
        S = np.concatenate([self.segment_samples(P[i], P[i + 1]) for i in range(len(P) - 1)])
        return self.points_clear(S)


class AirMover:
    """Retract, move and approach between two poses, keeping clear of the surface (module doc)."""

    def __init__(self, checker: ClearanceChecker | None, retract_m: float, speed_m_s: float,
                 step_m: float = 0.05):
        self.checker = checker
        self.retract_m = float(retract_m)
        self.speed_m_s = float(speed_m_s)
        self.step_m = float(step_m)
        self.unclear = 0
        self.count = 0

    def route(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        """Via points (excluding ``a`` and ``b``) of the shortest clear route from a to b."""
        ck = self.checker
        if ck is None or ck.polyline_clear([a, b]):
            return []
        lo, hi = ck.bounds
        best = None
        for k in range(3):
            for sign in (1, -1):
                lvl = hi[k] + self.retract_m if sign > 0 else lo[k] - self.retract_m
                a2, b2 = a.copy(), b.copy()
                a2[k] = max(a[k], lvl) if sign > 0 else min(a[k], lvl)
                b2[k] = max(b[k], lvl) if sign > 0 else min(b[k], lvl)
                path = [a, a2, b2, b]
                L = sum(float(np.linalg.norm(path[i + 1] - path[i])) for i in range(3))
                if best is not None and L >= best[0]:
                    continue
                if ck.polyline_clear(path):
                    best = (L, [a2, b2])
        if best is None:
            self.unclear += 1
            return []
        return best[1]

    def move(self, A: np.ndarray, B: np.ndarray) -> Waypoints:
        """Waypoints strictly between poses A and B (retract point, vias, approach point)."""
        self.count += 1
        pa = A[:3, 3] - self.retract_m * A[:3, 2]
        pb = B[:3, 3] - self.retract_m * B[:3, 2]
        vias = self.route(pa, pb)
        P = np.stack([pa] + vias + [pb])
        # sample the route every ``step_m``, so that a robot interpolating its joints between
        # consecutive waypoints stays close to this clear Cartesian route
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        n_sub = np.ones(len(seg), np.int64)
        if self.step_m > 0:
            n_sub = np.maximum(1, np.ceil(seg / self.step_m).astype(np.int64))
        dense = [P[:1]]
        for i, m in enumerate(n_sub):
            t = (np.arange(1, m + 1) / m)[:, None]
            dense.append(P[i] + t * (P[i + 1] - P[i]))
        P = np.concatenate(dense)
        seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        u = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(P))
        R = _slerp_rotations(A[:3, :3], B[:3, :3], u)
        k = len(P)
        return Waypoints(_poses(P, R), np.zeros(k, bool), -np.ones(k, np.int64), -np.ones(k, np.int64),
                         np.full(k - 1, self.speed_m_s))


@dataclass(frozen=True)
class LinkOptions:
    """Options of the in-cell linking (metres and m/s)."""

    standoff_m: float
    speed_m_s: float
    overshoot_m: float
    turn_max_m: float
    clearance_m: float
    turn_samples: int = 9
    speed_reference: str = "surface"
    smoothing_m: float = 0.0  # Gaussian smoothing of the tool path along each pass (tool_poses.smooth_pass)
    axis_smoothing_m: float | None = None  # of the spray axis (tool_poses.pass_tool_frames; None: smoothing_m)
    speed_smoothing_m: float = 0.0  # window of the surface speed ratio (surface_speed.surface_speed_ratio)
    pass_order: str = "level"  # fill passes moved where they cost least; "strict_level": every pass by level;
    # "shortest": the level order shortened by shorter_pass_order ([plan] pass_order)


def order_passes(passes: list[Pass], start: np.ndarray | None = None) -> list[tuple[int, bool]]:
    """Painting order of a cell's passes: by level, each starting at its end nearer the previous
    finish.  Returns ``(index, reversed)`` pairs."""
    if not passes:
        return []
    order = sorted(range(len(passes)), key=lambda i: (passes[i].level_m, -passes[i].length_m))
    out = []
    cur = None if start is None else np.asarray(start, float)
    for i in order:
        p = passes[i]
        if p.closed or cur is None:
            rev = False
            if cur is not None and not p.closed:
                rev = np.linalg.norm(p.points[-1] - cur) < np.linalg.norm(p.points[0] - cur)
        else:
            rev = bool(np.linalg.norm(p.points[-1] - cur) < np.linalg.norm(p.points[0] - cur))
        out.append((i, rev))
        pts = p.points[::-1] if rev else p.points
        cur = pts[0] if p.closed else pts[-1]
    return out


def link_time_s(distance_m, turn_max_m: float, speed_m_s: float, retract_m: float, air_speed_m_s: float):
    """Estimated time (s) of the move between two pass ends ``distance_m`` apart (array or float).

    A turn (ends at most ``turn_max_m`` apart) takes about the distance at the pass speed; an air
    move retracts, moves and approaches: the distance plus twice ``retract_m`` at the air speed.
    (Both leave out the time the tool takes to turn, about the same for either.)

    Example
    -------
    >>> link_time_s(np.array([0.1, 0.5]), 0.35, 0.5, 0.15, 1.0).round(3).tolist()
    [0.2, 0.8]
    """
    d = np.asarray(distance_m, dtype=np.float64)
    return np.where(d <= turn_max_m, d / speed_m_s, (d + 2.0 * retract_m) / air_speed_m_s)


def shorter_pass_order(entries, exits, order: list[tuple[int, bool]], link_time,
                       max_rounds: int = 50, movable=None) -> list[tuple[int, bool]]:
    """A painting order of runs no slower than ``order`` by the estimated link times.

    Parameters
    ----------
    entries, exits : (k, 3) where run i starts and ends painted forwards (a reversed run starts at its
        exit); metres
    order : the starting order, ``(run, reversed)`` pairs covering every run once
    link_time : callable, distances (array, m) -> times (array, s), e.g. ``link_time_s`` bound to the
        link options
    max_rounds : at most this many rounds of improvement
    movable : (k,) bool, the runs that may move (None: all); when given, only those runs are moved
        (either way round) and no run of positions is reversed, so the others keep their order and
        direction

    Each round tries, for every position, moving that run (either way round) to the place between
    two others where it adds the least time, and reversing every run of consecutive positions
    (2-opt); a change is made only where it saves more than a microsecond, so the order only gets
    faster and a regular back-and-forth stays as it is.

    Example
    -------
    Three parallel passes 0.1 m apart given in the order 0, 2, 1: back and forth across them again.

    >>> E = np.array([[0.0, 0, 0], [0, 0.1, 0], [0, 0.2, 0]]); X = E + [1.0, 0, 0]
    >>> t = lambda d: np.where(d <= 0.3, d, d + 1.0)
    >>> shorter_pass_order(E, X, [(0, False), (2, True), (1, False)], t)
    [(2, True), (1, False), (0, True)]
    """
    E = np.asarray(entries, dtype=np.float64).reshape(-1, 3)
    X = np.asarray(exits, dtype=np.float64).reshape(-1, 3)
    k = len(E)
    seq = [int(i) for i, _ in order]
    rev = [bool(r) for _, r in order]
    if sorted(seq) != list(range(k)):
        raise InputError("shorter_pass_order: the order must hold every run exactly once")
    if k < 3:
        return list(zip(seq, rev))
    Q = np.concatenate([E, X])  # node i: entry of run i forwards, node k + i: its exit
    C = np.asarray(link_time(np.linalg.norm(Q[:, None, :] - Q[None, :, :], axis=2)), dtype=np.float64)

    def start(i, r):  # node where run i begins
        return k + i if r else i

    def end(i, r):  # node where it ends
        return i if r else k + i

    eps = 1e-6
    for _ in range(max_rounds):
        improved = False
        # move one run elsewhere (or-opt)
        pos = 0
        while pos < len(seq):
            i, r = seq[pos], rev[pos]
            n = len(seq)
            if movable is not None and not movable[i]:
                pos += 1
                continue
            prev_end = end(seq[pos - 1], rev[pos - 1]) if pos > 0 else None
            next_start = start(seq[pos + 1], rev[pos + 1]) if pos + 1 < n else None
            removed = 0.0
            if prev_end is not None:
                removed += C[prev_end, start(i, r)]
            if next_start is not None:
                removed += C[end(i, r), next_start]
            if prev_end is not None and next_start is not None:
                removed -= C[prev_end, next_start]
            rest_s = seq[:pos] + seq[pos + 1:]
            rest_r = rev[:pos] + rev[pos + 1:]
            ends_ = np.array([end(a, b) for a, b in zip(rest_s, rest_r)])
            starts_ = np.array([start(a, b) for a, b in zip(rest_s, rest_r)])
            best = (removed - eps, None, None)
            for rr in (False, True):
                s_n, e_n = start(i, rr), end(i, rr)
                # slots: before the first (0), between q-1 and q (1..n-2), after the last (n-1)
                add = np.empty(len(rest_s) + 1)
                add[0] = C[e_n, starts_[0]]
                add[-1] = C[ends_[-1], s_n]
                if len(rest_s) > 1:
                    add[1:-1] = C[ends_[:-1], s_n] + C[e_n, starts_[1:]] - C[ends_[:-1], starts_[1:]]
                slot = int(np.argmin(add))
                if add[slot] < best[0] and not (slot == pos and rr == r):
                    best = (float(add[slot]), slot, rr)
            if best[1] is not None:
                slot, rr = best[1], best[2]
                seq = rest_s[:slot] + [i] + rest_s[slot:]
                rev = rest_r[:slot] + [rr] + rest_r[slot:]
                improved = True
            pos += 1
        # reverse a run of positions (2-opt)
        n = len(seq) if movable is None else 0
        for a in range(n - 1):
            for b in range(a + 1, n):
                if a == 0 and b == n - 1:
                    continue  # the whole sequence: the same moves
                before = after = 0.0
                if a > 0:
                    pe = end(seq[a - 1], rev[a - 1])
                    before += C[pe, start(seq[a], rev[a])]
                    after += C[pe, start(seq[b], not rev[b])]
                if b + 1 < n:
                    ns = start(seq[b + 1], rev[b + 1])
                    before += C[end(seq[b], rev[b]), ns]
                    after += C[end(seq[a], not rev[a]), ns]
                if after < before - eps:
                    seq[a:b + 1] = seq[a:b + 1][::-1]
                    rev[a:b + 1] = [not x for x in rev[a:b + 1][::-1]]
                    improved = True
        if not improved:
            break
    return list(zip(seq, rev))


def _travel_tangent(P: np.ndarray, N: np.ndarray, at_end: bool, reach: float) -> np.ndarray:
    """Unit travel direction at the start (or end) of a polyline, from the chord over ``reach``
    metres, projected onto the tangent plane there."""
    if at_end:
        P = P[::-1]
        N = N[::-1]
    seg = np.linalg.norm(np.diff(P, axis=0), axis=1)
    s = np.cumsum(seg)
    j = int(min(np.searchsorted(s, reach), len(P) - 2)) + 1
    d = P[j] - P[0]
    n = N[0]
    d = d - (d @ n) * n
    d = _unit(d)
    return -d if at_end else d


#: Bell acceleration the overshoots leave room for, m/s^2: at 1 m/s a pass needs 12.5 cm to reach
#: or leave its speed (the figure of issue 15 for the booth's painters).
BELL_ACCELERATION_M_S2 = 4.0


class CellLinker:
    """Builds the waypoints of one cell's passes (module doc)."""

    def __init__(self, options: LinkOptions, checker: ClearanceChecker | None, air: AirMover):
        self.o = options
        self.checker = checker
        self.air = air
        self.turns = 0
        self.shortened_overshoots = 0

    def _overshoot_length(self, W0: np.ndarray, direction: np.ndarray, speed_m_s: float = 0.0) -> float:
        """Overshoot beyond a pass end: ``overshoot_m``, at least the braking distance
        ``v^2 / (2 a)`` of the pass speed at ``BELL_ACCELERATION_M_S2`` (so the robot reaches and
        leaves the pass speed off the part), shortened where it would come too near the body."""
        L = self.o.overshoot_m
        if L > 0:
            L = max(L, speed_m_s ** 2 / (2.0 * BELL_ACCELERATION_M_S2))
        if L <= 0 or self.checker is None:
            return L
        p0 = W0[:3, 3]
        if self.checker.polyline_clear([p0, p0 + L * direction]):
            return L
        self.shortened_overshoots += 1
        lo, hi = 0.0, L
        for _ in range(12):
            m = 0.5 * (lo + hi)
            if self.checker.polyline_clear([p0, p0 + m * direction]):
                lo = m
            else:
                hi = m
        return lo

    def _pass_speeds(self, points: np.ndarray, W: np.ndarray, factor: float = 1.0,
                     scale: np.ndarray | None = None) -> np.ndarray:
        """Bell speed of each pass segment: constant (``speed_reference = "tool"``), or such that the
        pass point on the surface, i.e. the centre of the spray pattern, moves at ``speed_m_s``
        (``"surface"``): on a convex panel the bell, further from the centre of curvature, moves
        faster by (R + standoff) / R, so the film per pass is the same as on a plane; the ratio is
        taken over ``speed_smoothing_m`` (``surface_speed``).  Both times the pass's
        ``speed_factor`` (``factor``) and, per segment, ``scale`` ((k - 1,), the film speeds'
        ``Pass.segment_speed_scale``; None: 1)."""
        v0 = self.o.speed_m_s * float(factor)
        if scale is not None:
            v0 = v0 * np.asarray(scale, dtype=np.float64)
        v = np.broadcast_to(v0, (len(W) - 1,)).astype(np.float64)
        if self.o.speed_reference == "tool" or len(W) < 2:
            return v
        return v0 * surface_speed_ratio(points, W[:, :3, 3], self.o.speed_smoothing_m)

    def pass_waypoints(self, p: Pass, pass_id: int) -> Waypoints:
        """Waypoints of one pass in its point order: overshoot in, the pass, overshoot out."""
        o = self.o
        P, N, W = pass_tool_frames(p.points, p.normals, p.reference_tangents, p.closed, o.standoff_m, o.smoothing_m,
                                   o.axis_smoothing_m)
        flow = p.segment_flow()
        if p.closed:
            W = np.concatenate([W, W[:1]])
            k = len(W)
            pts = np.concatenate([P, P[:1]])
            if p.flow is not None:
                flow = np.r_[flow, 0.5 * (p.flow[-1] + p.flow[0])]
            else:
                flow = np.ones(k - 1)
            scale = None
            if p.speed_scale is not None:
                d = 1.0 / np.asarray(p.speed_scale, dtype=np.float64)
                scale = 2.0 / (d + np.roll(d, -1))
            return Waypoints(W, np.ones(k, bool), np.full(k, p.cell, np.int64), np.full(k, pass_id, np.int64),
                             self._pass_speeds(pts, W, p.speed_factor, scale), np.ones(k - 1, dtype=bool), flow)
        speeds = self._pass_speeds(P, W, p.speed_factor, None if p.speed_scale is None else p.segment_speed_scale())
        reach = min(max(2.0 * float(np.linalg.norm(P[1] - P[0])), 0.02), p.length_m)
        t0 = _travel_tangent(P, N, False, reach)
        t1 = _travel_tangent(P, N, True, reach)
        parts = [W]
        spray = [np.ones(len(W), bool)]
        seg_v = [speeds]
        L0 = self._overshoot_length(W[0], -t0, float(speeds[0]) if len(speeds) else o.speed_m_s)
        L1 = self._overshoot_length(W[-1], t1, float(speeds[-1]) if len(speeds) else o.speed_m_s)
        if L0 > 1e-9:  # the overshoots keep the speed of the pass end they extend
            w0 = W[0].copy()
            w0[:3, 3] -= L0 * t0
            parts.insert(0, w0[None])
            spray.insert(0, np.zeros(1, bool))
            seg_v.insert(0, speeds[:1] if len(speeds) else np.array([o.speed_m_s]))
        if L1 > 1e-9:
            w1 = W[-1].copy()
            w1[:3, 3] += L1 * t1
            parts.append(w1[None])
            spray.append(np.zeros(1, bool))
            seg_v.append(speeds[-1:] if len(speeds) else np.array([o.speed_m_s]))
        Wall = np.concatenate(parts)
        k = len(Wall)
        spray_all = np.concatenate(spray)
        seg_flow = np.ones(k - 1)
        on = np.flatnonzero(spray_all[:-1] & spray_all[1:])  # the pass's own segments, in order
        seg_flow[on] = flow[:len(on)]
        return Waypoints(Wall, spray_all, np.full(k, p.cell, np.int64), np.full(k, pass_id, np.int64),
                         np.concatenate(seg_v), np.ones(k - 1, dtype=bool), seg_flow)

    def turn(self, A: np.ndarray, tA: np.ndarray, B: np.ndarray, tB: np.ndarray, cell: int) -> Waypoints | None:
        """Waypoints strictly between the end pose A (leaving along tA) and the start pose B (arriving
        along tB), or None when a turn is not possible (too far or not clear)."""
        pa, pb = A[:3, 3], B[:3, 3]
        L = float(np.linalg.norm(pb - pa))
        if L > self.o.turn_max_m:
            return None
        n = max(2, int(self.o.turn_samples))
        u = np.linspace(0.0, 1.0, n + 2)[1:-1]
        h00 = 2 * u**3 - 3 * u**2 + 1
        h10 = u**3 - 2 * u**2 + u
        h01 = -2 * u**3 + 3 * u**2
        h11 = u**3 - u**2
        scale = max(L, 1e-6)
        P = (h00[:, None] * pa + h10[:, None] * scale * tA + h01[:, None] * pb + h11[:, None] * scale * tB)
        if self.checker is not None and not self.checker.polyline_clear(np.concatenate([[pa], P, [pb]])):
            return None
        R = _slerp_rotations(A[:3, :3], B[:3, :3], u)
        self.turns += 1
        return Waypoints(_poses(P, R), np.zeros(n, bool), np.full(n, cell, np.int64), -np.ones(n, np.int64),
                         np.full(n - 1, self.o.speed_m_s))

    def cell_sequence(self, passes: list[Pass], pass_ids: list[int], cell: int) -> Waypoints:
        """All passes of a cell linked back and forth, in the level order, or in the fastest of it and the
        orders ``shorter_pass_order`` finds: with ``pass_order = "level"`` (and fill passes among them)
        moving only the fill passes, from the level order and from ``_regular_first``; with
        ``"shortest"`` moving any pass, from the level order (module doc)."""
        level = order_passes(passes)
        forward = {}
        reorder = self.o.pass_order == "shortest" or (self.o.pass_order == "level"
                                                        and any(p.fill for p in passes))
        if len(passes) >= 3 and reorder:
            for i, p in enumerate(passes):
                forward[i] = self.pass_waypoints(p, pass_ids[i])
            entries = np.stack([forward[i].W[0, :3, 3] for i in range(len(passes))])
            exits = np.stack([forward[i].W[-1, :3, 3] for i in range(len(passes))])
            for i, p in enumerate(passes):
                if p.closed:  # a loop starts and ends at the same place whichever way round
                    exits[i] = entries[i]
            o, air = self.o, self.air

            def link_time(d):
                return link_time_s(d, o.turn_max_m, o.speed_m_s, air.retract_m, air.speed_m_s)

            if o.pass_order == "shortest":
                candidates = [shorter_pass_order(entries, exits, level, link_time)]
            else:
                movable = np.array([p.fill for p in passes])
                candidates = [shorter_pass_order(entries, exits, start, link_time, movable=movable)
                              for start in (level, self._regular_first(passes, movable))]
            return self._fastest(passes, pass_ids, cell, [level] + candidates, forward)
        return self._sequence(passes, pass_ids, cell, level, forward)

    @staticmethod
    def _regular_first(passes: list[Pass], fill: np.ndarray) -> list[tuple[int, bool]]:
        """The regular passes back and forth among themselves by level, then the fill passes by level
        from where the last regular one ends (a start for moving the fill passes to where they cost least:
        by level the regular passes' directions are chosen around the fill passes between them)."""
        reg, fills = np.flatnonzero(~fill), np.flatnonzero(fill)
        out = [(int(reg[i]), r) for i, r in order_passes([passes[i] for i in reg])]
        end = None
        if out:
            last = passes[out[-1][0]]
            end = last.points[0] if out[-1][1] else last.points[-1]
        return out + [(int(fills[i]), r) for i, r in order_passes([passes[i] for i in fills], end)]

    def _fastest(self, passes: list[Pass], pass_ids: list[int], cell: int, orders: list[list[tuple[int, bool]]],
                 forward: dict[int, Waypoints]) -> Waypoints:
        """The sequence of the order whose waypoints take least time (the first of equals; ``orders[0]``,
        the level order, when no other is faster), with the turn and air-move counts of that one."""
        counts = (self.turns, self.air.count, self.air.unclear)
        best = None
        seen = []
        for order in orders:
            if order in seen:
                continue
            seen.append(order)
            self.turns, self.air.count, self.air.unclear = counts
            wp = self._sequence(passes, pass_ids, cell, order, forward)
            t = times_for(wp.W, wp.seg_speed, wp.seg_exact)[-1]
            if best is None or t < best[0]:
                best = (t, wp, (self.turns, self.air.count, self.air.unclear))
        self.turns, self.air.count, self.air.unclear = best[2]
        return best[1]

    def _sequence(self, passes: list[Pass], pass_ids: list[int], cell: int, order: list[tuple[int, bool]],
                  forward: dict[int, Waypoints]) -> Waypoints:
        """The passes linked in ``order`` (``forward``: waypoints already made of passes painted forwards)."""
        runs: list[Waypoints] = []
        links: list[float] = []
        prev_end = None
        prev_t = None
        for i, rev in order:
            p = passes[i].reversed() if rev else passes[i]
            wp = forward[i] if (not rev and i in forward) else self.pass_waypoints(p, pass_ids[i])
            if prev_end is not None:
                A = runs[-1].W[-1]
                B = wp.W[0]
                tB = _unit(wp.W[1, :3, 3] - wp.W[0, :3, 3]) if len(wp) > 1 else prev_t
                t = self.turn(A, prev_t, B, tB, cell)
                if t is None:
                    t = self.air.move(A, B)
                    runs.append(t)
                    links.append(self.air.speed_m_s)
                    links.append(self.air.speed_m_s)
                else:
                    runs.append(t)
                    links.append(self.o.speed_m_s)
                    links.append(self.o.speed_m_s)
            runs.append(wp)
            prev_t = _unit(wp.W[-1, :3, 3] - wp.W[-2, :3, 3]) if len(wp) > 1 else prev_t
            prev_end = wp.W[-1]
        if not runs:
            raise InputError(f"cell {cell} has no passes")
        return Waypoints.join(runs, links)


def order_sequences(entries, exits, max_two_opt_rounds: int = 50) -> tuple[list[int], list[bool]]:
    """Order runs to keep the moves between them short.

    ``entries[i]``/``exits[i]`` (k, 3): where run i starts and ends; a
    reversed run starts at its exit.  Nearest neighbour from every start
    (run and direction), the best kept, then 2-opt on the open path.
    Returns the order and a reversed flag per position.
    """
    E0 = np.asarray(entries, float)
    X0 = np.asarray(exits, float)
    k = len(E0)
    if k == 0:
        return [], []
    if k == 1:
        return [0], [False]

    def ends(i, rev):
        return (X0[i], E0[i]) if rev else (E0[i], X0[i])

    best = None
    starts = [(i, r) for i in range(k) for r in (False, True)]
    if k > 150:
        starts = starts[:2]
    for i0, r0 in starts:
        order, revs = [i0], [r0]
        left = set(range(k)) - {i0}
        cur = ends(i0, r0)[1]
        cost = 0.0
        while left:
            li = np.fromiter(left, dtype=np.int64)
            dE = np.linalg.norm(E0[li] - cur, axis=1)
            dX = np.linalg.norm(X0[li] - cur, axis=1)
            j = int(np.argmin(np.minimum(dE, dX)))
            rev = bool(dX[j] < dE[j])
            nxt = int(li[j])
            cost += float(min(dE[j], dX[j]))
            order.append(nxt)
            revs.append(rev)
            left.remove(nxt)
            cur = ends(nxt, rev)[1]
        if best is None or cost < best[0] - 1e-12:
            best = (cost, order, revs)
    _, order, revs = best

    def link(a, ra, b, rb):
        return float(np.linalg.norm(ends(b, rb)[0] - ends(a, ra)[1]))

    for _ in range(max_two_opt_rounds):
        improved = False
        for i in range(k - 1):
            for j in range(i + 1, k):
                # reverse positions i..j
                before = (link(order[i - 1], revs[i - 1], order[i], revs[i]) if i > 0 else 0.0) + \
                         (link(order[j], revs[j], order[j + 1], revs[j + 1]) if j + 1 < k else 0.0)
                after = (link(order[i - 1], revs[i - 1], order[j], not revs[j]) if i > 0 else 0.0) + \
                        (link(order[i], not revs[i], order[j + 1], revs[j + 1]) if j + 1 < k else 0.0)
                if after < before - 1e-12:
                    order[i:j + 1] = order[i:j + 1][::-1]
                    revs[i:j + 1] = [not r for r in revs[i:j + 1][::-1]]
                    improved = True
        if not improved:
            break
    return order, revs


def times_for(W: np.ndarray, seg_speed: np.ndarray, seg_exact: np.ndarray | None = None) -> np.ndarray:
    """(k,) waypoint times.

    A segment takes length / speed; segments not marked ``seg_exact``
    (turns and air moves) take at least the time to turn the tool at
    ``ANGULAR_SPEED_RAD_S``.  Passes keep their speed exactly: how fast the
    robot can follow is the simulation's time scaling's business.  Every
    segment takes at least a microsecond.
    """
    if len(W) == 1:
        return np.zeros(1)
    L = np.linalg.norm(np.diff(W[:, :3, 3], axis=0), axis=1)
    R0, R1 = W[:-1, :3, :3], W[1:, :3, :3]
    tr = np.einsum("nij,nij->n", R0, R1)  # trace(R0^T R1)
    ang = np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))
    exact = np.zeros(len(L), dtype=bool) if seg_exact is None else np.asarray(seg_exact, dtype=bool)
    dt = np.where(exact, L / seg_speed, np.maximum(L / seg_speed, ang / ANGULAR_SPEED_RAD_S))
    return np.concatenate([[0.0], np.cumsum(np.maximum(dt, 1e-6))])
