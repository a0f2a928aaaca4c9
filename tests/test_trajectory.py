import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.trajectory import Trajectory


def _line(n=5):
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, 0, 3] = np.linspace(0, 1, n)
    return np.linspace(0, 2, n), T


def test_derived_quantities_and_roundtrip(tmp_path):
    t, T = _line()
    spray = [False, True, True, True, False]
    traj = Trajectory.from_arrays(t, T, spray, cell_id=[-1, 0, 0, 0, -1], pass_id=[-1, 0, 0, 0, -1])
    assert np.allclose(traj.speed_m_s, 0.5)
    assert traj.sprayed_length_m == pytest.approx(0.5)
    assert traj.spray_time_s == pytest.approx(1.0)
    assert traj.summaries() == {0: {"passes": 1, "turns": 0, "length_m": 0.5, "time_s": 1.0}}
    traj.save(tmp_path / "t.npz")
    back = Trajectory.load(tmp_path / "t.npz")
    assert np.array_equal(back.world_from_tool, traj.world_from_tool)
    mid = traj.interpolate([0.25])
    assert mid[0, 0, 3] == pytest.approx(0.125)


def test_bad_arrays():
    t, T = _line()
    with pytest.raises(InputError, match="strictly increasing"):
        Trajectory(t[::-1], T, np.ones(5, bool))
    T2 = T.copy()
    T2[2, :3, :3] *= 2
    with pytest.raises(InputError, match="rigid"):
        Trajectory(t, T2, np.ones(5, bool))
    with pytest.raises(InputError, match="shape"):
        Trajectory(t, T[:3], np.ones(5, bool))


def test_flow_scale_defaults_to_one_and_round_trips(tmp_path):
    t, T = _line()
    traj = Trajectory(t, T, np.ones(5, bool))
    assert np.array_equal(traj.flow_scale, np.ones(5))
    flow = [0.5, 0.5, 2.0, 2.0, 1.0]
    traj = Trajectory(t, T, [True, True, True, False, False], flow_scale=flow)
    # segment i sprays at the flow of its start waypoint; segments that do not spray have none
    assert traj.segment_flow_scale.tolist() == [0.5, 0.5, 0.0, 0.0]
    assert traj.nominal_spray_time_s == pytest.approx(0.5 * 0.5 + 0.5 * 0.5)
    traj.save(tmp_path / "t.npz")
    assert np.array_equal(Trajectory.load(tmp_path / "t.npz").flow_scale, flow)
    with pytest.raises(InputError, match="flow_scale"):
        Trajectory(t, T, np.ones(5, bool), flow_scale=[1, 1, -1, 1, 1])
    with pytest.raises(InputError, match="flow_scale"):
        Trajectory(t, T, np.ones(5, bool), flow_scale=[1, 1])
