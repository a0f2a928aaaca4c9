"""Headless robot replay: tracking, reach, speed limits, collisions, booth assignment.

Robots: the right robot's rail runs along x at y = -2.4 m, rail top at z = 0 (booth at
the origin); its arm points along +y.  One PyBullet connection per booth, shared by the
tests of this module.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import trimesh

from autoseg_sim.geometry.surface import Surface
from autoseg_sim.sim.config import RobotConfig
from autoseg_sim.sim.ik import frame_with_axis
from autoseg_sim.sim.replay import Replayer
from autoseg_sim.trajectory import Trajectory

RAIL_Y = -2.4
RIGHT = RobotConfig(layout="fixed", sides="right", center_on_surface=False, lateral_offset_m=-RAIL_Y)


def _poses(points, axes) -> np.ndarray:
    T = np.tile(np.eye(4), (len(points), 1, 1))
    for k, (pt, z) in enumerate(zip(points, axes)):
        z = np.asarray(z, float) / np.linalg.norm(z)
        T[k, :3, :3] = frame_with_axis(z, np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0]))
        T[k, :3, 3] = pt
    return T


def _line(a, b, axis, n, speed, cell=None) -> Trajectory:
    P = np.linspace(a, b, n)
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1) / speed)]
    c = None if cell is None else np.full(n, cell)
    return Trajectory(t, _poses(P, [axis] * n), np.ones(n, bool), c, None if cell is None else np.zeros(n, int))


def _box(lo, hi) -> Surface:
    m = trimesh.creation.box(np.subtract(hi, lo))
    m.apply_translation(0.5 * (np.asarray(lo) + np.asarray(hi)))
    m = m.subdivide()
    return Surface(m.vertices, m.faces)


@pytest.fixture(scope="module")
def free():
    with Replayer(None, RIGHT) as rp:
        yield rp


def _planned_at(traj: Trajectory, pidx: float) -> np.ndarray:
    i = min(int(np.floor(pidx)), len(traj) - 2)
    f = pidx - i
    return traj.interpolate([(1 - f) * traj.time_s[i] + f * traj.time_s[i + 1]])[0]


def test_straight_line_in_front_is_tracked_within_1mm(free):
    # a 1.2 m horizontal pass 2.0 m in front of the rail, spray axis tilting from +y to
    # 30 degrees down, waypoints 5 cm apart
    n = 25
    P = np.linspace([-0.6, RAIL_Y + 2.0, 1.1], [0.6, RAIL_Y + 2.0, 1.1], n)
    ang = np.radians(np.linspace(0, 30, n))
    axes = np.stack([np.zeros(n), np.cos(ang), -np.sin(ang)], 1)
    traj = Trajectory(np.linspace(0, 2.4, n), _poses(P, axes), np.ones(n, bool))
    res = free.run(traj)
    rep = res.report
    assert rep["unreachable"] == 0 and rep["reached"] == n
    assert rep["max_position_error_mm"] <= 1.0 and rep["max_angle_error_deg"] <= 1.0
    assert res.reached.spray_on.all()
    ik = free.booth.robots[0].ik
    tr = res.tracks[0]
    # every waypoint of the joint track, by forward kinematics
    for q, pidx in zip(tr.q, tr.planned_index):
        pe, ae = ik.errors(ik.fk(q), _planned_at(traj, pidx))
        assert pe <= 1e-3 and ae <= 1.0
    # the joint-interpolated motion between them, at 20 points per segment
    worst = 0.0
    for k in range(len(tr.q) - 1):
        for f in np.linspace(0, 1, 21)[1:-1]:
            q = (1 - f) * tr.q[k] + f * tr.q[k + 1]
            pidx = (1 - f) * tr.planned_index[k] + f * tr.planned_index[k + 1]
            pe, ae = ik.errors(ik.fk(q), _planned_at(traj, pidx))
            worst = max(worst, pe)
            assert ae <= 1.0
    assert worst <= 1e-3
    # a straight pass needs no carriage tricks: the rail follows the bell along x
    np.testing.assert_allclose(tr.q[:, 0], np.interp(tr.planned_index, np.arange(n), P[:, 0]), atol=0.05)


def test_free_roll_joint_stays_put_along_a_curved_pass(free):
    # the spray axis turns by 120 degrees about z along the pass: the arm turns, the last joint
    # (the roll about the spray axis, which moves neither the bell nor the axis) stays at home
    ik = free.booth.robots[0].ik
    assert ik.roll_joint == 6
    n = 41
    ang = np.radians(np.linspace(-60, 60, n))
    P = np.stack([0.4 * np.sin(ang), RAIL_Y + 1.6 + 0.4 * (1 - np.cos(ang)), np.full(n, 1.2)], 1)
    axes = np.stack([np.sin(ang), np.cos(ang), np.zeros(n)], 1)
    traj = Trajectory(np.linspace(0, 2.0, n), _poses(P, axes), np.ones(n, bool))
    res = free.run(traj)
    assert res.report["unreachable"] == 0
    q = res.tracks[0].q
    assert np.ptp(q[:, 6]) == 0.0 and q[0, 6] == free.booth.robots[0].model.home()[6]
    assert res.report["joint_jumps"] == 0
    assert np.ptp(q[:, 1:6], axis=0).max() > 0.5  # the arm did move


def test_target_beyond_reach_is_reported_with_spray_off(free):
    # a pass running straight away from the robot, out to 5 m from the rail
    n = 31
    traj = _line([0.2, RAIL_Y + 1.8, 1.0], [0.2, RAIL_Y + 5.0, 1.0], [0, 1, 0], n, 0.5)
    res = free.run(traj)
    rep = res.report
    turret_to_target = np.hypot(traj.positions[:, 1] - RAIL_Y, traj.positions[:, 2] - 0.2)
    far = turret_to_target > free.booth.model.reach_bound_m  # certainly out of reach
    assert far.sum() >= 5
    planned = res.planned_index
    at = {int(p): k for k, p in enumerate(planned) if p >= 0 and float(p).is_integer()}
    assert sorted(at) == list(range(n))  # nothing dropped
    for i in np.flatnonzero(far):
        k = at[i]
        assert not res.within_tolerance[k] and not res.reached.spray_on[k]
    assert rep["unreachable"] >= far.sum()
    assert rep["unreachable"] == int((~res.within_tolerance[[at[i] for i in range(n)]]).sum())
    listed = {w["waypoint"] for w in rep["unreachable_where"]}
    assert set(np.flatnonzero(far)) <= listed
    assert all(w["position_error_mm"] > 1.0 or w["angle_error_deg"] > 1.0 for w in rep["unreachable_where"])
    # the near end, 1.8-2.6 m from the rail, is painted
    near = np.flatnonzero(traj.positions[:, 1] - RAIL_Y <= 2.6)
    assert all(res.within_tolerance[at[i]] and res.reached.spray_on[at[i]] for i in near[:-1])


def test_joint_speeds_stay_within_limits_after_time_scaling(free):
    # 1.6 m along x in 0.4 s (4 m/s) plus a 60 degree swing of the spray axis: too fast
    n = 41
    P = np.linspace([-0.8, RAIL_Y + 2.0, 1.0], [0.8, RAIL_Y + 2.0, 1.0], n)
    ang = np.radians(np.linspace(-30, 30, n))
    axes = np.stack([np.sin(ang), np.cos(ang), np.zeros(n)], 1)
    traj = Trajectory(np.linspace(0, 0.4, n), _poses(P, axes), np.ones(n, bool))
    res = free.run(traj)
    assert res.report["unreachable"] == 0
    J = res.joints_arrays()
    q, t, vmax = J["q"], J["time_s"], J["velocity_limits"][0]
    planned_t = np.interp(J["planned_index"], np.arange(n), traj.time_s)
    assert (np.abs(np.diff(q, axis=0)) / np.diff(planned_t)[:, None] / vmax).max() > 1.5  # needed scaling
    ratio = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None] / vmax
    assert ratio.max() <= 1.01
    amax = J["acceleration_limits"][0]
    v = np.diff(q, axis=0) / np.diff(t)[:, None]
    acc = np.abs(np.diff(v, axis=0)) / (0.5 * (np.diff(t)[1:] + np.diff(t)[:-1]))[:, None]
    assert (acc / amax).max() <= 1.0 + 1e-6
    rep = res.report
    assert rep["time_scaling"]["factor"] > 1.0 and rep["cycle_time_s"] > traj.duration_s
    # the whole line is one pass run slower with its flow scaled down, here to the bell's lowest
    # flow (100 of 300 cm^3/min: 3 times slower), and slowed further where it needs more: not held
    (p,) = rep["flow_scaled_where"]
    assert p["speed_factor"] == pytest.approx(3.0) and p["flow_scale"] == pytest.approx(1 / 3) and not p["held"]
    assert res.reached.spray_time_s > 3.0 * traj.spray_time_s
    assert res.reached.nominal_spray_time_s == pytest.approx(res.reached.spray_time_s / 3.0, rel=1e-9)
    assert rep["flow_limited_passes"] == 1 and rep["speed_held_fraction"] < 1.0


@pytest.mark.parametrize("via_file", [False, True])
def test_arm_driven_through_a_box_collides(via_file):
    line = _line([-0.5, RAIL_Y + 2.0, 1.0], [0.5, RAIL_Y + 2.0, 1.0], [0, 1, 0], 21, 0.5)
    lo, hi = np.array([-0.2, RAIL_Y + 1.85, 0.85]), np.array([0.2, RAIL_Y + 2.1, 1.15])
    with Replayer(_box(lo, hi), RIGHT, body_via_file=via_file) as rp:
        res = rp.run(line)
    rep = res.report
    assert rep["unreachable"] == 0  # IK does not see the box: the arm goes through it
    assert rep["collisions"] > 0 and set(rep["collision_kinds"]) == {"body"}
    links = {e["link"] for e in rep["collision_events"]}
    assert links & {"bell", "link_6", "link_5"}
    for e in rep["collision_events"]:
        on_box = np.array(e["position_on_other"])
        assert np.all(on_box >= lo - 1e-3) and np.all(on_box <= hi + 1e-3)
        assert e["distance_m"] < RIGHT.collision_margin_m == rep["collision_margin_m"] == 0.02
    assert min(e["distance_m"] for e in rep["collision_events"]) < 0  # it goes through
    assert rep["min_clearance_m"] == pytest.approx(min(e["distance_m"] for e in rep["collision_events"]))
    assert rep["collisions_body"] == rep["collisions"] and rep["collisions_robot"] == 0
    # the robot's clearance over its timeline, for the recording: every sample, its smallest the report's
    t, d = res.clearance["right"]
    assert len(t) == len(d) == rep["collision_samples"] and np.all(np.diff(t) > 0)
    assert d.min() == pytest.approx(rep["min_clearance_m"]) and d.max() <= rep["clearance_checked_m"]
    assert np.sum(d < rep["collision_margin_m"]) == rep["collisions"]
    # the colliding waypoints are those whose bell is inside the box (|x| < 0.2 + bell radius)
    xs = np.array([line.positions[int(round(e["planned_waypoint"])), 0] for e in rep["collision_events"]])
    assert np.all(np.abs(xs) < 0.2 + 0.2)
    # the time in contact: the samples under the margin, each for half the time to its neighbours
    span = 0.5 * (np.r_[t[1:], t[-1]] - np.r_[t[0], t[:-1]])
    assert rep["collision_time_s"] == pytest.approx(span[d < rep["collision_margin_m"]].sum(), rel=1e-12)
    assert rep["collision_time_body_s"] == rep["collision_time_s"] > 0 and rep["collision_time_robot_s"] == 0


def test_contact_time_does_not_depend_on_how_densely_the_timeline_is_sampled():
    # the arm through the box, the timeline sampled every 0.05 and every 0.0125 rad of joint motion:
    # four times the colliding samples, about the same seconds in contact
    line = _line([-0.5, RAIL_Y + 2.0, 1.0], [0.5, RAIL_Y + 2.0, 1.0], [0, 1, 0], 21, 0.5)
    box = _box([-0.2, RAIL_Y + 1.85, 0.85], [0.2, RAIL_Y + 2.1, 1.15])
    reps = {}
    for step in (0.05, 0.0125):
        with Replayer(box, dataclasses.replace(RIGHT, collision_step=step)) as rp:
            reps[step] = rp.run(line).report
    coarse, fine = reps[0.05], reps[0.0125]
    assert fine["collisions"] >= 2 * coarse["collisions"] > 0
    assert fine["collision_time_s"] == pytest.approx(coarse["collision_time_s"], rel=0.15)


def test_same_motion_in_free_space_and_in_a_concave_slot_has_no_collision(free):
    line = _line([-0.15, RAIL_Y + 2.0, 1.0], [0.15, RAIL_Y + 2.0, 1.0], [0, 1, 0], 13, 0.5)
    res = free.run(line)
    rep = res.report
    assert rep["collisions"] == 0 and rep["min_clearance_m"] == rep["clearance_checked_m"]  # nothing near
    assert np.all(res.clearance["right"][1] == rep["clearance_checked_m"])
    # two walls either side of the pass: their convex hull would contain the bell, the
    # concave triangle mesh does not
    walls = [_box([-0.6, RAIL_Y + 1.2, 0.5], [-0.45, RAIL_Y + 2.4, 1.5]),
             _box([0.45, RAIL_Y + 1.2, 0.5], [0.6, RAIL_Y + 2.4, 1.5])]
    V = np.concatenate([w.vertices for w in walls])
    F = np.concatenate([walls[0].faces, walls[1].faces + walls[0].n_vertices])
    with Replayer(Surface(V, F), RIGHT) as rp:
        rep = rp.run(line).report
    assert rep["unreachable"] == 0 and rep["collisions"] == 0
    assert rep["collision_samples"] >= len(line)
    assert rep["min_clearance_m"] >= rep["collision_margin_m"]


def _side_cell(side: float, cell: int, x0=-0.3, x1=0.3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Two passes on a vertical side at y = side * 0.9 (bell 0.2 m out, spray inwards)."""
    y = side * 1.1
    P = np.r_[np.linspace([x0, y, 0.8], [x1, y, 0.8], 13), np.linspace([x1, y, 1.0], [x0, y, 1.0], 13)]
    return P, np.tile([0.0, -side, 0.0], (len(P), 1)), np.full(len(P), cell)


