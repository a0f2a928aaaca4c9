"""Scheduling two robots apart (pure arrays, point "robots" on a line with analytic answers; one slow
end-to-end case, the two arms over the ``sphere_cap`` dome)."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.sim import schedule
from autoseg_sim.sim.schedule import START, held_timeline, sample_times, schedule_apart, shifted_times
from autoseg_sim.sim.time_scaling import _accel_ratio, time_scale

GAP = 0.1  # the point robots touch when closer than this (m)


def _touch(A, B):
    return np.abs(A[:, 0] - B[:, 0]) < GAP


def _there_and_back(lo, hi, n=21, duration=2.0):
    """A point going from lo to hi and back at constant speed: (t, q)."""
    t = np.linspace(0.0, duration, n)
    h = n // 2
    q = np.r_[np.linspace(lo, hi, h + 1), np.linspace(hi, lo, h + 1)[1:]][:, None]
    return t, q


def _min_gap(sched, qs, n=40001):
    """Smallest distance of the two scheduled points, on a dense grid (independent of the sampling)."""
    lines = [held_timeline(t, q, [(w.index, w.duration_s) for w in sched.waits_of(r)])[:2]
             for r, (t, q) in enumerate(qs)]
    T = np.linspace(0.0, max(t[-1] for t, _ in lines) + 1.0, n)
    a = np.interp(T, lines[0][0], lines[0][1][:, 0])
    b = np.interp(T, lines[1][0], lines[1][1][:, 0])
    return float(np.min(np.abs(a - b)))


def test_two_points_meeting_head_on_wait_the_analytic_time():
    # 0 -> 0.5 -> 0 and 1 -> 0.5 -> 1 at 0.5 m/s: they meet at t = 1 s.  Robot 1 delayed by w at
    # its start keeps 0.5 w from robot 0 (both move at 0.5 m/s the same way once it starts), so
    # the shortest wait is GAP / 0.5 = 0.2 s
    ta, qa = _there_and_back(0.0, 0.5)
    tb, qb = ta.copy(), 1.0 - qa
    may = [np.zeros(21, bool), np.r_[True, np.zeros(20, bool)]]
    s = schedule_apart([ta, tb], [qa, qb], may, _touch, step=0.01, wait_step_s=0.02, may_start_later=(False, False))
    assert [(w.robot, w.index, w.start_s) for w in s.waits] == [(1, 0, 0.0)]
    assert 0.2 <= s.waits[0].duration_s <= 0.2 + 0.01 + 1e-9
    assert s.residual == ()
    assert _min_gap(s, [(ta, qa), (tb, qb)]) >= GAP - 1e-6
    np.testing.assert_allclose(s.time_s[1], tb + s.waits[0].duration_s * (np.arange(21) > 0))
    np.testing.assert_array_equal(s.time_s[0], ta)


def test_the_robot_whose_wait_costs_the_cycle_least_waits():
    ta, qa = _there_and_back(0.0, 0.5)
    tb, qb = ta.copy(), 1.0 - qa
    long_t, long_q = np.r_[ta, 10.0], np.r_[qa, qa[-1:]]          # robot 0 works until t = 10 s
    may_a, may_b = np.ones(22, bool), np.ones(21, bool)
    may_a[1:-1] = may_b[1:] = False                                  # both may wait at their start
    s = schedule_apart([long_t, tb], [long_q, qb], [may_a, may_b], _touch, step=0.01, wait_step_s=0.02)
    assert [w.robot for w in s.waits] == [1]                         # free: robot 1 ends at 2 s
    s = schedule_apart([tb, long_t], [qb, long_q], [may_b, may_a], _touch, step=0.01, wait_step_s=0.02)
    assert [w.robot for w in s.waits] == [0]                         # the same, robots swapped


def test_a_hold_point_in_the_other_robots_way_is_not_used():
    # robot 1 runs 1.0 -> 0.55 in 0.45 s, may stop there, then paints slowly to 0.54 and goes back;
    # robot 0 comes within GAP of 0.55 from t = 0.9 s, so waiting at 0.55 is no good at any length:
    # it waits at its start
    ta, qa = _there_and_back(0.0, 0.5)
    tb = np.array([0.0, 0.2, 0.45, 1.5, 2.0])
    qb = np.array([[1.0], [0.8], [0.55], [0.54], [1.0]])
    may = [np.zeros(21, bool), np.array([True, False, True, False, False])]
    assert _touch(qa[9:12], np.full((3, 1), 0.55)).any()           # robot 0 passes the held pose
    assert not _touch(qa, np.full((21, 1), 1.0)).any()              # but never the start
    s = schedule_apart([ta, tb], [qa, qb], may, _touch, step=0.01, wait_step_s=0.02, may_start_later=(False, False))
    assert [(w.robot, w.index) for w in s.waits] == [(1, 0)]
    assert s.residual == ()
    assert _min_gap(s, [(ta, qa), (tb, qb)]) >= GAP - 1e-6


def test_waits_only_where_allowed_and_residual_when_none_helps():
    # robot 1 ends parked 0.05 m from where robot 0 ends: no wait can part them for good
    ta, qa = _there_and_back(0.0, 0.5)
    ta, qa = ta[:11], qa[:11]                                        # 0 -> 0.5, stays there
    tb = np.array([0.0, 1.0, 2.0])
    qb = np.array([[1.0], [0.8], [0.55]])
    may = [np.zeros(11, bool), np.array([True, True, False])]
    s = schedule_apart([ta, tb], [qa, qb], may, _touch, step=0.01, wait_step_s=0.05)
    assert all(may[w.robot][w.index] for w in s.waits)
    assert len(s.residual) == 1 and s.residual[0][0] > 1.0
    # nothing may wait: the contact is residual as found
    s = schedule_apart([ta, tb], [qa, qb], [np.zeros(11, bool), np.zeros(3, bool)], _touch, step=0.01)
    assert s.waits == () and len(s.residual) == 1


def test_waits_keep_the_acceleration_rule(rng):
    # a time-scaled random walk for robot 1 that crosses robot 0's path while moving fast; it may
    # stop anywhere: the stop must be long enough to brake and start again within amax
    amax = np.array([2.0])
    qb = np.r_[1.0, 1.0 - np.cumsum(rng.uniform(0.0, 0.04, 40)), 0.7][:, None]
    sc = time_scale(np.linspace(0, 1.0, 42), qb, [3.0], amax)
    tb = sc.time_s
    ta, qa = _there_and_back(0.0, 0.5, duration=tb[-1])
    s = schedule_apart([ta, tb], [qa, qb], [np.zeros(21, bool), np.ones(42, bool)], _touch, step=0.005,
                       acceleration_limits=[amax, amax], wait_step_s=0.01)
    assert s.waits and s.residual == ()
    t, q, _, _ = held_timeline(tb, qb, [(w.index, w.duration_s) for w in s.waits_of(1)])
    assert _accel_ratio(np.diff(q, axis=0), np.diff(t), amax, True).max() <= 1.0 + 1e-9
    assert _min_gap(s, [(ta, qa), (tb, qb)]) >= GAP - 1e-3


def test_sample_times_as_the_collision_report_samples(rng):
    # the reference: the per-segment loop the replay's collision report used
    t = np.cumsum(rng.uniform(0.01, 0.2, 50))
    q = np.cumsum(rng.normal(size=(50, 3)) * 0.1, axis=0)
    times = [t]
    steps = np.max(np.abs(np.diff(q, axis=0)), axis=1)
    nsub = np.ceil(steps / 0.05).astype(int)
    for k in np.flatnonzero(nsub > 1):
        times.append(t[k] + np.arange(1, nsub[k]) / nsub[k] * (t[k + 1] - t[k]))
    np.testing.assert_array_equal(sample_times([(t, q)], 0.05), np.unique(np.concatenate(times)))


def test_shifted_times_and_held_timeline_agree():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    q = np.arange(4.0)[:, None]
    waits = [(1, 0.5), (2, 0.25)]
    tt, qq, src, copy = held_timeline(t, q, waits)
    np.testing.assert_allclose(shifted_times(t, waits), [0.0, 1.0, 2.5, 3.75])
    np.testing.assert_allclose(tt, [0.0, 1.0, 1.5, 2.5, 2.75, 3.75])
    np.testing.assert_array_equal(src, [0, 1, 1, 2, 2, 3])
    np.testing.assert_array_equal(qq[:, 0], q[src, 0])
    assert copy.tolist() == [False, False, True, False, True, False]
    tt, qq, src, copy = held_timeline(t, q, [(START, 1.0)] + waits)  # and it starts 1 s later
    np.testing.assert_allclose(tt, [0.0, 1.0, 2.0, 2.5, 3.5, 3.75, 4.75])
    assert src.tolist() == [0, 0, 1, 1, 2, 2, 3] and copy.tolist() == [True, False, False, True, False, True, False]


def test_out_of_budget_the_conflict_is_residual(monkeypatch):
    ta, qa = _there_and_back(0.0, 0.5)
    tb, qb = ta.copy(), 1.0 - qa
    may = [np.zeros(21, bool), np.r_[True, np.zeros(20, bool)]]
    monkeypatch.setattr(schedule, "SAMPLE_BUDGET_FLOOR", 0)
    s = schedule_apart([ta, tb], [qa, qb], may, _touch, step=0.01, wait_step_s=0.02, sample_budget=0.5)
    assert s.exhausted and s.waits == () and len(s.residual) == 1
    t_meet = 1.0                                                     # they meet at 0.5 m at t = 1 s
    assert s.residual[0][0] < t_meet < s.residual[0][1]
    s = schedule_apart([ta, tb], [qa, qb], may, _touch, step=0.01, wait_step_s=0.02)
    assert not s.exhausted and s.samples > 0


def test_a_robot_that_may_stop_nowhere_starts_later():
    # as head-on above, but robot 1 sprays from its first state on: it waits before its start,
    # which is the same as a wait at a first state at rest, 0.2 s
    ta, qa = _there_and_back(0.0, 0.5)
    tb, qb = ta.copy(), 1.0 - qa
    s = schedule_apart([ta, tb], [qa, qb], [np.zeros(21, bool), np.zeros(21, bool)], _touch, step=0.01,
                       wait_step_s=0.02, may_start_later=(False, True))
    assert s.waits[0].robot == 1
    assert len(s.waits) == 1 and s.waits[0].index == START and s.waits[0].start_s == 0.0
    assert 0.2 <= s.waits[0].duration_s <= 0.2 + 0.01 + 1e-9 and s.residual == ()
    assert _min_gap(s, [(ta, qa), (tb, qb)]) >= GAP - 1e-6
    np.testing.assert_allclose(s.time_s[s.waits[0].robot], ta + s.waits[0].duration_s)


@pytest.mark.slow
def test_the_search_finishes_on_sphere_cap_and_parts_most_contacts():
    # the two arms meet over the small dome pass after pass: the search for waits must not run out of
    # its budget there (it did with a floor of 100k samples, with 219 touching samples left),
    # and what it parts must be most of what the robots touch unscheduled
    import autoseg_sim

    runs = {on: autoseg_sim.run("sphere_cap", config={"robot": {"schedule_robots": on}}, recording=False)
            for on in (True, False)}
    sched, free = runs[True].score["robot"], runs[False].score["robot"]
    assert not sched["schedule_exhausted"] and sched["schedule_waits"] > 0
    assert free["schedule_waits"] == 0 and free["collisions_robot"] > 0
    assert sched["collisions_robot"] <= 0.5 * free["collisions_robot"]
