"""Paint simulation of a planned trajectory: robot replay (optional), film build and score.

``simulate_paint`` takes a surface, the planned ``Trajectory`` and the stage
configurations and returns plain data: the trajectory that was deposited
(the robots' reached poses and scaled timing, or the plan itself with
``robot=None``), the film with its keyframe snapshots, the score (the keys of
``score.json``) and the robot replay.  It writes nothing; the commands do.

With robots, the two robots of the booth work in parallel: the cycle time
is the longer robot's time (``replay.report["cycle_time_s"]``), while the
deposited trajectory runs the robots one after the other on one timeline
(its duration is the sum), so the film keyframes follow the painting order.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .errors import InputError
from .geometry.surface import Surface
from .trajectory import Trajectory

#: Keys of the ``robot`` section of score.json taken from the replay report.
ROBOT_SCORE_KEYS = (
    "robots", "waypoints", "executed", "reached", "unreachable", "unreachable_spray", "reachable_fraction",
    "unreachable_cells", "max_position_error_mm", "p95_position_error_mm", "max_angle_error_deg",
    "collisions", "collision_kinds", "time_scaling", "planned_duration_s", "cycle_time_s", "assignment",
    "split_cells", "per_robot", "unreachable_where", "collision_events", "tolerance",
    "collisions_body", "collisions_robot", "collisions_self", "collision_time_s", "collision_time_body_s",
    "collision_time_robot_s", "collision_margin_m", "min_joint_limit_margin_rad",
    "rail_travel_m", "speed_held_fraction", "sprayed_slow_fraction", "flow_scaled_fraction", "flow_scaled_passes",
    "flow_limited_passes", "overdose_cut_length_m", "flow_scaled_where", "planned_spray_time_s", "sprayed_time_s",
    "joint_jumps",
    "min_clearance_m", "clearance_checked_m", "schedule_waits", "schedule_wait_s", "schedule_residual",
    "schedule_waits_where", "schedule_exhausted", "schedule_dropped", "midplane", "spray_breaks", "joint_moves",
)


@dataclass(frozen=True)
class PaintSimulation:
    """What ``simulate_paint`` returns.

    trajectory : the trajectory whose spray was integrated (reached or planned)
    deposition : ``paint.deposition.DepositionResult`` (film, volumes, transfer efficiency, keyframes)
    score : the content of score.json
    thickness : the arrays of thickness.npz
    replay : ``sim.replay.ReplayResult`` or None without robots
    face_mask : (m,) bool, the paint target
    """

    trajectory: Trajectory
    deposition: Any
    score: dict[str, Any]
    thickness: dict[str, np.ndarray]
    replay: Any = None
    face_mask: np.ndarray | None = None
    timings_s: Mapping[str, float] = field(default_factory=dict)


def keyframe_times(trajectory: Trajectory, count: int) -> np.ndarray:
    """``count`` film keyframe times evenly spread over the trajectory, the last at its end."""
    if count < 1:
        raise InputError(f"film keyframes must be >= 1 (got {count})")
    t0, t1 = float(trajectory.time_s[0]), float(trajectory.time_s[-1])
    return np.linspace(t0, t1, count + 1)[1:]


def simulate_paint(
    surface: Surface,
    trajectory: Trajectory,
    config=None,
    *,
    use_robot: bool = True,
    face_mask: np.ndarray | None = None,
    cell_labels: np.ndarray | None = None,
    film_keyframes: int = 20,
    progress: Callable[[str, float], None] | None = None,
) -> PaintSimulation:
    """Replay ``trajectory`` on the booth's robots (unless ``use_robot`` is False), build the film
    and score it.

    Parameters
    ----------
    surface : the body (metres)
    trajectory : the planned trajectory
    config : the run configuration (``run_config.RunConfig``; default the built-in defaults): its
        ``[spray]``, ``[paint]``, ``[score]`` and ``[robot]`` tables are used
    face_mask : (m,) bool paint target (default: every face)
    cell_labels : (m,) int cell of each face, for the per-cell and boundary-band reports
    film_keyframes : number of film snapshots over the trajectory (for the recording)
    progress : optional callable(step name, fraction done)
    """
    import time

    from .paint.deposition import DepositionSolver, thickness_arrays
    from .paint.score import score
    from .run_config import RunConfig

    def tick(name: str, frac: float) -> None:
        if progress is not None:
            progress(name, frac)

    cfg = RunConfig() if config is None else config
    if not isinstance(cfg, RunConfig):
        raise InputError(f"simulate_paint needs a RunConfig, got {type(cfg).__name__}")
    spray = cfg.spray
    timings: dict[str, float] = {}

    rep = None
    deposited = trajectory
    if use_robot:
        from .sim.replay import replay

        tick("robots", 0.0)
        t0 = time.perf_counter()
        rep = replay(surface, trajectory, cfg.robot, nominal_flow_cm3_min=spray.flow_rate_cm3_min)
        timings["replay"] = time.perf_counter() - t0
        deposited = rep.reached
        tick("robots", 1.0)

    tick("film", 0.0)
    t0 = time.perf_counter()
    solver = DepositionSolver(surface, spray)
    result = solver.deposit(deposited, face_mask=face_mask, keyframe_time_s=keyframe_times(deposited, film_keyframes))
    timings["deposit"] = time.perf_counter() - t0
    tick("film", 1.0)

    doc = score(surface, result.thickness_um, target_thickness_um=cfg.paint.target_thickness_um,
                tolerance_fraction=cfg.paint.tolerance_fraction, face_mask=face_mask, cell_labels=cell_labels,
                trajectory=deposited, transfer_efficiency=result.transfer_efficiency,
                coverage_threshold=cfg.score.coverage_threshold)
    doc["deposition"] = result.to_dict()
    if rep is not None:
        doc["robot"] = {k: rep.report[k] for k in ROBOT_SCORE_KEYS if k in rep.report}
        doc["cycle_time_s"] = rep.report["cycle_time_s"]
    else:
        doc["robot"] = None
    arrays = thickness_arrays(surface, result, face_mask=face_mask, cell_labels=cell_labels)
    return PaintSimulation(trajectory=deposited, deposition=result, score=doc, thickness=arrays, replay=rep,
                           face_mask=face_mask, timings_s=timings)
