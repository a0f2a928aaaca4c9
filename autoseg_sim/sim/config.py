"""The ``[robot]`` table of a scene: booth layout, IK, reach tolerances, limits, collisions.

``RobotConfig`` is a frozen ``ConfigTable`` (unknown keys, wrong types and
out-of-range values raise ``InputError``).

Booth frame
-----------
With ``layout = "auto"`` (the default) the booth keys below are worked out from
the body's bounding box (``booth.resolve_layout``); ``"fixed"`` keeps them as given.
The car runs along world x; "left" is +y (ISO 8855 vehicle axes: x forward, y
left, z up).  With ``center_on_surface`` (default) the booth is centred on the
car body's bounding box: the rails run along x through the box centre, at
``y = cy +- lateral_offset_m``, with the top of each rail ``rail_height_m``
above the body's lowest point.  Without it the booth origin is the world origin
(rails at ``y = +-lateral_offset_m``, rail top at ``z = rail_height_m``, rail
centre at ``x = rail_center_x_m``).  Each robot faces the car.

Example
-------
>>> cfg = RobotConfig.from_mapping({"layout": "fixed", "lateral_offset_m": 2.0, "sides": "left"})
>>> cfg.lateral_offset_m, cfg.robot_names, cfg.collision_margin_m
(2.0, ('left',), 0.02)
>>> RobotConfig.from_mapping({"angle_tolerance_deg": 0})
Traceback (most recent call last):
...
autoseg_sim.errors.InputError: config [robot] angle_tolerance_deg = 0: out of range; allowed: a number in (0, 180) deg
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..config import ConfigTable
from ..errors import InputError


@dataclass(frozen=True)
class RobotConfig(ConfigTable):
    """The ``[robot]`` table: the booth, the robots' IK, limits, reach tolerances and collision checks."""

    section = "robot"

    urdf: str = field(default="", metadata={
        "doc": "URDF of the painting robot; empty = the packaged painter7.urdf"})
    sides: str = field(default="both", metadata={
        "choices": ("both", "left", "right"), "doc": "which robots the booth has: one on each side of the car, "
                                                     "or only one"})
    layout: str = field(default="auto", metadata={
        "choices": ("auto", "fixed"),
        "doc": "booth from the body's extents (auto: rails along the body 1.5 m from its sides, its length "
               "plus 0.85 m at each end long, on the floor 0.2 m below its lowest point; sim.booth.resolve_layout) "
               "or from the keys lateral_offset_m, rail_length_m, rail_height_m, center_on_surface and "
               "rail_center_x_m (fixed)"})
    lateral_offset_m: float = field(default=2.4, metadata={
        "gt": 0.0, "max": 50.0, "unit": "m", "doc": "distance of each rail from the car's centre line (2.4 m: the arm reaches "
                                       "from the rocker panel to the roof's centre line of a 1.8 m wide, 1.45 m "
                                       "high body)"})
    rail_length_m: float = field(default=6.0, metadata={
        "gt": 0.0, "max": 100.0, "unit": "m", "doc": "rail length = carriage travel (the carriage moves +- half of it)"})
    rail_height_m: float = field(default=0.0, metadata={
        "min": -10.0, "max": 10.0, "unit": "m", "doc": "height of the rail top above the body's lowest point (or above z = 0)"})
    center_on_surface: bool = field(default=True, metadata={
        "doc": "centre the booth on the body's bounding box (else on the world origin)"})
    rail_center_x_m: float = field(default=0.0, metadata={
        "min": -100.0, "max": 100.0, "unit": "m", "doc": "rail centre along x when center_on_surface is false"})
    velocity_scale: float = field(default=1.0, metadata={
        "gt": 0.0, "max": 1.0, "doc": "fraction of the URDF joint velocity limits the controller may use"})
    acceleration_limits: tuple[float, ...] = field(default=(), metadata={
        "gt": 0.0, "max": 1000.0, "doc": "joint acceleration limits: rail in m/s^2, then joints 1-6 in rad/s^2; empty = the "
                          "robot model's documented defaults"})
    rest_at_ends: bool = field(default=True, metadata={
        "doc": "the robot starts and ends at rest (time scaling accelerates from and brakes to zero)"})
    ik_max_iterations: int = field(default=100, metadata={
        "min": 1, "max": 100000, "doc": "iterations of one PyBullet IK call"})
    ik_residual_threshold: float = field(default=1e-5, metadata={
        "gt": 0.0, "max": 1.0, "doc": "residual at which one PyBullet IK call stops"})
    ik_refinements: int = field(default=3, metadata={
        "min": 0, "max": 50, "doc": "extra IK calls from the last solution while a waypoint is not within "
                                    "tolerance (PyBullet's IK ignores limits and never reports failure)"})
    free_spray_roll: bool = field(default=True, metadata={
        "doc": "the rotation about the spray axis is free (the bell is axially symmetric)"})
    ik_retries: bool = field(default=True, metadata={
        "doc": "retry an unreached waypoint from the home pose and from rolled targets"})
    position_tolerance_m: float = field(default=1e-3, metadata={
        "gt": 0.0, "max": 1.0, "unit": "m", "doc": "reach tolerance of the bell cup position"})
    angle_tolerance_deg: float = field(default=1.0, metadata={
        "gt": 0.0, "lt": 180.0, "unit": "deg", "doc": "reach tolerance of the spray axis direction"})
    interpolation_check: bool = field(default=True, metadata={
        "doc": "check the joint-interpolated motion between spraying waypoints and insert IK waypoints where "
               "it leaves the tolerance"})
    max_subdivisions: int = field(default=4, metadata={
        "min": 0, "max": 12, "doc": "at most this many halvings of a segment by the interpolation check"})
    check_collisions: bool = field(default=True, metadata={
        "doc": "check robot links against the body, themselves and the other robot"})
    collision_margin_m: float = field(default=0.02, metadata={
        "min": 0.0, "max": 0.5, "unit": "m", "doc": "a contact is reported when a distance is below this, so that "
                                                    "'no collision' means at least this much air (0: penetration "
                                                    "only)"})
    collision_step: float = field(default=0.05, metadata={
        "gt": 0.0, "max": 10.0, "doc": "largest joint step between collision samples along a motion (rad, or m "
                                       "for the rail)"})
    choose_rail_per_pass: bool = field(default=True, metadata={
        "doc": "the carriage of a sprayed pass that needs a slow-down at its planned speed goes on the smooth "
               "rail profile, among a few, that needs the least: the solved offset from the bell (smoothed "
               "where it steps, as where the IK freed the carriage) and that shifted by 0.15 and 0.3 m either "
               "way (which bends a nearly straight wrist); kept only where every waypoint is reached without "
               "a joint jump or a new contact"})
    route_joint_moves: bool = field(default=True, metadata={
        "doc": "a joint move between two blocks of a robot (a cell of the other robot in between) that would "
               "touch the body or the robot itself goes round through via poses: the bell backed off along its "
               "spray axis at both ends, or the arm parked at both ends' rail positions (sim.joint_moves); "
               "needs check_collisions"})
    via_backoff_m: float = field(default=0.3, metadata={
        "gt": 0.0, "max": 2.0, "unit": "m",
        "doc": "how far a via pose of a routed joint move backs the bell off along its spray axis"})
    schedule_robots: bool = field(default=True, metadata={
        "doc": "schedule the two robots' timelines apart: where they would come within collision_margin_m of "
               "each other, one of them waits with its spray off (sim.schedule) before the collision report; "
               "needs check_collisions"})
    split_cells: bool = field(default=True, metadata={
        "doc": "a cell that neither robot reaches whole may be split between the two, where the other robot "
               "reaches spraying waypoints the first does not"})
    split_at_midplane: bool = field(default=True, metadata={
        "doc": "two robots paint a cell that lies across the booth (each has at least midplane_min_share of its "
               "sprayed waypoints on its side of the plane halfway between the rails) in halves, each its "
               "near side, instead of one robot reaching across the body (sim.midplane_split); where that "
               "replay is not free of collisions, the replay with every cell given whole is made too and the "
               "one with fewer colliding samples kept (score.json robot.midplane says which)"})
    midplane_band_m: float = field(default=0.05, metadata={
        "min": 0.0, "max": 1.0, "unit": "m",
        "doc": "dead band about the midplane: a waypoint less than this past it stays with the robot before it, "
               "so a pass running along the plane is not handed back and forth"})
    midplane_min_share: float = field(default=0.15, metadata={
        "gt": 0.0, "max": 0.5, "doc": "a cell is painted in halves when each robot has at least this share of "
                                     "its sprayed waypoints on its side"})
    midplane_balance_m: float = field(default=0.3, metadata={
        "min": 0.0, "max": 2.0, "unit": "m",
        "doc": "the plane the cells in halves are split at may move up to this far from halfway between the "
               "rails, so that the two robots' planned times (the cells each paints whole, by the nearer rail, "
               "and its halves) come out even (0: halfway); score.json robot.midplane gives the shift"})
    max_reported: int = field(default=50, metadata={
        "min": 0, "max": 100000, "doc": "how many unreachable waypoints and collision events the report lists"})

    hold_pass_speed: bool = field(default=True, metadata={
        "doc": "time scaling keeps every pass at its planned speed profile and puts the slowing into turns and "
               "air moves; a pass the robot cannot hold runs uniformly slower with its flow scaled by the same "
               "factor (false: every segment is slowed where the limits need it, the film thickens there)"})
    free_move_speedup: float = field(default=1.0, metadata={
        "min": 1.0, "max": 10.0,
        "doc": "with hold_pass_speed, the moves with the spray off (overshoots, turns, air moves) run up to this "
               "many times faster than planned where the joint limits allow (1: never faster than planned); the "
               "passes keep their planned speed profile"})
    bell_flow_min_cm3_min: float = field(default=100.0, metadata={
        "gt": 0.0, "max": 10000.0, "unit": "cm^3/min",
        "doc": "lowest flow the bell paints with (a slowed pass is not scaled below it); 100 cm^3/min is the "
               "lowest clearcoat flow of the rotary-bell measurements of Ray and Henshaw, J. Coat. Technol. "
               "Res. 15(1) 41-49, 2018"})
    bell_flow_max_cm3_min: float = field(default=1000.0, metadata={
        "gt": 0.0, "max": 10000.0, "unit": "cm^3/min",
        "doc": "highest flow of the bell (ASSUMPTION: 1000 cm^3/min for a high-flow bell; the replay only "
               "lowers the flow of slowed passes, so this bounds nothing it does today)"})

    def check(self) -> None:
        if self.bell_flow_min_cm3_min >= self.bell_flow_max_cm3_min:
            raise InputError(f"config [robot] bell_flow_min_cm3_min = {self.bell_flow_min_cm3_min}: must be below "
                             f"bell_flow_max_cm3_min = {self.bell_flow_max_cm3_min}")
        if self.acceleration_limits and len(self.acceleration_limits) != 7:
            raise InputError(f"config [robot] acceleration_limits = {list(self.acceleration_limits)!r}: must have "
                             "7 entries (rail, joints 1-6) or be empty")

    @property
    def robot_names(self) -> tuple[str, ...]:
        return ("left", "right") if self.sides == "both" else (self.sides,)


#: The brief's name for the booth part of the config: one table holds both.
BoothConfig = RobotConfig
