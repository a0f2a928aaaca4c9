"""Time scaling of a joint trajectory to joint velocity and acceleration limits.

The robot moves linearly in joint space between waypoints, so segment ``i``
has the constant joint velocity ``v_i = (q[i+1] - q[i]) / dt_i``.  Scaling only
ever stretches segments (never speeds up the plan):

1. velocity: ``dt_i >= max_j |dq_ij| / vmax_j`` for every segment;
2. acceleration: at each waypoint the velocity change must fit the limit over
   the half-segments on either side, ``|v_i - v_(i-1)| <= amax (dt_(i-1) + dt_i) / 2``
   (and, with ``rest_at_ends``, from and to rest over the first and last half
   segment).  In segment rates ``s = 1/dt`` each side of the rule bounds one of
   the two rates in closed form given the other (``_rate_bound``): forward sweeps
   bound a rate by the one before it (speeding up), backward sweeps by the one
   after it (slowing down), as in the velocity planning of time-optimal path
   following.  Rates only decrease, so the sweeps are repeated until nothing
   changes, where every side of every rule holds.  A uniform stretch (which
   divides every ratio by the square of the stretch) guards against round-off
   and the iteration cap, so the limits always hold on return.

Holding the passes
------------------
``time_scale_passes`` is the same scaling with the sprayed segments held: every
segment of a pass (``pass_of_segment >= 0``) keeps its planned duration times
its pass's factor ``k >= 1``, one factor per pass, so a pass runs at exactly its
planned speed profile (``k = 1``) or uniformly slower, never with a slow-down
of its own.  ``k`` is the smallest value the pass's own segments need (joint
velocity ``k >= |dq| / (vmax dt)`` and, at waypoints inside the pass or where
two passes meet, the acceleration rule, whose ratio a uniform stretch divides
by ``k^2``).  Every other segment (overshoots, turns, air moves) is free and
takes all the slowing: the sweeps only lower free rates, and a velocity change
between a held and a free segment always fits the rule once the free segment
is slow enough (the allowed change grows with its duration), so no held rate
is ever touched.  The caller scales the paint flow of a pass with ``k > 1`` by
``1 / k`` so that its dwell, and so its film, stays as planned.

Free moves at the limits
------------------------
With ``max_speedup > 1`` a free segment starts from that many times its planned rate (capped
by the velocity limit) before the sweeps lower it, so the turns and air moves run as fast as
the joint limits allow, up to ``max_speedup`` times their planned speed: their planned pace is
the planner's nominal TCP speed, while a robot flies the moves with the spray off as fast as
it can.  Held passes, and so the film, do not change.

A pass whose ``k`` would exceed ``max_factor`` (the bell cannot lower its flow
that far) runs at ``max_factor`` instead and is not held: its segments start
from ``max_factor`` times their planned duration and are slowed further only
where the limits need it, like free segments (the film thickens there, and the
caller reports it).

Pure functions on arrays, no PyBullet.

Example
-------
>>> import numpy as np
>>> q = np.linspace(0.0, 1.0, 11)[:, None]          # 1 rad in 10 steps of 0.1 s
>>> r = time_scale(np.linspace(0.0, 0.1, 11), q, [2.0], [1e9], rest_at_ends=False)
>>> round(float(r.time_s[-1]), 6), round(r.factor, 3)  # 10 rad/s needed, 2 allowed
(0.5, 5.0)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numba
import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class TimeScaling:
    """Result of ``time_scale``.

    ``time_s (n,)`` new waypoint times (same start), ``dt_s (n-1,)`` new segment
    durations, ``planned_dt_s (n-1,)`` the input ones, ``slowed (n-1,)`` bool:
    segments stretched by more than 1e-9 relative (``time_scale_passes`` with
    ``max_speedup > 1`` may also shorten free segments).
    """

    time_s: np.ndarray
    dt_s: np.ndarray
    planned_dt_s: np.ndarray
    slowed: np.ndarray
    #: (P,) factor of each held pass (``time_scale_passes``; empty for ``time_scale``)
    pass_factor: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def factor(self) -> float:
        """Scaled duration over planned duration (1.0 = no slow-down)."""
        p = float(self.planned_dt_s.sum())
        return float(self.dt_s.sum()) / p if p > 0 else 1.0

    @property
    def added_s(self) -> float:
        """Seconds added by the scaling (net of what faster free moves saved)."""
        return float(self.dt_s.sum() - self.planned_dt_s.sum())


def joint_velocities(time_s, q) -> np.ndarray:
    """(n-1, dof) constant joint velocity of each segment of a joint-linear trajectory."""
    t = np.asarray(time_s, float)
    q = np.asarray(q, float)
    return np.diff(q, axis=0) / np.diff(t)[:, None]


def _accel_ratio(dq: np.ndarray, dt: np.ndarray, amax: np.ndarray, rest_at_ends: bool) -> np.ndarray:
    """(n,) max over joints of |velocity change| / allowed change at each waypoint."""
    v = dq / dt[:, None]
    n = len(dt) + 1
    ratio = np.zeros(n)
    if n > 2:
        allowed = 0.5 * (dt[:-1] + dt[1:])[:, None] * amax
        ratio[1:-1] = np.max(np.abs(v[1:] - v[:-1]) / allowed, axis=1)
    if rest_at_ends:
        ratio[0] = np.max(np.abs(v[0]) / (0.5 * dt[0] * amax))
        ratio[-1] = np.max(np.abs(v[-1]) / (0.5 * dt[-1] * amax))
    return ratio


def uniform_factor(q: np.ndarray, dt_s: np.ndarray, velocity_limits, acceleration_limits) -> float:
    """The smallest uniform slow-down ``k >= 1`` at which the joint path ``q (n, dof)`` with segment
    durations ``dt_s (n-1,)`` s keeps the velocity limits and the acceleration rule at its inner
    waypoints (module doc: a stretch by ``k`` divides velocity ratios by ``k`` and acceleration
    ratios by ``k^2``): the factor a held pass needs on its own.

    >>> uniform_factor(np.array([[0.0], [0.2], [0.4]]), np.array([0.1, 0.1]), [1.0], [10.0])
    2.0
    """
    q = np.asarray(q, float)
    dt = np.asarray(dt_s, float)
    if len(q) < 2:
        return 1.0
    vmax = np.asarray(velocity_limits, float)
    dq = np.diff(q, axis=0)
    k = float(np.max(np.abs(dq) / (dt[:, None] * vmax)))
    if len(q) > 2:
        k = max(k, math.sqrt(float(np.max(_accel_ratio(dq, dt, np.asarray(acceleration_limits, float), False)))))
    return max(1.0, k)


def _rate_bound(dx: np.ndarray, dp: np.ndarray, sp: float, amax: np.ndarray) -> float:
    """Largest rate ``s`` of a segment with joint step ``dx`` next to a segment of step ``dp``
    and fixed rate ``sp`` such that ``sign (dx s - dp sp) <= a (1/sp + 1/s) / 2`` holds for
    every joint and sign whose left side grows with ``s`` (``sign dx > 0``).

    Multiplied by ``s`` such an inequality is ``A s^2 + B s + C <= 0`` with ``A > 0`` and
    ``C = -a/2 < 0``: it holds exactly for rates up to the positive root.  The other
    inequalities grow as the neighbour's rate grows and are bounded from its side.
    """
    half = 0.5 * amax
    out = np.inf
    for sign in (1.0, -1.0):
        A = sign * dx
        m = A > 0
        if not m.any():
            continue
        A, B, C = A[m], (-sign * dp * sp - half / sp)[m], -half[m]
        sq = np.sqrt(B * B - 4.0 * A * C)
        root = np.where(B > 0, -2.0 * C / (B + sq), (-B + sq) / (2.0 * A))
        out = min(out, float(root.min()))
    return out * (1.0 - 1e-12)


@numba.njit(cache=True)
def _rate_bound_nb(dx, dp, sp, amax):
    """``_rate_bound`` compiled (one segment, loops over joints)."""
    out = np.inf
    for sign in (1.0, -1.0):
        for j in range(dx.shape[0]):
            A = sign * dx[j]
            if A <= 0.0:
                continue
            half = 0.5 * amax[j]
            B = -sign * dp[j] * sp - half / sp
            C = -half
            sq = math.sqrt(B * B - 4.0 * A * C)
            root = -2.0 * C / (B + sq) if B > 0 else (-B + sq) / (2.0 * A)
            if root < out:
                out = root
    return out * (1.0 - 1e-12)


@numba.njit(cache=True)
def _sweep_free(s, dq, amax, fwd, bwd, max_iterations):
    """Forward and backward sweeps of ``_rate_bound`` over the free segments only, in place on
    the rates ``s`` (n-1,), until nothing changes (at most ``max_iterations`` pairs)."""
    for _ in range(max_iterations):
        changed = False
        for i in fwd:
            b = _rate_bound_nb(dq[i], dq[i - 1], s[i - 1], amax)
            if b < s[i] * (1.0 - 1e-12):
                changed = True
            if b < s[i]:
                s[i] = b
        for i in bwd:
            b = _rate_bound_nb(dq[i], dq[i + 1], s[i + 1], amax)
            if b < s[i] * (1.0 - 1e-12):
                changed = True
            if b < s[i]:
                s[i] = b
        if not changed:
            break


def _checked(time_s, q, velocity_limits, acceleration_limits, planned_dt_s):
    """Validated float arrays ``(t (n,), q (n, dof), vmax, amax, planned (n-1,))`` (InputError)."""
    q = np.asarray(q, dtype=np.float64)
    if q.ndim != 2:
        raise InputError(f"joint trajectory q must be (n, dof), got shape {q.shape}")
    n, dof = q.shape
    t = np.asarray(time_s, dtype=np.float64).reshape(-1)
    if t.shape != (n,):
        raise InputError(f"time_s must have {n} entries, got {t.shape[0]}")
    vmax = np.asarray(velocity_limits, dtype=np.float64).reshape(-1)
    amax = np.asarray(acceleration_limits, dtype=np.float64).reshape(-1)
    if vmax.shape != (dof,) or amax.shape != (dof,):
        raise InputError(f"velocity and acceleration limits need {dof} entries")
    if np.any(vmax <= 0) or np.any(amax <= 0):
        raise InputError("velocity and acceleration limits must be > 0")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(t))):
        raise InputError("joint trajectory has NaN or inf values")
    if n < 2:
        return t, q, vmax, amax, np.zeros(0)
    planned = np.diff(t) if planned_dt_s is None else np.asarray(planned_dt_s, np.float64).reshape(-1)
    if planned.shape != (n - 1,) or np.any(~(planned > 0)):
        raise InputError("segment durations must be > 0 (time_s strictly increasing)")
    return t, q, vmax, amax, planned


def time_scale(time_s, q, velocity_limits, acceleration_limits, rest_at_ends: bool = True,
               planned_dt_s=None, max_iterations: int = 50, tolerance: float = 1e-9) -> TimeScaling:
    """Stretch the segments of a joint trajectory so that no joint exceeds its limits.

    Parameters
    ----------
    time_s : (n,) float, seconds, strictly increasing (only its differences matter)
    q : (n, dof) float, joint positions (rad or m)
    velocity_limits, acceleration_limits : (dof,) float > 0 (rad/s, rad/s^2 or m/s, m/s^2)
    rest_at_ends : the motion starts from and ends at rest
    planned_dt_s : (n-1,) float, optional; segment durations to start from instead of
        ``diff(time_s)`` (lets a caller mark joint moves with a tiny duration so that the
        scaling alone decides how long they take); must be > 0
    max_iterations : forward-backward sweep pairs at most

    Returns
    -------
    TimeScaling with the new times; after it, |dq/dt| <= vmax (1 + tolerance) on every
    segment and every waypoint meets the acceleration rule above.
    """
    t, q, vmax, amax, planned = _checked(time_s, q, velocity_limits, acceleration_limits, planned_dt_s)
    n = len(q)
    if n < 2:
        return TimeScaling(t.copy(), np.zeros(0), np.zeros(0), np.zeros(0, bool))
    dq = np.diff(q, axis=0)
    # segment rates s = 1 / dt (segments per second), never faster than planned
    with np.errstate(divide="ignore"):
        s_vel = np.min(np.where(dq != 0, vmax / np.abs(dq), np.inf), axis=1)
    s = np.minimum(1.0 / planned, s_vel * (1.0 - 1e-12))
    # 2. acceleration: one forward and one backward sweep (see _rate_bound)
    if rest_at_ends:
        with np.errstate(divide="ignore"):
            s_rest = np.sqrt(np.min(np.where(dq != 0, amax / (2.0 * np.abs(dq)), np.inf), axis=1))
        s[0] = min(s[0], s_rest[0] * (1.0 - 1e-12))
        s[-1] = min(s[-1], s_rest[-1] * (1.0 - 1e-12))
    for _ in range(max_iterations):
        before = s.copy()
        for i in range(1, n - 1):
            s[i] = min(s[i], _rate_bound(dq[i], dq[i - 1], s[i - 1], amax))
        for i in range(n - 3, -1, -1):
            s[i] = min(s[i], _rate_bound(dq[i], dq[i + 1], s[i + 1], amax))
        if np.all(s >= before * (1.0 - 1e-12)) or \
                float(_accel_ratio(dq, 1.0 / s, amax, rest_at_ends).max()) <= 1.0 + tolerance:
            break
    dt = 1.0 / s
    # numerical safety net: a uniform stretch divides every ratio by its square
    for _ in range(10):
        worst = float(_accel_ratio(dq, dt, amax, rest_at_ends).max()) if n > 1 else 0.0
        if worst <= 1.0 + tolerance:
            break
        dt = dt * math.sqrt(worst) * (1.0 + 1e-9)
    new_t = t[0] + np.r_[0.0, np.cumsum(dt)]
    slowed = dt > planned * (1.0 + 1e-9)
    return TimeScaling(new_t, dt, planned, slowed)


def time_scale_passes(time_s, q, velocity_limits, acceleration_limits, pass_of_segment,
                      rest_at_ends: bool = True, planned_dt_s=None, max_iterations: int = 50,
                      tolerance: float = 1e-9, max_factor: float = math.inf,
                      max_speedup: float = 1.0) -> TimeScaling:
    """``time_scale`` with the passes held: each pass uniformly at its planned profile times ``k``.

    Parameters
    ----------
    time_s, q, velocity_limits, acceleration_limits, rest_at_ends, planned_dt_s, max_iterations :
        as ``time_scale``
    pass_of_segment : (n-1,) int, the pass ``0..P-1`` a segment belongs to (a sprayed segment),
        or -1 for a free segment (overshoot, turn, air move, joint move)
    max_factor : largest pass factor; a pass that needs more runs at it, not held (module doc)
    max_speedup : float >= 1: a free segment may run up to this many times faster than planned where
        the limits allow (module doc, "Free moves at the limits"); 1 = never faster than planned

    Returns
    -------
    TimeScaling whose ``pass_factor (P,)`` holds each pass's ``k >= 1``: every segment of pass
    ``p`` lasts exactly ``k[p]`` times its planned duration (at least, where ``k[p]`` is
    ``max_factor``); the limits hold as after ``time_scale`` (module doc, "Holding the passes").

    Example
    -------
    >>> import numpy as np
    >>> t = np.linspace(0.0, 1.2, 13)
    >>> q = np.r_[0.0, np.linspace(0.1, 1.1, 11), 1.2][:, None]        # 1 rad/s all along
    >>> pas = np.r_[-1, np.zeros(10, int), -1]                          # 1 s pass between two free steps
    >>> r = time_scale_passes(t, q, [2.0], [4.0], pas, rest_at_ends=True)
    >>> r.pass_factor.tolist(), bool(np.allclose(r.dt_s[1:-1], 0.1))     # held; the ends take the braking
    ([1.0], True)
    >>> r = time_scale_passes(t, q, [0.5], [4.0], pas)                 # 1 rad/s needed, 0.5 allowed
    >>> r.pass_factor.round(6).tolist(), bool(np.allclose(r.dt_s[1:-1], 0.2))
    ([2.0], True)
    """
    t, q, vmax, amax, planned = _checked(time_s, q, velocity_limits, acceleration_limits, planned_dt_s)
    n = len(q)
    pid = np.asarray(pass_of_segment, dtype=np.int64).reshape(-1)
    if pid.shape != (max(n - 1, 0),):
        raise InputError(f"pass_of_segment must have {max(n - 1, 0)} entries, got {pid.shape[0]}")
    n_pass = int(pid.max()) + 1 if len(pid) else 0
    if n < 2:
        return TimeScaling(t.copy(), np.zeros(0), np.zeros(0), np.zeros(0, bool), np.ones(n_pass))
    held = pid >= 0
    hp = np.maximum(pid, 0)
    dq = np.diff(q, axis=0)
    with np.errstate(divide="ignore"):
        s_vel = np.min(np.where(dq != 0, vmax / np.abs(dq), np.inf), axis=1)
    # 1. the factor of each pass: velocity, then the acceleration rule where only held segments meet
    k = np.ones(max(n_pass, 1))  # one spare entry: k[hp] of a free segment is never used
    need_v = np.where(np.isfinite(s_vel), (1.0 / planned) / s_vel, 0.0) * (1.0 + 1e-12)
    np.maximum.at(k, pid[held], need_v[held])
    left_held = np.r_[True, held]    # node i: segment i-1 (node 0: none)
    right_held = np.r_[held, True]   # node i: segment i (node n-1: none)
    all_held = left_held & right_held
    if not rest_at_ends:
        all_held[0] = all_held[-1] = False
    for _ in range(100):
        over = held & (k[hp] > max_factor)
        if over.any():  # given up (not held): it no longer constrains its neighbours
            held = held & ~over
            all_held = np.r_[True, held] & np.r_[held, True]
            if not rest_at_ends:
                all_held[0] = all_held[-1] = False
        dt = np.where(held, planned * k[hp], planned)
        ratio = _accel_ratio(dq, dt, amax, rest_at_ends)
        bad = np.flatnonzero(all_held & (ratio > 1.0 + tolerance))
        if len(bad) == 0:
            break
        grow = np.ones(len(k))
        f = np.sqrt(ratio[bad]) * (1.0 + 1e-9)
        lb, rb = bad >= 1, bad <= n - 2
        np.maximum.at(grow, pid[bad[lb] - 1], f[lb])
        np.maximum.at(grow, pid[bad[rb]], f[rb])
        k = k * grow
    k = np.minimum(k, max_factor)
    start = np.where(pid >= 0, planned * k[hp], planned)  # a capped pass: max_factor x planned at most
    # 2. free segments: velocity limit, rest at the ends, then the sweeps over free segments only
    if not (max_speedup >= 1.0):
        raise InputError(f"max_speedup must be >= 1, got {max_speedup!r}")
    s = np.where(held, 1.0 / start, np.minimum(np.where(pid >= 0, 1.0, float(max_speedup)) / start,
                                               s_vel * (1.0 - 1e-12)))
    if rest_at_ends:
        with np.errstate(divide="ignore"):
            s_rest = np.sqrt(np.min(np.where(dq != 0, amax / (2.0 * np.abs(dq)), np.inf), axis=1))
        for i in (0, n - 2):
            if not held[i]:
                s[i] = min(s[i], s_rest[i] * (1.0 - 1e-12))
    free = np.flatnonzero(~held)
    fwd = free[free >= 1]
    bwd = free[free <= n - 3][::-1]
    _sweep_free(s, np.ascontiguousarray(dq), amax, fwd.astype(np.int64), bwd.astype(np.int64), int(max_iterations))
    dt = 1.0 / s
    # 3. safety net on the free segments only: stretch those next to a waypoint still over the rule
    # (the allowed velocity change grows with a free segment's duration, so this ends)
    for _ in range(200):
        ratio = _accel_ratio(dq, dt, amax, rest_at_ends)
        bad = np.flatnonzero(ratio > 1.0 + tolerance)
        if len(bad) == 0:
            break
        f = np.sqrt(ratio[bad]) * (1.0 + 1e-9)
        stretch = np.ones(n - 1)
        lb = bad >= 1
        lb[lb] = ~held[bad[lb] - 1]
        rb = bad <= n - 2
        rb[rb] = ~held[bad[rb]]
        np.maximum.at(stretch, bad[lb] - 1, f[lb])
        np.maximum.at(stretch, bad[rb], f[rb])
        if np.all(stretch == 1.0):
            break
        dt = dt * stretch
    new_t = t[0] + np.r_[0.0, np.cumsum(dt)]
    slowed = dt > planned * (1.0 + 1e-9)
    return TimeScaling(new_t, dt, planned, slowed, k[:n_pass])
