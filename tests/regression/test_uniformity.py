"""Uniformity regression: every built-in scene through the whole pipeline (robots included)
against ``tests/baselines/<scene>.json``.

Fails if cv grows by more than 10 % relative, in_spec_fraction or
transfer_efficiency drops by more than 0.02, or a pass at least one spacing
long exceeds the geodesic-curvature limit (rule and exemptions:
``autoseg_sim.regression``).  After an intended change, rewrite the baselines with
``.venv/bin/python scripts/regenerate_baselines.py [--scenes ...]`` and review
the diff.
"""
from __future__ import annotations

import pytest

from autoseg_sim.regression import CASES, REGENERATE_COMMAND, baseline_path, compare_to_baseline, load_baseline, run_record


@pytest.mark.slow
@pytest.mark.timeout(900)  # a stage that loops forever fails here instead of stalling CI
@pytest.mark.parametrize("scene", sorted(CASES))
def test_uniformity_against_baseline(scene, tmp_path):
    case = CASES[scene]
    baseline = load_baseline(scene)
    assert baseline is not None, f"no baseline {baseline_path(scene)}: run {REGENERATE_COMMAND} --scenes {scene}"
    record = run_record(case, tmp_path / scene)
    assert record["robots"], "the regression run must replay the trajectory on the robots"
    problems = compare_to_baseline(baseline, record)
    assert not problems, (f"{scene} at {case.resolution_m} m regressed against {baseline_path(scene).name}:\n  "
                          + "\n  ".join(problems)
                          + f"\n(if the change is intended: {REGENERATE_COMMAND} --scenes {scene}, then review the diff)")