def _traj(parts) -> Trajectory:
    P = np.concatenate([p for p, _, _ in parts])
    A = np.concatenate([a for _, a, _ in parts])
    C = np.concatenate([c for _, _, c in parts])
    d = np.maximum(np.linalg.norm(np.diff(P, axis=0), axis=1), 1e-3)
    return Trajectory(np.r_[0.0, np.cumsum(d / 0.5)], _poses(P, A), np.ones(len(P), bool), C, np.zeros(len(P), int))


def test_booth_gives_each_side_to_its_robot():
    # a 1.8 m wide box body between the two rails; cell 0 on its left side (+y), cell 1 right
    body = _box([-1.0, -0.9, 0.3], [1.0, 0.9, 1.4])
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=2.4)
    with Replayer(body, cfg) as rp:
        res = rp.run(_traj([_side_cell(+1, 0), _side_cell(-1, 1)]))
    rep = res.report
    assert rep["assignment"] == {"0": "left", "1": "right"}
    assert rep["split_cells"] == [] and rep["unreachable"] == 0
    # the nearer robot reaches all of its side: the other is not tried
    assert rep["cell_scores"]["0"] == {"left": 1.0, "right": None}
    left, right = res.tracks
    assert left.name == "left" and set(np.floor(left.planned_index).astype(int)) <= set(range(26))
    assert set(np.floor(right.planned_index).astype(int)) <= set(range(26, 52))
    # the robots run in parallel: the cycle time is the longer robot time, not the sum
    assert rep["cycle_time_s"] == pytest.approx(max(left.duration_s, right.duration_s))
    assert rep["cycle_time_s"] < left.duration_s + right.duration_s


