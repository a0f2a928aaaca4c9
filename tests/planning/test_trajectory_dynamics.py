import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.planning.trajectory_dynamics import bell_dynamics, trajectory_dynamics
from autoseg_sim.trajectory import Trajectory


def _uneven_times(rng, n, T):
    dt = rng.uniform(0.5, 1.5, n - 1)
    return np.r_[0.0, np.cumsum(dt)] * (T / dt.sum())


def test_constant_acceleration_along_a_line_is_exact_on_uneven_steps(rng):
    # x = a t^2 / 2: the segment velocities are a (t_i + t_i+1) / 2, so their change over the half
    # segments is exactly a, however unevenly the waypoints are timed
    t = _uneven_times(rng, 60, 1.0)
    a = 3.0
    P = np.c_[0.5 * a * t ** 2, np.zeros(60), np.zeros(60)]
    d = bell_dynamics(t, P, np.tile([0.0, 0, -1], (60, 1)), np.ones(60, bool))
    assert np.allclose(d.acceleration_m_s2[1:-1], a, rtol=1e-9)
    assert np.allclose(d.tangential_m_s2[1:-1], a, rtol=1e-9)
    assert np.abs(d.normal_m_s2).max() < 1e-6
    assert np.abs(d.axis_rate_rad_s).max() == 0 and np.abs(d.axis_acceleration_rad_s2).max() == 0


def test_circle_at_constant_speed_is_centripetal():
    R, v = 0.7, 1.2
    th = np.linspace(0.0, 2.0, 401)
    t = th * R / v
    P = R * np.c_[np.cos(th), np.sin(th), np.zeros_like(th)]
    d = bell_dynamics(t, P, -P / R, np.ones(len(t), bool))
    # a polygon of 401 chords: v^2 / R up to the chord's (d theta)^2 / 24 (2e-6 here)
    assert np.allclose(d.normal_m_s2[1:-1], v ** 2 / R, rtol=1e-5)
    assert np.abs(d.tangential_m_s2).max() < 1e-9
    assert np.allclose(d.axis_rate_rad_s, v / R, rtol=1e-9)
    assert np.abs(d.axis_acceleration_rad_s2).max() < 1e-6


def test_spray_axis_turning_with_constant_angular_acceleration(rng):
    # theta = alpha t^2 / 2 about x: angular rate alpha (t_i + t_i+1) / 2, acceleration alpha exactly
    t = _uneven_times(rng, 50, 0.5)
    alpha = 20.0
    th = 0.5 * alpha * t ** 2
    Z = np.c_[np.zeros_like(th), np.sin(th), -np.cos(th)]
    P = np.c_[t, np.zeros_like(t), np.zeros_like(t)]  # 1 m/s along x: no linear acceleration
    d = bell_dynamics(t, P, Z, np.ones(len(t), bool))
    assert np.allclose(d.axis_rate_rad_s, alpha * 0.5 * (t[:-1] + t[1:]), rtol=1e-9)
    assert np.allclose(d.axis_acceleration_rad_s2[1:-1], alpha, rtol=1e-8)
    assert np.abs(d.acceleration_m_s2).max() < 1e-6


def test_sprayed_waypoints_need_both_segments_spraying():
    T = np.tile(np.eye(4), (6, 1, 1))
    T[:, 0, 3] = [0.0, 0.1, 0.3, 0.4, 0.5, 0.6]
    spray = [False, True, True, True, True, False]
    d = trajectory_dynamics(Trajectory.from_arrays(np.arange(6) * 0.1, T, spray))
    assert d.sprayed.tolist() == [False, False, True, True, False, False]
    assert d.sprayed_segments.tolist() == [False, True, True, True, False]
    # speeds 1, 2, 1, 1, 1 m/s: +10 m/s^2 then -10 at waypoints 1 and 2
    assert d.tangential_m_s2.round(9).tolist() == [0.0, 10.0, -10.0, 0.0, 0.0, 0.0]
    pc = d.sprayed_percentiles()
    assert pc["acceleration_m_s2"]["max"] == pytest.approx(10.0)   # only waypoints 2 and 3 count
    assert pc["acceleration_m_s2"]["p50"] == pytest.approx(5.0)


def test_bad_input_is_refused():
    with pytest.raises(InputError):
        bell_dynamics([0.0, 1.0], np.zeros((3, 3)), np.zeros((3, 3)), [True] * 3)
    with pytest.raises(InputError):
        bell_dynamics([0.0, 0.0, 1.0], np.zeros((3, 3)), np.ones((3, 3)), [True] * 3)
