"""IK of one painter: the refinement of near misses and the carriage at a chosen rail position."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.sim.config import RobotConfig
from autoseg_sim.sim.ik import IKSolution, frame_with_axis
from autoseg_sim.sim.replay import Replayer

RIGHT = RobotConfig(layout="fixed", sides="right", center_on_surface=False, lateral_offset_m=2.4)


@pytest.fixture(scope="module")
def robot():
    with Replayer(None, RIGHT) as rp:
        yield rp.booth.robots[0]


def _target(x=0.1, z=1.1, axis=(0.0, 1.0, 0.3)) -> np.ndarray:
    T = np.eye(4)
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    T[:3, :3] = frame_with_axis(a, np.array([1.0, 0.0, 0.0]))
    T[:3, 3] = [x, -2.4 + 1.9, z]
    return T


def test_refine_finishes_a_near_miss_without_moving_the_rail_or_the_roll(robot):
    ik = robot.ik
    T = _target()
    sol = ik.solve(T, ik.home_for(T[:3, 3]))
    assert sol.reached
    rng = np.random.default_rng(5)
    k_rail = int(np.flatnonzero(robot.model.prismatic)[0])
    for _ in range(10):
        q = sol.q.copy()
        arm = [j for j in range(len(q)) if j not in (k_rail, ik.roll_joint)]
        q[arm] += rng.normal(0.0, 0.01, len(arm))  # about a centimetre off
        Tq = ik.fk(q)
        pe, ae = ik.errors(Tq, T)
        assert pe > ik.position_tolerance_m
        out = ik._refine(T, IKSolution(q, Tq, pe, ae, False), rail_free=False)
        assert out.reached and out.position_error_m < 0.1 * ik.position_tolerance_m
        assert out.angle_error_deg < 0.1 * ik.angle_tolerance_deg
        assert out.q[k_rail] == q[k_rail] and out.q[ik.roll_joint] == q[ik.roll_joint]
        Tf = ik.fk(out.q)  # the reported pose is the robot's
        assert np.allclose(Tf, out.world_from_tool)


def test_refine_never_returns_a_worse_solution(robot):
    ik = robot.ik
    T = _target(x=0.0, z=1.1)
    T_far = T.copy()
    T_far[:3, 3] += [0.0, 5.0, 0.0]  # out of reach: no round can get closer than the arm's length
    sol = ik.solve(T, ik.home_for(T[:3, 3]))
    pe, ae = ik.errors(sol.world_from_tool, T_far)
    out = ik._refine(T_far, IKSolution(sol.q, sol.world_from_tool, pe, ae, False), rail_free=True)
    assert not out.reached and out.position_error_m <= pe + 1e-12


def test_solve_at_rail_puts_the_carriage_where_asked(robot):
    ik = robot.ik
    T = _target(x=0.2)
    k_rail = int(np.flatnonzero(robot.model.prismatic)[0])
    seed = ik.home_for(T[:3, 3])
    for shift in (-0.3, 0.0, 0.25):
        rail = ik.rail_coordinate(T[:3, 3]) + shift
        sol = ik.solve_at_rail(T, seed, rail)
        assert sol.reached, shift
        assert sol.q[k_rail] == pytest.approx(rail, abs=1e-12)
    # the rail coordinate of a point is its position along the rail from the rail's origin
    p0 = ik.rail_origin_world
    assert ik.rail_coordinate(p0 + 0.7 * ik.rail_axis_world) == pytest.approx(0.7)
