"""Fast tests of the regression rule (``autoseg_sim.regression``) and of the committed baselines."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest

import autoseg_sim.regression as rc
from autoseg_sim.regression import (CASES, Case, compare_to_baseline, load_baseline, pass_curvature_check, record_from_run,
                              write_baseline)


def _record(cv=0.30, in_spec=0.60, te=0.90, over=()):
    return {"scene": "s", "resolution_m": 0.05, "planner": "hierarchical", "robots": True,
            "metrics": {"cv": cv, "in_spec_fraction": in_spec, "transfer_efficiency": te},
            "curvature": {"limit_per_m": 0.5, "min_pass_length_m": 0.08, "over_limit": list(over)},
            "context": {"limit_reached_cells": []}}


BASE = _record()


def test_identical_record_passes():
    assert compare_to_baseline(BASE, copy.deepcopy(BASE)) == []


@pytest.mark.parametrize("worse, key", [
    (_record(cv=0.30 * 1.11), "cv grew"),
    (_record(in_spec=0.60 - 0.03), "in_spec_fraction dropped"),
    (_record(te=0.90 - 0.025), "transfer_efficiency dropped"),
    (_record(cv=None), "cv missing"),
    (_record(over=[{"index": 3, "cell": 2, "length_m": 0.5, "fill": False,
                    "mean_geodesic_curvature_per_m": -0.7}]), "exceed the geodesic curvature limit"),
])
def test_worse_score_fails(worse, key):
    problems = compare_to_baseline(BASE, worse)
    assert len(problems) == 1 and key in problems[0], problems


@pytest.mark.parametrize("better", [
    _record(cv=0.20, in_spec=0.75, te=0.95),            # better everywhere
    _record(cv=0.30 * 1.09, in_spec=0.585, te=0.885),   # worse, but within the tolerances
    _record(cv=0.0, in_spec=1.0, te=1.0),               # perfect
])
def test_better_or_tolerated_score_passes(better):
    assert compare_to_baseline(BASE, better) == []


def test_all_regressions_are_reported_together():
    worse = _record(cv=0.5, in_spec=0.3, te=0.5, over=[{"index": 0, "cell": 0, "length_m": 1.0, "fill": True,
                                                        "mean_geodesic_curvature_per_m": 2.0}])
    assert len(compare_to_baseline(BASE, worse)) == 4


@pytest.mark.parametrize("key, value", [("scene", "other"), ("resolution_m", 0.02), ("planner", "raster"),
                                        ("robots", False)])
def test_record_of_another_case_is_not_comparable(key, value):
    other = dict(copy.deepcopy(BASE), **{key: value})
    problems = compare_to_baseline(BASE, other)
    assert len(problems) == 1 and "not comparable" in problems[0]


def test_rule_matches_its_definition_on_random_scores():
    rng = np.random.default_rng(9)
    b_cv, b_is, b_te = 0.3, 0.6, 0.9
    decided = {True: 0, False: 0}
    for _ in range(400):
        cv = b_cv * rng.uniform(0.7, 1.3)
        ins = b_is + rng.uniform(-0.05, 0.05)
        te = b_te + rng.uniform(-0.05, 0.05)
        # stay clear of the exact thresholds (float rounding decides there)
        if min(abs(cv / b_cv - 1.1), abs(b_is - ins - 0.02), abs(b_te - te - 0.02)) < 1e-6:
            continue
        expect_fail = cv > 1.1 * b_cv or ins < b_is - 0.02 or te < b_te - 0.02
        got = compare_to_baseline(_record(b_cv, b_is, b_te), _record(cv, ins, te))
        assert bool(got) == expect_fail, (cv, ins, te, got)
        decided[expect_fail] += 1
    assert decided[True] > 50 and decided[False] > 50


def _pass(length, k, fill=False, cell=0):
    return {"cell": cell, "length_m": length, "fill": fill, "mean_geodesic_curvature_per_m": k, "level_m": 0.0,
            "closed": False, "points": 5}


def test_curvature_check_exempts_short_passes_only():
    passes = [_pass(1.0, 0.3), _pass(0.05, -19.0, fill=True),   # short fill pass: exempt
              _pass(0.08, 0.5),                                  # exactly at the limit, exactly one spacing long
              _pass(0.5, -0.51, fill=True, cell=4),              # long fill pass over the limit: counted
              _pass(2.0, 0.8, cell=7)]
    r = pass_curvature_check(passes, 0.5, 0.08)
    assert (r["checked"], r["exempt_short"]) == (4, 1)
    assert [(p["index"], p["cell"], p["fill"]) for p in r["over_limit"]] == [(3, 4, True), (4, 7, False)]
    assert r["worst_checked_per_m"] == 0.8 and r["worst_all_per_m"] == 19.0


def test_curvature_check_exempts_passes_beyond_free_edges():
    edge = {**_pass(0.5, 3.1, cell=2), "edge": True}  # follows a window corner off the surface
    r = pass_curvature_check([_pass(1.0, 0.3), edge, _pass(0.6, 0.7, cell=3)], 0.5, 0.08)
    assert (r["checked"], r["exempt_short"], r["exempt_edge"]) == (2, 0, 1)
    assert [p["cell"] for p in r["over_limit"]] == [3] and r["worst_all_per_m"] == 3.1


def test_curvature_check_rejects_a_bad_limit():
    with pytest.raises(ValueError):
        pass_curvature_check([], 0.0, 0.1)


def _synthetic_run(k_long=0.2):
    score = {"cv": 0.4123456789, "in_spec_fraction": 0.55, "transfer_efficiency": 0.91, "cells": 2, "passes": 3,
             "turns": 1, "mean_um": 41.0, "coverage_fraction": 0.99, "p05_um": 30.0, "p95_um": 50.0,
             "cycle_time_s": 100.0, "path_length_m": 50.0, "planner": "hierarchical",
             "target": {"thickness_um": 40.0}, "scene": {"faces": 100, "vertices": 60},
             "robot": {"reachable_fraction": 0.99, "collisions": 0}}
    plan = {"planner": "hierarchical",
            "parameters": {"geodesic_curvature_limit_per_m": 0.5, "min_pass_length_m": 0.08, "spacing_m": 0.08,
                           "speed_m_s": 0.7},
            "passes": [_pass(1.0, k_long), _pass(0.9, -0.1), _pass(0.02, 3.0, fill=True, cell=1)],
            "cells": [{"cell": 0, "limit_reached": False}, {"cell": 1, "limit_reached": False}]}
    return score, plan


def test_record_from_run_holds_metrics_curvature_and_context(tmp_path):
    case = Case("s", 0.05)
    score, plan = _synthetic_run()
    r = record_from_run(case, score, plan)
    assert r["metrics"] == {"cv": 0.412346, "in_spec_fraction": 0.55, "transfer_efficiency": 0.91}
    assert r["robots"] and r["planner"] == "hierarchical" and r["surface"]["faces"] == 100
    assert r["curvature"]["over_limit"] == [] and r["curvature"]["exempt_short"] == 1
    assert r["context"]["fill_passes"] == 1 and "--scenes s" in r["regenerate"]
    assert compare_to_baseline(r, r) == []
    # the same run with a long pass over the limit fails against its own clean baseline
    bad = record_from_run(case, *_synthetic_run(k_long=0.6))
    assert any("geodesic curvature limit" in p for p in compare_to_baseline(r, bad))
    # written deterministically and read back unchanged
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    write_baseline(r, a)
    write_baseline(record_from_run(case, *_synthetic_run()), b)
    assert a.read_bytes() == b.read_bytes()
    assert json.loads(a.read_text()) == r


def test_every_builtin_scene_has_a_case():
    from autoseg_sim.scenes.registry import list_scenes

    assert sorted(CASES) == sorted(name for name, _ in list_scenes())


@pytest.mark.parametrize("scene", sorted(CASES))
def test_committed_baseline_matches_its_case(scene):
    b = load_baseline(scene)
    assert b is not None, f"missing {rc.baseline_path(scene)}: run {rc.REGENERATE_COMMAND} --scenes {scene}"
    case = CASES[scene]
    assert (b["scene"], b["resolution_m"], b["planner"], b["robots"]) == (
        case.scene, case.resolution_m, case.planner, case.use_robot)
    assert b["record_version"] == rc.RECORD_VERSION
    assert all(b["metrics"][k] is not None for k in rc.COMPARED)
    # a baseline that breaks the curvature rule itself could never pass
    assert b["curvature"]["over_limit"] == []
    assert compare_to_baseline(b, b) == []
