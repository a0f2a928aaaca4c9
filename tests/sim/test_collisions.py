"""Contact queries: the robot-robot query agrees with the full contact list."""
from __future__ import annotations

import numpy as np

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
