"""Glue of the run steps: the robots' clearance put on the recording's time axis."""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from autoseg_sim.workflow import clearance_scalars


def test_clearance_is_put_on_the_reached_time_axis_within_each_robots_track():
    # the left robot's track runs 0..2 s on the common clock, at reached times 10, 11, 13 s; the right
    # robot's 0..4 s at reached times 0, 1, 2; the clearance is sampled every 0.5 s on the common clock
    ts = np.arange(0.0, 4.01, 0.5)
    left = SimpleNamespace(name="left", time_s=np.array([0.0, 1.0, 2.0]), reached_index=np.array([3, 4, 5]))
    right = SimpleNamespace(name="right", time_s=np.array([0.0, 2.0, 4.0]), reached_index=np.array([0, 1, 2]))
    reached = SimpleNamespace(time_s=np.array([0.0, 1.0, 2.0, 10.0, 11.0, 13.0]))
    rep = SimpleNamespace(tracks=(left, right), reached=reached,
                          clearance={"left": (ts, ts * 0.01), "right": (ts, 0.03 - ts * 0.001)})
    out = clearance_scalars(rep)
    assert set(out) == {"robots/left/clearance_m", "robots/right/clearance_m"}
    t, d = out["robots/left/clearance_m"]
    assert t.tolist() == [10.0, 10.5, 11.0, 12.0, 13.0]  # only while the left robot works: 0..2 s
    assert np.allclose(d, [0.0, 0.005, 0.01, 0.015, 0.02])
    t, d = out["robots/right/clearance_m"]
    assert np.allclose(t, ts / 2) and len(d) == len(ts)


def test_no_clearance_without_collision_checks():
    tr = SimpleNamespace(name="left", time_s=np.array([0.0, 1.0]), reached_index=np.array([0, 1]))
    rep = SimpleNamespace(tracks=(tr,), reached=SimpleNamespace(time_s=np.array([0.0, 1.0])), clearance={})
    assert clearance_scalars(rep) == {}
