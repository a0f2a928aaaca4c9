"""Headless replay of a planned tool trajectory by the booth's robots.

``replay(surface, trajectory, config) -> ReplayResult`` (or a reusable
``Replayer``) finds what the robots can really do with a planned
``Trajectory``:

1. **Blocks and links.**  Waypoints of a cell, with the turns between its
   passes (cell id -1 between two waypoints of the same cell), form a block;
   the air moves between blocks are links.  A trajectory without cell ids is
   one block.
2. **Assignment.**  The blocks of a cell are solved by the robot whose rail is
   nearest (seeded IK from the robot's home pose with the carriage under the
   block's first waypoint, then each waypoint from the previous solution; see
   ``ik.IKSolver``) and checked for collisions with the body and itself; by the
   other robot too only when the nearest does not reach all of it without
   collision (``cell_scores`` is None for a robot not tried).  The bell is
   axisymmetric, so a solved pose that touches the body, or that jumps from the
   one before (a revolute joint steps more than ``JUMP_RAD``), is solved again
   with the target rolled about the spray axis (``COLLISION_ROLLS``) and the
   collision-free, or the smoothest, solution is kept; the last joint, when it
   only turns the bell about its axis, keeps its value (``ik.IKSolver``).  What the forward
   sweep leaves unreached is solved backwards from the waypoint after it, and a sprayed stretch
   that no sweep reaches from seeds spread over the joint ranges (``Replayer._fill_unreached``).
   Each cell goes to the robot with the larger fraction of its spraying waypoints reached without collision
   (ties: the robot whose rail is nearer).  A cell that neither robot reaches
   whole is split between the two, waypoint by waypoint, when the other robot
   reaches spraying waypoints the first does not (reported in ``split_cells``).  With
   ``split_at_midplane`` a cell across the booth is painted in halves instead, each robot its
   side of the plane between the rails (``midplane_split``; the plane moved up to
   ``midplane_balance_m`` so the robots' planned times come out even; the other robot takes what
   one does not reach, and the robot taking over a pass also paints from the other's last waypoint, so
   nothing of the pass is lost; also in ``split_cells``, and in ``midplane_cells``).  A link between blocks of
   one robot is flown by that robot (IK from the end of the previous block);
   a link between blocks of different robots is flown by neither (its
   waypoints are "unassigned", spray off, and counted).
3. **Between waypoints.**  The robot moves linearly in joint space.  Where a
   spraying segment's joint-interpolated motion (checked at 1/4, 1/2, 3/4) leaves
   the tolerance, IK waypoints are inserted (halving, up to ``max_subdivisions``).
4. **Time scaling** per robot to its velocity and acceleration limits, over the
   waypoints it reaches.  With ``hold_pass_speed`` (the default) every pass keeps its
   planned speed profile (``time_scaling.time_scale_passes``): all slowing goes into
   the overshoots, turns and air moves, and a pass the robot cannot hold at its profile
   runs uniformly slower by its factor ``k`` with its paint flow scaled by ``1 / k``
   (``flow_scale`` of the reached trajectory), so its dwell and film stay as planned,
   within the bell's flow range (``bell_flow_min_cm3_min``..``bell_flow_max_cm3_min``
   around the nominal ``[spray]`` flow; a pass that would need less flow than the bell
   gives is painted at the bell's lowest flow and reported as not held; on its segments
   that would still get more than ``OVERDOSE_CUT`` times their planned dwell the spray is
   turned off).  Without it,
   ``time_scaling.time_scale`` slows any segment where the limits need it.  Segments the robot
   skips (cells of the other robot, with its own unreachable waypoints next to them) become
   joint moves as fast as the limits allow; where such a move would touch the body or the robot
   itself it goes round through via poses (``joint_moves``, with ``route_joint_moves``:
   spray off, reported in ``joint_moves``); over a stretch of only its own unreachable
   waypoints it keeps the planned pace, passing them by joint interpolation between the reached neighbours (the
   reached trajectory shows the bell where it really is there, spray off).
   The robots run in parallel, each from t = 0: the cycle time is the longest
   robot time.
5. **Schedule** (``schedule.schedule_apart``, with ``schedule_robots``): where the
   two robots would come within ``collision_margin_m`` of each other on the common
   timeline, one of them waits, with its spray off, at a state before the motion
   that leads into the conflict (the one whose wait lengthens the cycle least),
   until no robot-robot contact is left or the tries run out (``schedule_residual``).
   A wait is a repeated state in the robot's track and a spray-off copy of the
   waiting pose in ``reached`` (planned index -1), so the robot's times, the cycle
   time and the recording include it while the sprayed segments, and so the film,
   stay the same.  Reported: ``schedule_waits``, ``schedule_wait_s``.
6. **Collisions** of all robots at once, on their (scheduled) common timeline, sampled at
   every waypoint and every ``collision_step`` of joint motion in between
   (``schedule.sample_times``).  ``collisions`` counts the colliding samples; as samples are
   taken along the common timeline, that count moves with the timing of either robot, so
   ``collision_time_s`` (by kind: ``collision_time_body_s``, ``collision_time_robot_s``) also
   gives the seconds of the timeline in contact (each sample standing for half the time to its
   neighbours), which compares runs of different timings.

The result's ``reached`` trajectory is what the deposition integrates: the
reached tool poses (FK), the scaled segment durations, spray off at every
waypoint that is unreachable or not executed.  It keeps the planned order
(robot after robot where the plan alternates), so its ``duration_s`` is the
sum of the robots' times, not the cycle time; the film only depends on the
poses and the durations of the spraying segments.  Where a split cell hands
over from one robot to the other, a spray-off copy of the first pose of the
new robot is inserted so that no segment sprays between two robots; where a robot
waits (step 5), a spray-off copy of its pose ends the wait.

Nothing is dropped silently: every planned waypoint appears in ``reached``
(executed or not), and the ``report`` counts what was not reached, not
executed, inserted, slowed down and in collision.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..geometry.surface import Surface
from ..trajectory import Trajectory
from .booth import Booth, SimRobot
from .config import RobotConfig
from .ik import IKSolution
from .joint_moves import route_move
from .midplane_split import balancing_offset, handover_copies, midplane_labels
from .schedule import START, Schedule, held_timeline, sample_times, schedule_apart
from .time_scaling import TimeScaling, time_scale, time_scale_passes, uniform_factor

#: Planned duration given to a joint move the robot makes between blocks it skips,
#: seconds; the time scaling stretches it to what the limits allow.
JOINT_MOVE_DT_S = 1e-3
_INTERP_FRACTIONS = (0.25, 0.5, 0.75)
#: Inside a stretch of unreachable waypoints the IK retries (home seed, rolled targets)
#: are made at the first failure and then at every this many waypoints.
RETRY_EVERY = 4
#: Rolls about the spray axis (rad) tried, in order, for a reached pose that collides: the bell is
#: axisymmetric, so each is the same spray pose with the wrist and arm elsewhere.
COLLISION_ROLLS = (math.pi, math.pi / 2, -math.pi / 2)
#: Carriage shifts along the rail (m) tried, in order, when no roll frees a colliding pose: the arm
#: then reaches the same spray pose from further along the car.
COLLISION_RAIL_SHIFTS_M = (0.4, -0.4, 0.8, -0.8)
#: Planned index offset of a hand-over copy (``midplane_split``): the robot taking over a pass paints
#: from the last waypoint of the other, as a state just after it (not an executed planned waypoint).
HANDOVER_EPS = 1e-6
#: Largest step of a revolute joint between two consecutive solved waypoints (rad) that is not a
#: jump (waypoints are a few cm apart: a smooth pass moves a joint by hundredths of a radian).
JUMP_RAD = 0.2
#: The schedule's robot-robot checks ask for the robots' distance up to this far (m), and skip the
#: samples until the motion since could have closed it (``Replayer._robot_contact``).
CONTACT_LOOKAHEAD_M = 1.0
#: Largest step of the carriage's offset from the bell along the rail between two waypoints of a
#: pass (m) that ``choose_rail_per_pass`` leaves as it is.  Waypoints 2.5 cm apart at 0.75 m/s are
#: 33 ms apart: a 5 mm step there and back is 4.5 m/s^2 on the carriage, over its 4 m/s^2 limit.
RAIL_OFFSET_STEP_M = 0.005
#: Shifts of a pass's carriage profile (m along the rail) that ``choose_rail_per_pass`` also tries:
#: at 1 m from the wrist, 0.3 m turns the forearm by about 17 degrees, and so the wrist's bend.
PASS_RAIL_SHIFTS_M = (0.15, -0.15, 0.3, -0.3)
#: Seeds spread over the joint ranges tried on a stretch of sprayed waypoints that no seeded sweep
#: reaches (``Replayer._fill_unreached``).  On ``focus`` (2026-12-25) the unreached waypoints under
#: the front bumper lip were reached from 2 to 91 of 200 such seeds, one in ten on average.
RESTART_SEEDS = 48
#: Planned index offset between the via states of a routed joint move (``joint_moves``): they sort
#: just after the state the move starts from, before any planned waypoint after it.
VIA_EPS = 1e-4

#: A pass the robot cannot hold even at the bell's lowest flow (``flow_limited``) is slowed where the
#: limits need it; on a segment whose dwell (time x relative flow) comes out more than this many times
#: the planned one, the spray is turned off instead.  A segment's paint spreads over the pattern
#: (15 cm and more along the pass): leaving out a 1.5 cm segment takes about a tenth off the film
#: under it, while painting it at r times its dwell adds (r - 1) tenths, so past r = 2 the thin
#: spot is the smaller error.  On ``focus`` at 0.04 m, flow-limited fragments of 6-8 cm crawled at
#: 0.01-0.04 m/s for 0.3-0.7 s with the spray on (five times the planned dwell), each a spot 10-16
#: um over a 40 um target.  Cut segments are reported (``overdose_cut_length_m``).
OVERDOSE_CUT = 2.0


def _arm_step(robot: "SimRobot", q: np.ndarray, q_prev: np.ndarray) -> float:
    """Largest revolute-joint step from ``q_prev`` to ``q``, rad."""
    rev = ~np.asarray(robot.model.prismatic, bool)
    return float(np.max(np.abs(np.asarray(q)[rev] - np.asarray(q_prev)[rev])))


@dataclass
class _State:
    """One waypoint a robot executes (planned or inserted)."""

    pidx: float            # planned waypoint index, fractional for inserted waypoints
    t_plan: float          # planned time, seconds
    T_plan: np.ndarray     # planned world_from_tool (4, 4)
    sol: IKSolution
    spray: bool            # planned spray state (off where the time scaling cuts an overdose, OVERDOSE_CUT)
    cell: int
    pass_id: int
    untracked_before: bool = False  # the segment ending here is not tracked within tolerance
    flow: float = 1.0               # flow relative to the plan's (a pass run slower paints with less)
    via: bool = False               # a via pose of a routed joint move (``joint_moves``), spray off


@dataclass(frozen=True)
class RobotTrack:
    """The joint trajectory of one robot on its own timeline (from 0 s; robots run in parallel).

    Only the waypoints the robot reaches: ``time_s (k,)``, ``q (k, dof)``,
    ``planned_index (k,)`` float (fraction = inserted), ``reached_index (k,)`` index into
    ``ReplayResult.reached``, ``within_tolerance (k,)`` (all true), ``scaling`` (of the
    reached waypoints, before the schedule).  A scheduled wait is a repeated row (same ``q``
    and ``planned_index``; ``reached_index`` the spray-off copy that ends the wait).
    """

    name: str
    joint_names: tuple[str, ...]
    time_s: np.ndarray
    q: np.ndarray
    planned_index: np.ndarray
    reached_index: np.ndarray
    within_tolerance: np.ndarray
    scaling: TimeScaling
    velocity_limits: np.ndarray
    acceleration_limits: np.ndarray

    @property
    def duration_s(self) -> float:
        return float(self.time_s[-1] - self.time_s[0]) if len(self.time_s) else 0.0


@dataclass(frozen=True)
class ReplayResult:
    """What the robots did with a planned trajectory.

    ``reached``: the Trajectory to deposit (see module docstring).  Per waypoint of
    ``reached`` (N,): ``planned_index`` (float; -1 for hand-over and wait copies), ``robot``
    (index into ``robot_names``, -1 = not executed), ``within_tolerance``,
    ``position_error_m`` and ``angle_error_deg`` (NaN where not executed).
    ``tracks``: one ``RobotTrack`` per robot.  ``collision_events``: the first
    ``max_reported`` contacts (dicts).  ``report``: the plain dict for score.json.
    ``clearance``: each robot's clearance over its timeline (for the recording).
    """

    reached: Trajectory
    planned_index: np.ndarray
    robot: np.ndarray
    within_tolerance: np.ndarray
    position_error_m: np.ndarray
    angle_error_deg: np.ndarray
    robot_names: tuple[str, ...]
    tracks: tuple[RobotTrack, ...]
    collision_events: tuple[dict, ...]
    report: dict = field(default_factory=dict)
    #: robot name -> ``(time_s (m,), clearance_m (m,))``: the robot's smallest distance to the body or the
    #: other robot at every collision sample, on its own timeline (``RobotTrack.time_s``), capped at
    #: ``report["clearance_checked_m"]`` (empty without collision checks)
    clearance: dict = field(default_factory=dict)

    def joints_arrays(self) -> dict[str, np.ndarray]:
        """Arrays for ``DIR/joints.npz``: every robot's track, concatenated in robot order.

        ``joint_names (dof,)``, ``robot_names (R,)``, ``robot (K,)`` int, ``time_s (K,)``
        (each robot's own timeline), ``q (K, dof)``, ``planned_index (K,)``,
        ``reached_index (K,)``, ``within_tolerance (K,)``, ``velocity_limits (R, dof)``,
        ``acceleration_limits (R, dof)``.
        """
        dof = len(self.tracks[0].joint_names) if self.tracks else 0
        cat = (lambda xs, shape: np.concatenate(xs) if xs else np.zeros(shape))  # noqa: E731
        return {
            "joint_names": np.array(self.tracks[0].joint_names if self.tracks else [], dtype=str),
            "robot_names": np.array(self.robot_names, dtype=str),
            "robot": cat([np.full(len(t.time_s), k, np.int64) for k, t in enumerate(self.tracks)], (0,)).astype(np.int64),
            "time_s": cat([t.time_s for t in self.tracks], (0,)),
            "q": cat([t.q for t in self.tracks], (0, dof)),
            "planned_index": cat([t.planned_index for t in self.tracks], (0,)),
            "reached_index": cat([t.reached_index for t in self.tracks], (0,)).astype(np.int64),
            "within_tolerance": cat([t.within_tolerance for t in self.tracks], (0,)).astype(bool),
            "velocity_limits": np.array([t.velocity_limits for t in self.tracks]).reshape(-1, dof),
            "acceleration_limits": np.array([t.acceleration_limits for t in self.tracks]).reshape(-1, dof),
        }


# ------------------------------------------------------------------ helpers
def _owner_cells(cell_id: np.ndarray) -> np.ndarray:
    """(n,) cell a waypoint's block belongs to: its own cell, the cell around a turn
    (-1 between two waypoints of the same cell), or -1 for links between cells."""
    n = len(cell_id)
    idx = np.flatnonzero(cell_id >= 0)
    if len(idx) == 0:
        return np.full(n, -1, np.int64)
    pos = np.arange(n)
    k_prev = np.searchsorted(idx, pos, side="right") - 1
    k_next = np.searchsorted(idx, pos, side="left")
    prev_c = np.where(k_prev >= 0, cell_id[idx[np.clip(k_prev, 0, len(idx) - 1)]], -2)
    next_c = np.where(k_next < len(idx), cell_id[idx[np.clip(k_next, 0, len(idx) - 1)]], -3)
    return np.where(cell_id >= 0, cell_id, np.where(prev_c == next_c, prev_c, -1)).astype(np.int64)


def _runs(labels: np.ndarray) -> list[tuple[int, int, int]]:
    """Maximal runs ``(start, stop, label)`` of equal labels."""
    n = len(labels)
    if n == 0:
        return []
    cut = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts = np.r_[0, cut]
    stops = np.r_[cut, n]
    return [(int(a), int(b), int(labels[a])) for a, b in zip(starts, stops)]


def _rotation_power(R: np.ndarray, f: float) -> np.ndarray:
    """``R ** f`` for a rotation matrix: the rotation about the same axis by ``f`` times the angle."""
    c = min(1.0, max(-1.0, (np.trace(R) - 1.0) / 2.0))
    angle = math.acos(c)
    if angle < 1e-12:
        return np.eye(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    nw = np.linalg.norm(w)
    if nw < 1e-9:  # angle near pi: axis from the symmetric part
        B = (R + np.eye(3)) / 2.0
        axis = B[:, int(np.argmax(np.diag(B)))]
        axis = axis / np.linalg.norm(axis)
    else:
        axis = w / nw
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    a = f * angle
    return np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * (K @ K)


def _held_passes(seq: list, seg_spray: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int]], np.ndarray]:
    """The passes a robot's reached states run, for ``time_scaling.time_scale_passes``.

    ``seq``: the reached ``_State`` s of one robot in order.  A segment between two of them is
    held when it is a tracked sprayed stretch of one pass: consecutive in the plan (at most one
    planned segment apart, inserted states included), both spraying, the planned segment
    spraying, same cell and pass.  Returns ``pass_of_segment (len(seq) - 1,)`` (index into
    ``keys``, -1 free), ``keys`` [(cell, pass_id)] and each pass's held length ``(P,)`` in metres.
    """
    m = max(len(seq) - 1, 0)
    out = np.full(m, -1, np.int64)
    keys: dict[tuple[int, int], int] = {}
    lengths: list[float] = []
    for k in range(m):
        a, b = seq[k], seq[k + 1]
        if not (b.pidx - a.pidx <= 1.0 + 1e-9 and a.spray and b.spray and a.cell == b.cell
                and a.pass_id == b.pass_id and seg_spray[int(math.floor(a.pidx))] and not b.untracked_before):
            continue
        key = (a.cell, a.pass_id)
        if key not in keys:
            keys[key] = len(keys)
            lengths.append(0.0)
        out[k] = keys[key]
        lengths[keys[key]] += float(np.linalg.norm(b.T_plan[:3, 3] - a.T_plan[:3, 3]))
    return out, list(keys), np.array(lengths, float)


def _joint_moves(pidx: np.ndarray, reached: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The joint moves of one robot's state sequence: pairs of consecutive reached states between which
    the robot skips planned waypoints it does not execute (another robot's), its own unreached states
    in between or not.  Over a stretch of only its own unreachable waypoints it keeps the planned
    pace instead (no move).  ``pidx (n,)`` planned indices of the states in order, ``reached (n,)``;
    returns ``(from, to)`` state indices.

    >>> _joint_moves(np.array([0.0, 1.0, 2.0, 3.0, 9.0, 10.0]), np.array([1, 1, 0, 0, 1, 1], bool))
    (array([1]), array([4]))
    """
    ok = np.flatnonzero(reached)
    if len(ok) < 2:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    skip = np.r_[np.diff(pidx) > 1.0 + 1e-9, False]  # a skipped waypoint after state i
    cs = np.r_[0, np.cumsum(skip)]
    has = cs[ok[1:]] - cs[ok[:-1]] > 0
    return ok[:-1][has], ok[1:][has]


def _pass_runs(traj: Trajectory, indices: list[int]) -> list[list[int]]:
    """Maximal runs of ``indices`` (in their order, at least 3 long) that are consecutive waypoints of
    one sprayed pass."""
    runs: list[list[int]] = []
    cur: list[int] = []
    key = None
    for i in indices:
        k = (int(traj.cell_id[i]), int(traj.pass_id[i])) if traj.spray_on[i] else None
        if k is not None and cur and k == key and abs(i - cur[-1]) == 1:
            cur.append(i)
            continue
        if len(cur) >= 3:
            runs.append(cur)
        cur, key = ([i], k) if k is not None else ([], None)
    if len(cur) >= 3:
        runs.append(cur)
    return runs


def _smoothed(x: np.ndarray, w: int) -> np.ndarray:
    """``x (n,)`` smoothed by a moving average over ``w`` (odd) samples, the ends held.

    >>> _smoothed(np.array([0.0, 0.0, 3.0, 0.0, 0.0]), 3).tolist()
    [0.0, 1.0, 1.0, 1.0, 0.0]
    """
    pad = np.r_[np.full(w // 2, x[0]), x, np.full(w // 2, x[-1])]
    return np.convolve(pad, np.ones(w) / w, mode="valid")


def _offset_profiles(off: np.ndarray, step: float) -> list[np.ndarray]:
    """Smooth carriage-offset profiles (m, one per waypoint of a pass) to try for a pass whose solved
    offsets ``off (n,)`` step, in order: constant at the median, at the first and at the last offset,
    the straight ramp from the first to the last, and ``off`` smoothed by a moving average over a
    third of the pass (repeated until no step exceeds ``step``, at most 20 times); profiles closer
    than ``step`` everywhere to one before are left out.

    >>> [p.round(2).tolist() for p in _offset_profiles(np.array([0.0, 0.0, 0.3, 0.3]), 0.005)][:4]
    [[0.15, 0.15, 0.15, 0.15], [0.0, 0.0, 0.0, 0.0], [0.3, 0.3, 0.3, 0.3], [0.0, 0.1, 0.2, 0.3]]
    """
    off = np.asarray(off, float)
    n = len(off)
    out = [np.full(n, np.median(off)), np.full(n, off[0]), np.full(n, off[-1]), np.linspace(off[0], off[-1], n)]
    w = max(3, (n // 3) | 1)
    sm = off.copy()
    for _ in range(20):
        sm = _smoothed(sm, w)
        if np.max(np.abs(np.diff(sm)), initial=0.0) <= step:
            break
    out.append(sm)
    kept: list[np.ndarray] = []
    for p in out:
        if not any(np.max(np.abs(p - k)) <= step for k in kept):
            kept.append(p)
    return kept


def _mean_or_none(values: np.ndarray) -> float | None:
    """The mean of ``values`` as a float, or None where there are none."""
    return float(np.mean(values)) if len(values) else None


def _point_segment_distance(P: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = b - a
    L2 = float(d @ d)
    t = np.zeros(len(P)) if L2 == 0 else np.clip((P - a) @ d / L2, 0.0, 1.0)
    return np.linalg.norm(P - (a + t[:, None] * d), axis=1)


@dataclass
class _RobotTiming:
    """One robot's time scaling (``Replayer._time_scale_robot``): the scaling of its reached states,
    its gap segments (joint moves between blocks it skips), ``timeline`` (time and q of every
    state, reached or passed), the records of its passes run slower and its joint jumps."""

    scaling: TimeScaling
    gap: np.ndarray
    timeline: tuple[np.ndarray, np.ndarray]
    pass_records: list[dict]
    joint_jumps: int


def scheduled_timelines(states: list[list[_State]], timelines: list[tuple[np.ndarray, np.ndarray]],
                        sched: Schedule | None):
    """Each robot's timeline of all its states with the schedule's waits, and the waits by state.

    ``states``, ``timelines``: per robot, the states in order and ``(time (n,), q (n, dof))`` of
    every state; a wait of ``sched`` is at a reached state (its index among the reached ones) and
    delays every later state.  Returns ``(timelines, wait_after)``, ``wait_after[r]``: state index
    in ``states[r]`` -> wait there, seconds (``schedule.START``: before the robot's first state).
    """
    wait_after: list[dict[int, float]] = [dict() for _ in states]
    if sched is None:
        return list(timelines), wait_after
    out = []
    for r, (seq, (t, q)) in enumerate(zip(states, timelines)):
        reached_seq = np.flatnonzero([s_.sol.reached for s_ in seq])
        shift = np.zeros(len(seq))
        for w in sched.waits_of(r):
            i = START if w.index == START else int(reached_seq[w.index])
            wait_after[r][i] = wait_after[r].get(i, 0.0) + w.duration_s
            shift[i + 1:] += w.duration_s  # START: every state
        out.append((t + shift, q))
    return out, wait_after


@dataclass(frozen=True)
class AssembledReached:
    """What ``assemble_reached`` returns: the ``reached`` Trajectory, its per-waypoint ``arrays``
    (``planned_index``, ``robot``, ``within_tolerance``, ``position_error_m``, ``angle_error_deg``),
    per robot ``reached_index`` (index in ``reached`` of each state, -1 none) and ``wait_index``
    (state -> its wait copy), and the number of spray ``breaks`` inserted."""

    reached: Trajectory
    arrays: dict
    reached_index: list[np.ndarray]
    wait_index: list[dict[int, int]]
    breaks: int


def assemble_reached(traj: Trajectory, states: list[list[_State]], timelines: list[tuple[np.ndarray, np.ndarray]],
                     wait_after: list[dict[int, float]]) -> AssembledReached:
    """The reached trajectory in planned order (module doc): each robot's states at the spacing of
    its own timeline, robot after robot at the planned spacing, a spray-off copy where the spray
    would run across a hand-over or an untracked segment, a spray-off copy of the pose where a robot
    waits (``wait_after``), and every planned waypoint no robot executes at its planned pose, spray off.

    Pure (no PyBullet): ``states[r]`` are robot ``r``'s states in order, ``timelines[r]`` the times
    (and joint vectors) of every one of them, ``wait_after[r]`` state index -> wait after it, s.
    """
    n = len(traj)
    items = []  # (pidx, robot, k in robot seq)
    for ri, seq in enumerate(states):
        items += [(s.pidx, ri, k) for k, s in enumerate(seq)]
    executed = np.zeros(n, bool)
    for pidx, _, _ in items:
        if float(pidx).is_integer():
            executed[int(pidx)] = True
    items += [(float(i), -1, -1) for i in np.flatnonzero(~executed)]
    items.sort(key=lambda it: it[0])
    out = {k: [] for k in ("t", "T", "spray", "cell", "pass", "pidx", "robot", "ok", "pe", "ae", "flow")}

    def emit(t, T, spray, cell, pas, pidx, ri, ok, pe, ae, flow):
        for k, v in zip(out, (t, T, spray, cell, pas, pidx, ri, ok, pe, ae, flow)):
            out[k].append(v)

    reached_index = [np.full(len(seq), -1, np.int64) for seq in states]
    wait_index: list[dict[int, int]] = [dict() for _ in states]
    t = float(traj.time_s[0])
    prev = None
    breaks = 0
    for pidx, ri, k in items:
        if ri >= 0:
            s = states[ri][k]
            T, spray, ok = s.sol.world_from_tool, s.spray and s.sol.reached, s.sol.reached
            cell, pas, pe, ae, tpl = s.cell, s.pass_id, s.sol.position_error_m, s.sol.angle_error_deg, s.t_plan
            cut = s.untracked_before
            flow = s.flow * float(traj.flow_scale[min(int(math.floor(s.pidx)), n - 1)])
        else:
            i = int(pidx)
            T, spray, cell, pas = traj.world_from_tool[i], False, int(traj.cell_id[i]), int(traj.pass_id[i])
            ok, pe, ae, tpl, cut = False, math.nan, math.nan, float(traj.time_s[i]), False
            flow = float(traj.flow_scale[i])
        pre = wait_after[ri].get(START) if ri >= 0 and k == 0 else None  # the robot starts later
        if prev is not None:
            p_ri, p_k, p_spray, p_tpl = prev
            if ri >= 0 and ri == p_ri:
                dt = max(float(timelines[ri][0][k] - timelines[ri][0][p_k] - wait_after[ri].get(p_k, 0.0)), 1e-6)
            else:
                dt = max(tpl - p_tpl, 1e-6)
            if spray and p_spray and pre is None and (ri != p_ri or cut):
                # hand-over between robots, or a segment the robot does not track: no spray on it
                d_break = min(1e-4, 0.5 * dt)
                t += dt - d_break
                emit(t, T, False, cell, pas, -1.0, -1, False, math.nan, math.nan, flow)
                breaks += 1
                dt = d_break
            t += dt
        if pre is not None:  # standing at its first pose, spray off, until it starts
            emit(t, T, False, cell, pas, -1.0, ri, ok, pe, ae, flow)
            wait_index[ri][START] = len(out["t"]) - 1
            t += pre
        emit(t, T, spray, cell, pas, pidx, ri, ok, pe, ae, flow)
        if ri >= 0:
            reached_index[ri][k] = len(out["t"]) - 1
            w = wait_after[ri].get(k)
            if w is not None:  # the robot waits here (spray off), then goes on
                t += w
                emit(t, T, False, cell, pas, -1.0, ri, ok, pe, ae, flow)
                wait_index[ri][k] = len(out["t"]) - 1
                spray = False
        prev = (ri, k, spray, tpl)
    reached = Trajectory(np.array(out["t"]), np.array(out["T"]), np.array(out["spray"]),
                         np.array(out["cell"]), np.array(out["pass"]), np.array(out["flow"]))
    arrays = dict(planned_index=np.array(out["pidx"], float), robot=np.array(out["robot"], np.int64),
                  within_tolerance=np.array(out["ok"], bool),
                  position_error_m=np.array(out["pe"], float), angle_error_deg=np.array(out["ae"], float))
    return AssembledReached(reached, arrays, reached_index, wait_index, breaks)


class Replayer:
    """Replays trajectories in one booth (expensive set-up: reuse it for several runs).

    Parameters
    ----------
    surface : the car body (collision mesh, booth placement), or None for free space
    config : ``RobotConfig`` (the scene's ``[robot]`` table)
    body_via_file : load the body mesh through a temporary OBJ file (None = by size)
    nominal_flow_cm3_min : the ``[spray]`` flow the plan's ``flow_scale`` refers to (None: the
        ``SprayConfig`` default); with the bell's flow range it bounds the flow scaling of slowed passes

    Example
    -------
    >>> import numpy as np
    >>> from autoseg_sim.trajectory import Trajectory
    >>> T = np.tile(np.eye(4), (5, 1, 1))
    >>> T[:, :3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]     # spray axis +y
    >>> T[:, 0, 3] = np.linspace(-0.2, 0.2, 5); T[:, 1, 3] = 0.0; T[:, 2, 3] = 1.2
    >>> traj = Trajectory(np.linspace(0, 1, 5), T, [True] * 5)
    >>> cfg = RobotConfig(sides="right", center_on_surface=False)
    >>> with Replayer(None, cfg) as rp:
    ...     res = rp.run(traj)
    >>> res.report["unreachable"], res.report["max_position_error_mm"] < 1.0
    (0, True)
    """

    def __init__(self, surface: Surface | None, config: RobotConfig | None = None,
                 body_via_file: bool | None = None, nominal_flow_cm3_min: float | None = None):
        if surface is not None and not isinstance(surface, Surface):
            raise InputError(f"replay needs a Surface (or None), got {type(surface).__name__}")
        self.config = config or RobotConfig()
        if nominal_flow_cm3_min is None:
            from ..paint.spray_profiles import SprayConfig

            nominal_flow_cm3_min = SprayConfig().flow_rate_cm3_min
        if not (nominal_flow_cm3_min > 0 and math.isfinite(nominal_flow_cm3_min)):
            raise InputError(f"replay: nominal flow must be > 0 cm^3/min, got {nominal_flow_cm3_min}")
        self.nominal_flow_cm3_min = float(nominal_flow_cm3_min)
        self.booth = Booth(surface, self.config, body_via_file=body_via_file)
        self._turret_segments = [self._turret_segment(r) for r in self.booth.robots]

    def close(self) -> None:
        self.booth.close()

    def __enter__(self) -> "Replayer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------ geometry
    def _turret_segment(self, robot: SimRobot) -> tuple[np.ndarray, np.ndarray]:
        """World positions of the turret joint's origin at both ends of the rail."""
        import pybullet as p

        m = robot.model
        names = list(m.joint_names)
        link = robot.joint_indices[names.index(m.turret_joint)] if m.turret_joint in names else robot.tcp_index
        ends = []
        for rail in (m.lower[m.prismatic], m.upper[m.prismatic]):
            q = m.home()
            q[m.prismatic] = rail
            robot.ik.set_q(q)
            s = p.getLinkState(robot.body, link, computeForwardKinematics=True, physicsClientId=self.booth.client)
            ends.append(np.array(s[4], float))
        robot.ik.set_q(m.home())
        return ends[0], ends[1]

    # ------------------------------------------------------------ solving
    def _midplane_cells(self, traj: Trajectory, owner: np.ndarray, cells) -> tuple[dict, float]:
        """The cells painted in halves (``midplane_split``; config ``split_at_midplane``).

        Returns ``({cell: (members, labels)}, offset_m)``: every cell with at least
        ``midplane_min_share`` of its sprayed waypoints on each robot's side of the plane halfway
        between the rails, ``members`` its waypoints (turns included) in order, ``labels`` the robot
        index of each (``midplane_split.midplane_labels``) with the plane moved by ``offset_m``
        towards the second robot (``midplane_split.balancing_offset``, within ``midplane_balance_m``),
        so that the robots' planned times come out even, each cell given whole counted for the robot
        whose rail is nearer (the one that solves it first).
        """
        cfg = self.config
        halves, fixed = {}, np.zeros(2)
        after = np.r_[np.diff(traj.time_s), 0.0]  # the planned time that follows each waypoint
        for c in cells:
            members = np.flatnonzero(owner == c)
            sprayed = traj.spray_on[members]
            P = traj.positions[members]
            d = np.stack([_point_segment_distance(P, *self._turret_segments[r.index]) for r in self.booth.robots])
            if len(members) >= 2 and sprayed.any():
                lab = midplane_labels(d, cfg.midplane_band_m)
                share = np.bincount(lab[sprayed], minlength=2) / sprayed.sum()
                if share.min() >= cfg.midplane_min_share:
                    halves[c] = (members, d)
                    continue
            near = d[:, sprayed].mean(axis=1) if sprayed.any() else d.mean(axis=1)
            fixed[int(np.argmin(near))] += after[members].sum()
        offset = balancing_offset([(d, after[m]) for m, d in halves.values()], fixed, cfg.midplane_balance_m,
                                  cfg.midplane_band_m)
        return {c: (m, midplane_labels(d, cfg.midplane_band_m, offset)) for c, (m, d) in halves.items()}, offset

    def _solve_halves(self, traj: Trajectory, members: np.ndarray, lab: np.ndarray, seg_spray: np.ndarray,
                      sols: list[dict[int, IKSolution]], good: np.ndarray):
        """IK of a cell painted in halves: each robot its side, then the other robot for the waypoints
        a robot does not reach without collision (when the other does), then the waypoints each
        robot taking over a pass also paints from (``midplane_split.handover_copies``).

        Fills ``sols`` and ``good`` in place; returns the final labels and the hand-overs
        ``[(waypoint, robot taking over)]``.
        """
        cfg = self.config
        robots = self.booth.robots
        check = cfg.check_collisions
        lab = lab.copy()
        for k, r in enumerate(robots):
            own = members[lab == k]
            self.booth.park_all()
            free: dict[int, bool] = {}
            s = self._solve_run(r, traj, own.tolist(), None, free if check else None)
            sols[k].update(s)
            good[k, own] = [free.get(int(i), True) and s[int(i)].reached for i in own]
        for k, r in enumerate(robots):  # the other robot where one fails
            o = 1 - k
            bad = members[(lab == k) & ~good[k, members]]
            if len(bad) == 0:
                continue
            self.booth.park_all()
            free = {}
            s = self._solve_run(robots[o], traj, bad.tolist(), None, free if check else None)
            take = np.array([free.get(int(i), True) and s[int(i)].reached for i in bad], bool)
            for i in bad[take]:
                sols[o][int(i)] = s[int(i)]
            good[o, bad[take]] = True
            lab[np.isin(members, bad[take])] = o
        seg = seg_spray[members[:-1]] & (np.diff(members) == 1)
        hand = [(int(members[j]), int(lab[j + 1])) for j in handover_copies(lab, seg, traj.pass_id[members])]
        for i, taker in hand:  # seeded from the taker's own next waypoint: continuous with it
            nxt = sols[taker].get(i + 1)
            s = self._solve_run(robots[taker], traj, [i], nxt.q if nxt is not None and nxt.reached else None)
            sols[taker][i] = s[i]
        return lab, hand

    def _solve_run(self, robot: SimRobot, traj: Trajectory, indices, seed: np.ndarray | None,
                   free: dict[int, bool] | None = None) -> dict[int, IKSolution]:
        """Seeded IK over ``indices`` in the given order; a hopeless target skips IK.

        With ``free`` (a dict filled in place: waypoint -> reached without body or self contact),
        a reached pose that collides is solved again about the spray axis (``COLLISION_ROLLS``,
        from the same seed) and the first collision-free solution is kept; the waypoints after
        it continue from there.
        """
        out: dict[int, IKSolution] = {}
        a, b = self._turret_segments[robot.index]
        indices = list(indices)
        if not indices:
            return out
        P = traj.positions[indices]
        far = _point_segment_distance(P, a, b) > robot.model.reach_bound_m
        pass_ends = {run[-1]: run for run in _pass_runs(traj, indices)} if self.config.choose_rail_per_pass else {}
        q = robot.ik.home_for(P[0]) if seed is None else np.asarray(seed, float)
        fails = 0
        touching = 0  # waypoints in a row whose solution touches the body
        reached_any = seed is not None
        for k, i in enumerate(indices):
            T = traj.world_from_tool[i]
            if far[k]:
                qh = robot.ik.home_for(T[:3, 3])
                Th = robot.ik.fk(qh)
                pe, ae = robot.ik.errors(Th, T)
                out[i] = IKSolution(qh, Th, pe, ae, False)
                continue
            seed = q if (reached_any or k == 0) else robot.ik.home_for(T[:3, 3])
            # retries: at the first failure, then every RETRY_EVERY (every 2nd while no
            # waypoint of the run has been reached: looking for a way in)
            sol = robot.ik.solve(T, seed, retry=fails % (RETRY_EVERY if reached_any else 2) == 0)
            if sol.reached and reached_any and _arm_step(robot, sol.q, q) > JUMP_RAD:
                # a joint jump (a wrist flip near the straight wrist, a branch change): the same
                # spray pose rolled about its axis may continue smoothly from the seed
                for roll in COLLISION_ROLLS:
                    alt = robot.ik.solve_rolled(T, q, roll)
                    if alt.reached and _arm_step(robot, alt.q, q) < _arm_step(robot, sol.q, q):
                        sol = alt
            if free is not None:
                ok = sol.reached and self._free_of_body(robot, sol)
                if sol.reached and not ok and touching % RETRY_EVERY == 0:
                    # along a stretch that touches, the other postures are looked for at its first
                    # waypoint and then every RETRY_EVERY (each search is up to 7 IK solves and
                    # contact queries; the shared TORCS car spent 302 of its first 900 s of replay
                    # in them, measured 2026-12-25)
                    sol, ok = self._collision_free_alternative(robot, T, seed, sol)
                touching = 0 if ok or not sol.reached else touching + 1
                free[i] = ok
            out[i] = sol
            if i in pass_ends:  # a pass is solved: its carriage profile is chosen before going on
                self._choose_pass_rails(robot, traj, pass_ends[i], out, free)
                sol = out[i]
            if sol.reached:
                q = sol.q
                fails = 0
                reached_any = True
            else:
                fails += 1
        self._fill_unreached(robot, traj, indices, far, out, free)
        return out

    def _fill_unreached(self, robot: SimRobot, traj: Trajectory, indices: list[int], far: np.ndarray,
                        out: dict[int, IKSolution], free: dict[int, bool] | None) -> None:
        """Solve again the waypoints of ``indices`` that the forward sweep of ``_solve_run`` left unreached.

        A seeded sweep only goes forward: where the previous waypoint's posture cannot be carried on
        (the arm at the end of its rail, a joint at its limit) every waypoint after it fails until the
        target comes back into that posture's reach, although another posture reaches them.  Each
        stretch of unreached waypoints (not ``far``) is first solved backwards from the reached
        waypoint after it; where that does not reach all of it, a stretch with the spray on is looked
        into with ``RESTART_SEEDS`` seeds spread over the joint ranges (the carriage within 1 m of the
        target, a generator seeded by the waypoint's index: the same run gives the same result), and
        from a seed that reaches the waypoint in the middle of what is left, the stretch is solved
        backwards and forwards.  A solution is kept only when it is reached, does not jump from the
        one it continues (``JUMP_RAD``) and, with ``free``, touches neither the body nor the robot.
        On ``focus`` (2026-12-25), 25 sprayed waypoints under the front bumper lip, where the left
        robot stands at the end of its rail, were reached this way and by no seeded sweep.
        """
        miss = np.array([not out[i].reached for i in indices], bool) & ~far
        if not miss.any():
            return
        ik = robot.ik
        before = {indices[k]: (out[indices[k]], None if free is None else free.get(indices[k]))
                  for k in np.flatnonzero(miss)}

        def accept(i: int, seed: np.ndarray, check_jump: bool) -> bool:
            sol = ik.solve(traj.world_from_tool[i], seed, retry=False)
            if not sol.reached or (check_jump and _arm_step(robot, sol.q, seed) > JUMP_RAD):
                return False
            if free is not None:
                if not self._free_of_body(robot, sol):
                    return False
                free[i] = True
            out[i] = sol
            return True

        def sweep(ks, seed: np.ndarray) -> None:
            for k in ks:
                if not miss[k] or not accept(indices[k], seed, True):
                    return
                miss[k] = False
                seed = out[indices[k]].q

        n = len(indices)
        for a, b, m in _runs(miss.astype(np.int64)):
            if m and b < n and out[indices[b]].reached:
                sweep(range(b - 1, a - 1, -1), out[indices[b]].q)
        spray = traj.spray_on[indices]
        lo, hi = np.asarray(robot.model.lower, float), np.asarray(robot.model.upper, float)
        rail = np.flatnonzero(np.asarray(robot.model.prismatic, bool))
        for a, b, m in _runs(miss.astype(np.int64)):
            if not m or not spray[a:b].any():
                continue
            mid = a + (b - a) // 2
            i = indices[mid]
            rng = np.random.default_rng(i)
            for _ in range(RESTART_SEEDS):
                seed = lo + (hi - lo) * rng.random(len(lo))
                if len(rail) == 1:
                    k = int(rail[0])
                    seed[k] = float(np.clip(ik.rail_coordinate(traj.positions[i]) + rng.uniform(-1.0, 1.0),
                                            lo[k], hi[k]))
                if accept(i, seed, False):
                    miss[mid] = False
                    sweep(range(mid - 1, a - 1, -1), out[i].q)
                    sweep(range(mid + 1, b), out[i].q)
                    break
        if free is not None:
            self._undo_fills_that_swing_through(robot, indices, out, free, before)

    def _undo_fills_that_swing_through(self, robot: SimRobot, indices: list[int], out: dict[int, IKSolution],
                                       free: dict[int, bool], before: dict) -> None:
        """``_fill_unreached``'s solutions are collision-free where they stand, but one on another
        posture than its reached neighbour is joined to it by a joint step that may swing the arm
        through the body (the moves are checked every ``collision_step``).  Each stretch of filled
        waypoints whose step into or out of it jumps (``JUMP_RAD``) and touches the body is put back
        as it was: unreached, with the spray off there, rather than painted through a collision."""
        filled = np.array([i in before and out[i].reached for i in indices], bool)
        reached = np.array([out[i].reached for i in indices], bool)
        for a, b, m in _runs(filled.astype(np.int64)):
            if not m:
                continue
            ends = [(a - 1, a)] if a > 0 and reached[a - 1] else []
            ends += [(b - 1, b)] if b < len(indices) and reached[b] else []
            if any(self._move_touches(robot, out[indices[j]].q, out[indices[k]].q) for j, k in ends):
                for i in indices[a:b]:
                    out[i], free[i] = before[i][0], bool(before[i][1])

    def _move_touches(self, robot: SimRobot, qa: np.ndarray, qb: np.ndarray) -> bool:
        """The joint-linear move ``qa -> qb`` is a jump (``JUMP_RAD``) that touches the body or the robot
        itself at a sample every ``collision_step`` (rad or m of the largest joint step)."""
        if _arm_step(robot, qb, qa) <= JUMP_RAD:
            return False
        n = int(math.ceil(float(np.max(np.abs(np.asarray(qb) - np.asarray(qa)))) / self.config.collision_step))
        return any(self._touches(robot, qa + (qb - qa) * (j / n)) for j in range(1, n))

    def _choose_pass_rails(self, robot: SimRobot, traj: Trajectory, run: list[int], out: dict[int, IKSolution],
                           free: dict[int, bool] | None) -> None:
        """``choose_rail_per_pass``: each stretch of reached waypoints of the sprayed pass ``run``
        (waypoints of one pass in order, ``_pass_runs``) that needs a slow-down (the
        ``time_scaling.uniform_factor`` of its joint path at the planned times is above 1) is put on
        the smooth rail profile, among a few, that needs the least.  ``_solve_run`` calls this as
        soon as a pass is solved, so the waypoints after it continue from the choice.

        The rail is the redundant joint: where it steps along a pass (the IK freed the carriage to
        reach a waypoint, or a collision moved it) the carriage accelerates far beyond its limit,
        and where the wrist is nearly straight the carriage's place along the car sets how far the
        wrist bends, and so how fast joint 4 turns.  Tried, as offsets from the bell along the rail:
        the solved offsets (or, where they step by more than ``RAIL_OFFSET_STEP_M``, the smooth
        profiles of ``_offset_profiles``) and the first of those shifted by ``PASS_RAIL_SHIFTS_M``
        (tried too and left out: the carriage standing still, or following the bell smoothed, which
        held more passes on ``focus`` at 0.03 with the same film, but at 0.04 the passes after them
        started from worse postures, cv 0.024 -> 0.029).
        The profile with the smallest factor replaces the solutions in ``out`` (and ``free``) in
        place when every waypoint is reached without a joint jump and without a contact where there
        was none."""
        m = robot.model
        rail = np.flatnonzero(np.asarray(m.prismatic, bool))
        ik = robot.ik
        if len(rail) != 1 or ik.arm_body is None or ik.rail_axis_world is None:
            return
        k = int(rail[0])
        reached = np.array([out[i].reached for i in run], bool)
        for a, b, ok in _runs(reached.astype(np.int64)):
            if ok and b - a >= 3:
                self._choose_rail(robot, traj, run[a:b], out, free, k)

    def _choose_rail(self, robot: SimRobot, traj: Trajectory, run: list[int], out: dict[int, IKSolution],
                     free: dict[int, bool] | None, k: int) -> None:
        """``_choose_pass_rails`` on one stretch of reached waypoints of a pass (``k``: the rail joint)."""
        m, ik = robot.model, robot.ik
        dt = np.maximum(np.abs(np.diff(traj.time_s[run])), 1e-9)
        q0 = np.array([out[i].q for i in run])
        k0 = uniform_factor(q0, dt, m.velocity, m.acceleration)
        if k0 <= 1.0 + 1e-9:
            return
        s = np.array([ik.rail_coordinate(traj.positions[i]) for i in run])
        off = q0[:, k] - s
        smooth = np.max(np.abs(np.diff(off))) <= RAIL_OFFSET_STEP_M
        base = [off] if smooth else _offset_profiles(off, RAIL_OFFSET_STEP_M)
        profiles = base[1:] if smooth else base
        profiles = profiles + [base[0] + d for d in PASS_RAIL_SHIFTS_M]
        found = []
        for j, o in enumerate(profiles):
            sols = self._solve_at_offset(robot, traj, run, s + o, out, k)
            if sols is not None:
                found.append((uniform_factor(np.array([x.q for x in sols]), dt, m.velocity, m.acceleration), j, sols))
                if found[-1][0] <= 1.0 + 1e-9:
                    break  # held at its planned speed: no profile does better
        for kf, _, sols in sorted(found, key=lambda f: (f[0], f[1])):
            if kf >= k0 * (1.0 - 1e-3):
                return
            ok = [True] * len(run)
            if free is not None:
                ok = [self._free_of_body(robot, x) for x in sols]
                if any(not o_ and free.get(i, True) for o_, i in zip(ok, run)):
                    continue
            for i, x, o_ in zip(run, sols, ok):
                out[i] = x
                if free is not None:
                    free[i] = o_
            return

    def _solve_at_offset(self, robot: SimRobot, traj: Trajectory, run: list[int], rail_m: np.ndarray,
                         out: dict[int, IKSolution], k: int) -> list[IKSolution] | None:
        """The waypoints ``run`` solved with the carriage (joint ``k``) at ``rail_m`` (per waypoint), each
        from the one before (the first from its old solution with the carriage moved), or None when one
        is not reached or jumps (a revolute joint steps more than ``JUMP_RAD``)."""
        q = np.array(out[run[0]].q, float)
        q[k] = rail_m[0]
        sols = []
        for j, i in enumerate(run):
            sol = robot.ik.solve_at_rail(traj.world_from_tool[i], q, float(rail_m[j]))
            if not sol.reached or (j and _arm_step(robot, sol.q, q) > JUMP_RAD):
                return None
            sols.append(sol)
            q = sol.q
        return sols

    def _collision_free_alternative(self, robot: SimRobot, T: np.ndarray, seed: np.ndarray,
                                    sol: IKSolution) -> tuple[IKSolution, bool]:
        """Another solution of the spray pose ``T`` for a ``sol`` that touches the body: rolled about
        the spray axis (``COLLISION_ROLLS``), then with the carriage shifted along the rail
        (``COLLISION_RAIL_SHIFTS_M``).  Returns (solution, collision-free); ``sol`` when none is."""
        for roll in COLLISION_ROLLS:
            alt = robot.ik.solve_rolled(T, seed, roll)
            if alt.reached and self._free_of_body(robot, alt):
                return alt, True
        m = robot.model
        rail = np.flatnonzero(np.asarray(m.prismatic, bool))
        if len(rail) == 1:
            k = int(rail[0])
            for shift in COLLISION_RAIL_SHIFTS_M:
                s2 = np.array(seed, float)
                s2[k] = float(np.clip(s2[k] + shift, m.lower[k], m.upper[k]))
                if s2[k] == seed[k]:
                    continue
                alt = robot.ik.solve_rolled(T, s2, 0.0)
                if alt.reached and self._free_of_body(robot, alt):
                    return alt, True
        return sol, False

    def _free_of_body(self, robot: SimRobot, sol: IKSolution) -> bool:
        """No body or self contact for ``robot`` at ``sol.q`` (other robots parked)."""
        return not self.config.check_collisions or not self._touches(robot, sol.q)

    # ------------------------------------------------------------ the run
    def run(self, trajectory: Trajectory) -> ReplayResult:
        """Replay ``trajectory`` (a planned ``Trajectory``) in the booth.

        With ``split_at_midplane``, cells across the booth are painted in halves (module doc,
        step 2).  Where that replay is not free of collisions (a robot would touch the other after
        the schedule, their arms reaching over the same part at once as over a small dome, or the
        body), the replay with every cell given whole is made too, and the one with fewer colliding
        samples is kept (the halves on a tie): on ``sphere_cap`` the halves touch in 106 samples,
        the whole cells in 377 (measured 2026-12-25).
        ``report["midplane"]`` says which, and why, and how far the plane was moved to share the
        planned time evenly (``offset_m``, towards the second robot; ``midplane_split.balancing_offset``).
        """
        if not isinstance(trajectory, Trajectory):
            raise InputError(f"replay needs a Trajectory, got {type(trajectory).__name__}")
        blocks: dict = {}  # the whole-cell blocks solved by the first replay, reused by the second
        res = self._run(trajectory, self.config.split_at_midplane, blocks)
        halved = res.report.get("midplane_cells", [])
        if not halved or res.report["collisions"] == 0:
            res.report["midplane"] = {"cells": halved, "used": bool(halved), "why": None,
                                      "offset_m": res.report["midplane_offset_m"]}
            return res
        whole = self._run(trajectory, False, blocks)
        n_half, n_whole = res.report["collisions"], whole.report["collisions"]
        why = (f"in halves {n_half} samples came within the margin (robot against robot "
               f"{res.report['collisions_robot']}, against the body {res.report['collisions_body']}), "
               f"with every cell given whole {n_whole}")
        if n_half <= n_whole:  # the halves touch no more than the whole cells do: they are kept
            res.report["midplane"] = {"cells": halved, "used": True, "why": why + ": the halves kept",
                                      "offset_m": res.report["midplane_offset_m"]}
            return res
        whole.report["midplane"] = {"cells": halved, "used": False, "why": why + ": every cell given whole",
                                    "offset_m": 0.0}
        return whole

    def _run(self, trajectory: Trajectory, split_at_midplane: bool, solved_blocks: dict | None = None) -> ReplayResult:
        """One replay (``run``), cells across the booth in halves or not.

        ``solved_blocks``: ``(robot, start, stop) -> (solutions, collision-free)`` of the blocks of
        cells given whole, filled here and read back: the second replay of ``run`` solves only the
        cells the first painted in halves (the IK of a block from the home seed, with the other robots
        parked, does not depend on anything else of the run).
        """
        solved_blocks = {} if solved_blocks is None else solved_blocks
        cfg = self.config
        booth = self.booth
        robots = booth.robots
        traj = trajectory
        n = len(traj)
        booth.park_all()

        owner = _owner_cells(traj.cell_id)
        if not np.any(traj.cell_id >= 0):
            owner = np.zeros(n, np.int64)  # one block, no cells
            block_cell_label = {0: -1}
        else:
            block_cell_label = None
        runs = _runs(owner)
        blocks = [(a, b, c) for a, b, c in runs if c >= 0]
        seg_spray = np.r_[traj.segment_spray, False] if n > 1 else np.zeros(1, bool)

        # ---- 2. score the blocks of every cell with its nearest robot first; the others only
        # when that one does not reach all of it without collision (it would win anyway)
        sols: list[dict[int, IKSolution]] = [dict() for _ in robots]
        good = np.zeros((len(robots), n), bool)
        cells = sorted({c for _, _, c in blocks})
        tried: dict[int, set[int]] = {}
        halves, plane_offset = self._midplane_cells(traj, owner, cells) \
            if split_at_midplane and len(robots) == 2 and block_cell_label is None else ({}, 0.0)
        copies: list[list[int]] = [[] for _ in robots]  # waypoints a robot also paints to (hand-overs)
        for c, (members, lab) in list(halves.items()):
            lab, hand = self._solve_halves(traj, members, lab, seg_spray, sols, good)
            halves[c] = (members, lab)
            for i, taker in hand:
                copies[taker].append(i)
            tried[c] = {0, 1}
        for c in cells:
            if c in halves:
                continue
            members = np.flatnonzero(owner == c)
            relevant = members[traj.spray_on[members]]
            if len(relevant) == 0:
                relevant = members
            dist = [_point_segment_distance(traj.positions[relevant], *self._turret_segments[r.index]).mean()
                    for r in robots]
            tried[c] = set()
            for k in sorted(range(len(robots)), key=lambda k: dist[k]):
                r = robots[k]
                booth.park_all()
                for a, b, cc in blocks:
                    if cc != c:
                        continue
                    if (k, a, b) not in solved_blocks:
                        free: dict[int, bool] = {}
                        solved_blocks[(k, a, b)] = (self._solve_run(r, traj, range(a, b), None,
                                                                    free if cfg.check_collisions else None), free)
                    s, free = solved_blocks[(k, a, b)]
                    sols[k].update(s)
                    for i in range(a, b):
                        good[k, i] = free.get(i, True) and s[i].reached
                tried[c].add(k)
                if good[k, relevant].all():
                    break
        booth.park_all()
        robot_of = np.full(n, -1, np.int64)
        assignment: dict[int, str] = {}
        split_cells: list[int] = []
        cell_scores: dict[int, dict[str, float]] = {}
        for c in cells:
            if c in halves:  # each robot its side of the booth
                members, lab = halves[c]
                robot_of[members] = lab
                sprayed = traj.spray_on[members]
                # a side the shifted plane leaves without sprayed waypoints has no score (None, not NaN)
                cell_scores[c] = {r.name: _mean_or_none(good[r.index, members[sprayed & (lab == r.index)]])
                                  for r in robots}
                split_cells.append(c)
                assignment[c] = "split"
                continue
            members = np.flatnonzero(owner == c)
            relevant = members[traj.spray_on[members]]
            if len(relevant) == 0:
                relevant = members
            frac = good[:, relevant].mean(axis=1)
            dist = np.array([_point_segment_distance(traj.positions[relevant], *self._turret_segments[r.index]).mean()
                             for r in robots])
            order = sorted(range(len(robots)), key=lambda k: (-frac[k], dist[k]))
            best = order[0]
            label = c if block_cell_label is None else -1
            cell_scores[label] = {robots[k].name: (float(frac[k]) if k in tried[c] else None)
                                  for k in range(len(robots))}
            robot_of[members] = best
            if frac[best] < 1.0 and cfg.split_cells and len(robots) == 2:
                other = order[1]
                if np.any(good[other, relevant] & ~good[best, relevant]):
                    take_other = ~good[best, members] & (good[other, members] |
                                                         ~np.array([sols[best][i].reached for i in members]))
                    take_other &= np.array([sols[other][i].reached for i in members])
                    robot_of[members[take_other]] = other
                    split_cells.append(label)
            assignment[label] = robots[best].name if label not in split_cells else "split"

        # ---- links between blocks
        unassigned = 0
        for a, b, c in runs:
            if c >= 0:
                continue
            rp = robot_of[a - 1] if a > 0 else -1
            rn = robot_of[b] if b < n else -1
            if a == 0 and b == n:
                r = 0
            elif a == 0:
                r = rn
            elif b == n:
                r = rp
            else:
                r = rp if rp == rn else -1
            if r < 0:
                unassigned += b - a
                continue
            robot = robots[r]
            if a > 0 and rp == r:
                s = self._solve_run(robot, traj, range(a, b), sols[r][a - 1].q)
            else:  # leading link: solve backwards from the first block
                s = self._solve_run(robot, traj, range(b - 1, a - 1, -1), sols[r][b].q if b < n else None)
            sols[r].update(s)
            robot_of[a:b] = r

        # ---- per-robot state sequences, 3. interpolation check
        states: list[list[_State]] = []
        interp_max = [0.0, 0.0]
        inserted = untracked = 0
        move_stats = {"checked": 0, "routed": 0, "unrouted": 0}
        for r in robots:
            idx = np.flatnonzero(robot_of == r.index)
            # a hand-over copy sorts just after the waypoint it copies (the other robot's), so the
            # reached trajectory runs ... i (one robot), i (the other, spray break between), i+1 ...
            pidx = sorted([float(i) for i in idx] + [i + HANDOVER_EPS for i in copies[r.index]])
            seq = [_State(p_, float(traj.time_s[int(p_)]), traj.world_from_tool[int(p_)], sols[r.index][int(p_)],
                          bool(traj.spray_on[int(p_)]), int(traj.cell_id[int(p_)]), int(traj.pass_id[int(p_)]))
                   for p_ in pidx]
            if cfg.interpolation_check and len(seq) > 1:
                seq, ins, unt, emax = self._subdivide(r, traj, seq, seg_spray)
                inserted += ins
                untracked += unt
                interp_max = [max(interp_max[0], emax[0]), max(interp_max[1], emax[1])]
            if cfg.check_collisions and cfg.route_joint_moves:
                seq, moves = self._route_joint_moves(r, seq)
                for key in move_stats:
                    move_stats[key] += moves[key]
            states.append(seq)

        # ---- 4. time scaling per robot, on the waypoints it reaches; the ones it does
        # not reach are passed through on the way (joint interpolation, spray off)
        timings = [self._time_scale_robot(r, seq, seg_spray) for r, seq in zip(robots, states)]
        scalings = [tm.scaling for tm in timings]
        gap_masks = [tm.gap for tm in timings]
        timelines = [tm.timeline for tm in timings]  # per robot: (time of every state, q of every state)
        pass_records = [rec for tm in timings for rec in tm.pass_records]  # passes run slower, with their flow
        joint_jumps = sum(tm.joint_jumps for tm in timings)  # sprayed segments with a joint step > JUMP_RAD

        # ---- 5. schedule the robots apart: waits with the spray off where they would touch
        sched = self._schedule(states, scalings) if cfg.check_collisions and cfg.schedule_robots else None
        timelines, wait_after = scheduled_timelines(states, timelines, sched)

        # ---- the reached trajectory in planned order, and each robot's joint track
        asm = assemble_reached(traj, states, timelines, wait_after)
        reached, result_arrays = asm.reached, asm.arrays
        tracks = [self._track(r, seq, sc, ridx, widx, sched)
                  for r, seq, sc, ridx, widx in zip(robots, states, scalings, asm.reached_index, asm.wait_index)]

        # ---- 6. collisions on the common timeline
        events, coll, clearance = self._collisions(tracks) if cfg.check_collisions else \
            ([], {"samples": 0, "colliding": 0, "pairs": {}, "kinds": {}}, {})
        booth.park_all()

        report = self._report(traj, reached, result_arrays, tracks, gap_masks, assignment, split_cells,
                              cell_scores, unassigned, inserted, interp_max, events, coll)
        report.update(speed_report(traj, reached, result_arrays["planned_index"], pass_records,
                                   cfg.max_reported))
        report.update(self._schedule_report(sched, tracks))
        report["untracked_segments"] = int(untracked)
        report["joint_jumps"] = int(joint_jumps)
        report["spray_breaks"] = int(asm.breaks)
        report["midplane_cells"] = sorted(int(c) for c in halves)
        report["midplane_offset_m"] = float(plane_offset) if halves else 0.0
        report["joint_moves"] = dict(move_stats)
        return ReplayResult(reached, robot_names=tuple(r.name for r in robots), tracks=tuple(tracks),
                            collision_events=tuple(events[: cfg.max_reported]), report=report,
                            clearance=clearance, **result_arrays)

    # ------------------------------------------------------------ subdivision
    def _plan_at(self, traj: Trajectory, pidx: float) -> tuple[float, np.ndarray]:
        """Planned (time, pose) at a fractional waypoint index: lerp position, slerp rotation
        (the ``Trajectory.interpolate`` convention, for one segment)."""
        i = min(int(math.floor(pidx)), len(traj) - 2)
        f = pidx - i
        t = (1 - f) * traj.time_s[i] + f * traj.time_s[i + 1]
        T0, T1 = traj.world_from_tool[i], traj.world_from_tool[i + 1]
        T = np.eye(4)
        T[:3, 3] = (1 - f) * T0[:3, 3] + f * T1[:3, 3]
        T[:3, :3] = T0[:3, :3] @ _rotation_power(T0[:3, :3].T @ T1[:3, :3], f)
        return float(t), T

    def _subdivide(self, robot: SimRobot, traj: Trajectory, seq: list[_State], seg_spray: np.ndarray):
        """Insert IK waypoints where joint interpolation of a spraying segment leaves the tolerance.

        Returns the new sequence, the number inserted, the number of segments still out of
        tolerance at the depth limit (their end state gets ``untracked_before``) and the
        largest remaining (position m, angle deg) error at the checked fractions.
        """
        ik = robot.ik
        out = [seq[0]]
        inserted = untracked = 0
        emax = [0.0, 0.0]
        for a, b in zip(seq[:-1], seq[1:]):
            if not (b.pidx - a.pidx <= 1.0 + 1e-9 and seg_spray[int(math.floor(a.pidx))]
                    and a.sol.reached and b.sol.reached):
                out.append(b)
                continue
            stack = [(a, b, 0)]
            while stack:  # depth first, left half first: pieces complete left to right
                s0, s1, depth = stack.pop()
                worst = (0.0, 0.0)
                for f in _INTERP_FRACTIONS:
                    q = (1 - f) * s0.sol.q + f * s1.sol.q
                    _, T_plan = self._plan_at(traj, (1 - f) * s0.pidx + f * s1.pidx)
                    pe, ae = ik.errors(ik.fk(q), T_plan)
                    worst = (max(worst[0], pe), max(worst[1], ae))
                ok = worst[0] <= ik.position_tolerance_m and worst[1] <= ik.angle_tolerance_deg
                sol = None
                if not ok and depth < self.config.max_subdivisions:
                    pm = 0.5 * (s0.pidx + s1.pidx)
                    tm, Tm = self._plan_at(traj, pm)
                    seed = 0.5 * (s0.sol.q + s1.sol.q)
                    sol = ik.solve(Tm, seed, retry=False)
                    if sol.reached and np.max(np.abs(sol.q - seed)) > np.max(np.abs(s1.sol.q - s0.sol.q)) + 1e-6:
                        sol = None  # another branch of the IK: it would not lie between its neighbours
                if sol is None or not sol.reached:
                    if not ok:
                        untracked += 1
                        s1.untracked_before = True
                    emax = [max(emax[0], worst[0]), max(emax[1], worst[1])]
                    out.append(s1)
                    continue
                mid = _State(pm, tm, Tm, sol, a.spray and b.spray, a.cell, a.pass_id)
                inserted += 1
                stack.append((mid, s1, depth + 1))
                stack.append((s0, mid, depth + 1))
        return out, inserted, untracked, emax

    # ------------------------------------------------------------ joint moves
    def _touches(self, robot: SimRobot, q: np.ndarray) -> bool:
        """``robot`` at ``q`` touches the body or itself within the margin (the other robots as they stand)."""
        robot.ik.set_q(q)
        return any(c.robot == robot.name and c.kind in ("body", "self") for c in self.booth.checker.contacts())

    def _via_candidates(self, robot: SimRobot, a: _State, b: _State):
        """Via configurations for a joint move from state ``a`` to ``b``, yielded in the order tried (made
        only when asked for: the straight move is checked first, and most are free): the bell
        backed off along its spray axis by ``via_backoff_m`` at both ends (IK from each end's solution),
        the arm at its parking pose at both ends' rail positions, both (back off, park, park,
        back off), and both with the shoulder and elbow folded to their parking angles first (the
        turret and wrist then turn with the arm folded)."""
        m = robot.model
        rail = np.flatnonzero(np.asarray(m.prismatic, bool))

        def backed_off(s: _State) -> np.ndarray:
            T = np.array(s.sol.world_from_tool, float)
            T[:3, 3] -= self.config.via_backoff_m * T[:3, 2]
            return robot.ik.solve(T, s.sol.q, retry=False).q

        def parked(s: _State) -> np.ndarray:
            return m.park(float(s.sol.q[rail[0]])) if len(rail) else m.park()

        def folded(q: np.ndarray) -> np.ndarray:  # the joints parking moves (shoulder, elbow) at park
            park, home = m.park(), m.home()
            out = np.array(q, float)
            out[park != home] = park[park != home]
            return out

        ba, bb = backed_off(a), backed_off(b)
        yield [ba, bb]
        pa, pb = parked(a), parked(b)
        yield [pa, pb]
        yield [ba, pa, pb, bb]
        yield [ba, folded(ba), pa, pb, folded(bb), bb]

    def _route_joint_moves(self, robot: SimRobot, seq: list[_State]) -> tuple[list[_State], dict]:
        """Route every joint move of ``robot`` between two of its blocks (``_joint_moves``) that would touch
        the body or the robot itself through the via poses of ``_via_candidates``
        (``joint_moves.route_move``), the other robots parked.

        Returns the sequence with the via states inserted (spray off, ``via``) and the counts
        ``{"checked", "routed", "unrouted"}`` (unrouted: no candidate is free; the move stays straight).
        """
        self.booth.park_all()
        out: list[_State] = []
        stats = {"checked": 0, "routed": 0, "unrouted": 0}
        step = self.config.collision_step
        ok = np.array([s_.sol.reached for s_ in seq], bool)
        move_after = dict(zip(*_joint_moves(np.array([s_.pidx for s_ in seq], float), ok)))

        def touches(q: np.ndarray) -> bool:
            return self._touches(robot, q)

        for k, a in enumerate(seq):
            out.append(a)
            if k not in move_after:
                continue
            b = seq[move_after[k]]
            stats["checked"] += 1
            move = route_move(a.sol.q, b.sol.q, self._via_candidates(robot, a, b), touches, step)
            if move.route == -1:
                continue
            if not move.free:
                stats["unrouted"] += 1
                continue
            stats["routed"] += 1
            for j, q in enumerate(move.vias, start=1):
                T = robot.ik.fk(q)
                t = a.t_plan + j * 1e-9 * max(b.t_plan - a.t_plan, 0.0)
                out.append(_State(a.pidx + j * VIA_EPS, t, T, IKSolution(q, T, 0.0, 0.0, True), False, -1, -1,
                                  via=True))
        self.booth.park_all()
        return out, stats

    # ------------------------------------------------------------ time scaling
    def _time_scale_robot(self, r: SimRobot, seq: list[_State], seg_spray: np.ndarray) -> "_RobotTiming":
        """Time scaling of one robot over the states it reaches (``time_scaling``; module doc, step 4).

        Sets each state's ``flow`` (the flow of its pass when the pass runs slower) and, for the
        states it does not reach, the pose the bell really has while passing them.
        """
        cfg = self.config
        ok = np.array([s.sol.reached for s in seq], bool)
        tpl = np.array([s.t_plan for s in seq], float)
        q_all = np.array([s.sol.q for s in seq], float).reshape(-1, r.model.dof)
        if ok.sum() == 0:
            return _RobotTiming(TimeScaling(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, bool)),
                                np.zeros(0, bool), (tpl - (tpl[0] if len(tpl) else 0.0), q_all), [], 0)
        q = q_all[ok]
        pidx = np.array([s.pidx for s in seq])[ok]
        tk = tpl[ok]
        # a gap: the robot skips planned waypoints done by the other robot
        gap = np.zeros(max(len(pidx) - 1, 0), bool)
        gap[np.searchsorted(np.flatnonzero(ok), _joint_moves(np.array([s.pidx for s in seq]), ok)[0])] = True
        via = np.array([s.via for s in seq], bool)[ok]
        gap |= via[:-1] | via[1:]  # the pieces of a routed joint move
        dt = np.where(gap, JOINT_MOVE_DT_S, np.maximum(np.diff(tk), 1e-9))
        seq_ok = [s for s, o in zip(seq, ok) if o]
        pass_of_seg, keys, lengths = _held_passes(seq_ok, seg_spray) if cfg.hold_pass_speed else \
            (np.full(len(seq_ok) - 1, -1, np.int64), [], np.zeros(0))
        sprayed_seg = np.array([a.spray and b.spray and b.pidx - a.pidx <= 1.0 + 1e-9
                                for a, b in zip(seq_ok[:-1], seq_ok[1:])], bool)
        steps = np.abs(np.diff(q[:, ~np.asarray(r.model.prismatic, bool)], axis=0)).max(axis=1) \
            if len(q) > 1 else np.zeros(0)
        joint_jumps = int(np.sum(sprayed_seg & (steps > JUMP_RAD))) if len(steps) else 0
        lo = cfg.bell_flow_min_cm3_min / self.nominal_flow_cm3_min
        hi = cfg.bell_flow_max_cm3_min / self.nominal_flow_cm3_min
        if cfg.hold_pass_speed:
            sc = time_scale_passes(np.r_[0.0, np.cumsum(dt)], q, r.model.velocity, r.model.acceleration,
                                   pass_of_seg, rest_at_ends=cfg.rest_at_ends, planned_dt_s=dt,
                                   max_factor=max(1.0, 1.0 / lo), max_speedup=cfg.free_move_speedup)
        else:
            sc = time_scale(np.r_[0.0, np.cumsum(dt)], q, r.model.velocity, r.model.acceleration,
                            rest_at_ends=cfg.rest_at_ends, planned_dt_s=dt)
        sc = TimeScaling(sc.time_s - sc.time_s[0], sc.dt_s, sc.planned_dt_s, sc.slowed, sc.pass_factor)
        # the flow of each held pass: 1 / k within the bell's range
        flow = np.ones(len(keys))
        held_pass = np.ones(len(keys), bool)
        if len(keys):
            flow = np.where(sc.pass_factor > 1.0 + 1e-9, np.clip(1.0 / sc.pass_factor, lo, hi), 1.0)
            m = pass_of_seg >= 0  # held: every segment at exactly k times its planned time
            exact = np.abs(sc.dt_s[m] - sc.planned_dt_s[m] * sc.pass_factor[pass_of_seg[m]]) \
                <= 1e-9 * sc.planned_dt_s[m] * sc.pass_factor[pass_of_seg[m]]
            np.logical_and.at(held_pass, pass_of_seg[m], exact)
        flow_of = {key: float(f) for key, f in zip(keys, flow)}
        for s_ in seq:  # every state of a scaled pass paints at its pass's flow
            s_.flow = flow_of.get((s_.cell, s_.pass_id), 1.0)
        cut = _cut_overdose(seq_ok, sc.dt_s, sc.planned_dt_s, pass_of_seg, flow, held_pass) if len(keys) \
            else np.zeros(0)
        records = [{"robot": r.name, "cell": int(c), "pass": int(pp), "speed_factor": float(kf),
                    "flow_scale": float(f), "flow_cm3_min": float(f * self.nominal_flow_cm3_min),
                    "held": bool(hp and abs(kf * f - 1.0) <= 1e-6),
                    "sprayed_length_m": float(length), "cut_length_m": float(cut[p])}
                   for p, ((c, pp), kf, f, length, hp)
                   in enumerate(zip(keys, sc.pass_factor, flow, lengths, held_pass)) if kf > 1.0 + 1e-9]
        # all states: reached ones at their scaled time, the others in between by planned time
        t_all = np.interp(tpl, tk, sc.time_s)
        t_all[ok] = sc.time_s
        before, after = tpl < tk[0], tpl > tk[-1]
        t_all[before] = sc.time_s[0] - (tk[0] - tpl[before])
        t_all[after] = sc.time_s[-1] + (tpl[after] - tk[-1])
        q_full = q_all.copy()
        for j in range(r.model.dof):
            q_full[~ok, j] = np.interp(tpl[~ok], tk, q[:, j])
        for k in np.flatnonzero(~ok):  # where the bell really is while passing
            T = r.ik.fk(q_full[k])
            pe, ae = r.ik.errors(T, seq[k].T_plan)
            seq[k].sol = IKSolution(q_full[k], T, pe, ae, False)
        return _RobotTiming(sc, gap, (t_all, q_full), records, joint_jumps)

    def _track(self, r: SimRobot, seq: list[_State], sc: TimeScaling, ridx: np.ndarray, widx: dict[int, int],
               sched: Schedule | None) -> RobotTrack:
        """The joint track of one robot: its reached states at their (scheduled) times."""
        ok = np.array([s.sol.reached for s in seq], bool)
        q = np.array([s.sol.q for s in seq]).reshape(-1, r.model.dof)[ok]
        pidx = np.array([s.pidx for s in seq], float)[ok]
        ridx = ridx[ok]
        time_s = sc.time_s
        if sched is not None and sched.waits_of(r.index):
            # each wait is a repeated state: the robot stands still from its start to its end
            waits = [(w.index, w.duration_s) for w in sched.waits_of(r.index)]
            time_s, q, src, copy = held_timeline(sc.time_s, q, waits)
            seq_of = np.flatnonzero(ok)
            keys = [int(seq_of[k]) for k in src[copy]]
            if waits[0][0] == START:  # its copy is the first row
                keys[0] = START
            ridx = ridx[src].copy()
            ridx[copy] = [widx[k] for k in keys]
            pidx = pidx[src]
        return RobotTrack(r.name, r.model.joint_names, time_s, q, pidx, ridx, np.ones(len(time_s), bool), sc,
                          np.array(r.model.velocity), np.array(r.model.acceleration))

    # ------------------------------------------------------------ schedule
    def _robot_contact(self, Qa: np.ndarray, Qb: np.ndarray) -> np.ndarray:
        """(m,) the two robots touch (a robot-robot contact within the margin) at ``Qa[i]``, ``Qb[i]``
        (the samples of a timeline in time order, each pair joint-linear to the next).

        Conservative advancement: where the robots are a distance ``d`` apart, the samples after it
        are not looked at while the motion since bounds how far any point of either robot has moved
        (``RobotModel.levers_m`` times the joint changes, summed) under ``d`` less the margin: they
        cannot touch there.  Measured on the shared TORCS car the schedule's contact checks took 156 s
        of a 614 s replay querying every sample (``CONTACT_LOOKAHEAD_M``)."""
        ra, rb = self.booth.robots
        checker = self.booth.checker
        margin = checker.margin_m
        out = np.zeros(len(Qa), bool)
        la, lb = ra.model.levers_m, rb.model.levers_m
        if la is None or lb is None:  # no bound on the motion (a robot model made by hand): every sample
            moved = np.full(len(Qa), np.inf)
        else:  # an unbounded lever (mesh geometry) gives inf as well, or nan where its joint stands still
            moved = np.r_[0.0, np.abs(np.diff(Qa, axis=0)) @ la + np.abs(np.diff(Qb, axis=0)) @ lb]
            moved[~np.isfinite(moved)] = np.inf
        room = 0.0  # how far the robots may still move towards each other without touching
        for i in range(len(Qa)):
            room -= moved[i]
            if room > 0.0:
                continue
            ra.ik.set_q(Qa[i])
            rb.ik.set_q(Qb[i])
            d = checker.robots_distance(ra.name, rb.name, CONTACT_LOOKAHEAD_M)
            out[i] = d < margin
            room = min(d, CONTACT_LOOKAHEAD_M) - margin
        return out

    def _schedule(self, states: list[list[_State]], scalings: list[TimeScaling]) -> Schedule | None:
        """``schedule.schedule_apart`` on the robots' reached states (at their scaled times): a robot
        may wait at a state whose spray is off."""
        robots = self.booth.robots
        if len(robots) != 2:
            return None
        time_s, q, may = [], [], []
        for r, seq, sc in zip(robots, states, scalings):
            ok = [s_ for s_ in seq if s_.sol.reached]
            time_s.append(np.asarray(sc.time_s, float))
            q.append(np.array([s_.sol.q for s_ in ok], float).reshape(-1, r.model.dof))
            may.append(np.array([not s_.spray for s_ in ok], bool))
        if any(len(t) == 0 for t in time_s):
            return None
        sched = schedule_apart(time_s, q, may, self._robot_contact, self.config.collision_step,
                               acceleration_limits=[r.model.acceleration for r in robots])
        self.booth.park_all()
        return sched

    def _schedule_report(self, sched: Schedule | None, tracks: list[RobotTrack]) -> dict:
        """The ``schedule_*`` keys of the report: how many waits, how long in all, the contact runs left
        (``[start, end]`` s on the scheduled timeline), whether the search ran out of its budget, the
        samples it checked, and the longest waits (robot, start, duration, planned waypoint held)."""
        names = [r.name for r in self.booth.robots]
        waits = [] if sched is None else list(sched.waits)
        where = []
        for w in sorted(waits, key=lambda w: -w.duration_s)[: self.config.max_reported]:
            tr = tracks[w.robot]
            where.append({"robot": names[w.robot], "start_s": w.start_s, "duration_s": w.duration_s,
                          "planned_waypoint": float(tr.planned_index[min(int(np.searchsorted(tr.time_s, w.start_s)),
                                                                         len(tr.time_s) - 1)])})
        return {"schedule_waits": len(waits), "schedule_wait_s": float(sum(w.duration_s for w in waits)),
                "schedule_residual": [] if sched is None else [list(c) for c in sched.residual],
                "schedule_exhausted": bool(sched is not None and sched.exhausted),
                "schedule_dropped": bool(sched is not None and sched.dropped),
                "schedule_samples": 0 if sched is None else int(sched.samples),
                "schedule_waits_where": where}

    # ------------------------------------------------------------ collisions
    def _collisions(self, tracks: list[RobotTrack]):
        """Contacts of all robots at once on their common timeline (module doc, step 6).  Returns the
        events (the first few contacts), the counts for the report, and each working robot's clearance
        ``name -> (time_s, clearance_m)`` at every sample (``ReplayResult.clearance``)."""
        cfg = self.config
        robots = self.booth.robots
        ts = sample_times([(tr.time_s, tr.q) for tr in tracks], cfg.collision_step)
        if len(ts) == 0:
            return [], {"samples": 0, "colliding": 0, "pairs": {}, "kinds": {}}, {}
        Q = []
        for tr in tracks:
            if len(tr.time_s) == 0:
                Q.append(None)
                continue
            Q.append(np.stack([np.interp(ts, tr.time_s, tr.q[:, j]) for j in range(tr.q.shape[1])], axis=1))
        events, pairs, kinds = [], {}, {}
        colliding = 0
        by_kind = {"body": 0, "robot": 0, "self": 0}
        time_by_kind = {"any": 0.0, "body": 0.0, "robot": 0.0, "self": 0.0}  # seconds of the timeline in contact
        span = 0.5 * (np.r_[ts[1:], ts[-1]] - np.r_[ts[0], ts[:-1]])  # the time each sample stands for
        for r, Qr in zip(robots, Q):  # a robot without work stays parked
            if Qr is None:
                r.ik.set_q(r.model.park())
        per_robot = {r.name: np.full(len(ts), self.booth.checker.checked_distance_m) for r in robots}
        for s, t in enumerate(ts):
            for r, Qr in zip(robots, Q):
                if Qr is not None:
                    r.ik.set_q(Qr[s])
            contacts = self.booth.checker.contacts()
            for name, d in self.booth.checker.last_clearance_by_robot.items():
                per_robot[name][s] = d
            if not contacts:
                continue
            colliding += 1
            for kind in {c.kind for c in contacts}:
                by_kind[kind] = by_kind.get(kind, 0) + 1
                time_by_kind[kind] = time_by_kind.get(kind, 0.0) + float(span[s])
            time_by_kind["any"] += float(span[s])
            seen = set()
            for c in contacts:
                key = (c.kind, c.robot, c.link, c.other, c.other_link)
                if key in seen:
                    continue
                seen.add(key)
                name = f"{c.robot}:{c.link}|{c.other}" + (f":{c.other_link}" if c.other_link else "")
                pairs[name] = pairs.get(name, 0) + 1
                kinds[c.kind] = kinds.get(c.kind, 0) + 1
                if len(events) < max(cfg.max_reported, 1) * 4:
                    k = [r.name for r in robots].index(c.robot)
                    tr = tracks[k]
                    j = int(np.clip(np.searchsorted(tr.time_s, t), 0, len(tr.time_s) - 1))
                    if j > 0 and abs(tr.time_s[j - 1] - t) < abs(tr.time_s[j] - t):
                        j -= 1
                    d = c.to_dict()
                    d.update(time_s=float(t), waypoint=int(tr.reached_index[j]),
                             planned_waypoint=float(tr.planned_index[j]))
                    events.append(d)
        per_track = {tr.name: (ts.copy(), per_robot[tr.name]) for tr in tracks if len(tr.time_s)}
        return events, {"samples": int(len(ts)), "colliding": colliding, "pairs": pairs, "kinds": kinds,
                        **{f"colliding_{k}": int(v) for k, v in by_kind.items()},
                        **{f"contact_time_{k}_s": float(v) for k, v in time_by_kind.items()},
                        "min_clearance_m": float(min(d.min() for d in per_robot.values())),
                        "clearance_checked_m": float(self.booth.checker.checked_distance_m)}, per_track

    # ------------------------------------------------------------ report
    def _joint_margin(self, tracks) -> float:
        """Smallest distance of any revolute joint from its limits over every track, rad."""
        best = math.inf
        for r, tr in zip(self.booth.robots, tracks):
            if len(tr.q) == 0:
                continue
            m = r.model
            arm = ~np.asarray(m.prismatic, bool)
            lo, hi = np.asarray(m.lower)[arm], np.asarray(m.upper)[arm]
            best = min(best, float(np.min(np.minimum(tr.q[:, arm] - lo, hi - tr.q[:, arm]))))
        return best if math.isfinite(best) else 0.0

    def _report(self, traj, reached, arr, tracks, gap_masks, assignment, split_cells, cell_scores,
                unassigned, inserted, interp_max, events, coll) -> dict:
        cfg = self.config
        n = len(traj)
        planned = arr["planned_index"]
        is_planned = (planned >= 0) & (planned == np.floor(planned))
        executed = is_planned & (arr["robot"] >= 0)
        ok = arr["within_tolerance"]
        unreach = executed & ~ok
        pidx_unreach = planned[unreach].astype(np.int64)
        where = []
        for k in np.flatnonzero(unreach)[: cfg.max_reported]:
            i = int(planned[k])
            where.append({"waypoint": i, "cell": int(traj.cell_id[i]), "pass": int(traj.pass_id[i]),
                          "robot": self.booth.robots[int(arr["robot"][k])].name,
                          "position": traj.positions[i].tolist(), "spray": bool(traj.spray_on[i]),
                          "position_error_mm": float(arr["position_error_m"][k] * 1e3),
                          "angle_error_deg": float(arr["angle_error_deg"][k])})
        cells_unreach: dict[str, int] = {}
        for i in pidx_unreach:
            key = str(int(traj.cell_id[i]))
            cells_unreach[key] = cells_unreach.get(key, 0) + 1
        pe = arr["position_error_m"][executed & ok] * 1e3
        ae = arr["angle_error_deg"][executed & ok]
        per_robot = {}
        planned_s = added_s = scaled_s = joint_moves_s = 0.0
        slowed = 0
        for tr, gap in zip(tracks, gap_masks):
            sc = tr.scaling
            ng = ~gap
            p_s, s_s = float(sc.planned_dt_s[ng].sum()), float(sc.dt_s[ng].sum())
            planned_s += p_s
            scaled_s += s_s
            joint_moves_s += float(sc.dt_s[gap].sum())
            slowed += int(sc.slowed[ng].sum())
            rail = tr.q[:, 0] if len(tr.q) else np.zeros(1)
            per_robot[tr.name] = {
                "waypoints": int(len(tr.time_s)),
                "cells": sorted(int(c) for c, name in assignment.items() if name == tr.name),
                "duration_s": tr.duration_s,
                "planned_s": p_s,
                "added_s": s_s - p_s,
                "joint_moves_s": float(sc.dt_s[gap].sum()),
                "rail_travel_m": float(np.abs(np.diff(rail)).sum()) if len(rail) > 1 else 0.0,
                "wait_s": float(tr.duration_s - (sc.time_s[-1] - sc.time_s[0])) if len(sc.time_s) else 0.0,
            }
        added_s = scaled_s - planned_s
        cycle = max((tr.duration_s for tr in tracks), default=0.0)
        spray_unreach = int(np.sum(traj.spray_on[pidx_unreach])) if len(pidx_unreach) else 0
        return {
            "robots": [r.name for r in self.booth.robots],
            "waypoints": int(n),
            "executed": int(executed.sum()),
            "reached": int((executed & ok).sum()),
            "unreachable": int(unreach.sum()),
            "unreachable_spray": spray_unreach,
            "reachable_fraction": float((executed & ok).sum() / n) if n else 1.0,
            "unreachable_cells": cells_unreach,
            "unreachable_where": where,
            "unassigned": int(unassigned),
            "inserted_waypoints": int(inserted),
            "max_position_error_mm": float(pe.max()) if len(pe) else 0.0,
            "p95_position_error_mm": float(np.percentile(pe, 95)) if len(pe) else 0.0,
            "max_angle_error_deg": float(ae.max()) if len(ae) else 0.0,
            "max_interpolation_error_mm": float(interp_max[0] * 1e3),
            "max_interpolation_angle_deg": float(interp_max[1]),
            "collisions": int(coll["colliding"]),
            "collisions_body": int(coll.get("colliding_body", 0)),
            "collisions_robot": int(coll.get("colliding_robot", 0)),
            "collisions_self": int(coll.get("colliding_self", 0)),
            "collision_time_s": float(coll.get("contact_time_any_s", 0.0)),
            "collision_time_body_s": float(coll.get("contact_time_body_s", 0.0)),
            "collision_time_robot_s": float(coll.get("contact_time_robot_s", 0.0)),
            "collision_margin_m": float(cfg.collision_margin_m),
            "min_clearance_m": coll.get("min_clearance_m"),
            "clearance_checked_m": coll.get("clearance_checked_m"),
            "min_joint_limit_margin_rad": self._joint_margin(tracks),
            "rail_travel_m": {name: v["rail_travel_m"] for name, v in per_robot.items()},
            "collision_samples": int(coll["samples"]),
            "collision_kinds": coll["kinds"],
            "collision_pairs": coll["pairs"],
            "collision_events": events[: cfg.max_reported],
            "time_scaling": {
                "factor": float(scaled_s / planned_s) if planned_s > 0 else 1.0,
                "added_s": float(added_s),
                "segments_slowed": int(slowed),
                "joint_moves_s": float(joint_moves_s),
            },
            "planned_duration_s": float(traj.duration_s),
            "cycle_time_s": float(cycle),
            "assignment": {str(c): name for c, name in assignment.items()},
            "split_cells": [int(c) for c in split_cells],
            "cell_scores": {str(c): v for c, v in cell_scores.items()},
            "per_robot": per_robot,
            "tolerance": {"position_mm": cfg.position_tolerance_m * 1e3, "angle_deg": cfg.angle_tolerance_deg,
                          "free_spray_roll": cfg.free_spray_roll},
        }


def _cut_overdose(states: list[_State], dt_s: np.ndarray, planned_dt_s: np.ndarray, pass_of_seg: np.ndarray,
                  flow: np.ndarray, held: np.ndarray) -> np.ndarray:
    """Turn the spray off where a pass that is not held would paint more than ``OVERDOSE_CUT`` times
    its planned dwell (module constant).  ``states (k,)`` the reached states of one robot, in order
    (their ``spray`` is changed in place); ``dt_s, planned_dt_s, pass_of_seg (k-1,)`` per segment;
    ``flow, held (P,)`` per pass.  A segment sprays when both its ends do, so a run of over-dosed
    segments loses its inner states and, when it is one segment long, the end whose other segment
    is not of the pass or is the thicker one.  Returns the sprayed length cut per pass (P,), m."""
    P = len(flow)
    cut = np.zeros(P)
    pid = np.asarray(pass_of_seg, np.int64)
    if P == 0 or len(pid) == 0:
        return cut
    p = np.maximum(pid, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        dose = np.where(pid >= 0, dt_s / np.maximum(planned_dt_s, 1e-300) * flow[p], 0.0)
    over = (pid >= 0) & ~held[p] & (dose > OVERDOSE_CUT)
    if not over.any():
        return cut
    before = np.array([a.spray and b.spray for a, b in zip(states[:-1], states[1:])], bool)
    idx = np.flatnonzero(over)
    runs = np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1)
    n_seg = len(pid)
    for run in runs:
        a, b = int(run[0]), int(run[-1])
        for k in range(a + 1, b + 1):
            states[k].spray = False
        if a == b:
            left = dose[a - 1] if a >= 1 and pid[a - 1] == pid[a] else np.inf
            right = dose[a + 1] if a + 1 < n_seg and pid[a + 1] == pid[a] else np.inf
            states[a if left >= right else a + 1].spray = False
    after = np.array([a.spray and b.spray for a, b in zip(states[:-1], states[1:])], bool)
    lost = before & ~after & (pid >= 0)
    P0 = np.array([st.sol.world_from_tool[:3, 3] for st in states])
    L = np.linalg.norm(np.diff(P0, axis=0), axis=1)
    np.add.at(cut, pid[lost], L[lost])
    return cut


def speed_report(planned: Trajectory, reached: Trajectory, planned_index: np.ndarray, slowed_passes: list[dict],
                 max_reported: int = 50) -> dict:
    """How well the replay holds the plan's dwell on the sprayed stretches.

    ``planned_index (N,)``: the planned waypoint of each waypoint of ``reached`` (fractional for
    inserted ones, -1 for hand-over copies).  Each planned sprayed segment collects the replayed
    sprayed sub-segments that start on it; its dwell is time times relative flow (film per pass
    goes with it).  ``speed_held_fraction``: the share of sprayed length whose replayed dwell is
    within 5 % of the planned one (unexecuted stretches are not held); ``sprayed_slow_fraction``:
    the share of sprayed segments that take more than 5 % longer than planned (flow-scaled ones
    included); ``flow_scaled_fraction``: the share of sprayed length on passes run slower with
    their flow scaled (``slowed_passes``, the records of the replay); ``overdose_cut_length_m``: the
    sprayed length whose spray the time scaling turned off (``OVERDOSE_CUT``); the spray times, s.

    Example
    -------
    >>> import numpy as np
    >>> T = np.tile(np.eye(4), (3, 1, 1)); T[:, 0, 3] = [0.0, 0.1, 0.2]
    >>> plan = Trajectory([0.0, 0.1, 0.2], T, [True] * 3)
    >>> slow = Trajectory([0.0, 0.2, 0.4], T, [True] * 3, flow_scale=[0.5, 0.5, 0.5])
    >>> r = speed_report(plan, slow, np.arange(3.0), [])
    >>> r["speed_held_fraction"], r["sprayed_slow_fraction"]     # twice as slow at half the flow
    (1.0, 1.0)
    """
    n = len(planned)
    pr = np.asarray(planned_index, float)
    L = planned.segment_lengths_m
    sprayed = planned.segment_spray
    total = float(L[sprayed].sum())
    d_plan = np.diff(planned.time_s) * planned.segment_flow_scale
    t_rep = np.zeros(max(n - 1, 0))
    d_rep = np.zeros(max(n - 1, 0))
    if len(reached) > 1 and n > 1:
        start = pr[:-1]
        ok = (start >= 0) & reached.segment_spray
        j = np.minimum(np.floor(start[ok]).astype(np.int64), n - 2)
        dt = np.diff(reached.time_s)[ok]
        np.add.at(t_rep, j, dt)
        np.add.at(d_rep, j, dt * reached.segment_flow_scale[ok])
    with np.errstate(divide="ignore", invalid="ignore"):
        held = sprayed & (np.abs(d_rep / d_plan - 1.0) <= 0.05)
        slow = sprayed & (t_rep > 1.05 * np.diff(planned.time_s))
    scaled_len = float(sum(r["sprayed_length_m"] for r in slowed_passes))
    where = sorted(slowed_passes, key=lambda r: -r["speed_factor"])[:max_reported]
    return {
        "speed_held_fraction": float(L[held].sum() / total) if total > 0 else 1.0,
        "sprayed_slow_fraction": float(slow.sum() / sprayed.sum()) if sprayed.any() else 0.0,
        "flow_scaled_fraction": scaled_len / total if total > 0 else 0.0,
        "flow_scaled_passes": int(len(slowed_passes)),
        "flow_limited_passes": int(sum(not r["held"] for r in slowed_passes)),
        "overdose_cut_length_m": float(sum(r.get("cut_length_m", 0.0) for r in slowed_passes)),
        "flow_scaled_where": where,
        "planned_spray_time_s": float(planned.spray_time_s),
        "sprayed_time_s": float(reached.spray_time_s),
    }


def replay(surface: Surface | None, trajectory: Trajectory, config: RobotConfig | None = None,
           body_via_file: bool | None = None, nominal_flow_cm3_min: float | None = None) -> ReplayResult:
    """One-off replay: set up the booth, replay ``trajectory``, close the booth (see ``Replayer``).

    Example
    -------
    >>> import numpy as np
    >>> from autoseg_sim.trajectory import Trajectory
    >>> T = np.tile(np.eye(4), (5, 1, 1))
    >>> T[:, :3, :3] = [[1, 0, 0], [0, 0, 1], [0, -1, 0]]     # spray axis +y
    >>> T[:, 0, 3] = np.linspace(-0.2, 0.2, 5); T[:, 2, 3] = 1.2
    >>> res = replay(None, Trajectory(np.linspace(0, 1, 5), T, [True] * 5),
    ...              RobotConfig(sides="right", center_on_surface=False, layout="fixed"))
    >>> res.report["unreachable"], [t.name for t in res.tracks]
    (0, ['right'])
    """
    with Replayer(surface, config, body_via_file=body_via_file, nominal_flow_cm3_min=nominal_flow_cm3_min) as rp:
        return rp.run(trajectory)
