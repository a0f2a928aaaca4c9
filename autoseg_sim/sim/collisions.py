"""Collision bodies and contact queries in a PyBullet client.

The car body goes in as a static concave triangle mesh
(``GEOM_FORCE_CONCAVE_TRIMESH``; without the flag PyBullet takes its convex
hull).  In-memory mesh shapes fail above 131,072 vertices (PyBullet 3.2, measured), so
large meshes are written as an OBJ file to a temporary folder, loaded from
there and the folder is removed again.

``CollisionChecker.contacts()`` runs ``performCollisionDetection`` on the
current joint states and returns every contact closer than the margin:
robot links against the body (and other obstacles), against links of the same
robot (PyBullet's ``URDF_USE_SELF_COLLISION`` skips parent-child pairs, which
touch by construction) and against the other robot.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import numpy as np
import pybullet as p

#: In-memory mesh shapes fail above 131,072 vertices; stay well below.
MAX_IN_MEMORY_VERTICES = 100_000


@dataclass(frozen=True)
class Contact:
    """One contact: ``kind`` is ``"body"`` (robot vs. an obstacle), ``"self"`` or ``"robot"``
    (robot vs. robot); ``position`` on the robot's link and ``position_on_other`` on the
    obstacle or other link, world metres; ``distance_m`` < 0 is penetration."""

    kind: str
    robot: str
    link: str
    other: str
    other_link: str
    position: tuple[float, float, float]
    distance_m: float
    position_on_other: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def to_dict(self) -> dict:
        return {"kind": self.kind, "robot": self.robot, "link": self.link, "other": self.other,
                "other_link": self.other_link, "position": list(self.position),
                "position_on_other": list(self.position_on_other), "distance_m": self.distance_m}


def _write_obj(path: str, V: np.ndarray, F: np.ndarray) -> None:
    with open(path, "w") as f:
        np.savetxt(f, V, fmt="v %.9g %.9g %.9g")
        np.savetxt(f, F + 1, fmt="f %d %d %d")


def add_mesh_body(client: int, vertices, faces, via_file: bool | None = None) -> int:
    """Add a static concave triangle-mesh body; returns its PyBullet body id.

    Parameters
    ----------
    vertices : (n, 3) float, metres, world frame
    faces : (m, 3) int
    via_file : load through a temporary OBJ file (True), from memory (False) or by size
        (None: file above ``MAX_IN_MEMORY_VERTICES`` vertices).
    """
    V = np.ascontiguousarray(vertices, dtype=np.float64)
    F = np.ascontiguousarray(faces, dtype=np.int64)
    if via_file is None:
        via_file = len(V) > MAX_IN_MEMORY_VERTICES
    if via_file:
        with tempfile.TemporaryDirectory(prefix="autoseg_sim_body_") as d:
            path = os.path.join(d, "body.obj")
            _write_obj(path, V, F)
            shape = p.createCollisionShape(p.GEOM_MESH, fileName=path, flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                           physicsClientId=client)
    else:
        shape = p.createCollisionShape(p.GEOM_MESH, vertices=V.tolist(), indices=F.reshape(-1).tolist(),
                                       flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=client)
    if shape < 0:
        raise RuntimeError("PyBullet could not create the body's collision mesh")
    return p.createMultiBody(baseMass=0, baseCollisionShapeIndex=shape, physicsClientId=client)


class CollisionChecker:
    """Contacts of the robots in a client with obstacles, themselves and each other.

    Parameters
    ----------
    client : PyBullet client id
    robots : mapping robot name -> (body id, link names by link index, -1 = base)
    obstacles : mapping obstacle name -> body id (e.g. ``{"body": car}``)
    margin_m : report contacts with distance below this (0 = penetration only)
    """

    def __init__(self, client: int, robots: dict, obstacles: dict, margin_m: float = 0.0):
        self.client = client
        self.margin_m = float(margin_m)
        self._robot_of_body = {int(b): name for name, (b, _) in robots.items()}
        self._body_of_robot = {name: int(b) for name, (b, _) in robots.items()}
        self._links = {int(b): links for _, (b, links) in robots.items()}
        self._obstacle_of_body = {int(b): name for name, b in obstacles.items()}
        # contacts are kept by the narrow phase up to the breaking threshold (0.02 m by default)
        #: distances are seen up to this (m): a clearance at least this large is reported as this
        self.checked_distance_m = max(0.02, self.margin_m + 0.01)
        p.setPhysicsEngineParameter(contactBreakingThreshold=self.checked_distance_m, physicsClientId=client)
        #: robot name -> its smallest distance to an obstacle or the other robot at the last
        #: ``contacts()`` call, at most ``checked_distance_m``
        self.last_clearance_by_robot = {name: self.checked_distance_m for name in self._robot_of_body.values()}

    def _link_name(self, body: int, link: int) -> str:
        links = self._links.get(body)
        if links is None:
            return ""
        return links.get(link, str(link))

    def robots_touch(self, robot_a: str, robot_b: str) -> bool:
        """Whether two robots come within the margin of each other at the current joint states.

        Asks PyBullet for the closest points of the two robot bodies alone
        (``getClosestPoints``, no ``performCollisionDetection``), so the car body, whose
        concave mesh costs most of a full query (1.3 ms a query near a 140k-face car, measured
        2026-12-25), is not looked at.  The same pairs within the same margin as the ``"robot"``
        contacts of ``contacts()``.
        """
        return self.robots_distance(robot_a, robot_b, self.margin_m) < self.margin_m

    def robots_distance(self, robot_a: str, robot_b: str, up_to_m: float) -> float:
        """Smallest distance between the collision geometry of two robots at the current joint
        states, or ``inf`` where none is closer than ``up_to_m`` (PyBullet ``getClosestPoints`` of the
        two bodies alone, as ``robots_touch``; they touch when it is under ``margin_m``)."""
        pts = p.getClosestPoints(self._body_of_robot[robot_a], self._body_of_robot[robot_b], float(up_to_m),
                                 physicsClientId=self.client)
        return min((c[8] for c in pts), default=float("inf"))

    def contacts(self) -> list[Contact]:
        """Contacts at the current joint states (robot-robot pairs reported once)."""
        p.performCollisionDetection(physicsClientId=self.client)
        out = []
        seen_pairs = set()
        by_robot = {name: self.checked_distance_m for name in self._robot_of_body.values()}
        for c in p.getContactPoints(physicsClientId=self.client):
            a, b, la, lb, pos, pos_b, dist = c[1], c[2], c[3], c[4], c[5], c[6], c[8]
            ra, rb = self._robot_of_body.get(a), self._robot_of_body.get(b)
            if ra is None and rb is None:
                continue
            if a != b:  # a robot against the body, an obstacle or the other robot
                for r in (ra, rb):
                    if r is not None:
                        by_robot[r] = min(by_robot[r], float(dist))
            if dist >= self.margin_m:
                continue
            if ra is None:  # put the robot first
                a, b, la, lb, ra, rb = b, a, lb, la, rb, ra
                pos, pos_b = pos_b, pos
            if rb is None:
                kind, other, other_link = "body", self._obstacle_of_body.get(b, str(b)), ""
            elif a == b:
                kind, other, other_link = "self", ra, self._link_name(b, lb)
            else:
                key = tuple(sorted([(a, la), (b, lb)]))
                if key in seen_pairs:
                    continue
                seen_pairs.add(key)
                kind, other, other_link = "robot", rb, self._link_name(b, lb)
            out.append(Contact(kind, ra, self._link_name(a, la), other, other_link,
                               (float(pos[0]), float(pos[1]), float(pos[2])), float(dist),
                               (float(pos_b[0]), float(pos_b[1]), float(pos_b[2]))))
        self.last_clearance_by_robot = by_robot
        return out