def test_cell_on_both_sides_is_split_between_the_robots():
    # one cell with a pass on each side of a 1.8 m body: no single robot reaches it whole
    # (by reach: without the split at the midplane, which would give each robot its side anyway)
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=2.4, check_collisions=False,
                      split_at_midplane=False)
    with Replayer(None, cfg) as rp:
        res = rp.run(_traj([_side_cell(+1, 0), _side_cell(-1, 0)]))
    rep = res.report
    assert rep["split_cells"] == [0] and rep["assignment"] == {"0": "split"}
    assert rep["unreachable"] == 0
    assert rep["cell_scores"]["0"]["left"] < 1.0 and rep["cell_scores"]["0"]["right"] < 1.0
    # no spraying segment joins two robots: the hand-over is a spray-off break
    r = res.robot
    seg = res.reached.segment_spray
    assert np.all(r[:-1][seg] == r[1:][seg]) and np.all(r[:-1][seg] >= 0)
    assert rep["spray_breaks"] >= 1


def _roof_cell(n_pass=4, half_width=0.6, z=1.5, step=0.025, speed=0.6) -> Trajectory:
    """A boustrophedon over a horizontal plate across the booth (passes along y, bell pointing down
    0.2 m above z), turns of half a spacing beyond the ends: one cell, pass ids 0.."""
    P, S, K = [], [], []
    ys = np.linspace(-half_width, half_width, int(round(2 * half_width / step)) + 1)
    for k in range(n_pass):
        y = ys if k % 2 == 0 else ys[::-1]
        P.append(np.c_[np.full(len(y), 0.1 * k), y, np.full(len(y), z)]), S.append(np.ones(len(y), bool))
        K.append(np.full(len(y), k))
        if k < n_pass - 1:
            P.append([[0.1 * k + 0.05, y[-1] + 0.05 * np.sign(y[-1]), z]]), S.append([False]), K.append([-1])
    P, S, K = np.concatenate(P), np.concatenate(S), np.concatenate(K)
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1) / speed)]
    C = np.where(K >= 0, 0, -1)
    return Trajectory(t, _poses(P, [[0, 0, -1]] * len(P)), S, C, K)


def test_cell_across_the_booth_is_painted_in_halves():
    # both robots reach the whole plate (rails 1.6 m from its centre line); each paints its own side
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=1.6, check_collisions=False,
                      split_at_midplane=True)
    from autoseg_sim.sim.replay import _point_segment_distance

    traj = _roof_cell()
    with Replayer(None, cfg) as rp:
        res = rp.run(traj)
        d = [_point_segment_distance(traj.positions, *rp._turret_segments[k]) for k in (0, 1)]
    rep = res.report
    assert rep["split_cells"] == [0] and rep["assignment"] == {"0": "split"}
    assert rep["unreachable"] == 0 and rep["cell_scores"]["0"] == {"left": 1.0, "right": 1.0}
    left, right = res.tracks
    band = cfg.midplane_band_m
    # the plane moved by offset_m (towards the right rail when > 0) to share the time: two of the
    # turns are at the left ends of the passes, one at the right, so the left robot gives up a little
    shift = rep["midplane"]["offset_m"]
    assert -0.1 < shift < 0.0
    # signed distance from the plane, > 0 on the left's side
    side = 0.5 * (d[1] - d[0]) + shift
    for tr, sign in ((left, 1.0), (right, -1.0)):  # each paints its side of the plane and the dead band
        own = tr.planned_index[tr.planned_index == np.floor(tr.planned_index)].astype(int)
        assert np.all(sign * side[own] > -band - 1e-9)
    # every planned sprayed segment is painted, once, at its planned dwell: nothing lost at the
    # hand-overs (the robot that takes over paints from the other's last waypoint)
    assert rep["speed_held_fraction"] == pytest.approx(1.0, abs=1e-9)
    dwell = (lambda tr: float((np.diff(tr.time_s) * tr.segment_flow_scale)[tr.segment_spray].sum()))  # noqa: E731
    assert dwell(res.reached) == pytest.approx(dwell(traj), rel=1e-6)  # one lost segment would be 2 %
    # each pass crosses the midplane once: one hand-over (a spray break) per pass
    assert rep["spray_breaks"] == 4
    # shared work: the cycle is well under the one-robot time
    with Replayer(None, dataclasses.replace(cfg, split_at_midplane=False)) as rp:
        one = rp.run(traj).report
    assert one["split_cells"] == [] and one["unreachable"] == 0
    assert rep["cycle_time_s"] < 0.75 * one["cycle_time_s"]


def _roof_and_side() -> Trajectory:
    """``_roof_cell`` (cell 0, across the booth) then two passes on the left side (cell 1, one robot's)."""
    roof = _roof_cell(n_pass=2)
    P, A, _ = _side_cell(+1, 1)
    side = Trajectory(np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1) / 0.5)], _poses(P, A),
                      np.ones(len(P), bool), np.ones(len(P), int), np.r_[np.zeros(13, int), np.ones(13, int)])
    t = np.r_[roof.time_s, roof.time_s[-1] + 1.0 + side.time_s]
    return Trajectory(t, np.concatenate([roof.world_from_tool, side.world_from_tool]),
                      np.r_[roof.spray_on, side.spray_on], np.r_[roof.cell_id, side.cell_id],
                      np.r_[roof.pass_id, side.pass_id + 10])


def test_halves_where_the_robots_touch_give_way_to_whole_cells(monkeypatch):
    # the choice of run(): the halves are kept when their replay is free of collisions, else the
    # replay with fewer colliding samples
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=1.6, check_collisions=False)
    traj = _roof_and_side()
    with Replayer(None, cfg) as rp:
        real, real_solve = rp._run, rp._solve_run
        calls, solved = [], []

        def fake(trajectory, split_at_midplane, blocks, contact):
            res = real(trajectory, split_at_midplane, blocks)
            calls.append(split_at_midplane)
            if split_at_midplane:
                res.report["collisions_robot"] = res.report["collisions"] = contact
            return res

        def counting_solve(robot, tr, indices, *args, **kw):
            indices = list(indices)
            solved.append((robot.index, indices[0], calls[:]))
            return real_solve(robot, tr, indices, *args, **kw)

        monkeypatch.setattr(rp, "_solve_run", counting_solve)
        monkeypatch.setattr(rp, "_run", lambda t, s, b: fake(t, s, b, 0))
        rep = rp.run(traj).report
        assert calls == [True] and rep["midplane"]["used"] and rep["split_cells"] == [0]
        assert rep["assignment"]["1"] == "left"
        calls.clear()
        monkeypatch.setattr(rp, "_run", lambda t, s, b: fake(t, s, b, 3))
        res = rp.run(traj)
        rep = res.report
        assert calls == [True, False] and not rep["midplane"]["used"] and rep["midplane"]["cells"] == [0]
        assert rep["split_cells"] == [] and "3 samples" in rep["midplane"]["why"]
        # the second replay reuses the first one's solution of the whole cell 1 (its block starts at
        # the first waypoint of cell 1) and gives the replay made afresh without halves
        start_1 = int(np.flatnonzero(traj.cell_id == 1)[0])
        second = [s for s in solved if s[2] == [True]]
        assert second and all(first != start_1 for _, first, _ in second)
        fresh = real(traj, False)
        assert np.array_equal(res.reached.positions, fresh.reached.positions)
        assert np.array_equal(res.reached.time_s, fresh.reached.time_s)
        # the whole cells touching more than the halves do: the halves are kept
        calls.clear()

        def fake_both(trajectory, split_at_midplane, blocks):
            res = real(trajectory, split_at_midplane, blocks)
            calls.append(split_at_midplane)
            res.report["collisions_robot"] = res.report["collisions"] = 3 if split_at_midplane else 5
            return res

        monkeypatch.setattr(rp, "_run", fake_both)
        rep = rp.run(traj).report
        assert calls == [True, False] and rep["midplane"]["used"] and rep["split_cells"] == [0]
        assert rep["collisions"] == 3 and "whole 5" in rep["midplane"]["why"]


def test_joints_arrays_shapes_and_limits(free):
    res = free.run(_line([-0.3, RAIL_Y + 2.0, 1.0], [0.3, RAIL_Y + 2.0, 1.0], [0, 1, 0], 7, 0.5))
    J = res.joints_arrays()
    assert J["joint_names"].tolist()[0] == "rail_x" and J["q"].shape == (len(J["time_s"]), 7)
    m = free.booth.model
    assert np.all(J["q"] >= m.lower - 1e-12) and np.all(J["q"] <= m.upper + 1e-12)
    assert np.all(np.diff(J["time_s"]) > 0) and J["robot"].tolist() == [0] * len(J["time_s"])
    assert np.all(J["reached_index"] < len(res.reached))


