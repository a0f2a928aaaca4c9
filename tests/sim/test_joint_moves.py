"""Joint moves between blocks: sampling along a straight joint move, and routing round contact."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.sim.joint_moves import path_is_free, route_move, segment_samples


def test_segment_samples_bound_every_joint_step_and_end_at_the_target():
    rng = np.random.default_rng(3)
    for _ in range(100):
        q0, q1 = rng.uniform(-3, 3, 7), rng.uniform(-3, 3, 7)
        step = rng.uniform(0.01, 0.5)
        S = segment_samples(q0, q1, step)
        steps = np.abs(np.diff(np.vstack([q0, S]), axis=0))
        assert steps.max() <= step + 1e-12
        assert np.allclose(S[-1], q1)
        # the fewest samples that keep that bound
        assert len(S) == max(int(np.ceil(np.abs(q1 - q0).max() / step - 1e-12)), 1)
        # on the straight line between the two
        f = (S - q0) @ (q1 - q0) / ((q1 - q0) @ (q1 - q0))
        assert np.allclose(q0 + f[:, None] * (q1 - q0), S)


def test_segment_samples_of_a_standstill_and_a_bad_step():
    q = np.array([0.5, -0.2])
    assert segment_samples(q, q, 0.1).tolist() == [q.tolist()]
    with pytest.raises(ValueError, match="step"):
        segment_samples(q, q, 0.0)


def _disk(centre, radius):
    c = np.asarray(centre, float)
    return lambda q: float(np.linalg.norm(np.asarray(q)[:2] - c)) < radius


def test_path_is_free_sees_an_obstacle_between_the_corners_only_when_it_lies_on_the_path():
    hit = _disk([0.5, 0.0], 0.1)
    assert not path_is_free([np.zeros(2), np.array([1.0, 0.0])], hit, 0.05)
    assert path_is_free([np.zeros(2), np.array([0.0, 1.0]), np.array([1.0, 1.0]), np.array([1.0, 0.0])], hit, 0.05)
    # the start is where the robot stands: it is not tested
    assert path_is_free([np.array([0.5, 0.0]), np.array([0.5, 1.0])], _disk([0.5, 0.0], 0.01), 0.05)


def test_route_move_is_straight_when_free_and_takes_the_first_free_candidate_otherwise():
    a, b = np.zeros(2), np.array([1.0, 0.0])
    over = [np.array([0.0, 1.0]), np.array([1.0, 1.0])]
    under = [np.array([0.0, -1.0]), np.array([1.0, -1.0])]
    m = route_move(a, b, [over], lambda q: False, 0.05)
    assert m.free and m.route == -1 and m.vias == ()
    wall = lambda q: 0.4 < q[0] < 0.6 and q[1] < 0.5  # noqa: E731  (the 'under' route crosses it too)
    m = route_move(a, b, [under, over], wall, 0.05)
    assert m.free and m.route == 1 and [v.tolist() for v in m.vias] == [[0.0, 1.0], [1.0, 1.0]]
    m = route_move(a, b, [under], wall, 0.05)
    assert not m.free and m.route is None and m.vias == ()


def test_route_move_checks_every_piece_of_a_candidate():
    a, b = np.zeros(2), np.array([1.0, 0.0])
    # the obstacle sits on the last piece of the route (from the second via down to the target)
    hit = _disk([1.0, 0.5], 0.1)
    blocked_line = lambda q: hit(q) or (0.4 < q[0] < 0.6 and abs(q[1]) < 0.2)  # noqa: E731
    m = route_move(a, b, [[np.array([0.0, 1.0]), np.array([1.0, 1.0])]], blocked_line, 0.05)
    assert not m.free
