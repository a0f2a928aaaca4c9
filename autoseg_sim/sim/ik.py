"""Inverse kinematics of one robot with PyBullet, limits enforced and checked by FK.

PyBullet's ``calculateInverseKinematics`` (damped least squares) ignores joint
limits and never reports failure (PyBullet 3.2; seen on every test arm here).  ``IKSolver.solve`` therefore:

1. calls it from the seed (set as the joint state) with ``max_iterations`` and
   ``residual_threshold``;
2. brings each revolute joint into its limits by whole turns (the one nearest
   the seed) and clips what is still outside;
3. checks the reached ``tcp`` frame by forward kinematics
   (``getLinkState(..., computeForwardKinematics=True)[4:6]``) and, while the
   waypoint is not within tolerance and the error still falls (by 10 % a
   round), repeats from the last solution (at most ``refinements`` extra rounds); a
   solution still outside the tolerance but near the target (``REFINE_FROM_M``) is finished
   by a few Levenberg-Marquardt rounds on the position and the spray axis (``_refine``, free roll);
4. with ``retries``, an unreached waypoint is tried again from the rolled
   targets (+90, 180, -90 degrees about the spray axis, when the roll is free)
   and from the home pose with the rail under the target; the best solution wins.

Carriage under the target
-------------------------
The rail makes the robot redundant (7 joints for a 5- or 6-constraint task),
and damped least squares lets the redundancy drift: over a long path the
carriage wanders and the arm ends up in odd, near-singular poses.  When the
solver is given the rail-less twin of the robot (``arm_body``: the same URDF
with the rail joint fixed, placed by its base), each waypoint is first solved
with the carriage moved along the rail by as much as the bell moves along it
from the seed (clipped to the travel; from the home seed, which stands under
its target, that puts the carriage under the bell) and only the six arm
joints free; only if that fails does the rail join the IK.  This is how
painters on rails are usually programmed: the rail follows the TCP along the
car.

Free spray roll
---------------
A rotary bell is axisymmetric, so only the spray axis (tool z) matters: 5 of
the 6 pose constraints.  With ``free_roll`` (the default) each IK target keeps
the planned position and spray axis and takes the roll about that axis from
the current solution (the current tool x projected onto the plane normal to
the planned spray axis): the wrist does not spin to follow a roll that does not
matter, which helps reach.  The orientation error is then the angle between the
reached and the planned spray axis.  Without ``free_roll`` the full planned
orientation is the target and the error is the full rotation angle.

When the last joint turns about the spray axis through the bell cup (the
packaged painter's joint_6: the bell sits on its axis), that joint *is* the
free roll: it moves neither the bell cup nor the spray axis.  With
``free_roll`` every solution then keeps it at the seed's value, so it never
spins along a pass nor wraps by a whole turn at its limit (a joint jump that
the time scaling would have to slow the pass for); ``roll_joint`` is its
index (None when the robot has no such joint).

The solver needs a PyBullet client with the robot loaded: ``booth.Booth`` makes one.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from .robot_model import RobotModel


@dataclass(frozen=True)
class IKSolution:
    """``q (dof,)`` within limits, ``world_from_tool (4, 4)`` reached by FK, errors, reached flag."""

    q: np.ndarray
    world_from_tool: np.ndarray
    position_error_m: float
    angle_error_deg: float
    reached: bool


def _quat_from_matrix(R: np.ndarray) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix (Shepperd's method)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x, y, z = 0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2]) * 2
        w, x, y, z = (R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2]) * 2
        w, x, y, z = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1]) * 2
        w, x, y, z = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s
    return [x, y, z, w]


def _any_perpendicular(z: np.ndarray) -> np.ndarray:
    a = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = a - (a @ z) * z
    return x / np.linalg.norm(x)


def frame_with_axis(z: np.ndarray, x_hint: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose z column is ``z`` and whose x column is ``x_hint`` made normal to it."""
    z = np.asarray(z, float) / np.linalg.norm(z)
    x = np.asarray(x_hint, float) - (np.asarray(x_hint, float) @ z) * z
    nx = np.linalg.norm(x)
    x = _any_perpendicular(z) if nx < 1e-9 else x / nx
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.stack([x, y, z], axis=1)