@pytest.mark.slow
def test_film_from_replay_matches_planned_film_on_sphere_cap_in_reach():
    deposition = pytest.importorskip("autoseg_sim.paint.deposition")
    planning = pytest.importorskip("autoseg_sim.planning.plan")
    caps = pytest.importorskip("autoseg_sim.scenes.sphere_cap")
    # the part of the sphere_cap dome (radius 0.5 m) that faces the right robot (normals within
    # 50 degrees of -y), 2.0 m in front of its rail
    V, F, _ = caps.sphere_cap(edge_length=0.03)
    dome = Surface(V, F)
    keep = dome.face_normals @ np.array([0.0, -1.0, 0.0]) > np.cos(np.radians(50))
    T = np.eye(4)
    T[:3, 3] = [0.0, RAIL_Y + 2.0, 0.3]
    surf = dome.submesh(keep).surface.transformed(T)
    # slow enough that the joints need no time scaling over the convex dome
    # (free edges not painted past: the extensions would leave the part of the dome the test keeps in reach)
    # (constant pass speeds: the film speeds keep the bell within 0.6-1.5 m/s, faster than this test's 0.5)
    traj = planning.plan(surf, config={"planner": "raster", "overshoot_m": 0.1, "speed_m_s": 0.5,
                                       "pass_speed": "constant"},
                         path_config={"free_edges": False}).trajectory
    cfg = RobotConfig(layout="fixed", sides="right", center_on_surface=False, lateral_offset_m=-RAIL_Y,
                      acceleration_limits=(1e3,) * 7, rest_at_ends=False)
    with Replayer(surf, cfg) as rp:
        res = rp.run(traj)
    assert res.report["unreachable"] == 0 and res.report["collisions"] == 0
    # (essentially) no scaling needed; a pass that needs a little is run that much slower with its
    # flow scaled to match, so the film below still equals the plan's
    assert res.report["time_scaling"]["factor"] < 1.02 and res.report["speed_held_fraction"] == 1.0
    f_plan = deposition.deposit(surf, traj).thickness_um
    f_robot = deposition.deposit(surf, res.reached).thickness_um
    rms = np.sqrt(np.mean((f_robot - f_plan) ** 2)) / np.sqrt(np.mean(f_plan ** 2))
    assert rms <= 0.01


# ------------------------------------------------------------------ holding the pass speed
def _plate() -> Surface:
    from autoseg_sim.geometry.primitives import plane

    V, F = plane(1.6, 0.6, 0.02)[:2]
    # the rectangle stood up 2.0 m in front of the rail, facing it (normal -y), z 0.8..1.4 m
    W = np.stack([V[:, 0] - 0.8, np.full(len(V), RAIL_Y + 2.0), V[:, 1] + 0.8], 1)
    return Surface(W, F)


def _plate_pass(swing_deg: float, width_m: float, speed=1.0, L=0.8, overshoot=0.05, step=0.02) -> Trajectory:
    """One pass along x, 0.2 m in front of the plate at z = 1.1 m, overshoots without spray; the spray
    axis tilts by ``swing_deg`` (about x) over the middle ``width_m`` of the pass."""
    x = np.r_[-L / 2 - overshoot, np.arange(-L / 2, L / 2 + 1e-9, step), L / 2 + overshoot]
    n = len(x)
    P = np.stack([x, np.full(n, RAIL_Y + 1.8), np.full(n, 1.1)], 1)
    ang = np.radians(swing_deg * (np.clip(x / width_m + 0.5, 0, 1) - 0.5))
    axes = np.stack([np.zeros(n), np.cos(ang), np.sin(ang)], 1)
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1) / speed)]
    spray = np.ones(n, bool)
    spray[[0, -1]] = False
    return Trajectory(t, _poses(P, axes), spray, np.zeros(n, int), np.zeros(n, int))


def _film_rms(surface, a: Trajectory, b: Trajectory) -> float:
    from autoseg_sim.paint.deposition import deposit

    fa, fb = deposit(surface, a).thickness_um, deposit(surface, b).thickness_um
    return float(np.sqrt(np.mean((fb - fa) ** 2)) / np.sqrt(np.mean(fa ** 2)))


@pytest.fixture(scope="module")
def plate():
    return _plate()


def test_straight_pass_over_a_plate_is_held_and_paints_the_ideal_film(plate):
    # 1 m/s with 5 cm overshoots, from rest: the robot needs more than the overshoot to speed up,
    # all of that goes into the overshoots and the pass itself runs as planned
    traj = _plate_pass(0.0, 0.1)
    with Replayer(plate, RIGHT) as rp:
        res = rp.run(traj)
    rep = res.report
    assert rep["unreachable"] == 0 and rep["collisions"] == 0
    assert rep["speed_held_fraction"] == 1.0 and rep["flow_scaled_passes"] == 0
    assert rep["sprayed_time_s"] == pytest.approx(rep["planned_spray_time_s"], rel=1e-9)
    assert rep["time_scaling"]["factor"] > 1.0  # the overshoots were slowed
    assert np.all(res.reached.flow_scale == 1.0)
    assert _film_rms(plate, traj, res.reached) <= 0.01
    # without holding, the same limits slow the pass ends and the film there thickens
    cfg = RobotConfig(**{**{f: getattr(RIGHT, f) for f in ("layout", "sides", "center_on_surface", "lateral_offset_m")},
                         "hold_pass_speed": False})
    with Replayer(plate, cfg) as rp:
        loose = rp.run(traj).report
    assert loose["speed_held_fraction"] < 0.95 and loose["sprayed_time_s"] > loose["planned_spray_time_s"]


def test_pass_with_a_turn_too_sharp_for_the_wrist_runs_scaled_with_its_flow(plate):
    # the spray axis tilts by 30 degrees within 10 cm at 1 m/s: faster than the wrist turns
    traj = _plate_pass(30.0, 0.1)
    with Replayer(plate, RIGHT) as rp:
        res = rp.run(traj)
    rep = res.report
    assert rep["unreachable"] == 0 and rep["flow_scaled_passes"] == 1 and rep["flow_limited_passes"] == 0
    (p,) = rep["flow_scaled_where"]
    assert 1.0 < p["speed_factor"] < 3.0 and p["flow_scale"] == pytest.approx(1.0 / p["speed_factor"])
    assert p["held"] and rep["speed_held_fraction"] == 1.0 and rep["flow_scaled_fraction"] == pytest.approx(1.0)
    # the whole pass runs uniformly slower (no slow-down of its own) ...
    assert rep["sprayed_time_s"] == pytest.approx(p["speed_factor"] * rep["planned_spray_time_s"], rel=1e-9)
    # ... and its dwell, so its film, is the plan's
    assert res.reached.nominal_spray_time_s == pytest.approx(traj.nominal_spray_time_s, rel=1e-9)
    assert _film_rms(plate, traj, res.reached) <= 0.02


def test_pass_beyond_the_bells_flow_range_is_reported_not_held(plate):
    # 60 degrees within 10 cm needs the pass more than 3 times slower: 300 cm^3/min cannot go
    # below the bell's 100, so the pass runs 3 times slower at 100 cm^3/min and slower still where
    # the wrist turns; the film there is thicker, up to twice the planned dwell, and where it would
    # be more the spray is off (OVERDOSE_CUT); the report says so
    from autoseg_sim.sim.replay import OVERDOSE_CUT

    traj = _plate_pass(60.0, 0.1)
    with Replayer(plate, RIGHT) as rp:
        res = rp.run(traj)
    rep = res.report
    (p,) = rep["flow_scaled_where"]
    assert p["speed_factor"] == pytest.approx(3.0) and p["flow_cm3_min"] == pytest.approx(100.0)
    assert not p["held"] and rep["flow_limited_passes"] == 1
    # where the wrist turns, the pass runs slower still: only there is the dwell not held
    assert 0.5 < rep["speed_held_fraction"] < 1.0
    assert 0.0 < rep["overdose_cut_length_m"] < 0.5 * traj.sprayed_length_m
    assert rep["overdose_cut_length_m"] == pytest.approx(p["cut_length_m"])
    # nothing sprayed gets more than the cut's dwell: time x flow over the plan's, segment by segment
    pl, rc = traj, res.reached
    d_plan = np.diff(pl.time_s) * pl.segment_flow_scale
    j = np.floor(res.planned_index[:-1]).astype(int)
    on = rc.segment_spray & (res.planned_index[:-1] >= 0)
    dose = np.zeros(len(d_plan))
    np.add.at(dose, j[on], (np.diff(rc.time_s) * rc.segment_flow_scale)[on])
    planned_on = pl.segment_spray
    assert np.all(dose[planned_on] <= OVERDOSE_CUT * d_plan[planned_on] * (1 + 1e-9))
    # where it is painted whole, at least the planned dwell (3 times slower at a third of the flow);
    # the reached pieces of the planned sprayed segments left unpainted are the length reported cut
    inside = res.planned_index[:-1] >= 0
    dark = inside & ~rc.segment_spray
    dark[inside] &= planned_on[j[inside]]
    whole = planned_on.copy()
    whole[j[dark]] = False
    assert np.all(dose[whole] >= d_plan[whole] * (1 - 1e-6)) and whole.sum() > 0.8 * planned_on.sum()
    assert rc.segment_lengths_m[dark].sum() == pytest.approx(rep["overdose_cut_length_m"], rel=1e-6)


