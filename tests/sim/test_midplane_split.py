"""Cells across the booth in halves: the midplane labels and the hand-over waypoints."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.sim.midplane_split import handover_copies, midplane_labels


def _dist(s):
    """Distances from two rails 2 m either side of the midplane for signed offsets ``s``
    (> 0: towards robot 0)."""
    s = np.asarray(s, float)
    return np.stack([2.0 - s, 2.0 + s])


def test_each_waypoint_goes_to_the_robot_on_its_side():
    s = np.linspace(0.9, -0.9, 37)
    lab = midplane_labels(_dist(s), band_m=0.0)
    assert np.array_equal(lab, np.where(s >= 0, 0, 1))


def test_dead_band_keeps_the_label_of_the_waypoint_before():
    # a pass running along the midplane, wobbling 3 cm either side: never handed over within 5 cm
    rng = np.random.default_rng(3)
    s = rng.uniform(-0.03, 0.03, 200)
    s[0] = -0.01
    assert np.all(midplane_labels(_dist(s), band_m=0.05) == 1)
    # a label changes only once the waypoint is past the band on the other side
    s = np.array([0.2, 0.04, -0.04, -0.06, -0.02, 0.04, 0.06])
    assert midplane_labels(_dist(s), band_m=0.05).tolist() == [0, 0, 0, 1, 1, 1, 0]
    assert midplane_labels(_dist(s), band_m=0.0).tolist() == [0, 0, 1, 1, 1, 0, 0]


def test_handover_is_only_on_a_sprayed_segment_of_one_pass():
    lab = np.array([0, 0, 1, 1, 0, 0, 1])
    spray = np.array([True, True, True, False, True, True])
    key = np.array([0, 0, 0, 0, 1, 1, 2])
    # 1->2 within pass 0, sprayed: a copy; 3->4 is not sprayed; 5->6 changes pass
    assert handover_copies(lab, spray, key).tolist() == [1]


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="shape"):
        midplane_labels(np.zeros((3, 4)))
    with pytest.raises(InputError, match="band"):
        midplane_labels(np.zeros((2, 4)), band_m=-1.0)
    with pytest.raises(InputError, match="do not match"):
        handover_copies(np.zeros(4), np.ones(2, bool), np.zeros(4))


def test_balancing_offset_shares_the_time_and_stops_at_its_limit():
    from autoseg_sim.sim.midplane_split import balancing_offset

    x = np.linspace(-1.0, 1.0, 401)  # one pass across the booth, robots at x = -2 and +2, 1 s per waypoint
    d = _dist(x)
    w = np.ones(len(x))

    def loads(off, fixed):
        lab = midplane_labels(d, 0.0, off)
        return np.bincount(lab, weights=w, minlength=2) + fixed

    assert balancing_offset([(d, w)], [0.0, 0.0], 0.5, band_m=0.0) == pytest.approx(0.0, abs=0.01)
    for fixed in ([0.0, 60.0], [30.0, 0.0]):
        off = balancing_offset([(d, w)], fixed, 0.5, band_m=0.0)
        a, b = loads(off, np.array(fixed))
        assert abs(a - b) <= 1.0 + 1e-9                              # even to one waypoint
        assert np.sign(off) == np.sign(fixed[1] - fixed[0])          # towards the busier robot's rail
    # 300 s more on robot 1 is more than the whole pass: the largest shift, and no more
    assert balancing_offset([(d, w)], [0.0, 300.0], 0.3, band_m=0.0) == 0.3
    assert balancing_offset([(d, w)], [0.0, 300.0], 0.0, band_m=0.0) == 0.0
    assert balancing_offset([], [0.0, 300.0], 0.3) == 0.0
    with pytest.raises(InputError):
        balancing_offset([(d, w)], [0.0, 0.0], -0.1)
