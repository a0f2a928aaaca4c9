"""Uniformity regression: the cases, the baseline records and the comparison rule.

One definition shared by ``tests/regression/test_uniformity.py``,
``scripts/regenerate_baselines.py`` and ``scripts/compare_planners.py``, so the
tests and the command that rewrites the baselines always run the same thing.

A *case* is a built-in scene at a coarse resolution, run through the whole
pipeline (segmentation, the hierarchical planner, both robots, film, score)
with the scene's own tables; recording and pictures are skipped.  Its
*record* (``record_from_run``) holds the compared metrics of score.json,
the pass-curvature check from plan.json and some context for reviewing a
diff (planner, cells, passes, turns, mean film, coverage, cycle time, robot
reach).  ``tests/baselines/<scene>.json`` is the record of an accepted run.

The rule (issue 9), ``compare_to_baseline(baseline, current)``: a run fails if

* ``cv`` grows by more than 10 % relative (``current > 1.10 x baseline``),
* ``in_spec_fraction`` drops by more than 0.02 (absolute),
* ``transfer_efficiency`` drops by more than 0.02 (absolute),
* any pass exceeds the geodesic-curvature limit.

The curvature check (``pass_curvature_check``) follows the planner's own
rule (``planning.path_stage``): a pass shorter than ``min_pass_length_m``
(one pass spacing by default) never triggers a split, because its average
geodesic curvature is set by its end tangents, so it is *exempt* (counted,
not checked).  Every pass at least that long, regular or ``fill``, must
have ``|mean_geodesic_curvature_per_m| <= geodesic_curvature_limit_per_m``;
the planner drops fill passes over the limit, and keeps over-limit passes
only in a cell that hit ``max_cells_per_cell`` (``limit_reached``), which
therefore fails the check too (the message names the cell).  Passes added
beyond a free edge (``edge``) follow the edge off the surface and are exempt
(``exempt_edge``), as the path stage exempts them.
Note that score.json's ``worst_pass_geodesic_curvature_per_m`` is the
maximum over *all* passes, short ones included, so it may exceed the limit
on a run that passes this check.

The comparison is a pure function of two records; the records are plain
dicts (JSON), so the unit tests build synthetic ones.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

#: The source checkout this module sits in (the baselines live in its ``tests/baselines``).
REPO = Path(__file__).resolve().parents[1]
BASELINE_DIR = REPO / "tests" / "baselines"
REGENERATE_COMMAND = ".venv/bin/python scripts/regenerate_baselines.py"

#: ``cv`` may grow by at most this fraction of the baseline's.
CV_GROWTH_MAX = 0.10
#: ``in_spec_fraction`` may drop by at most this much (absolute).
IN_SPEC_DROP_MAX = 0.02
#: ``transfer_efficiency`` may drop by at most this much (absolute).
TE_DROP_MAX = 0.02
#: Relative slack on the curvature limit (float noise only).
CURVATURE_SLACK = 1e-9
#: Metrics of score.json that the rule compares.
COMPARED = ("cv", "in_spec_fraction", "transfer_efficiency")
#: Significant digits kept in a record (diffs stay readable; far below the tolerances).
DIGITS = 6
#: Version of the record layout.
RECORD_VERSION = 1


@dataclass(frozen=True)
class Case:
    """One regression case: a built-in scene, the resolution it is meshed at, planner and robots."""

    scene: str
    resolution_m: float
    planner: str = "hierarchical"
    use_robot: bool = True


#: The regression cases, by scene.  Resolutions are coarse so the four cases, robots included,
#: run in about 2 minutes on the 2-core development machine (measured: sphere_cap 9 s,
#: extruded_hole 6 s, cuboid_corner 9 s, focus 105 s, of which 95 s robot replay; the replay
#: scales with the trajectory's waypoints, set by the area and the pass spacing, not the mesh).
CASES: dict[str, Case] = {c.scene: c for c in (
    Case("cuboid_corner", 0.025),
    Case("extruded_hole", 0.03),
    Case("focus", 0.04),
    Case("sphere_cap", 0.03),
)}


def _sig(x: Any, digits: int = DIGITS) -> Any:
    """``x`` rounded to ``digits`` significant digits (None, ints and strings unchanged)."""
    if x is None or isinstance(x, (bool, int, str)):
        return x
    f = float(x)
    if not math.isfinite(f):
        return None
    return float(f"{f:.{digits}g}")


def pass_curvature_check(passes: Iterable[Mapping[str, Any]], limit_per_m: float,
                         min_pass_length_m: float) -> dict[str, Any]:
    """The geodesic-curvature check of plan.json passes (see the module doc for the rule).

    Parameters
    ----------
    passes : plan.json ``passes`` (each with ``cell``, ``length_m``, ``fill``,
        ``mean_geodesic_curvature_per_m`` in 1/m)
    limit_per_m : ``geodesic_curvature_limit_per_m`` of the plan, 1/m (> 0)
    min_pass_length_m : passes shorter than this (metres) are exempt
    Passes added beyond a free edge (``edge``: true, by ``planning.pass_modifiers.free_edges``) are
    exempt too and counted in ``exempt_edge``: they lie off the surface along the edge and follow its
    shape (a window corner bends them), so the level-set passes' curvature limit does not apply; the
    planner does not split them either.

    Returns
    -------
    dict with ``limit_per_m``, ``min_pass_length_m``, ``checked`` (passes at
    least the minimum length), ``exempt_short`` (shorter ones), ``exempt_edge`` (edge passes),
    ``worst_checked_per_m`` (largest |mean geodesic curvature| of the checked
    passes, 0 if none), ``worst_all_per_m`` (over every pass) and
    ``over_limit``: the checked passes over the limit, as
    ``{"index", "cell", "length_m", "fill", "mean_geodesic_curvature_per_m"}``.

    Example
    -------
    >>> r = pass_curvature_check([{"cell": 0, "length_m": 1.0, "fill": False,
    ...                            "mean_geodesic_curvature_per_m": 0.6},
    ...                           {"cell": 0, "length_m": 0.01, "fill": True,
    ...                            "mean_geodesic_curvature_per_m": 9.0}], 0.5, 0.08)
    >>> r["checked"], r["exempt_short"], [p["index"] for p in r["over_limit"]]
    (1, 1, [0])
    """
    limit = float(limit_per_m)
    min_len = float(min_pass_length_m)
    if not (math.isfinite(limit) and limit > 0):
        raise ValueError(f"geodesic curvature limit must be > 0 1/m, got {limit_per_m!r}")
    checked = exempt = exempt_edge = 0
    worst_checked = worst_all = 0.0
    over = []
    for i, p in enumerate(passes):
        k = abs(float(p["mean_geodesic_curvature_per_m"]))
        worst_all = max(worst_all, k)
        if p.get("edge"):
            exempt_edge += 1
            continue
        if float(p["length_m"]) < min_len:
            exempt += 1
            continue
        checked += 1
        worst_checked = max(worst_checked, k)
        if k > limit * (1.0 + CURVATURE_SLACK):
            over.append({"index": i, "cell": int(p.get("cell", -1)), "length_m": _sig(p["length_m"]),
                         "fill": bool(p.get("fill", False)),
                         "mean_geodesic_curvature_per_m": _sig(p["mean_geodesic_curvature_per_m"])})
    return {"limit_per_m": _sig(limit), "min_pass_length_m": _sig(min_len), "checked": checked,
            "exempt_short": exempt, "exempt_edge": exempt_edge, "worst_checked_per_m": _sig(worst_checked),
            "worst_all_per_m": _sig(worst_all), "over_limit": over}


def record_from_run(case: Case, score: Mapping[str, Any], plan: Mapping[str, Any]) -> dict[str, Any]:
    """The baseline record of one run: ``score`` (score.json) and ``plan`` (plan.json) of ``case``."""
    params = plan.get("parameters", {})
    curv = pass_curvature_check(plan.get("passes", []), params["geodesic_curvature_limit_per_m"],
                                params["min_pass_length_m"])
    limit_cells = sorted(int(c["cell"]) for c in plan.get("cells", []) if c.get("limit_reached"))
    robot = score.get("robot") or None
    scene = score.get("scene", {})
    return {
        "record_version": RECORD_VERSION,
        "scene": case.scene,
        "resolution_m": case.resolution_m,
        "planner": score.get("planner", plan.get("planner")),
        "robots": robot is not None,
        "surface": {"faces": scene.get("faces"), "vertices": scene.get("vertices")},
        "metrics": {k: _sig(score.get(k)) for k in COMPARED},
        "curvature": curv,
        "context": {
            "cells": score.get("cells"),
            "passes": score.get("passes"),
            "fill_passes": sum(1 for p in plan.get("passes", []) if p.get("fill")),
            "turns": score.get("turns"),
            "limit_reached_cells": limit_cells,
            "mean_um": _sig(score.get("mean_um")),
            "target_um": _sig(score.get("target", {}).get("thickness_um")),
            "coverage_fraction": _sig(score.get("coverage_fraction")),
            "p05_um": _sig(score.get("p05_um")),
            "p95_um": _sig(score.get("p95_um")),
            "cycle_time_s": _sig(score.get("cycle_time_s")),
            "path_length_m": _sig(score.get("path_length_m")),
            "spacing_m": _sig(params.get("spacing_m")),
            "speed_m_s": _sig(params.get("speed_m_s")),
            "robot_reachable_fraction": _sig(robot.get("reachable_fraction")) if robot else None,
            "robot_collisions": robot.get("collisions") if robot else None,
        },
        "rule": {"cv_growth_max_relative": CV_GROWTH_MAX, "in_spec_drop_max": IN_SPEC_DROP_MAX,
                 "transfer_efficiency_drop_max": TE_DROP_MAX,
                 "passes_shorter_than_min_pass_length_exempt": True},
        "regenerate": f"{REGENERATE_COMMAND} --scenes {case.scene}",
    }


def _num(x: Any) -> float | None:
    if x is None:
        return None
    f = float(x)
    return f if math.isfinite(f) else None


def compare_to_baseline(baseline: Mapping[str, Any], current: Mapping[str, Any]) -> list[str]:
    """Problems of ``current`` against ``baseline`` (both records); empty when the run passes.

    Each problem is one line naming the metric, both values and the allowed bound.  A record
    made for another case (scene, resolution, planner or robots differ) is one problem: the
    numbers are not comparable.

    Example
    -------
    >>> b = {"scene": "s", "resolution_m": 0.1, "planner": "hierarchical", "robots": True,
    ...      "metrics": {"cv": 0.2, "in_spec_fraction": 0.6, "transfer_efficiency": 0.9},
    ...      "curvature": {"over_limit": []}}
    >>> compare_to_baseline(b, b)
    []
    >>> worse = dict(b, metrics={"cv": 0.25, "in_spec_fraction": 0.6, "transfer_efficiency": 0.9})
    >>> compare_to_baseline(b, worse)
    ['cv grew from 0.2 to 0.25 (+25.0 %; at most +10 % allowed, i.e. <= 0.22)']
    """
    problems: list[str] = []
    for key in ("scene", "resolution_m", "planner", "robots"):
        if baseline.get(key) != current.get(key):
            problems.append(f"baseline is for {key} = {baseline.get(key)!r}, this run has {current.get(key)!r}: "
                            f"not comparable")
    if problems:
        return problems
    bm, cm = baseline.get("metrics", {}), current.get("metrics", {})
    b_cv, c_cv = _num(bm.get("cv")), _num(cm.get("cv"))
    if b_cv is None:
        problems.append("baseline has no cv (a film of zero mean?)")
    elif c_cv is None:
        problems.append(f"cv missing in this run (zero film?), baseline {b_cv:.6g}")
    else:
        bound = b_cv * (1.0 + CV_GROWTH_MAX)
        if c_cv > bound:
            rel = (c_cv / b_cv - 1.0) * 100.0 if b_cv > 0 else math.inf
            problems.append(f"cv grew from {b_cv:.6g} to {c_cv:.6g} (+{rel:.1f} %; at most "
                            f"+{CV_GROWTH_MAX * 100:.0f} % allowed, i.e. <= {bound:.6g})")
    for key, drop in (("in_spec_fraction", IN_SPEC_DROP_MAX), ("transfer_efficiency", TE_DROP_MAX)):
        b, c = _num(bm.get(key)), _num(cm.get(key))
        if b is None:
            problems.append(f"baseline has no {key}")
        elif c is None:
            problems.append(f"{key} missing in this run, baseline {b:.6g}")
        elif c < b - drop - 1e-12:
            problems.append(f"{key} dropped from {b:.6g} to {c:.6g} (-{b - c:.4f}; at most -{drop} allowed, "
                            f"i.e. >= {b - drop:.6g})")
    curv = current.get("curvature", {})
    over = curv.get("over_limit", [])
    if over:
        worst = max(over, key=lambda p: abs(float(p["mean_geodesic_curvature_per_m"])))
        limit_cells = set(current.get("context", {}).get("limit_reached_cells", []))
        where = ", ".join(sorted({f"cell {p['cell']}" + (" (limit_reached)" if p["cell"] in limit_cells else "")
                                  for p in over}))
        problems.append(f"{len(over)} pass(es) at least {curv.get('min_pass_length_m')} m long exceed the geodesic "
                        f"curvature limit {curv.get('limit_per_m')} 1/m (worst "
                        f"{abs(float(worst['mean_geodesic_curvature_per_m'])):.4g} 1/m, pass {worst['index']}; "
                        f"{where})")
    return problems


def baseline_path(scene: str) -> Path:
    return BASELINE_DIR / f"{scene}.json"


def load_baseline(scene: str) -> dict[str, Any] | None:
    """The baseline record of ``scene``, or None if there is none."""
    p = baseline_path(scene)
    if not p.exists():
        return None
    return json.loads(p.read_text())


def run_case(case: Case, out_dir: str | Path, progress=None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run ``case`` through the whole pipeline into ``out_dir``; returns (score.json, plan.json).

    Recording and pictures are skipped (they do not change the score).  Outputs matching the
    same surface and tables already in ``out_dir`` are reused, as ``autoseg-sim run`` does;
    give a fresh folder for a fresh run.
    """
    from .job import RunDir, load_job
    from .workflow import simulate_step

    job = load_job(case.scene, resolution=case.resolution_m)
    rd = RunDir.create(out_dir)
    kw = {} if progress is None else {"progress": progress}
    with rd.locked():
        score = simulate_step(job, rd, planner=case.planner, use_robot=case.use_robot, recording=False,
                              pictures=False, **kw)
    del score  # the file is what a user sees (floats as written)
    return (json.loads(rd.file("score.json").read_text()), json.loads(rd.file("plan.json").read_text()))


def run_record(case: Case, out_dir: str | Path, progress=None) -> dict[str, Any]:
    """``record_from_run`` of a fresh run of ``case`` in ``out_dir``."""
    score, plan = run_case(case, out_dir, progress=progress)
    return record_from_run(case, score, plan)


def write_baseline(record: Mapping[str, Any], path: str | Path | None = None) -> Path:
    """Write ``record`` deterministically (sorted keys, fixed float format, atomic)."""
    from .atomic_io import write_json

    p = Path(path) if path is not None else baseline_path(record["scene"])
    write_json(p, record)
    return p


def select_cases(names: Sequence[str] | None) -> list[Case]:
    """The cases named (all when ``names`` is empty); an unknown name is a ``ValueError``."""
    if not names:
        return [CASES[k] for k in sorted(CASES)]
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ValueError(f"unknown regression scene {unknown[0]!r} (known: {', '.join(sorted(CASES))})")
    return [CASES[n] for n in dict.fromkeys(names)]