def test_pose_that_collides_with_one_roll_is_solved_with_another(monkeypatch):
    # a short pass 1.8 m in front of the rail, spraying along +y; the first solution from home
    # bends the wrist to +x (link_5 near x = +0.1 m): a block there touches it, the same spray pose
    # rolled by 180 degrees about the spray axis has the wrist at -x, clear of the block
    import autoseg_sim.sim.replay as replay_mod

    line = _line([-0.02, RAIL_Y + 1.8, 1.1], [0.02, RAIL_Y + 1.8, 1.1], [0, 1, 0], 3, 0.5)
    block = _box([0.12, RAIL_Y + 1.35, 1.05], [0.3, RAIL_Y + 1.5, 1.25])
    monkeypatch.setattr(replay_mod, "COLLISION_ROLLS", ())
    monkeypatch.setattr(replay_mod, "COLLISION_RAIL_SHIFTS_M", ())
    with Replayer(block, RIGHT) as rp:
        plain = rp.run(line).report
    assert plain["unreachable"] == 0 and plain["collisions_body"] > 0
    monkeypatch.setattr(replay_mod, "COLLISION_RAIL_SHIFTS_M", ())  # the rolls alone free it
    monkeypatch.setattr(replay_mod, "COLLISION_ROLLS", (np.pi, np.pi / 2, -np.pi / 2))
    with Replayer(block, RIGHT) as rp:
        res = rp.run(line)
    rep = res.report
    assert rep["unreachable"] == 0 and rep["collisions"] == 0 and res.reached.spray_on.all()
    assert rep["max_position_error_mm"] <= 1.0 and rep["max_angle_error_deg"] <= 1.0
    # with the rolls off, the carriage shifted along the rail frees it too
    monkeypatch.setattr(replay_mod, "COLLISION_ROLLS", ())
    monkeypatch.setattr(replay_mod, "COLLISION_RAIL_SHIFTS_M", (0.4, -0.4, 0.8, -0.8))
    with Replayer(block, RIGHT) as rp:
        rep = rp.run(line).report
    assert rep["unreachable"] == 0 and rep["collisions"] == 0


def test_joint_jumps_are_counted(free):
    # the spray axis tips by 60 degrees between two sprayed waypoints 1 cm apart: some joint
    # must step by about a radian there
    P = np.array([[-0.01, RAIL_Y + 1.8, 1.1], [0.0, RAIL_Y + 1.8, 1.1], [0.01, RAIL_Y + 1.8, 1.1]])
    a = np.radians(60)
    traj = Trajectory([0.0, 0.01, 0.02], _poses(P, [[0, 1, 0], [0, 1, 0], [0, np.cos(a), -np.sin(a)]]),
                      np.ones(3, bool))
    rep = free.run(traj).report
    assert rep["unreachable"] == 0 and rep["joint_jumps"] >= 1


def _crossing_cells(y: float) -> Trajectory:
    """Cell 0 for the left robot (+y rail, spray axis -y) and cell 1 for the right one (-y rail,
    spray axis +y), both two 0.8 m passes across x at z = 1.1 and 1.25 m, cell 0 in the plane
    ``y = +y``, cell 1 in ``y = -y``: with ``y < 0`` each bell reaches past the other's plane, the
    two cells overlap in space and are painted at the same time.  Each cell starts and ends 0.5 m
    back from its plane, spray off; a two-waypoint link joins them."""
    def cell(y0, toward, c):
        back = np.array([0.0, -0.5 * toward, 0.0])
        pts, spray = [np.array([-0.4, y0, 1.1]) + back], [False]
        for k, z in enumerate((1.1, 1.25)):
            xs = np.linspace(-0.4, 0.4, 17)[:: 1 if k == 0 else -1]
            pts += [np.array([x, y0, z]) for x in xs]
            spray += [True] * len(xs)
            if k == 0:
                pts.append(np.array([0.5, y0, 1.175]))
                spray.append(False)
        pts.append(pts[-1] + back)
        spray.append(False)
        return np.array(pts), np.array(spray), np.full(len(pts), c), np.tile([0.0, toward, 0.0], (len(pts), 1))
    a, b = cell(+y, -1.0, 0), cell(-y, +1.0, 1)
    link = np.linspace(a[0][-1], b[0][0], 4)[1:-1]
    P = np.r_[a[0], link, b[0]]
    spray = np.r_[a[1], np.zeros(len(link), bool), b[1]]
    cell_id = np.r_[a[2], np.full(len(link), -1), b[2]]
    axes = np.r_[a[3], np.tile([0.0, -1.0, 0.0], (len(link), 1)), b[3]]
    t = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(P, axis=0), axis=1) / 0.5)]
    return Trajectory(t, _poses(P, axes), spray, cell_id, np.zeros(len(P), int))


def _sprayed_segments(traj: Trajectory):
    """What the film is made of: each sprayed segment's end poses, duration and flow, in order."""
    i = np.flatnonzero(traj.segment_spray)
    return traj.world_from_tool[i], traj.world_from_tool[i + 1], np.diff(traj.time_s)[i], traj.flow_scale[i]


@pytest.mark.parametrize("start_sprayed", [False, True])
def test_two_robots_whose_cells_overlap_in_space_are_scheduled_apart(start_sprayed):
    traj = _crossing_cells(-0.1)
    if start_sprayed:  # each cell sprays from its first waypoint on: a robot can only start later
        spray = traj.spray_on.copy()
        spray[[0, int(np.flatnonzero(traj.cell_id == 1)[0])]] = True
        traj = Trajectory(traj.time_s, traj.world_from_tool, spray, traj.cell_id, traj.pass_id)
    base = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=2.4)
    with Replayer(None, dataclasses.replace(base, schedule_robots=False)) as rp:
        plain = rp.run(traj)
    with Replayer(None, base) as rp:
        res = rp.run(traj)
        # checked again on a 10 ms grid of the common timeline, every robot-robot contact
        left, right = res.tracks
        T = np.arange(0.0, max(left.duration_s, right.duration_s) + 0.5, 0.01)
        touching = 0
        for t in T:
            for r, tr in zip(rp.booth.robots, res.tracks):
                r.ik.set_q([np.interp(t, tr.time_s, tr.q[:, j]) for j in range(tr.q.shape[1])])
            touching += any(c.kind == "robot" for c in rp.booth.checker.contacts())
    rep, before = res.report, plain.report
    assert before["assignment"] == rep["assignment"] == {"0": "left", "1": "right"}
    assert before["unreachable"] == rep["unreachable"] == 0
    assert before["collisions_robot"] > 0 and before["schedule_waits"] == 0   # they do cross
    assert rep["collisions_robot"] == 0 and rep["collisions"] == 0 and touching == 0
    assert rep["schedule_waits"] >= 1 and rep["schedule_residual"] == []
    # the waits: a robot standing still, with the spray off, as long as reported
    waits = [k for k, p in enumerate(res.planned_index) if p < 0]
    assert len(waits) == rep["schedule_waits"]
    for k in waits:  # a wait ends at its copy; a later start begins at it
        j = k + 1 if start_sprayed else k - 1
        assert not res.reached.spray_on[k] and res.robot[k] == res.robot[j] >= 0
        np.testing.assert_array_equal(res.reached.world_from_tool[k], res.reached.world_from_tool[j])
    step = 1 if start_sprayed else -1
    assert sum(abs(res.reached.time_s[k] - res.reached.time_s[k + step]) for k in waits) == \
        pytest.approx(rep["schedule_wait_s"])
    if start_sprayed:
        assert [w["start_s"] for w in rep["schedule_waits_where"]] == [0.0]
    # the film is made of the same sprayed segments: same poses, durations and flows
    for x, y in zip(_sprayed_segments(res.reached), _sprayed_segments(plain.reached)):
        np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-12)
    # the cycle time includes the waits: the waiting robot ends that much later
    assert rep["cycle_time_s"] == pytest.approx(max(left.duration_s, right.duration_s))
    waited = {w["robot"] for w in rep["schedule_waits_where"]}
    for name in waited:
        assert rep["per_robot"][name]["duration_s"] == pytest.approx(
            before["per_robot"][name]["duration_s"] + rep["per_robot"][name]["wait_s"])
    assert rep["cycle_time_s"] <= before["cycle_time_s"] + rep["schedule_wait_s"] + 1e-9
    # the joint tracks hold still while waiting: every wait is a repeated state
    held = []
    for tr in res.tracks:
        same = np.flatnonzero(np.all(np.diff(tr.q, axis=0) == 0, axis=1))
        held += [int(x) for i in same for x in tr.reached_index[[i, i + 1]] if x in waits]
        assert np.all(np.diff(tr.time_s) > 0)
    assert sorted(held) == waits


