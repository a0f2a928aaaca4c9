"""Scheduling two robots' timelines apart: waits, with the spray off, where they would touch.

Each robot runs its own joint timeline from t = 0 (``replay``): states at
``time_s (n,)`` with joint vectors ``q (n, dof)``, joint-linear in between, and
parked at its first / last state before / after.  On the common timeline the two
robots may come within the collision margin of each other.  ``schedule_apart``
removes such contacts by delaying one robot at a time:

1. The common timeline is sampled at every state of either robot and wherever a
   robot's joint step since the last sample would exceed ``step``
   (``sample_times``; the samples the collision report uses), and the injected
   ``contact(Qa, Qb)`` says at which samples the two robots touch.
2. At the first contact, the conflict is the run of touching samples
   ``[t_c, t_c2]``.  For each robot a wait is tried at its hold points before
   ``t_c`` (states where it may wait, ``may_wait``: the spray is off there; the
   first state of each such stretch, the latest first, ``MAX_HOLD_POINTS`` of them;
   only where none of either robot parts them, the robot's start, ``START``,
   whatever its spray: it is off before the start; its check spans the timeline
   from 0): the robot stays at that state for ``w`` seconds, then goes on with the
   rest of its timeline ``w`` later.
   ``w`` grows from the state's smallest wait by doubling, and the first ``w``
   after which the common timeline from the hold point to ``t_c2 + w`` is free of
   contact (the held pose clear of the other robot's motion, and the robot's own
   way into the conflict clear after it) is narrowed by bisection.
3. Of the waits found the one is kept that lengthens the cycle (the longer
   robot's end) least, then the shortest; the contact-free prefix of the timeline
   grows to ``t_c2 + w``, and the next contact is looked for after it.  A conflict
   that no wait resolves is kept as residual, and so is anything left after
   ``max_iterations`` conflicts or once the search has asked about ``sample_budget``
   times the samples of the whole timeline.  Where contact is left, the waits are
   kept only if the robots touch at fewer samples of the whole timeline with them
   than without (else they are dropped, ``dropped``): a wait that parts one
   conflict can lengthen the next.

A wait is a stop: the robot brakes to rest at the held state and starts again.
With the time scaling's acceleration rule (``time_scaling``: the velocity change
at a state fits ``amax`` over the half segments on either side) a wait of
duration ``w`` fits as soon as ``w >= 2 |v| / amax`` for the velocity ``v`` of
either segment at the state, every joint (``min_wait_s``).

Pure functions on arrays; the contact test is a callback (the replay passes one
that poses both robots in PyBullet), so the schedule is tested without a booth.

Example
-------
Two point "robots" on a line, 1 m apart, each moving 0.5 m towards the other over
1 s and back (0.5 m/s); they touch when closer than 0.1 m.  Robot 1 may wait
at its first state only (neither may start later):

>>> import numpy as np
>>> t = np.linspace(0.0, 2.0, 21)
>>> qa = np.r_[np.linspace(0, 0.5, 11), np.linspace(0.5, 0, 11)[1:]][:, None]
>>> qb = 1.0 - qa
>>> touch = lambda A, B: np.abs(A[:, 0] - B[:, 0]) < 0.1
>>> s = schedule_apart([t, t], [qa, qb], [np.zeros(21, bool), np.r_[True, np.zeros(20, bool)]],
...                    touch, step=0.01, wait_step_s=0.05, may_start_later=(False, False))
>>> [(w.robot, w.index) for w in s.waits], s.residual
([(1, 0)], ())
>>> 0.2 <= s.waits[0].duration_s <= 0.225   # delayed by w, they keep 0.5 w apart: w = 0.2 s
True
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..arrayops import sorted_unique

#: The index of a wait before a robot's first state: the robot starts later (it stands at its first
#: state, the spray off, until then).
START = -1
#: Most conflicts ``schedule_apart`` tries to part before it reports what is left as residual.
MAX_ITERATIONS = 50
#: Shortest wait tried, seconds (the doubling starts here, the bisection stops at half of it).
WAIT_STEP_S = 0.25
#: Hold points tried per robot and conflict, the latest first.
MAX_HOLD_POINTS = 6
#: Samples handed to the contact callback at once (the check stops at the first chunk that touches).
CHUNK = 256
#: The search for waits asks the contact callback about at most this many times the samples of the
#: whole common timeline (then what is left is residual).  focus with the robots (measured with the
#: replay's callback): one conflict resolved with 3.0 times (83k samples of contact checks against
#: 28k on the timeline, 8.7-10.6 s, nearly all PyBullet's ``performCollisionDetection``, about
#: 65 us a sample here on a shared machine).
SAMPLE_BUDGET = 20.0
#: ... plus this many samples, for short timelines whose conflicts are long against them.
#: ``sphere_cap``, whose two arms meet over the dome pass after pass, needs 262k samples for its
#: halves (its timeline is short): at 100k it ran out with 219 touching samples left, at 1M it
#: finishes with 103 left that no wait parts (the same as with no limit), cycle 56.2 -> 59.1 s, the
#: film the same.  The replay's callback asks for the two robots' closest points only (about 40 us
#: a sample), so the floor costs at most about 40 s, whatever the body (measured 2026-12-25).
SAMPLE_BUDGET_FLOOR = 1_000_000

Contact = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Wait:
    """Robot ``robot`` stays at its state ``index`` (an index into its own timeline as given)
    for ``duration_s`` seconds, from ``start_s`` on the scheduled timeline."""

    robot: int
    index: int
    start_s: float
    duration_s: float

    def to_dict(self) -> dict:
        return {"robot": int(self.robot), "index": int(self.index), "start_s": float(self.start_s),
                "duration_s": float(self.duration_s)}


@dataclass(frozen=True)
class Schedule:
    """What ``schedule_apart`` returns.

    ``time_s``: per robot ``(n_r,)`` the scheduled time of each given state (a wait at state
    ``k`` shifts the states after it); ``waits``: in the order they were found; ``residual``:
    ``(start, end)`` of the contact runs left on the scheduled timeline, seconds.
    """

    time_s: tuple[np.ndarray, ...]
    waits: tuple[Wait, ...]
    residual: tuple[tuple[float, float], ...]
    #: the search ran out of its sample budget (``schedule_apart``)
    exhausted: bool = False
    #: samples the contact callback was asked about
    samples: int = 0
    #: waits were found but dropped: with them the robots touched at no fewer samples
    dropped: bool = False

    @property
    def wait_s(self) -> float:
        """Total waiting time of all robots, seconds."""
        return float(sum(w.duration_s for w in self.waits))

    def waits_of(self, robot: int) -> list[Wait]:
        """The waits of one robot, by state index."""
        return sorted((w for w in self.waits if w.robot == robot), key=lambda w: w.index)


def shifted_times(time_s: np.ndarray, waits: Sequence[tuple[int, float]]) -> np.ndarray:
    """(n,) state times after waits ``(index, duration)``: every state after ``index`` is later
    (``index`` -1: a wait before the first state, ``START``).

    >>> shifted_times(np.array([0.0, 1.0, 2.0]), [(0, 0.5)]).tolist()
    [0.0, 1.5, 2.5]
    >>> shifted_times(np.array([0.0, 1.0, 2.0]), [(START, 0.5)]).tolist()
    [0.5, 1.5, 2.5]
    """
    t = np.array(time_s, float)
    for k, w in waits:
        t[int(k) + 1:] += float(w)
    return t


def held_timeline(time_s: np.ndarray, q: np.ndarray, waits: Sequence[tuple[int, float]]):
    """The joint timeline with each wait as a repeated state: ``(time (n+W,), q (n+W, dof),
    source (n+W,) int, copy (n+W,) bool)`` where ``source`` is the given state each row repeats and
    ``copy`` marks the added row (the end of a wait; for a wait at ``START``, its beginning).

    >>> t, q, src, copy = held_timeline(np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), [(0, 2.0)])
    >>> t.tolist(), q[:, 0].tolist(), src.tolist(), copy.tolist()
    ([0.0, 2.0, 3.0], [0.0, 0.0, 1.0], [0, 0, 1], [False, True, False])
    >>> held_timeline(np.array([0.0, 1.0]), np.array([[0.0], [1.0]]), [(START, 2.0)])[0].tolist()
    [0.0, 2.0, 3.0]
    """
    t = shifted_times(time_s, waits)
    q = np.asarray(q, float)
    by = {}
    for k, w in waits:
        by[int(k)] = by.get(int(k), 0.0) + float(w)
    src = np.repeat(np.arange(len(t)), [2 if k in by else 1 for k in range(len(t))])
    tt = t[src].copy()
    copy = np.r_[False, src[1:] == src[:-1]]
    tt[copy] += np.array([by[int(k)] for k in src[copy]])
    if START in by and len(t):  # standing at the first state from the start on
        tt, src = np.r_[t[0] - by[START], tt], np.r_[0, src]
        copy = np.r_[True, copy]
    return tt, q[src], src, copy


def sample_times(timelines: Sequence[tuple[np.ndarray, np.ndarray]], step: float) -> np.ndarray:
    """(m,) sorted sample times of the common timeline: every state of every robot, and inside a
    segment ``ceil(max |dq| / step) - 1`` evenly spaced times, so that no joint moves more than
    ``step`` between two samples of its own robot.

    >>> sample_times([(np.array([0.0, 1.0]), np.array([[0.0], [0.3]]))], 0.1).round(3).tolist()
    [0.0, 0.333, 0.667, 1.0]
    """
    times = []
    for t, q in timelines:
        if len(t) == 0:
            continue
        times.append(np.asarray(t, float))
        if len(t) > 1:
            steps = np.max(np.abs(np.diff(q, axis=0)), axis=1)
            nsub = np.ceil(steps / step).astype(int)
            idx = np.flatnonzero(nsub > 1)
            cnt = nsub[idx] - 1
            seg = np.repeat(idx, cnt)
            j = np.arange(int(cnt.sum())) - np.repeat(np.cumsum(cnt) - cnt, cnt) + 1
            f = j / nsub[seg]  # the same numbers as np.arange(1, nsub) / nsub per segment
            times.append(t[seg] + f * (t[seg + 1] - t[seg]))
    return sorted_unique(np.concatenate(times)) if times else np.zeros(0)


def _window(time_s: np.ndarray, q: np.ndarray, a: float, b: float):
    """The states of a timeline from the last one at or before ``a`` to the first at or after ``b``
    (the samples in ``[a, b]`` come out of them as out of the whole timeline)."""
    i = max(int(np.searchsorted(time_s, a, side="right")) - 1, 0)
    j = min(int(np.searchsorted(time_s, b, side="left")) + 1, len(time_s)) if math.isfinite(b) else len(time_s)
    return time_s[i:j], q[i:j]


def joints_at(time_s: np.ndarray, q: np.ndarray, ts: np.ndarray) -> np.ndarray:
    """(m, dof) joint vectors at times ``ts`` (joint-linear; first / last state outside)."""
    return np.stack([np.interp(ts, time_s, q[:, j]) for j in range(q.shape[1])], axis=1)


def min_wait_s(time_s: np.ndarray, q: np.ndarray, acceleration_limits) -> np.ndarray:
    """(n,) shortest wait at each state that the acceleration rule allows: ``2 |v| / amax``,
    the largest over both segments at the state and every joint (module doc).

    >>> min_wait_s(np.array([0.0, 1.0, 2.0]), np.array([[0.0], [1.0], [1.0]]), [4.0]).tolist()
    [0.5, 0.5, 0.0]
    """
    t = np.asarray(time_s, float)
    q = np.asarray(q, float)
    n = len(t)
    out = np.zeros(n)
    if n < 2:
        return out
    amax = np.asarray(acceleration_limits, float).reshape(-1)
    need = np.max(2.0 * np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / amax, axis=1)  # (n-1,)
    out[:-1] = need
    out[1:] = np.maximum(out[1:], need)
    return out


class _OutOfBudget(Exception):
    pass


class _Scheduler:
    def __init__(self, time_s, q, may_wait, contact, step, min_wait, wait_step_s, budget, start_later):
        self.t0 = [np.asarray(t, float) for t in time_s]
        self.q = [np.asarray(x, float).reshape(len(t), -1) for t, x in zip(self.t0, q)]
        self.may = [np.asarray(m, bool) for m in may_wait]
        self.contact = contact
        self.step = float(step)
        self.min_wait = min_wait
        self.wait_step = float(wait_step_s)
        self.samples = 0          # samples asked about so far
        self.budget = budget      # at most this many while searching (None: no limit)
        self.exhausted = False
        self.start_later = start_later
        self.dropped = False      # the waits found were dropped (they did not lessen the contact)
        self.waits: list[list[tuple[int, float]]] = [[], []]
        # hold points: the first state of each stretch where the robot may wait
        self.holds = [np.flatnonzero(m & ~np.r_[False, m[:-1]]) for m in self.may]

    def timeline(self, r: int, extra: tuple[int, float] | None = None):
        waits = self.waits[r] + ([extra] if extra else [])
        t, q, _, _ = held_timeline(self.t0[r], self.q[r], waits)
        return t, q

    def hold_time(self, r: int, k: int) -> float:
        """When robot ``r`` would stop at hold point ``k`` (``START``: the start of its timeline)."""
        if k == START:
            return float(self.t0[r][0])
        return float(shifted_times(self.t0[r], self.waits[r])[k])

    def first_contact(self, lines, t_from: float, t_to: float = math.inf):
        """First run ``(t_c, t_c2)`` of touching samples in ``[t_from, t_to]`` (a run still
        touching at ``t_to`` ends there), or None."""
        lines = [_window(t, q, t_from, t_to) for t, q in lines]
        ts = sample_times(lines, self.step)
        ts = ts[(ts >= t_from) & (ts <= t_to)]
        start = last = None
        for a in range(0, len(ts), CHUNK):
            chunk = ts[a:a + CHUNK]
            self.samples += len(chunk)
            hit = np.asarray(self.contact(joints_at(*lines[0], chunk), joints_at(*lines[1], chunk)), bool)
            if start is None:
                if not hit.any():
                    continue
                i = int(np.argmax(hit))
                start = float(chunk[i])
                chunk, hit = chunk[i:], hit[i:]
            if not hit.all():
                j = int(np.argmin(hit))
                return start, float(chunk[j - 1]) if j > 0 else last
            last = float(chunk[-1])
        return None if start is None else (start, last)

    def contact_runs(self, lines):
        """Every run ``(start, end)`` of touching samples on the whole common timeline of ``lines``,
        and the number of touching samples."""
        ts = sample_times(lines, self.step)
        hit = np.zeros(len(ts), bool)
        for a in range(0, len(ts), CHUNK):
            chunk = ts[a:a + CHUNK]
            self.samples += len(chunk)
            hit[a:a + CHUNK] = np.asarray(self.contact(joints_at(*lines[0], chunk), joints_at(*lines[1], chunk)), bool)
        edges = np.flatnonzero(np.diff(np.r_[0, hit.astype(np.int8), 0]))
        return [(float(ts[i]), float(ts[j - 1])) for i, j in zip(edges[::2], edges[1::2])], int(hit.sum())

    def free_with(self, r: int, k: int, w: float, t_hold: float, t_end: float) -> bool:
        if self.budget is not None and self.samples > self.budget:
            raise _OutOfBudget
        lines = [self.timeline(0), self.timeline(1)]
        lines[r] = self.timeline(r, (k, w))
        return self.first_contact(lines, t_hold, t_end) is None

    def try_robot(self, r: int, t_c: float, t_c2: float, start: bool = False):
        """The best wait ``(k, w)`` of robot ``r`` for the conflict at ``[t_c, t_c2]``, or None: at
        its hold points, or (``start``) at ``START``."""
        o = 1 - r
        t_r = shifted_times(self.t0[r], self.waits[r])
        t_o_end = float(shifted_times(self.t0[o], self.waits[o])[-1])
        holds = [int(k) for k in self.holds[r] if t_r[k] <= t_c + 1e-12][::-1][:MAX_HOLD_POINTS]
        if start:  # the last resort: start later (spray off before the start)
            holds = [START] if self.start_later[r] and not (len(holds) and holds[-1] == 0) else []
        for k in holds:
            t_hold = self.hold_time(r, k)
            base = max(float(self.min_wait[r][max(k, 0)]), self.wait_step)
            cap = max(t_o_end - t_hold, 0.0) + 2.0 * base
            lo, w = 0.0, base
            found = None
            while True:
                if self.free_with(r, k, w, t_hold, t_c2 + w):
                    found = w
                    break
                if w >= cap:
                    break
                lo, w = w, min(2.0 * w, cap)
            if found is None:
                continue
            a = lo  # 0 (found at the first try) or the last wait that was too short
            while a > 0.0 and found - a > max(0.5 * self.wait_step, 0.05 * found):  # narrow it down
                m = 0.5 * (a + found)
                if self.free_with(r, k, m, t_hold, t_c2 + m):
                    found = m
                else:
                    a = m
            return k, found
        return None

    def run(self, max_iterations: int):
        """Insert waits (at most ``max_iterations`` tries); returns the residual contact runs."""
        residual = []
        t_from = -math.inf
        for _ in range(max_iterations):
            c = self.first_contact([self.timeline(0), self.timeline(1)], t_from)
            if c is None:
                t_from = math.inf
                break
            t_c, t_c2 = c
            ends = [float(shifted_times(self.t0[r], self.waits[r])[-1]) for r in (0, 1)]
            best = None
            for start, r in ((False, 0), (False, 1), (True, 0), (True, 1)):
                if start and best is not None:
                    break  # a robot starts later only where no hold point parts the robots
                try:
                    got = self.try_robot(r, t_c, t_c2, start)
                except _OutOfBudget:
                    self.exhausted = True
                    break
                if got is None:
                    continue
                k, w = got
                e = list(ends)
                e[r] += w
                key = (max(e) - max(ends), w)
                if best is None or key < best[0]:
                    best = (key, r, k, w)
            if self.exhausted:
                break
            if best is None:  # no wait resolves it
                residual.append(c)
                t_from = t_c2 + 1e-9
                continue
            _, r, k, w = best
            if any(kk == k for kk, _ in self.waits[r]):
                self.waits[r] = [(kk, ww + w) if kk == k else (kk, ww) for kk, ww in self.waits[r]]
            else:
                self.waits[r].append((k, w))
            t_from = t_c2 + w
        # out of tries (or of the budget): what is left, for the record
        lines = [self.timeline(0), self.timeline(1)]
        while t_from < math.inf and (c := self.first_contact(lines, t_from)) is not None:
            residual.append(c)
            t_from = c[1] + 1e-9
        if residual and any(self.waits):
            # not every contact parted: keep the waits only if the robots touch less often with them
            runs, touching = self.contact_runs(lines)
            runs0, touching0 = self.contact_runs([(self.t0[r], self.q[r]) for r in (0, 1)])
            if touching >= touching0:
                self.waits = [[], []]
                self.dropped = True
                return runs0
            return runs
        return residual


def schedule_apart(time_s: Sequence[np.ndarray], q: Sequence[np.ndarray], may_wait: Sequence[np.ndarray],
                   contact: Contact, step: float, *, acceleration_limits: Sequence | None = None,
                   wait_step_s: float = WAIT_STEP_S, max_iterations: int = MAX_ITERATIONS,
                   sample_budget: float | None = SAMPLE_BUDGET,
                   may_start_later: Sequence[bool] = (True, True)) -> Schedule:
    """Delay one of two robots at a time, where its spray is off, until they never touch.

    Parameters
    ----------
    time_s : two ``(n_r,)`` float arrays, seconds, increasing: each robot's state times
    q : two ``(n_r, dof_r)`` float arrays, the joint vector of every state
    may_wait : two ``(n_r,)`` bool arrays: the robot may stop at this state (its spray is off)
    contact : ``contact(Qa (m, dof_0), Qb (m, dof_1)) -> (m,) bool``: the two robots touch (come
        within the collision margin) with robot 0 at ``Qa[i]`` and robot 1 at ``Qb[i]``
    step : largest joint step between samples of a robot's motion (rad or m)
    acceleration_limits : two ``(dof_r,)`` arrays (``min_wait_s``); None: no lower bound but
        ``wait_step_s``
    wait_step_s : shortest wait tried, seconds (the bisection stops within half of it, or 5 %)
    max_iterations : most conflicts tried (what is left is residual)
    sample_budget : the search asks ``contact`` about at most this many times the samples of the
        whole common timeline, plus ``SAMPLE_BUDGET_FLOOR`` (None: no limit); then what is left is
        residual and ``exhausted``
    may_start_later : per robot, whether it may wait before its first state (``START``)

    Returns
    -------
    ``Schedule`` (module doc).  With fewer than two robots with states there is nothing to do.
    """
    if len(time_s) != 2 or any(len(t) == 0 for t in time_s):
        return Schedule(tuple(np.array(t, float) for t in time_s), (), (), False, 0)
    mins = [np.zeros(len(t)) if acceleration_limits is None else min_wait_s(t, x, a)
            for t, x, a in zip(time_s, q, acceleration_limits or [None, None])]
    full = len(sample_times(list(zip(time_s, q)), step))
    s = _Scheduler(time_s, q, may_wait, contact, step, mins, wait_step_s,
                   None if sample_budget is None else sample_budget * full + SAMPLE_BUDGET_FLOOR,
                   [bool(x) for x in may_start_later])
    residual = s.run(max_iterations)
    waits = []
    for r in (0, 1):
        waits += [Wait(r, k, s.hold_time(r, k), float(w)) for k, w in s.waits[r]]
    return Schedule(tuple(shifted_times(s.t0[r], s.waits[r]) for r in (0, 1)), tuple(waits),
                    tuple((float(a), float(b)) for a, b in residual), s.exhausted, s.samples, s.dropped)
