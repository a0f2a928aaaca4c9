"""The painting robot's description: joint names, limits and the URDF it comes from.

Parsed from the URDF with the standard library (no PyBullet needed), so that
limits can be checked and reported anywhere.  URDF has no acceleration limits:
``DEFAULT_ACCELERATION`` documents the ones used (an assumption, see below).

Example
-------
>>> m = load_robot_model()
>>> m.joint_names[0], m.dof, round(float(m.velocity[1]), 4)
('rail_x', 7, 2.3911)
"""
from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data import robots_dir
from ..errors import InputError

#: Folder of the packaged robot descriptions (repository ``robots/``, installed as package data).
ROBOTS_DIR = robots_dir()
#: The default robot: six-axis hollow-wrist painter on a rail (see its header comment).
DEFAULT_URDF = ROBOTS_DIR / "painter7.urdf"
#: Name of the bell-cup link whose z axis is the spray axis.
TCP_LINK = "tcp"

#: Acceleration limits (m/s^2 for the rail, rad/s^2 for joints 1-6).  ASSUMPTION: no
#: datasheet publishes joint accelerations.  Chosen so that the base joints give a TCP
#: acceleration of about 20 m/s^2 at 2.5 m radius (ABB quotes up to 24 m/s^2 TCP
#: acceleration for the IRB 5500 painter), the light wrist about 4x that of the base
#: joints, the rail 4 m/s^2.
DEFAULT_ACCELERATION = {
    "rail_x": 4.0,
    "joint_1": 8.0,
    "joint_2": 8.0,
    "joint_3": 8.0,
    "joint_4": 30.0,
    "joint_5": 30.0,
    "joint_6": 30.0,
}


@dataclass(frozen=True)
class RobotModel:
    """Movable joints of a serial robot in chain order, with their limits.

    ``lower``/``upper`` (dof,) position limits (m or rad), ``velocity`` (dof,) m/s or
    rad/s, ``acceleration`` (dof,) m/s^2 or rad/s^2, ``prismatic`` (dof,) bool.
    """

    urdf_path: Path
    name: str
    joint_names: tuple[str, ...]
    prismatic: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    tcp_link: str = TCP_LINK
    #: upper bound of the distance from the first revolute joint's origin to the tcp
    #: (sum of the joint offsets after it), metres: nothing farther can be reached.
    reach_bound_m: float = float("inf")
    #: name of the first revolute joint (the turret, whose origin ``reach_bound_m`` is from).
    turret_joint: str = ""
    #: (dof,) how far any point of the robot's collision geometry can move per unit of each joint
    #: (``lever_bounds``): 1 for a prismatic joint, for a revolute one an upper bound of the distance
    #: from its axis to the farthest collision geometry after it, metres per radian.  None: unknown.
    levers_m: np.ndarray | None = None

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    def home(self, rail_m: float = 0.0) -> np.ndarray:
        """(dof,) home pose: arm upright (all joints 0) with the rail at ``rail_m`` (clipped)."""
        q = np.zeros(self.dof)
        q[self.prismatic] = rail_m
        return np.clip(q, self.lower, self.upper)

    def park(self, rail_m: float = 0.0) -> np.ndarray:
        """(dof,) parking pose out of the car's way: upper arm leaning back, forearm up
        (joint 2 = -0.4 rad, joint 3 = -1.1 rad, within the painter7 limits), rail at ``rail_m``."""
        q = self.home(rail_m)
        names = list(self.joint_names)
        for name, v in (("joint_2", -0.4), ("joint_3", -1.1)):
            if name in names:
                q[names.index(name)] = v
        return np.clip(q, self.lower, self.upper)

    def with_limits(self, rail_half_travel_m: float | None = None, velocity_scale: float = 1.0,
                    acceleration=None) -> "RobotModel":
        """A copy with the rail travel set to +- ``rail_half_travel_m``, velocities scaled,
        and acceleration limits replaced by ``acceleration`` (dof,) when given."""
        lower, upper = self.lower.copy(), self.upper.copy()
        if rail_half_travel_m is not None:
            lower[self.prismatic] = -rail_half_travel_m
            upper[self.prismatic] = rail_half_travel_m
        acc = self.acceleration if acceleration is None or len(acceleration) == 0 else np.asarray(acceleration, float)
        if acc.shape != (self.dof,):
            raise InputError(f"robot acceleration limits need {self.dof} entries, got {acc.shape[0]}")
        for a in (lower, upper, acc):
            a.setflags(write=False)
        vel = self.velocity * float(velocity_scale)
        vel.setflags(write=False)
        return RobotModel(self.urdf_path, self.name, self.joint_names, self.prismatic, lower, upper, vel, acc,
                          self.tcp_link, self.reach_bound_m, self.turret_joint, self.levers_m)