def _states(traj: Trajectory, idx, robot_q: float):
    """Reached states of planned waypoints ``idx`` (their planned poses, one joint vector each)."""
    from autoseg_sim.sim.ik import IKSolution
    from autoseg_sim.sim.replay import _State
    return [_State(float(i), float(traj.time_s[i]), traj.world_from_tool[i],
                   IKSolution(np.full(7, robot_q + i), traj.world_from_tool[i], 0.0, 0.0, True),
                   bool(traj.spray_on[i]), int(traj.cell_id[i]), int(traj.pass_id[i])) for i in idx]


def test_assemble_reached_puts_each_robot_on_its_own_timeline_with_its_waits():
    from autoseg_sim.sim.replay import assemble_reached, scheduled_timelines
    from autoseg_sim.sim.schedule import START, Schedule, Wait
    # six planned waypoints 1 s apart; robot 0 does 0-2, robot 1 does 3-5 and waits 2 s at its
    # first (spray-off) state; robot 1's own timeline runs twice as fast as the plan
    T = np.tile(np.eye(4), (6, 1, 1))
    T[:, 0, 3] = np.arange(6.0)
    traj = Trajectory(np.arange(6.0), T, [True, True, True, False, True, True], np.zeros(6, int), np.zeros(6, int))
    states = [_states(traj, [0, 1, 2], 0.0), _states(traj, [3, 4, 5], 10.0)]
    lines = [(np.array([0.0, 1.0, 2.0]), np.zeros((3, 7))), (np.array([0.0, 0.5, 1.0]), np.zeros((3, 7)))]
    sched = Schedule((np.array([0.0, 1.0, 2.0]), np.array([0.0, 2.5, 3.0])), (Wait(1, 0, 0.0, 2.0),), ())
    lines, wait_after = scheduled_timelines(states, lines, sched)
    np.testing.assert_allclose(lines[1][0], [0.0, 2.5, 3.0])
    assert wait_after == [{}, {0: 2.0}]
    asm = assemble_reached(traj, states, lines, wait_after)
    r = asm.reached
    # robot 0 at its own spacing, planned spacing to robot 1, its wait, then its own spacing
    np.testing.assert_allclose(r.time_s, [0.0, 1.0, 2.0, 3.0, 5.0, 5.5, 6.0])
    assert r.spray_on.tolist() == [True, True, True, False, False, True, True]
    assert asm.arrays["planned_index"].tolist() == [0, 1, 2, 3, -1, 4, 5]
    assert asm.arrays["robot"].tolist() == [0, 0, 0, 1, 1, 1, 1]
    np.testing.assert_array_equal(r.world_from_tool[4], r.world_from_tool[3])  # standing still
    assert [x.tolist() for x in asm.reached_index] == [[0, 1, 2], [3, 5, 6]]
    assert asm.wait_index == [{}, {0: 4}] and asm.breaks == 0
    # without the wait, and with waypoint 3 sprayed: a spray-off break at the hand-over instead
    traj2 = Trajectory(np.arange(6.0), T, np.ones(6, bool), np.zeros(6, int), np.zeros(6, int))
    states = [_states(traj2, [0, 1, 2], 0.0), _states(traj2, [3, 4, 5], 10.0)]
    lines, wait_after = scheduled_timelines(states, [(np.array([0.0, 1.0, 2.0]), np.zeros((3, 7))),
                                                     (np.array([0.0, 0.5, 1.0]), np.zeros((3, 7)))], None)
    asm = assemble_reached(traj2, states, lines, wait_after)
    assert asm.breaks == 1 and asm.arrays["planned_index"].tolist() == [0, 1, 2, -1, 3, 4, 5]
    np.testing.assert_allclose(asm.reached.time_s, [0.0, 1.0, 2.0, 3.0 - 1e-4, 3.0, 3.5, 4.0])
    assert not asm.reached.segment_spray[2] and not asm.reached.segment_spray[3]
    # robot 1 starts 1.5 s later, its first state sprayed: a spray-off copy of its first pose first
    sched = Schedule((np.array([0.0, 1.0, 2.0]), np.array([1.5, 2.0, 2.5])), (Wait(1, START, 0.0, 1.5),), ())
    lines, wait_after = scheduled_timelines(states, [(np.array([0.0, 1.0, 2.0]), np.zeros((3, 7))),
                                                     (np.array([0.0, 0.5, 1.0]), np.zeros((3, 7)))], sched)
    assert wait_after == [{}, {START: 1.5}]
    np.testing.assert_allclose(lines[1][0], [1.5, 2.0, 2.5])
    asm = assemble_reached(traj2, states, lines, wait_after)
    np.testing.assert_allclose(asm.reached.time_s, [0.0, 1.0, 2.0, 3.0, 4.5, 5.0, 5.5])
    assert asm.reached.spray_on.tolist() == [True, True, True, False, True, True, True] and asm.breaks == 0
    assert asm.arrays["planned_index"].tolist() == [0, 1, 2, -1, 3, 4, 5]
    assert asm.wait_index == [{}, {START: 3}] and [x.tolist() for x in asm.reached_index] == [[0, 1, 2], [4, 5, 6]]


def _fin_scene():
    """The booth box body with a fin standing out of its right side (-y) at x = 0, and three cells:
    0 and 2 on the right side either side of the fin, 1 on the left side, painted in that order,
    so the right robot moves from cell 0 to cell 2 while the left one paints cell 1."""
    def cell(side, c, x0, x1):
        y = side * 1.1
        P = np.r_[np.linspace([x0, y, 0.8], [x1, y, 0.8], 9), np.linspace([x1, y, 1.0], [x0, y, 1.0], 9)]
        return P, np.tile([0.0, -side, 0.0], (len(P), 1)), np.full(len(P), c)

    body, fin = _box([-1.0, -0.9, 0.3], [1.0, 0.9, 1.4]), _box([-0.08, -1.7, 0.4], [0.08, -0.9, 1.4])
    surf = Surface(np.concatenate([body.vertices, fin.vertices]),
                   np.concatenate([body.faces, fin.faces + body.n_vertices]))
    return surf, _traj([cell(-1, 0, -0.9, -0.5), cell(+1, 1, -0.3, 0.3), cell(-1, 2, 0.5, 0.9)])


def _sprayed_segments(tr: Trajectory):
    s = tr.segment_spray
    return tr.positions[:-1][s], tr.positions[1:][s], np.diff(tr.time_s)[s]


