"""The booth layout: fixed from the [robot] keys, or worked out from the body's extents."""
from __future__ import annotations

import numpy as np
import pytest
import trimesh

from autoseg_sim.geometry.surface import Surface
from autoseg_sim.sim.booth import (AUTO_GROUND_CLEARANCE_M, AUTO_RAIL_OVERHANG_M, AUTO_SIDE_GAP_M, booth_layout,
                                   resolve_layout)
from autoseg_sim.sim.config import RobotConfig
from autoseg_sim.sim.ik import frame_with_axis
from autoseg_sim.sim.replay import Replayer
from autoseg_sim.trajectory import Trajectory

#: car-sized bodies (length, width, height), ground clearance 0.15 m
BODIES = {"hatchback": (3.5, 1.7, 1.45), "saloon": (5.0, 1.9, 1.45), "van": (5.0, 2.0, 1.9)}


def _bounds(L, W, H, x0=0.3, y0=-0.1):
    return np.array([[x0 - L / 2, y0 - W / 2, 0.15], [x0 + L / 2, y0 + W / 2, 0.15 + H]])


@pytest.mark.parametrize("name", sorted(BODIES))
def test_auto_booth_follows_the_body(name):
    L, W, H = BODIES[name]
    b = _bounds(L, W, H)
    cfg = resolve_layout(RobotConfig(), b)
    assert cfg.layout == "fixed" and cfg.center_on_surface
    assert cfg.rail_length_m == pytest.approx(L + 2 * AUTO_RAIL_OVERHANG_M)
    assert cfg.lateral_offset_m == pytest.approx(W / 2 + AUTO_SIDE_GAP_M)
    left, right = booth_layout(b, RobotConfig())
    centre = b.mean(axis=0)
    # rails along x through the body's centre, on the floor below it, facing the body
    assert left.world_from_rail[:3, 3] == pytest.approx([centre[0], b[1, 1] + AUTO_SIDE_GAP_M,
                                                         0.15 - AUTO_GROUND_CLEARANCE_M])
    assert right.world_from_rail[:3, 3] == pytest.approx([centre[0], b[0, 1] - AUTO_SIDE_GAP_M,
                                                          0.15 - AUTO_GROUND_CLEARANCE_M])
    assert left.toward_car == pytest.approx([0, -1, 0]) and right.toward_car == pytest.approx([0, 1, 0])


def test_fixed_booth_keeps_its_keys():
    cfg = RobotConfig(layout="fixed", lateral_offset_m=1.7, rail_length_m=3.0, center_on_surface=False)
    assert resolve_layout(cfg, _bounds(5.0, 1.9, 1.45)) == cfg
    (right,) = booth_layout(_bounds(5.0, 1.9, 1.45), RobotConfig(layout="fixed", sides="right",
                                                                 center_on_surface=False, lateral_offset_m=1.7))
    assert right.world_from_rail[:3, 3] == pytest.approx([0.0, -1.7, 0.0])


def _extremes(L, W, H, x0=0.3, y0=-0.1, standoff=0.2):
    """Bell poses at the far corners of the left half of a box body: its side low and high at both
    ends, and its roof's centre line at both ends (spray axis towards the body)."""
    z0 = 0.15
    side = [([x, y0 + W / 2 + standoff, z], [0, -1, 0]) for x in (x0 - L / 2 + 0.1, x0 + L / 2 - 0.1)
            for z in (z0 + 0.15, z0 + H - 0.1)]
    roof = [([x, y0, z0 + H + standoff], [0, 0, -1]) for x in (x0 - L / 2 + 0.1, x0 + L / 2 - 0.1)]
    return side + roof


@pytest.mark.parametrize("name", ["hatchback", "saloon"])  # the van's roof centre is out of reach
def test_auto_booth_reaches_the_corners_of_a_car_sized_body(name):
    L, W, H = BODIES[name]
    b = _bounds(L, W, H)
    box = trimesh.creation.box(b[1] - b[0])
    box.apply_translation(b.mean(axis=0))
    body = Surface(box.vertices, box.faces)
    with Replayer(body, RobotConfig(sides="left", check_collisions=False)) as rp:
        for p, z in _extremes(L, W, H):
            z = np.asarray(z, float)
            T = np.tile(np.eye(4), (2, 1, 1))
            T[:, :3, :3] = frame_with_axis(z, np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0]))
            T[:, :3, 3] = [p, np.add(p, [0.02, 0, 0])]
            rep = rp.run(Trajectory([0.0, 0.02], T, [True, True])).report
            assert rep["unreachable"] == 0, (name, p, z)