def _geometry_extent_m(geometry: ET.Element | None) -> float:
    """Upper bound of the distance from a collision element's geometry origin to its farthest point
    (box: half diagonal; cylinder: sqrt(r^2 + (l/2)^2); sphere: r; a mesh or anything else: inf)."""
    if geometry is None or len(geometry) == 0:
        return 0.0
    g = geometry[0]
    try:
        if g.tag == "box":
            return 0.5 * float(np.linalg.norm([float(v) for v in g.get("size", "").split()]))
        if g.tag == "cylinder":
            return math.hypot(float(g.get("radius")), 0.5 * float(g.get("length")))
        if g.tag == "sphere":
            return float(g.get("radius"))
    except (TypeError, ValueError):
        return float("inf")
    return float("inf")


def lever_bounds(root: ET.Element, joints: list[ET.Element]) -> np.ndarray:
    """(dof,) for each movable joint of the serial chain ``joints`` (URDF joint elements in chain
    order, fixed ones included), how far any point of the collision geometry after it moves per unit
    of the joint: 1 for a prismatic joint; for a revolute one the largest, over the links after it, of
    the distance from its origin to the link's frame (bounded by the sum of the joint offsets in
    between) plus the link's collision extent (``_geometry_extent_m`` plus the element's offset).  The
    distance from the axis is at most that from the origin, so a joint turning by ``dq`` moves no point
    farther than ``lever * |dq|``, and a joint-linear motion ``dq`` moves none farther than
    ``sum(levers * |dq|)``."""
    extent = {}
    for ln in root.findall("link"):
        e = 0.0
        for c in ln.findall("collision"):
            o = c.find("origin")
            off = 0.0 if o is None else float(np.linalg.norm([float(v) for v in o.get("xyz", "0 0 0").split()]))
            e = max(e, off + _geometry_extent_m(c.find("geometry")))
        extent[ln.get("name")] = e
    offs = []
    for j in joints:
        o = j.find("origin")
        offs.append(0.0 if o is None else float(np.linalg.norm([float(v) for v in o.get("xyz", "0 0 0").split()])))
    out = []
    for i, j in enumerate(joints):
        if j.get("type") == "fixed":
            continue
        if j.get("type") == "prismatic":
            out.append(1.0)
            continue
        lever, path = 0.0, 0.0
        for k in range(i, len(joints)):
            if k > i:
                path += offs[k]
            child = joints[k].find("child")
            lever = max(lever, path + extent.get(None if child is None else child.get("link"), 0.0))
        out.append(lever)
    return np.array(out, float)


def load_robot_model(urdf_path: str | os.PathLike | None = None) -> RobotModel:
    """Read joint names and limits of the movable joints of ``urdf_path`` (default painter7).

    Raises ``InputError`` when the file is missing, not URDF, lacks limits or a ``tcp`` link.
    Acceleration limits come from ``DEFAULT_ACCELERATION`` (by joint name; 10 units/s^2
    for joints it does not name).
    """
    path = Path(urdf_path) if urdf_path else DEFAULT_URDF
    if not path.is_file():
        raise InputError(f"robot URDF not found: {path}")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise InputError(f"robot URDF {path} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise InputError(f"robot URDF {path}: root element is <{root.tag}>, not <robot>")
    links = {ln.get("name") for ln in root.findall("link")}
    if TCP_LINK not in links:
        raise InputError(f"robot URDF {path} has no '{TCP_LINK}' link (the bell cup frame)")
    names, prism, lo, hi, vel = [], [], [], [], []
    reach, turret = 0.0, ""
    for j in root.findall("joint"):
        jtype = j.get("type")
        origin = j.find("origin")
        offset = np.zeros(3) if origin is None else np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
        if turret:
            reach += float(np.linalg.norm(offset))
        elif jtype in ("revolute", "continuous"):
            turret = j.get("name")
        if jtype in ("fixed",):
            continue
        if jtype not in ("revolute", "prismatic", "continuous"):
            raise InputError(f"robot URDF {path}: joint '{j.get('name')}' of type {jtype} is not supported")
        lim = j.find("limit")
        if lim is None or lim.get("velocity") is None:
            raise InputError(f"robot URDF {path}: joint '{j.get('name')}' has no velocity limit")
        names.append(j.get("name"))
        prism.append(jtype == "prismatic")
        if jtype == "continuous":
            lo.append(-4 * math.pi)
            hi.append(4 * math.pi)
        else:
            lo.append(float(lim.get("lower", "nan")))
            hi.append(float(lim.get("upper", "nan")))
        vel.append(float(lim.get("velocity")))
    if not names:
        raise InputError(f"robot URDF {path} has no movable joints")
    lower, upper, velocity = (np.array(a, float) for a in (lo, hi, vel))
    if not (np.all(np.isfinite(lower)) and np.all(upper > lower) and np.all(velocity > 0)):
        raise InputError(f"robot URDF {path}: every movable joint needs lower < upper and velocity > 0")
    acc = np.array([DEFAULT_ACCELERATION.get(n, 10.0) for n in names], float)
    prismatic = np.array(prism, bool)
    for a in (lower, upper, velocity, acc, prismatic):
        a.setflags(write=False)
    levers = lever_bounds(root, root.findall("joint"))
    levers.setflags(write=False)
    return RobotModel(path, root.get("name", path.stem), tuple(names), prismatic, lower, upper, velocity, acc,
                      TCP_LINK, reach if turret else float("inf"), turret, levers)