def test_joint_move_between_blocks_goes_round_the_body():
    surf, traj = _fin_scene()
    out = {}
    for route in (False, True):
        cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=2.4, route_joint_moves=route)
        with Replayer(surf, cfg) as rp:
            out[route] = rp.run(traj)
    straight, routed = out[False], out[True]
    for res in (straight, routed):
        assert res.report["assignment"] == {"0": "right", "1": "left", "2": "right"}
        assert res.report["unreachable"] == 0
    # straight in joint space, the right arm swings through the fin on its way from cell 0 to cell 2
    assert straight.report["collisions_body"] > 0
    events = straight.report["collision_events"]
    assert {e["robot"] for e in events} == {"right"}
    assert all(abs(e["position_on_other"][0]) <= 0.08 + 5e-3 for e in events)  # on the fin
    # routed through via poses: free, and the move is reported
    rep = routed.report
    assert rep["collisions"] == 0 and rep["min_clearance_m"] >= rep["collision_margin_m"]
    assert rep["joint_moves"] == {"checked": 1, "routed": 1, "unrouted": 0}
    right = routed.tracks[1]
    vias = (right.planned_index > 17) & (right.planned_index < 18)  # after the last waypoint of cell 0
    assert 2 <= vias.sum() <= 6
    k = right.reached_index[vias]
    assert not routed.reached.spray_on[k].any()  # spray off on the way round
    # the painted film is the same: every sprayed segment in the same place for the same time
    for a, b in zip(_sprayed_segments(straight.reached), _sprayed_segments(routed.reached)):
        assert np.allclose(a, b)
    # the way round is longer, and still within the joint limits
    assert rep["cycle_time_s"] > straight.report["cycle_time_s"]
    dq = np.abs(np.diff(right.q, axis=0)) / np.maximum(np.diff(right.time_s), 1e-12)[:, None]
    assert np.all(dq <= right.velocity_limits * (1 + 1e-6) + 1e-9)


def test_a_pass_whose_carriage_steps_is_solved_again_on_a_smooth_rail_profile(free):
    from autoseg_sim.sim.replay import RAIL_OFFSET_STEP_M
    from autoseg_sim.sim.time_scaling import uniform_factor

    line = _line([-0.4, RAIL_Y + 2.0, 1.0], [0.4, RAIL_Y + 2.0, 1.0], [0, 1, 0], 25, 0.5, cell=0)
    robot = free.booth.robots[0]
    ik, m = robot.ik, robot.model
    k = int(np.flatnonzero(m.prismatic)[0])
    dt = np.diff(line.time_s)
    factor = lambda o: uniform_factor(np.array([o[i].q for i in range(len(line))]), dt, m.velocity, m.acceleration)  # noqa: E731
    out = free._solve_run(robot, line, range(len(line)), None)
    s = np.array([ik.rail_coordinate(p) for p in line.positions])
    offset = lambda o: np.array([o[i].q[k] for i in range(len(line))]) - s  # noqa: E731
    assert all(o.reached for o in out.values())
    assert np.max(np.abs(np.diff(offset(out)))) <= RAIL_OFFSET_STEP_M  # solved smoothly already
    assert factor(out) == 1.0  # and held at its planned speed
    same = dict(out)
    free._choose_pass_rails(robot, line, list(range(len(line))), same, None)
    assert all(same[i] is out[i] for i in out)  # a pass that needs no slow-down is left as it is
    # the carriage steps by 0.3 m halfway along the pass, as where the IK freed the rail
    stepped = dict(out)
    q = out[12].q
    for i in range(12, len(line)):
        stepped[i] = ik.solve_at_rail(line.world_from_tool[i], q, s[i] + offset(out)[i] + 0.3)
        assert stepped[i].reached
        q = stepped[i].q
    assert np.max(np.abs(np.diff(offset(stepped)))) > 0.25
    before = factor(stepped)
    assert before > 3.0  # 0.3 m in 67 ms: the carriage at twice its speed limit, far over its acceleration
    free._choose_pass_rails(robot, line, list(range(len(line))), stepped, None)
    assert all(stepped[i].reached for i in range(len(line)))
    assert np.max(np.abs(np.diff(offset(stepped)))) <= RAIL_OFFSET_STEP_M
    assert factor(stepped) == 1.0
    for i in range(len(line)):
        pe, ae = ik.errors(ik.fk(stepped[i].q), line.world_from_tool[i])
        assert pe <= ik.position_tolerance_m and ae <= ik.angle_tolerance_deg


