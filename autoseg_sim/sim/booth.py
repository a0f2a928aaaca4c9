"""The paint booth: robots on rails on either side of the car, in a headless PyBullet client.

``booth_layout`` (pure) places the rails from the body's bounding box and the
``RobotConfig``; ``Booth`` is the expensive set-up: a ``p.DIRECT`` client with
the body as a concave mesh and each robot loaded, an ``IKSolver`` per robot and
a ``CollisionChecker``.  Close it (or use it as a context manager) to
disconnect.

Robot frames: the left robot stands at ``+y`` facing ``-y``, the right one at
``-y`` facing ``+y``; each rail frame has x along its rail, y towards the car,
z up (see ``robots/painter7.urdf``).

Example
-------
>>> from autoseg_sim.sim.config import RobotConfig
>>> lay = booth_layout(None, RobotConfig(center_on_surface=False))
>>> [(r.name, r.world_from_rail[:3, 3].round(2).tolist()) for r in lay]
[('left', [0.0, 2.4, 0.0]), ('right', [0.0, -2.4, 0.0])]
>>> with Booth(None, RobotConfig(sides="right", center_on_surface=False)) as booth:
...     T = booth.robots[0].ik.fk(booth.robots[0].model.home())
>>> T[:3, 2].round(3).tolist()    # home pose: spray axis along +y, towards the car
[0.0, 1.0, 0.0]
"""
from __future__ import annotations

import dataclasses
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np
import pybullet as p

from ..geometry.surface import Surface
from .collisions import CollisionChecker, add_mesh_body
from .config import RobotConfig
from .ik import IKSolver, _quat_from_matrix
from .robot_model import RobotModel, load_robot_model


@dataclass(frozen=True)
class RobotPlacement:
    """Where one robot's rail frame sits in the world: ``world_from_rail (4, 4)``."""

    name: str
    world_from_rail: np.ndarray

    @property
    def rail_axis(self) -> np.ndarray:
        return self.world_from_rail[:3, 0].copy()

    @property
    def toward_car(self) -> np.ndarray:
        return self.world_from_rail[:3, 1].copy()


