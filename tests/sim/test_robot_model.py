"""The painter7 URDF, its parsed limits and the [robot] config."""
from __future__ import annotations

import math

import numpy as np
import pytest

from autoseg_sim.config import from_mapping
from autoseg_sim.errors import InputError
from autoseg_sim.sim.config import RobotConfig
from autoseg_sim.sim.robot_model import DEFAULT_ACCELERATION, DEFAULT_URDF, load_robot_model


def test_limits_match_the_documented_sources():
    m = load_robot_model()
    assert m.joint_names == ("rail_x", "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
    assert m.prismatic.tolist() == [True] + [False] * 6
    # ROS-Industrial abb_irb5400_support: J1-J3 position limits and J1-J6 velocity limits
    np.testing.assert_allclose(m.upper[1:4], [2.617, 1.396, 1.308])
    np.testing.assert_allclose(m.velocity[1:], [2.3911, 2.3911, 2.3911, 8.1157, 6.1086, 9.3375])
    np.testing.assert_allclose(m.acceleration, [DEFAULT_ACCELERATION[n] for n in m.joint_names])
    assert np.all(m.lower < m.upper)
    # the URDF header: 0.300 + 1.200 + 1.352 = 2.85 m from axis 1 to the wrist along the arm
    assert 0.3 + 1.2 + math.hypot(1.339, 0.186) == pytest.approx(2.85, abs=0.01)
    assert 2.5 < m.reach_bound_m < 4.0


def test_with_limits_and_poses():
    m = load_robot_model().with_limits(rail_half_travel_m=1.5, velocity_scale=0.5, acceleration=[1.0] * 7)
    assert (m.lower[0], m.upper[0]) == (-1.5, 1.5)
    assert m.velocity[1] == pytest.approx(2.3911 / 2)
    assert m.home(9.0)[0] == 1.5 and np.all(m.home()[1:] == 0)
    assert np.all((m.park() >= m.lower) & (m.park() <= m.upper))
    with pytest.raises(InputError):
        load_robot_model().with_limits(acceleration=[1.0, 2.0])


def test_bad_urdf(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_robot_model(tmp_path / "none.urdf")
    bad = tmp_path / "bad.urdf"
    bad.write_text(DEFAULT_URDF.read_text().replace('<link name="tcp">', '<link name="tool0">'))
    with pytest.raises(InputError, match="tcp"):
        load_robot_model(bad)
    bad.write_text("<robot><link")
    with pytest.raises(InputError, match="XML"):
        load_robot_model(bad)


def test_config_from_toml_table():
    cfg = from_mapping(RobotConfig, {"sides": "left", "lateral_offset_m": 2.0, "rail_length_m": 4,
                                     "acceleration_limits": [4, 8, 8, 8, 30, 30, 30]}, section="robot")
    assert cfg.robot_names == ("left",) and cfg.rail_length_m == 4.0
    assert cfg.acceleration_limits == (4.0, 8.0, 8.0, 8.0, 30.0, 30.0, 30.0)
    assert RobotConfig().position_tolerance_m == 1e-3 and RobotConfig().angle_tolerance_deg == 1.0
    for bad in ({"sides": "middle"}, {"lateral_offset_m": 0}, {"velocity_scale": 1.5},
                {"acceleration_limits": [1, 2]}, {"ik_max_iterations": 0}, {"nonsense": 1}):
        with pytest.raises(InputError, match=r"config \[robot\]"):
            from_mapping(RobotConfig, bad, section="robot")


def test_levers_bound_how_far_the_geometry_moves():
    # turning one joint by dq moves no point of the robot farther than lever * |dq|: checked on points
    # of the bounding sphere of every collision element after it (six points on each sphere, fixed in
    # their link's frame, placed by PyBullet's forward kinematics)
    import xml.etree.ElementTree as ET

    import pybullet as p

    from autoseg_sim.sim.robot_model import _geometry_extent_m, load_robot_model

    m = load_robot_model()
    assert m.levers_m.shape == (m.dof,) and m.levers_m[0] == 1.0
    assert np.all(m.levers_m[1:] > 0) and np.all(np.diff(m.levers_m[1:]) <= 1e-12)  # shorter towards the wrist
    root = ET.parse(m.urdf_path).getroot()
    local = {}
    for ln in root.findall("link"):
        pts = []
        for c in ln.findall("collision"):
            o = c.find("origin")
            c0 = np.zeros(3) if o is None else np.array([float(v) for v in o.get("xyz", "0 0 0").split()])
            r = _geometry_extent_m(c.find("geometry"))
            pts.append(c0 + r * np.vstack([np.eye(3), -np.eye(3)]))
        if pts:
            local[ln.get("name")] = np.concatenate(pts)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(m.urdf_path), useFixedBase=True, physicsClientId=cid)
        info = [p.getJointInfo(body, j, physicsClientId=cid) for j in range(p.getNumJoints(body, physicsClientId=cid))]
        idx = {i[1].decode(): i[0] for i in info}
        link_of = {i[12].decode(): i[0] for i in info}
        rng = np.random.default_rng(3)

        def points(q):
            for name, v in zip(m.joint_names, q):
                p.resetJointState(body, idx[name], float(v), physicsClientId=cid)
            out = []
            for name, P in local.items():
                if name not in link_of:
                    continue  # the base link: moves with nothing
                st = p.getLinkState(body, link_of[name], computeForwardKinematics=True, physicsClientId=cid)
                R = np.array(p.getMatrixFromQuaternion(st[5])).reshape(3, 3)
                out.append(np.asarray(st[4]) + P @ R.T)
            return np.concatenate(out)

        for _ in range(20):
            q = rng.uniform(m.lower, m.upper)
            q[0] = 0.0
            for k in range(1, m.dof):
                q2 = q.copy()
                q2[k] = np.clip(q[k] + rng.uniform(-0.3, 0.3), m.lower[k], m.upper[k])
                moved = np.linalg.norm(points(q2) - points(q), axis=1).max()
                assert moved <= m.levers_m[k] * abs(q2[k] - q[k]) + 1e-9
                assert moved >= 0.2 * m.levers_m[k] * abs(q2[k] - q[k]) - 1e-9 or abs(q2[k] - q[k]) < 1e-6
    finally:
        p.disconnect(cid)