def test_offset_profiles_start_constant_and_end_smooth():
    from autoseg_sim.sim.replay import _offset_profiles

    rng = np.random.default_rng(11)
    for _ in range(50):
        n = int(rng.integers(3, 80))
        off = np.cumsum(rng.normal(0, 0.02, n)) + np.where(np.arange(n) > n // 2, rng.normal(0, 0.3), 0.0)
        profiles = _offset_profiles(off, 0.005)
        assert np.allclose(profiles[0], np.median(off))
        for p in profiles:
            assert p.shape == off.shape
            assert p.min() >= off.min() - 1e-12 and p.max() <= off.max() + 1e-12  # between the solved ones
        for a in range(len(profiles)):
            for b in range(a):
                assert np.max(np.abs(profiles[a] - profiles[b])) > 0.005  # no two alike


def _reached_states(x_m, pass_of_point):
    """Reached spraying states along x (one per point), of the given passes (-1: not sprayed)."""
    from autoseg_sim.sim.ik import IKSolution
    from autoseg_sim.sim.replay import _State

    out = []
    for i, (x, p) in enumerate(zip(x_m, pass_of_point)):
        T = np.eye(4)
        T[0, 3] = x
        out.append(_State(float(i), 0.1 * i, T, IKSolution(np.zeros(7), T, 0.0, 0.0, True), p >= 0, 0, int(p)))
    return out


def test_an_overdose_of_a_pass_not_held_is_cut_not_painted():
    from autoseg_sim.sim.replay import OVERDOSE_CUT, _cut_overdose

    # one pass of 10 segments 1 cm long, not held, at half flow: segments 3-4 ran 6 times their planned
    # time (dose 3), segment 7 five times (dose 2.5), segment 8 three times (dose 1.5: kept)
    st = _reached_states(np.arange(11) * 0.01, [0] * 11)
    planned = np.full(10, 0.1)
    dt = planned * np.array([2, 2, 2, 6, 6, 2, 2, 5, 3, 2], float)
    pid = np.zeros(10, np.int64)
    cut = _cut_overdose(st, dt, planned, pid, np.array([0.5]), np.array([False]))
    spraying = np.array([a.spray and b.spray for a, b in zip(st[:-1], st[1:])])
    dose = dt / planned * 0.5
    assert not spraying[dose > OVERDOSE_CUT].any()                 # nothing over the cut is painted
    assert spraying[[0, 1, 2, 5, 6, 9]].all()                      # a run of two loses only its inner state,
    assert spraying.sum() == 6                                     # the single one also its thicker neighbour (8)
    assert cut[0] == pytest.approx(0.04)
    # a held pass, or one under the cut, is left alone
    st2 = _reached_states(np.arange(11) * 0.01, [0] * 11)
    assert _cut_overdose(st2, dt, planned, pid, np.array([0.5]), np.array([True]))[0] == 0.0
    assert _cut_overdose(st2, dt, planned, pid, np.array([0.2]), np.array([False]))[0] == 0.0
    assert all(s.spray for s in st2)


class _BranchIK:
    """A stand-in IK with two postures: waypoint ``i`` (x = i cm) is reached from a seed on the
    upper branch (``q[1] > 0``) always, from one on the lower branch only while ``i < 3``."""

    def solve(self, T, seed, retry=True):
        from autoseg_sim.sim.ik import IKSolution

        i = int(round(T[0, 3] * 100))
        upper = seed[1] > 0
        q = np.array([0.0, 1.0 if upper else -1.0, 0.01 * i])
        ok = upper or i < 3
        return IKSolution(q, T, 0.0 if ok else 0.05, 0.0, ok)

    def rail_coordinate(self, position):
        return float(position[0])


class _BranchRobot:
    ik = _BranchIK()
    model = dataclasses.make_dataclass("M", [("lower", tuple), ("upper", tuple), ("prismatic", tuple)])(
        (-1.0, -1.0, -1.0), (1.0, 1.0, 1.0), (True, False, False))


def _branch_case(n, reached_upper_at=()):
    from autoseg_sim.sim.ik import IKSolution

    P = np.c_[np.arange(n) * 0.01, np.zeros(n), np.zeros(n)]
    traj = Trajectory(np.arange(n) * 0.1, _poses(P, [[0, 0, -1.0]] * n), np.ones(n, bool))
    out = {}
    for i in range(n):  # what a forward sweep from the lower branch leaves
        upper = i in reached_upper_at
        ok = i < 3 or upper
        out[i] = IKSolution(np.array([0.0, 1.0 if upper else -1.0, 0.01 * i]), traj.world_from_tool[i],
                            0.0 if ok else 0.05, 0.0, ok)
    return traj, out


def test_a_stretch_the_forward_sweep_misses_is_solved_backwards_from_the_waypoint_after_it():
    from autoseg_sim.sim.replay import Replayer

    traj, out = _branch_case(10, reached_upper_at=(7, 8, 9))
    Replayer._fill_unreached(None, _BranchRobot(), traj, list(range(10)), np.zeros(10, bool), out, None)
    assert all(out[i].reached for i in range(10))
    assert [out[i].q[1] for i in range(3, 7)] == [1.0] * 4            # on the posture it continues backwards
    assert [out[i].q[1] for i in range(3)] == [-1.0] * 3              # the reached ones untouched


def test_a_sprayed_stretch_no_sweep_reaches_is_found_from_spread_seeds_and_far_ones_are_left():
    from autoseg_sim.sim.replay import Replayer

    traj, out = _branch_case(10)
    far = np.zeros(10, bool)
    far[9] = True                                                     # too far for the arm: not looked into
    Replayer._fill_unreached(None, _BranchRobot(), traj, list(range(10)), far, out, None)
    assert all(out[i].reached for i in range(9)) and not out[9].reached
    again, out2 = _branch_case(10)                                    # the same run gives the same result
    Replayer._fill_unreached(None, _BranchRobot(), again, list(range(10)), far, out2, None)
    assert all(np.array_equal(out[i].q, out2[i].q) for i in range(10))
    # spray off: an air move is not searched with seeds
    traj3, out3 = _branch_case(10)
    traj3 = Trajectory(traj3.time_s, traj3.world_from_tool, np.zeros(10, bool))
    Replayer._fill_unreached(None, _BranchRobot(), traj3, list(range(10)), np.zeros(10, bool), out3, None)
    assert not any(out3[i].reached for i in range(3, 10))


def test_a_fill_whose_posture_change_swings_through_the_body_is_put_back():
    from autoseg_sim.sim.replay import Replayer

    class _Booth(Replayer):
        def __init__(self, wall):
            self.config = RobotConfig()
            self.wall = wall

        def _touches(self, robot, q):  # the body stands where joint 1 passes through 0 (mid-swing)
            return self.wall and abs(q[1]) < 0.5

    for wall in (False, True):
        traj, out = _branch_case(10, reached_upper_at=(7, 8, 9))
        free = {i: out[i].reached for i in range(10)}
        _Booth(wall)._fill_unreached(_BranchRobot(), traj, list(range(10)), np.zeros(10, bool), out, free)
        filled = [out[i].reached for i in range(3, 7)]
        # the filled stretch 3-6 is on the upper posture, 2 rad from waypoint 2's: kept only without the wall
        assert filled == [not wall] * 4 and [free[i] for i in range(3, 7)] == [not wall] * 4


def test_the_midplane_moves_so_the_robots_share_the_time():
    # the plate across the booth and, near the right rail, a cell only the right robot paints: the plane
    # of the halves moves towards the right rail, so the left robot paints more of the plate
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=1.6, check_collisions=False,
                      split_at_midplane=True)
    roof = _roof_cell(n_pass=6)
    side = _line([0.0, -1.0, 1.0], [0.8, -1.0, 1.0], [0, -1, 0], 33, 0.6, cell=1)  # 1.3 s along x
    traj = Trajectory(np.r_[roof.time_s, roof.time_s[-1] + 1.0 + side.time_s],
                      np.concatenate([roof.world_from_tool, side.world_from_tool]), np.r_[roof.spray_on, side.spray_on],
                      np.r_[roof.cell_id, side.cell_id], np.r_[roof.pass_id, side.pass_id + roof.pass_id.max() + 1])
    runs = {}
    for balance in (0.0, 0.3):
        with Replayer(None, dataclasses.replace(cfg, midplane_balance_m=balance)) as rp:
            runs[balance] = rp.run(traj).report
    even, moved = runs[0.0], runs[0.3]
    assert even["midplane"]["offset_m"] == 0.0 and moved["midplane"]["offset_m"] > 0.0
    gap = {b: abs(r["per_robot"]["left"]["planned_s"] - r["per_robot"]["right"]["planned_s"])
           for b, r in runs.items()}
    assert gap[0.3] < 0.5 * gap[0.0]
    assert moved["unreachable"] == 0 and moved["split_cells"] == [0]


def test_a_side_the_moved_plane_leaves_empty_scores_none():
    # a narrow plate across the booth and a long cell only the right robot paints: the plane of the
    # halves moves the whole 0.3 m towards the right rail, past the plate, so the right robot has no
    # sprayed waypoint of it: its score of that cell is None (the mean of nothing was NaN, with a
    # RuntimeWarning on the console)
    import warnings

    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=1.6, check_collisions=False,
                      split_at_midplane=True, midplane_balance_m=0.3)
    roof = _roof_cell(n_pass=3, half_width=0.15)
    side = _line([0.0, -1.0, 1.0], [2.0, -1.0, 1.0], [0, -1, 0], 81, 0.6, cell=1)
    traj = Trajectory(np.r_[roof.time_s, roof.time_s[-1] + 1.0 + side.time_s],
                      np.concatenate([roof.world_from_tool, side.world_from_tool]), np.r_[roof.spray_on, side.spray_on],
                      np.r_[roof.cell_id, side.cell_id], np.r_[roof.pass_id, side.pass_id + roof.pass_id.max() + 1])
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        with Replayer(None, cfg) as rp:
            rep = rp.run(traj).report
    assert rep["midplane"]["offset_m"] == pytest.approx(0.3) and rep["split_cells"] == [0]
    assert rep["cell_scores"]["0"] == {"left": 1.0, "right": None}
    assert rep["unreachable"] == 0


def test_free_move_speedup_shortens_the_air_moves_and_leaves_the_passes_as_planned():
    # two passes 0.8 m apart along x, joined by an air move planned at 0.3 m/s with the spray off
    a = _line([-0.6, RAIL_Y + 1.4, 1.0], [-0.2, RAIL_Y + 1.4, 1.0], [0, 1, 0], 17, 0.6, cell=0)
    air = _line([-0.15, RAIL_Y + 1.4, 1.05], [0.55, RAIL_Y + 1.4, 1.05], [0, 1, 0], 15, 0.3)
    b = _line([0.6, RAIL_Y + 1.4, 1.0], [1.0, RAIL_Y + 1.4, 1.0], [0, 1, 0], 17, 0.6, cell=1)
    t = np.r_[a.time_s, a.time_s[-1] + 0.2 + air.time_s]
    t = np.r_[t, t[-1] + 0.2 + b.time_s]
    traj = Trajectory(t, np.concatenate([a.world_from_tool, air.world_from_tool, b.world_from_tool]),
                      np.r_[a.spray_on, np.zeros(15, bool), b.spray_on], np.r_[a.cell_id, np.full(15, -1), b.cell_id],
                      np.r_[a.pass_id, np.full(15, -1), b.pass_id + 1])
    out = {}
    for speedup in (1.0, 2.0):
        with Replayer(None, dataclasses.replace(RIGHT, free_move_speedup=speedup)) as rp:
            out[speedup] = rp.run(traj)
    slow, fast = out[1.0], out[2.0]
    assert fast.report["unreachable"] == slow.report["unreachable"] == 0
    assert fast.report["cycle_time_s"] < slow.report["cycle_time_s"] - 0.5   # the 2.3 s air move
    for r in (slow, fast):  # the passes at their planned speed either way
        assert r.report["speed_held_fraction"] == pytest.approx(1.0, abs=1e-9)
    sprayed = (lambda tr: np.diff(tr.time_s)[tr.segment_spray])  # noqa: E731
    np.testing.assert_allclose(sprayed(fast.reached), sprayed(slow.reached), rtol=1e-9)