def _rz(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: The automatic booth (``layout = "auto"``) follows the one made by hand for the ``focus`` body
#: (4.3 x 1.8 x 1.45 m): rails 1.5 m from the body's sides, reaching beyond each end of the body by
#: 0.85 m (a 6 m rail), rail tops on the floor.  There the default robot reaches 99.7 % of the
#: waypoints, while rails 1.9 m from the centre line 0.3 m up left the lower door passes out of
#: reach (the scene file's measurement).
AUTO_SIDE_GAP_M = 1.5
AUTO_RAIL_OVERHANG_M = 0.85
#: The floor is taken this far below the body's lowest point (a car's ground clearance is about
#: 0.15-0.2 m; the ``focus`` body is cut at 0.22 m above its ground).
AUTO_GROUND_CLEARANCE_M = 0.2


def resolve_layout(config: RobotConfig, bounds: np.ndarray | None) -> RobotConfig:
    """The booth of ``config`` with the automatic layout worked out for a body's ``bounds (2, 3)``.

    ``layout = "fixed"`` (or no body) keeps the config's own booth keys.  ``"auto"`` centres the
    rails on the body's bounding box, ``AUTO_SIDE_GAP_M`` from its sides, the body's length plus
    ``AUTO_RAIL_OVERHANG_M`` at each end long, rail tops ``AUTO_GROUND_CLEARANCE_M`` below its
    lowest point: any car-sized body gets a booth that fits its length and width.

    Example
    -------
    >>> cfg = resolve_layout(RobotConfig(), np.array([[-2.5, -0.95, 0.15], [2.5, 0.95, 1.5]]))
    >>> cfg.layout, round(cfg.rail_length_m, 3), round(cfg.lateral_offset_m, 3), round(cfg.rail_height_m, 3)
    ('fixed', 6.7, 2.45, -0.2)
    """
    if config.layout == "fixed" or bounds is None:
        return config
    b = np.asarray(bounds, float)
    length, width = float(b[1, 0] - b[0, 0]), float(b[1, 1] - b[0, 1])
    return dataclasses.replace(config, layout="fixed", center_on_surface=True,
                               lateral_offset_m=0.5 * width + AUTO_SIDE_GAP_M,
                               rail_length_m=length + 2.0 * AUTO_RAIL_OVERHANG_M,
                               rail_height_m=-AUTO_GROUND_CLEARANCE_M)


def booth_layout(bounds: np.ndarray | None, config: RobotConfig) -> list[RobotPlacement]:
    """Rail frames of the booth's robots.

    ``bounds (2, 3)``: the body's bounding box (min, max) in metres, or None (booth at
    the origin).  The layout is first resolved (``resolve_layout``).  With
    ``config.center_on_surface`` and bounds, the rails are centred on the box in x and y
    and the rail tops are ``rail_height_m`` above its lowest point.
    """
    config = resolve_layout(config, bounds)
    if config.center_on_surface and bounds is not None:
        b = np.asarray(bounds, float)
        cx, cy, z0 = 0.5 * (b[0, 0] + b[1, 0]), 0.5 * (b[0, 1] + b[1, 1]), b[0, 2]
    else:
        cx, cy, z0 = config.rail_center_x_m, 0.0, 0.0
    z = z0 + config.rail_height_m
    out = []
    for name in config.robot_names:
        T = np.eye(4)
        if name == "left":
            T[:3, :3] = _rz(math.pi)  # x_rail = -x, y_rail = -y (towards the car)
            T[:3, 3] = [cx, cy + config.lateral_offset_m, z]
        else:
            T[:3, 3] = [cx, cy - config.lateral_offset_m, z]
        out.append(RobotPlacement(name, T))
    return out


@dataclass
class SimRobot:
    """A robot loaded in the booth's client."""

    name: str
    index: int
    body: int
    model: RobotModel
    placement: RobotPlacement
    joint_indices: list[int]
    tcp_index: int
    link_names: dict[int, str]
    ik: IKSolver


class Booth:
    """Headless PyBullet booth with the car body and the robots (expensive set-up, reuse it).

    Parameters
    ----------
    surface : the car body (``Surface``, world frame, metres), or None for free space
    config : ``RobotConfig``
    body_via_file : load the body mesh through an OBJ file (None = by size)
    """

    def __init__(self, surface: Surface | None, config: RobotConfig | None = None,
                 body_via_file: bool | None = None):
        bounds = None if surface is None else surface.bounds
        self.config = resolve_layout(config or RobotConfig(), bounds)  # the booth as laid out
        cfg = self.config
        base_model = load_robot_model(cfg.urdf or None)
        self.model = base_model.with_limits(rail_half_travel_m=0.5 * cfg.rail_length_m,
                                            velocity_scale=cfg.velocity_scale,
                                            acceleration=cfg.acceleration_limits or None)
        self.surface = surface
        self.layout = booth_layout(bounds, cfg)
        self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise RuntimeError("cannot start a PyBullet DIRECT client")
        try:
            self.obstacles: dict[str, int] = {}
            if surface is not None:
                self.obstacles["body"] = add_mesh_body(self.client, surface.vertices, surface.faces,
                                                       via_file=body_via_file)
            self.robots: list[SimRobot] = []
            for k, place in enumerate(self.layout):
                self.robots.append(self._load_robot(k, place))
            self.checker = CollisionChecker(
                self.client, {r.name: (r.body, r.link_names) for r in self.robots}, self.obstacles,
                margin_m=cfg.collision_margin_m)
        except BaseException:
            self.close()
            raise

    def _load_robot(self, k: int, place: RobotPlacement) -> SimRobot:
        cfg, model = self.config, self.model
        T = place.world_from_rail
        body = p.loadURDF(str(model.urdf_path), basePosition=T[:3, 3].tolist(),
                          baseOrientation=_quat_from_matrix(T[:3, :3]), useFixedBase=True,
                          flags=p.URDF_USE_SELF_COLLISION, physicsClientId=self.client)
        by_name, links = {}, {-1: p.getBodyInfo(body, physicsClientId=self.client)[0].decode()}
        tcp = None
        for j in range(p.getNumJoints(body, physicsClientId=self.client)):
            info = p.getJointInfo(body, j, physicsClientId=self.client)
            by_name[info[1].decode()] = j
            links[j] = info[12].decode()
            if links[j] == model.tcp_link:
                tcp = j
        missing = [n for n in model.joint_names if n not in by_name]
        if missing or tcp is None:
            raise RuntimeError(f"robot URDF loaded without joints {missing} or tcp link")
        jidx = [by_name[n] for n in model.joint_names]
        movable = [j for j in range(p.getNumJoints(body, physicsClientId=self.client))
                   if p.getJointInfo(body, j, physicsClientId=self.client)[2] != p.JOINT_FIXED]
        if movable != jidx:
            raise RuntimeError("robot URDF movable joints are not in chain order")
        arm, arm_jidx, arm_tcp = self._load_twin(model, T)
        ik = IKSolver(self.client, body, model, jidx, tcp, max_iterations=cfg.ik_max_iterations,
                      residual_threshold=cfg.ik_residual_threshold, refinements=cfg.ik_refinements,
                      free_roll=cfg.free_spray_roll, retries=cfg.ik_retries,
                      position_tolerance_m=cfg.position_tolerance_m, angle_tolerance_deg=cfg.angle_tolerance_deg,
                      rail_axis_world=place.rail_axis, rail_origin_world=T[:3, 3],
                      arm_body=arm, arm_joint_indices=arm_jidx, arm_tcp_index=arm_tcp,
                      rail_orientation_world=_quat_from_matrix(T[:3, :3]))
        robot = SimRobot(place.name, k, body, model, place, jidx, tcp, links, ik)
        ik.set_q(model.park())
        return robot

    def _load_twin(self, model: RobotModel, T: np.ndarray):
        """The robot with its rail joint fixed, for IK with the carriage locked: written as
        a URDF to a temporary folder (removed again), placed at the rail frame, without
        collisions.  Returns (body, arm joint indices, tcp index), or Nones without a rail."""
        rails = [n for n, pr in zip(model.joint_names, model.prismatic) if pr]
        if len(rails) != 1 or model.joint_names[0] != rails[0]:
            return None, None, None
        tree = ET.parse(model.urdf_path)
        for j in tree.getroot().findall("joint"):
            if j.get("name") == rails[0]:
                j.set("type", "fixed")
        with tempfile.TemporaryDirectory(prefix="autoseg_sim_robot_") as d:
            path = os.path.join(d, "twin.urdf")
            tree.write(path)
            body = p.loadURDF(path, basePosition=T[:3, 3].tolist(), baseOrientation=_quat_from_matrix(T[:3, :3]),
                              useFixedBase=True, physicsClientId=self.client)
        by_name, tcp = {}, None
        for j in range(-1, p.getNumJoints(body, physicsClientId=self.client)):
            p.setCollisionFilterGroupMask(body, j, 0, 0, physicsClientId=self.client)
            if j < 0:
                continue
            info = p.getJointInfo(body, j, physicsClientId=self.client)
            by_name[info[1].decode()] = j
            if info[12].decode() == model.tcp_link:
                tcp = j
        return body, [by_name[n] for n in model.joint_names[1:]], tcp

    def robot(self, name: str) -> SimRobot:
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(name)

    def park_all(self) -> None:
        """Put every robot in its parking pose (rail centred, arm up, out of the car's way)."""
        for r in self.robots:
            r.ik.set_q(r.model.park())

    def close(self) -> None:
        if getattr(self, "client", -1) is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:  # already disconnected
                pass
            self.client = -1

    def __enter__(self) -> "Booth":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - safety net only
        try:
            self.close()
        except Exception:
            pass