def rotation_angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Angle of the rotation from ``Ra`` to ``Rb`` (3x3), degrees."""
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return math.degrees(math.acos(min(1.0, max(-1.0, c))))


class IKSolver:
    """Seeded IK with limits for one robot body in a PyBullet client.

    Parameters
    ----------
    client : PyBullet physics client id (``p.DIRECT``)
    body : body id of the robot
    model : its ``RobotModel`` (limits used for clipping)
    joint_indices : (dof,) PyBullet joint index of each model joint
    tcp_index : PyBullet link index of the ``tcp`` link
    rail_axis_world, rail_origin_world : the rail's direction and the carriage's zero, world
    arm_body, arm_joint_indices, arm_tcp_index : the rail-less twin (see "Carriage under the
        target"); None solves every waypoint with the rail free
    rail_orientation_world : (x, y, z, w) orientation of the rail frame (placing the twin)
    max_iterations, residual_threshold : per ``calculateInverseKinematics`` call
    refinements : extra calls while the waypoint is not within tolerance
    free_roll : the roll about the spray axis is free (see module docstring)
    retries : try rolled targets and the home seed when a waypoint is not reached
    position_tolerance_m, angle_tolerance_deg : reach tolerance
    """

    def __init__(self, client: int, body: int, model: RobotModel, joint_indices, tcp_index: int,
                 max_iterations: int = 100, residual_threshold: float = 1e-5, refinements: int = 3,
                 free_roll: bool = True, retries: bool = True, position_tolerance_m: float = 1e-3,
                 angle_tolerance_deg: float = 1.0, rail_axis_world: np.ndarray | None = None,
                 rail_origin_world: np.ndarray | None = None, arm_body: int | None = None,
                 arm_joint_indices=None, arm_tcp_index: int | None = None,
                 rail_orientation_world=(0.0, 0.0, 0.0, 1.0)):
        self.client = client
        self.body = body
        self.model = model
        self.joint_indices = [int(j) for j in joint_indices]
        self.tcp_index = int(tcp_index)
        self.max_iterations = int(max_iterations)
        self.residual_threshold = float(residual_threshold)
        self.refinements = int(refinements)
        self.free_roll = bool(free_roll)
        self.retries = bool(retries)
        self.position_tolerance_m = float(position_tolerance_m)
        self.angle_tolerance_deg = float(angle_tolerance_deg)
        self.rail_axis_world = None if rail_axis_world is None else np.asarray(rail_axis_world, float)
        self.rail_origin_world = None if rail_origin_world is None else np.asarray(rail_origin_world, float)
        # the rail-less twin used to solve with the carriage locked (None: always free)
        self.arm_body = arm_body
        self.arm_joint_indices = None if arm_joint_indices is None else [int(j) for j in arm_joint_indices]
        self.arm_tcp_index = None if arm_tcp_index is None else int(arm_tcp_index)
        prism = np.flatnonzero(np.asarray(model.prismatic, bool))
        self._rail = int(prism[0]) if len(prism) == 1 else None
        if self._rail is None or self.rail_axis_world is None or self.rail_origin_world is None:
            self.arm_body = None
        self._rail_quat = [float(v) for v in rail_orientation_world]
        self._lower = np.asarray(model.lower, float)
        self._upper = np.asarray(model.upper, float)
        self._revolute = ~np.asarray(model.prismatic, bool)
        self._q = None  # joint state currently set in the client
        self.roll_joint = self._find_roll_joint() if self.free_roll else None

    def _find_roll_joint(self) -> int | None:
        """Index of the last joint if turning it moves neither the bell cup nor the spray axis."""
        k = len(self.joint_indices) - 1
        if k < 0 or not self._revolute[k]:
            return None
        q0 = np.clip(self.model.home(), self._lower, self._upper)
        ok = True
        for dq in (0.7, -1.3):
            q1 = q0.copy()
            q1[k] = float(np.clip(q0[k] + dq, self._lower[k], self._upper[k]))
            T0, T1 = self.fk(q0), self.fk(q1)
            ok &= bool(np.linalg.norm(T1[:3, 3] - T0[:3, 3]) < 1e-9 and T1[:3, 2] @ T0[:3, 2] > 1 - 1e-12)
        self.set_q(q0)
        return k if ok else None

    # ----------------------------------------------------------------- state
    def set_q(self, q) -> None:
        """Set the robot's joints to ``q`` (dof,) in the client."""
        q = np.asarray(q, float)
        p.resetJointStatesMultiDof(self.body, self.joint_indices, [[float(v)] for v in q],
                                   physicsClientId=self.client)
        self._q = q

    def fk(self, q=None) -> np.ndarray:
        """(4, 4) ``world_from_tool`` of the tcp link at ``q`` (default: the current state)."""
        if q is not None:
            self.set_q(q)
        s = p.getLinkState(self.body, self.tcp_index, computeForwardKinematics=True, physicsClientId=self.client)
        T = np.eye(4)
        T[:3, 3] = s[4]
        T[:3, :3] = np.array(p.getMatrixFromQuaternion(s[5]), float).reshape(3, 3)
        return T

    def home_for(self, position: np.ndarray) -> np.ndarray:
        """Home pose with the carriage under ``position`` (projected onto the rail axis)."""
        return self.model.home(self.rail_coordinate(position))

    def enforce_limits(self, q, seed) -> np.ndarray:
        """Bring ``q`` into the joint limits: whole turns nearest ``seed`` for revolute joints, then clip."""
        q = np.array(q, float)
        seed = np.asarray(seed, float)
        two_pi = 2 * math.pi
        rev = self._revolute
        k = np.round((seed[rev] - q[rev]) / two_pi)
        cand = q[rev] + two_pi * k  # the turn nearest the seed ...
        lo, hi = self._lower[rev], self._upper[rev]
        cand = np.where(cand > hi, cand - two_pi, cand)  # ... or the next one inside the limits
        cand = np.where(cand < lo, cand + two_pi, cand)
        inside = (cand >= lo) & (cand <= hi)
        q[rev] = np.where(inside, cand, q[rev])
        return np.clip(q, self._lower, self._upper)

    # ----------------------------------------------------------------- errors
    def errors(self, T_reached: np.ndarray, T_target: np.ndarray) -> tuple[float, float]:
        """(position error m, orientation error deg) of a reached tool pose."""
        pe = float(np.linalg.norm(T_reached[:3, 3] - T_target[:3, 3]))
        if self.free_roll:
            c = float(T_reached[:3, 2] @ T_target[:3, 2])
            ae = math.degrees(math.acos(min(1.0, max(-1.0, c))))
        else:
            ae = rotation_angle_deg(T_reached[:3, :3], T_target[:3, :3])
        return pe, ae

    def _within(self, pe: float, ae: float) -> bool:
        return pe <= self.position_tolerance_m and ae <= self.angle_tolerance_deg

    # ----------------------------------------------------------------- solve
    def _attempt(self, T_target: np.ndarray, seed: np.ndarray, roll: float, rail_locked: bool,
                 rail_at: float | None = None) -> IKSolution:
        """IK rounds from ``seed``; with ``rail_locked`` the carriage stands under the target
        and only the arm joints move (IK on the rail-less twin body); ``rail_at`` (m, with
        ``rail_locked``) puts the carriage there instead."""
        pos = [float(v) for v in T_target[:3, 3]]
        z = T_target[:3, 2]
        q = np.asarray(seed, float).copy()
        if rail_locked:  # the carriage follows the bell along the rail, keeping its offset
            moved = (T_target[:3, 3] - self.fk(q)[:3, 3]) @ self.rail_axis_world
            at = q[self._rail] + moved if rail_at is None else rail_at
            q[self._rail] = float(np.clip(at, self._lower[self._rail], self._upper[self._rail]))
            base = self.rail_origin_world + q[self._rail] * self.rail_axis_world
            p.resetBasePositionAndOrientation(self.arm_body, base.tolist(), self._rail_quat,
                                              physicsClientId=self.client)
        T = self.fk(q)
        best = None
        for _ in range(self.refinements + 1):
            if self.free_roll:
                R = frame_with_axis(z, T[:3, 0])
                if roll:
                    c, s = math.cos(roll), math.sin(roll)
                    R = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                    roll = 0.0  # later rounds follow the solution
            else:
                R = T_target[:3, :3]
            # the joint state is the seed: PyBullet's ``currentPositions`` argument gives
            # wrong solutions with maxNumIterations > 1 (measured)
            if rail_locked:
                arm_q = np.delete(q, self._rail)
                p.resetJointStatesMultiDof(self.arm_body, self.arm_joint_indices, [[float(v)] for v in arm_q],
                                           physicsClientId=self.client)
                sol = p.calculateInverseKinematics(
                    self.arm_body, self.arm_tcp_index, pos, _quat_from_matrix(R),
                    maxNumIterations=self.max_iterations, residualThreshold=self.residual_threshold,
                    physicsClientId=self.client)
                new = np.insert(np.asarray(sol, float)[: len(arm_q)], self._rail, q[self._rail])
            else:
                sol = p.calculateInverseKinematics(
                    self.body, self.tcp_index, pos, _quat_from_matrix(R),
                    maxNumIterations=self.max_iterations, residualThreshold=self.residual_threshold,
                    physicsClientId=self.client)
                new = np.asarray(sol, float)[: len(self.joint_indices)]
            q = self.enforce_limits(new, q)
            T = self.fk(q)
            pe, ae = self.errors(T, T_target)
            cand = IKSolution(q, T, pe, ae, self._within(pe, ae))
            improved = best is None or _score(cand) < 0.9 * _score(best)
            if best is None or _better(cand, best):
                best = cand
            if cand.reached or not improved:
                break  # refining only helps while the error still falls (by 10 % a round)
        if not best.reached and rail_locked and self.free_roll and best.position_error_m <= REFINE_FROM_M \
                and best.angle_error_deg <= REFINE_FROM_DEG:
            best = self._refine(T_target, best, rail_free=not rail_locked)
        return best

    def _refine(self, T_target: np.ndarray, sol: IKSolution, rail_free: bool) -> IKSolution:
        """Levenberg-Marquardt rounds on the 5 constraints of a free-roll pose (bell cup position,
        spray axis) from a damped-least-squares solution near the target (module doc, step 3): the
        arm joints, and the rail when ``rail_free``, not the roll joint.  Jacobian by forward
        differences of FK.  A round that lowers the error is kept and the damping falls; one that
        does not is dropped and the damping rises (near the straight-wrist singularity an undamped
        step overshoots).  Returns the best solution seen."""
        cols = [j for j in range(len(self.joint_indices))
                if j != self.roll_joint and (rail_free or j != self._rail)]
        pt, zt = T_target[:3, 3], T_target[:3, 2]
        best = sol
        q = np.array(sol.q, float)
        T = sol.world_from_tool
        lam = _REFINE_DAMPING
        J = None
        for _ in range(REFINE_ROUNDS):
            e = np.r_[pt - T[:3, 3], np.cross(T[:3, 2], zt)]  # position, then the axis's rotation
            if J is None:
                J = np.empty((6, len(cols)))
                for c, j in enumerate(cols):
                    q2 = q.copy()
                    q2[j] += _FD_STEP
                    T2 = self.fk(q2)
                    J[:3, c] = (T2[:3, 3] - T[:3, 3]) / _FD_STEP
                    J[3:, c] = np.cross(T[:3, 2], T2[:3, 2]) / _FD_STEP
            dq = J.T @ np.linalg.solve(J @ J.T + lam ** 2 * np.eye(6), e)
            big = float(np.max(np.abs(dq)))
            if big > _REFINE_MAX_STEP:  # a trust region: near the singularity the wrist would spin
                dq *= _REFINE_MAX_STEP / big
            q_new = q.copy()
            q_new[cols] += dq
            q_new = self.enforce_limits(q_new, q)
            if np.max(np.abs(q_new - sol.q)) > REFINE_MAX_CHANGE:
                break  # not a finishing touch any more: the wrist would swing round a singularity
            T_new = self.fk(q_new)
            pe, ae = self.errors(T_new, T_target)
            cand = IKSolution(q_new, T_new, pe, ae, self._within(pe, ae))
            if not _score(cand) < _score(best):
                lam *= 10.0  # same Jacobian, shorter step
                continue
            best, q, T, J = cand, q_new, T_new, None
            lam = max(lam / 3.0, _REFINE_DAMPING)
            if pe <= 0.1 * self.position_tolerance_m and ae <= 0.1 * self.angle_tolerance_deg:
                break
        self.set_q(best.q)
        return best

    def solve(self, world_from_tool: np.ndarray, seed, retry: bool = True) -> IKSolution:
        """Joint positions that put the bell cup at ``world_from_tool`` (4x4), seeded by ``seed`` (dof,).

        ``retry=False`` skips the retries for this call (used inside a stretch of
        unreachable waypoints, where they are made only every few waypoints).  The roll
        joint (module doc) keeps the seed's value.
        """
        return self._keep_roll(self._solve(world_from_tool, seed, retry), seed, np.asarray(world_from_tool, float))

    def solve_rolled(self, world_from_tool: np.ndarray, seed, roll: float) -> IKSolution:
        """``solve`` without retries, the target turned by ``roll`` (rad) about the spray axis first
        (carriage under the target, then free): another arm and wrist posture for the same spray
        pose (needs ``free_roll``; the roll joint keeps the seed's value)."""
        T_target = np.asarray(world_from_tool, float)
        seed = np.asarray(seed, float)
        best = self._attempt(T_target, seed, roll, self.arm_body is not None)
        if not best.reached and self.arm_body is not None:
            cand = self._attempt(T_target, seed, roll, False)
            if _better(cand, best):
                best = cand
        return self._keep_roll(best, seed, T_target)

    def solve_at_rail(self, world_from_tool: np.ndarray, seed, rail_m: float) -> IKSolution:
        """``solve`` with the carriage at ``rail_m`` (m along the rail, clipped to its travel) and only the
        arm joints free, no retries: the rail as a chosen, not a solved, joint (needs the rail-less
        twin, ``arm_body``; without it, plain ``solve`` without retries).  The roll joint keeps the
        seed's value."""
        T_target = np.asarray(world_from_tool, float)
        seed = np.asarray(seed, float)
        if self.arm_body is None:
            return self.solve(T_target, seed, retry=False)
        return self._keep_roll(self._attempt(T_target, seed, 0.0, True, rail_at=float(rail_m)), seed, T_target)

    def rail_coordinate(self, position: np.ndarray) -> float:
        """Where ``position`` (3,) world metres lies along the rail (m from the rail's origin; 0 without a rail)."""
        if self.rail_axis_world is None or self.rail_origin_world is None:
            return 0.0
        return float((np.asarray(position, float) - self.rail_origin_world) @ self.rail_axis_world)

    def _keep_roll(self, sol: IKSolution, seed, T_target) -> IKSolution:
        """``sol`` with the roll joint (module doc) back at the seed's value."""
        k = self.roll_joint
        if k is None or sol.q[k] == seed[k]:
            return sol
        q = sol.q.copy()
        q[k] = float(np.clip(np.asarray(seed, float)[k], self._lower[k], self._upper[k]))
        T = self.fk(q)
        pe, ae = self.errors(T, T_target)
        return IKSolution(q, T, pe, ae, self._within(pe, ae))

    def _solve(self, world_from_tool: np.ndarray, seed, retry: bool = True) -> IKSolution:
        T_target = np.asarray(world_from_tool, float)
        seed = np.asarray(seed, float)
        lock = self.arm_body is not None
        best = self._attempt(T_target, seed, 0.0, lock)
        if best.reached:
            return best
        if lock:  # the carriage may help: let the rail move too
            cand = self._attempt(T_target, seed, 0.0, False)
            if _better(cand, best):
                best = cand
        if best.reached or not (self.retries and retry):
            return best
        tries = []
        if self.free_roll:
            tries += [(seed, math.pi / 2), (seed, math.pi), (seed, -math.pi / 2)]
        tries += [(self.home_for(T_target[:3, 3]), 0.0)]
        for s, roll in tries:
            for locked in ((True, False) if lock else (False,)):
                cand = self._attempt(T_target, s, roll, locked)
                if _better(cand, best):
                    best = cand
                if best.reached:
                    return best
        return best


#: A damped-least-squares solution this close to its target (m, deg) is finished by ``_refine``.
#: PyBullet's solver, 100 iterations from the previous waypoint, often stops 1.0 to 1.7 mm from a
#: reachable target with the carriage locked (measured on ``focus``, 2026-12-25); the solver then
#: freed the rail, which reached the waypoint with the carriage stepped by up to 0.5 m.
REFINE_FROM_M = 0.03
REFINE_FROM_DEG = 10.0
#: At most this many Levenberg-Marquardt rounds (each one FK call, and dof more for a new Jacobian).
REFINE_ROUNDS = 10
_FD_STEP = 1e-6
_REFINE_DAMPING = 1e-3
#: Largest change of any joint by the whole refinement (rad, or m for the rail): a near miss needs
#: hundredths of a radian; more means the wrist near its straight singularity, where finishing the
#: pose would spin it (a joint step the time scaling has to slow the pass for).
REFINE_MAX_CHANGE = 0.1
#: Largest joint step of one refinement round (rad, or m for the rail).
_REFINE_MAX_STEP = 0.05


def _score(a: IKSolution) -> float:
    """Error of a solution as one number: millimetres plus degrees."""
    return a.position_error_m * 1e3 + a.angle_error_deg


def _better(a: IKSolution, b: IKSolution) -> bool:
    """``a`` is better than ``b``: reached beats unreached, then smaller scaled error."""
    if a.reached != b.reached:
        return a.reached
    return _score(a) < _score(b)
