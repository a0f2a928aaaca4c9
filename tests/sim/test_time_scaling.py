"""Time scaling to joint velocity and acceleration limits (pure numpy, analytic cases)."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.sim.time_scaling import _accel_ratio, joint_velocities, time_scale, time_scale_passes


def _random_path(rng, n=300, dof=7):
    q = np.cumsum(rng.normal(size=(n, dof)) * 0.03, axis=0)
    t = np.cumsum(rng.uniform(0.002, 0.02, n))
    return t, q


def test_limits_hold_after_scaling_on_random_paths(rng):
    for _ in range(4):
        t, q = _random_path(rng)
        vmax = rng.uniform(0.5, 3.0, q.shape[1])
        amax = rng.uniform(2.0, 30.0, q.shape[1])
        r = time_scale(t, q, vmax, amax)
        v = np.abs(joint_velocities(r.time_s, q))
        assert np.all(v <= vmax * (1 + 1e-9))
        assert _accel_ratio(np.diff(q, axis=0), r.dt_s, amax, True).max() <= 1 + 1e-6
        assert np.all(r.dt_s >= r.planned_dt_s * (1 - 1e-12))  # only ever slower
        assert r.factor > 1.0 and r.added_s > 0


def test_feasible_trajectory_is_unchanged_and_scaling_is_idempotent(rng):
    t, q = _random_path(rng)
    r = time_scale(t, q, np.full(7, 1e6), np.full(7, 1e9), rest_at_ends=False)
    np.testing.assert_allclose(r.time_s, t, rtol=0, atol=1e-12)
    assert not r.slowed.any() and r.factor == pytest.approx(1.0)
    r1 = time_scale(t, q, np.full(7, 2.0), np.full(7, 10.0))
    r2 = time_scale(r1.time_s, q, np.full(7, 2.0), np.full(7, 10.0))
    np.testing.assert_allclose(r2.dt_s, r1.dt_s, rtol=1e-9)


def test_trapezoidal_profile_is_time_optimal():
    # 1 rad, vmax 2 rad/s, amax 4 rad/s^2, rest to rest: 0.5 s (0.5 rad) speeding up to
    # 2 rad/s and 0.5 s braking, no cruise: d/v + v/a = 0.5 + 0.5 = 1.0 s
    q = np.linspace(0.0, 1.0, 2001)[:, None]
    r = time_scale(np.linspace(0.0, 0.05, 2001), q, [2.0], [4.0], rest_at_ends=True)
    assert r.time_s[-1] == pytest.approx(1.0, rel=2e-3)
    # without the rest constraint only the velocity limit binds: 1 rad at 2 rad/s
    r = time_scale(np.linspace(0.0, 0.05, 2001), q, [2.0], [4.0], rest_at_ends=False)
    assert r.time_s[-1] == pytest.approx(0.5, rel=1e-9)


def test_reversal_meets_the_acceleration_rule():
    # out and back at 10 rad/s: the velocity change at the reversal must fit the rule
    q = np.r_[np.linspace(0, 1, 101), np.linspace(1, 0, 101)[1:]][:, None]
    r = time_scale(np.linspace(0, 0.2, 201), q, [100.0], [10.0], rest_at_ends=False)
    assert _accel_ratio(np.diff(q, axis=0), r.dt_s, np.array([10.0]), False).max() <= 1 + 1e-6
    v = joint_velocities(r.time_s, q)[:, 0]
    assert np.all(v[:100] > 0) and np.all(v[100:] < 0)
    assert r.time_s[-1] > 0.2  # slowed down


def test_bad_input():
    with pytest.raises(InputError):
        time_scale([0, 1], np.zeros((2, 2)), [1.0], [1.0, 1.0])
    with pytest.raises(InputError):
        time_scale([0, 0], np.zeros((2, 1)), [1.0], [1.0])
    with pytest.raises(InputError):
        time_scale([0, 1], np.zeros((2, 1)), [0.0], [1.0])


def _random_passes(rng, n):
    """(n-1,) pass of each segment: runs of 20-60 held segments separated by 3-10 free ones."""
    pid = np.full(n - 1, -1)
    i, p = rng.integers(2, 6), 0
    while i < n - 1:
        m = int(rng.integers(20, 60))
        pid[i:i + m] = p
        p += 1
        i += m + int(rng.integers(3, 10))
    return pid


def _random_case(rng):
    """A random joint path, random limits and random passes: ``(t, q, vmax, amax, pid)``."""
    t, q = _random_path(rng)
    return t, q, rng.uniform(0.5, 3.0, q.shape[1]), rng.uniform(2.0, 30.0, q.shape[1]), _random_passes(rng, len(t))


def test_passes_are_held_uniformly_and_the_limits_hold(rng):
    for _ in range(4):
        t, q, vmax, amax, pid = _random_case(rng)
        r = time_scale_passes(t, q, vmax, amax, pid)
        held = pid >= 0
        assert len(r.pass_factor) == pid.max() + 1 and np.all(r.pass_factor >= 1.0)
        # every held segment lasts exactly its pass's factor times its planned duration
        np.testing.assert_allclose(r.dt_s[held], r.planned_dt_s[held] * r.pass_factor[pid[held]], rtol=1e-12)
        v = np.abs(joint_velocities(r.time_s, q))
        assert np.all(v <= vmax * (1 + 1e-9))
        assert _accel_ratio(np.diff(q, axis=0), r.dt_s, amax, True).max() <= 1 + 1e-6
        assert np.all(r.dt_s >= r.planned_dt_s * (1 - 1e-12))
        # each factor above 1 is the smallest one: a little less breaks a limit inside the pass
        dq = np.diff(q, axis=0)
        for p in np.flatnonzero(r.pass_factor > 1.0):
            seg = np.flatnonzero(pid == p)
            dt = r.planned_dt_s[seg] * r.pass_factor[p] * (1 - 1e-6)
            over_v = np.max(np.abs(dq[seg]) / dt[:, None] / vmax) > 1.0
            over_a = _accel_ratio(dq[seg], dt, amax, False).max() > 1.0
            assert over_v or over_a


def test_a_feasible_pass_keeps_its_planned_time_and_the_free_ends_brake():
    # a 1 m/s "rail" pass of 1 s between two 5 cm free overshoots, rest to rest, 4 m/s^2
    # (speeding up from rest takes 12.5 cm): the pass is held, only the overshoots are slowed
    dx = 0.01
    q = np.r_[np.arange(0.0, 0.05, dx), 0.05 + np.arange(0.0, 1.0 + 1e-9, dx), 1.05 + np.arange(dx, 0.05 + 1e-9, dx)]
    t = np.r_[0.0, np.cumsum(np.full(len(q) - 1, dx))]
    pid = np.full(len(q) - 1, -1)
    pid[5:105] = 0
    r = time_scale_passes(t, q[:, None], [2.0], [4.0], pid)
    assert r.pass_factor.tolist() == [1.0]
    np.testing.assert_allclose(r.dt_s[5:105], dx, rtol=1e-12)
    assert r.slowed[:5].all() and r.slowed[105:].all()
    # the plain scaling slows the pass itself near its ends
    r0 = time_scale(t, q[:, None], [2.0], [4.0])
    assert r0.slowed[5:105].any()


def test_a_pass_needing_more_than_max_factor_runs_at_it_and_slows_where_it_must(rng):
    t, q = _random_path(rng)
    vmax, amax = np.full(7, 1.0), np.full(7, 10.0)
    pid = _random_passes(rng, len(t))
    free = time_scale_passes(t, q, vmax, amax, pid)
    cap = 0.5 * (1.0 + free.pass_factor.max())
    r = time_scale_passes(t, q, vmax, amax, pid, max_factor=cap)
    assert r.pass_factor.max() == pytest.approx(cap)
    np.testing.assert_allclose(r.pass_factor, np.minimum(free.pass_factor, cap), rtol=1e-12)
    held = pid >= 0
    assert np.all(r.dt_s[held] >= r.planned_dt_s[held] * r.pass_factor[pid[held]] * (1 - 1e-12))
    # uncapped passes held exactly; the limits hold everywhere
    ok = held & (free.pass_factor[np.maximum(pid, 0)] < cap)
    np.testing.assert_allclose(r.dt_s[ok], r.planned_dt_s[ok] * r.pass_factor[pid[ok]], rtol=1e-12)
    assert np.all(np.abs(joint_velocities(r.time_s, q)) <= vmax * (1 + 1e-9))
    assert _accel_ratio(np.diff(q, axis=0), r.dt_s, amax, True).max() <= 1 + 1e-6


def test_pass_scaling_bad_input():
    with pytest.raises(InputError):
        time_scale_passes([0, 1, 2], np.zeros((3, 1)), [1.0], [1.0], [0])


def test_compiled_rate_bound_is_the_numpy_one(rng):
    from autoseg_sim.sim.time_scaling import _rate_bound, _rate_bound_nb

    for _ in range(200):
        dx, dp = rng.normal(size=7) * 0.05, rng.normal(size=7) * 0.05
        sp, amax = float(rng.uniform(1, 100)), rng.uniform(2, 30, 7)
        assert _rate_bound_nb(dx, dp, sp, amax) == pytest.approx(_rate_bound(dx, dp, sp, amax), rel=1e-12)


def test_free_moves_run_faster_up_to_max_speedup_and_the_passes_keep_their_time(rng):
    for _ in range(4):
        t, q, vmax, amax, pid = _random_case(rng)
        base = time_scale_passes(t, q, vmax, amax, pid)
        fast = time_scale_passes(t, q, vmax, amax, pid, max_speedup=2.0)
        held = pid >= 0
        np.testing.assert_allclose(fast.pass_factor, base.pass_factor, rtol=1e-12)
        np.testing.assert_allclose(fast.dt_s[held], base.dt_s[held], rtol=1e-12)
        assert np.all(fast.dt_s >= 0.5 * fast.planned_dt_s * (1 - 1e-12))
        assert np.all(np.abs(joint_velocities(fast.time_s, q)) <= vmax * (1 + 1e-9))
        assert _accel_ratio(np.diff(q, axis=0), fast.dt_s, amax, True).max() <= 1 + 1e-6
    with pytest.raises(InputError, match="max_speedup"):
        time_scale_passes(t, q, vmax, amax, pid, max_speedup=0.5)


def test_an_air_move_planned_slow_runs_at_max_speedup_or_the_velocity_limit():
    # a 3 m rail move planned at 0.5 m/s, rest to rest, 2 m/s and 4 m/s^2 allowed, no pass:
    # in the middle it runs at 1 m/s with max_speedup 2, at the 2 m/s limit with 10
    dx = 0.01
    q = np.arange(0.0, 3.0 + 1e-9, dx)[:, None]
    t = np.arange(len(q)) * dx / 0.5
    pid = np.full(len(q) - 1, -1)
    for speedup, cruise in ((1.0, 0.5), (2.0, 1.0), (10.0, 2.0)):
        r = time_scale_passes(t, q, [2.0], [4.0], pid, max_speedup=speedup)
        v = np.abs(joint_velocities(r.time_s, q))[:, 0]
        assert v.max() == pytest.approx(cruise, rel=1e-6)
        # braking from the cruise speed at 4 m/s^2 takes cruise^2 / 8 m at each end, about
        mid = slice(int(round(cruise ** 2 / 8 / dx)) + 2, len(v) - int(round(cruise ** 2 / 8 / dx)) - 2)
        np.testing.assert_allclose(v[mid], cruise, rtol=1e-6)
