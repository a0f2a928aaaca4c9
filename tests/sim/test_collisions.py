"""Contact queries: the robot-robot query agrees with the full contact list."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.sim.config import RobotConfig
from autoseg_sim.sim.replay import Replayer


def test_robots_touch_agrees_with_the_robot_contacts_of_the_full_query():
    # the two rails 1.6 m apart: both arms stretched towards the middle meet there
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=0.8)
    rng = np.random.default_rng(2)
    with Replayer(None, cfg) as rp:
        booth = rp.booth
        a, b = booth.robots
        chk = booth.checker
        booth.park_all()
        assert not chk.robots_touch(a.name, b.name)
        seen = set()
        for _ in range(60):
            for r in (a, b):
                q = r.model.home()
                q[1:4] = rng.uniform(-1.0, 1.0, 3) * [0.3, 1.2, 1.2]
                r.ik.set_q(q)
            full = any(c.kind == "robot" for c in chk.contacts())
            assert chk.robots_touch(a.name, b.name) == full == chk.robots_touch(b.name, a.name)
            seen.add(full)
        assert seen == {True, False}  # both cases were met


def test_robot_distance_is_what_the_touch_query_sees():
    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=0.8)
    rng = np.random.default_rng(5)
    with Replayer(None, cfg) as rp:
        a, b = rp.booth.robots
        chk = rp.booth.checker
        for _ in range(30):
            for r in (a, b):
                q = r.model.home()
                q[1:4] = rng.uniform(-1.0, 1.0, 3) * [0.3, 1.2, 1.2]
                r.ik.set_q(q)
            d = chk.robots_distance(a.name, b.name, 1.0)
            full = any(c.kind == "robot" for c in chk.contacts())
            assert (d < chk.margin_m) == full
            assert chk.robots_distance(b.name, a.name, 1.0) == pytest.approx(d, abs=1e-9)
            assert np.isfinite(d) == (d <= 1.0)


def test_robot_contact_skipping_samples_finds_every_touch():
    """The schedule's contact callback skips the samples the robots cannot have closed their distance
    in (conservative advancement with the joint levers): on timelines that bring both arms together in
    the middle of the booth and apart again it marks exactly the samples a query at every sample marks,
    asking fewer times."""
    import dataclasses

    cfg = RobotConfig(layout="fixed", center_on_surface=False, lateral_offset_m=0.8)
    rng = np.random.default_rng(11)
    with Replayer(None, cfg) as rp:
        a, b = rp.booth.robots
        calls = {"n": 0}
        real = rp.booth.checker.robots_distance

        def counted(*args):
            calls["n"] += 1
            return real(*args)

        rp.booth.checker.robots_distance = counted
        for trial in range(3):
            n = 400
            s = np.linspace(0.0, 1.0, n)[:, None]
            Q = []
            for r in (a, b):
                far, near = r.model.home(), r.model.home()
                far[1:4] = [0.0, -0.6, -1.0]
                near[1:4] = rng.uniform(-1.0, 1.0, 3) * [0.3, 0.3, 0.3] + [0.0, 1.0, 1.0]
                w = np.sin(np.pi * s) ** 2  # far -> near -> far
                Q.append(far + w * (near - far))
            calls["n"] = 0
            fast = rp._robot_contact(Q[0], Q[1])
            asked = calls["n"]
            models = [r.model for r in (a, b)]
            for r in (a, b):
                r.model = dataclasses.replace(r.model, levers_m=None)
            try:
                slow = rp._robot_contact(Q[0], Q[1])
            finally:
                for r, m in zip((a, b), models):
                    r.model = m
            assert np.array_equal(fast, slow)
            assert slow.any() and not slow.all()
            assert asked < 0.8 * n
