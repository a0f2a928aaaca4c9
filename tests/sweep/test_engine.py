"""A sweep on a LocalCluster of two workers, on the small built-in scenes."""
import json
import math
import os
import sys

import cloudpickle
import pyarrow.parquet as pq
import pytest

from autoseg_sim.cli import main
from autoseg_sim.sweep.case_run import row_from_score, run_case
from autoseg_sim.sweep.engine import run_sweep
from autoseg_sim.sweep.results import write_tables
from autoseg_sim.sweep.spec import read_spec

SPEC = """
[sweep]
bodies = ["sphere_cap", "cuboid_corner", "missing_body.obj"]
planners = ["hierarchical", "raster"]
robots = false
outputs = "scores"

[fixed]
"surface.resolution_m" = 0.08

[vary]
"plan.spacing_m" = [0.06, 0.09]
"""


def crash_on_cuboid_raster(case, out, outputs):
    """A runner whose worker dies on one case (as a worker killed for memory does)."""
    if case.body == "cuboid_corner" and case.planner == "raster" and case.values["plan.spacing_m"] == 0.09:
        os._exit(3)
    return run_case(case, out, outputs)


cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this test module


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    (d / "spec.toml").write_text(SPEC)
    spec = read_spec(d / "spec.toml")
    rows = run_sweep(spec, d / "out", workers=2, runner=crash_on_cuboid_raster)
    return spec, d, rows


def test_one_row_per_case_with_its_parameters(sweep):
    spec, d, rows = sweep
    assert len(rows) == 12
    assert [(r["case"], r["body"], r["planner"], r["plan.spacing_m"]) for r in rows] == \
        [(c.id, c.body, c.planner, c.values["plan.spacing_m"]) for c in spec.cases]
    ok = [r for r in rows if not r["error"]]
    assert len(ok) == 7
    for r in ok:
        assert 0 < r["cv"] < 1 and 0 <= r["in_spec_fraction"] <= 1 and 0 < r["transfer_efficiency"] <= 1
        assert r["cycle_time_s"] > 0 and r["seconds.total"] > 0 and r["worker"]
        assert (d / "out" / "cases" / r["case"] / "score.json").is_file()
    assert len({r["worker"] for r in ok}) == 2  # both workers did work


def test_failing_and_crashing_cases_are_error_rows(sweep):
    _, _, rows = sweep
    missing = [r for r in rows if r["body"] == "missing_body.obj"]
    assert len(missing) == 4 and all("mesh file not found" in r["error"] for r in missing)
    crashed = [r for r in rows if r["body"] == "cuboid_corner" and r["planner"] == "raster" and r["plan.spacing_m"] == 0.09]
    assert len(crashed) == 1 and "worker running this case died" in crashed[0]["error"]
    assert all("\n" not in r["error"] for r in rows)


def test_results_equal_the_same_cases_run_one_by_one(sweep, tmp_path, capsys):
    spec, _, rows = sweep
    for r in rows[:2] + rows[2:4]:  # sphere_cap, both planners, both spacings
        case = next(c for c in spec.cases if c.id == r["case"])
        cfg = tmp_path / f"{case.id}.toml"
        cfg.write_text(f"[surface]\nresolution_m = 0.08\n[plan]\nspacing_m = {case.values['plan.spacing_m']}\n")
        out = tmp_path / case.id
        assert main(["run", case.body, "--planner", case.planner, "--no-robot", "--config", str(cfg),
                     "--out", str(out), "--quiet"]) == 0
        alone = row_from_score(json.loads((out / "score.json").read_text()))
        got = {k: v for k, v in r.items() if k in alone}
        assert got == alone


def test_a_rerun_does_no_work_and_retries_the_failed(sweep):
    spec, d, first = sweep
    calls = []

    def counting(case, out, outputs):
        calls.append(case.id)
        return run_case(case, out, outputs)

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    rows = run_sweep(spec, d / "out", workers=1, runner=counting)
    done = [r for r in rows if r["skipped"]]
    assert len(done) == 7 and {r["case"] for r in done} == {r["case"] for r in first if not r["error"]}
    for a, b in zip(first, rows):
        if not a["error"]:
            assert {k: v for k, v in a.items() if k != "skipped"} == {k: v for k, v in b.items() if k != "skipped"}
    # the crashed case now runs (normal runner), the missing bodies fail again
    crashed = next(r for r in rows if r["body"] == "cuboid_corner" and r["planner"] == "raster" and r["plan.spacing_m"] == 0.09)
    assert crashed["error"] == "" and not crashed["skipped"]


def test_tables_round_trip(sweep, tmp_path):
    spec, _, rows = sweep
    csv_path, pq_path = write_tables(rows, spec.varied, tmp_path)
    table = pq.read_table(pq_path).to_pylist()
    assert [t["case"] for t in table] == [r["case"] for r in rows]
    for t, r in zip(table, rows):
        for k, v in r.items():
            if isinstance(v, float):
                assert math.isclose(t[k], v, rel_tol=0, abs_tol=0), k
            else:
                assert t[k] == v, k
    header = csv_path.read_text().splitlines()[0].split(",")
    assert header[:5] == ["case", "body", "planner", "robots", "plan.spacing_m"] and header[-3:] == ["worker", "skipped", "error"]
    assert "robot.collisions" in header or "cv" in header
