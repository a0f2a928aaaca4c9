"""The run configuration: one frozen object from layered tables, checked where each layer comes from."""
from __future__ import annotations

import dataclasses
import math
import tomllib
import typing

import pytest

from autoseg_sim.config import config_fields
from autoseg_sim.errors import InputError
from autoseg_sim.run_config import (MOVED, TABLES, RunConfig, check_tables, defaults_toml, field_reference,
                                    reference_markdown, table_class)


def test_defaults_round_trip_through_toml():
    text = defaults_toml()
    assert RunConfig.from_tables(tomllib.loads(text)) == RunConfig()
    # every table and every key appears, computed ones commented out with how they are computed
    for name in TABLES:
        assert f"[{name}]" in text
        for ref in field_reference(name):
            if ref["default"] is None:
                assert f"# {ref['key']} = <computed: " in text
            else:
                assert f"\n{ref['key']} = " in text


def test_a_changed_configuration_round_trips_too():
    cfg = RunConfig.from_tables({"plan": {"spacing_m": 0.07, "planner": "raster"},
                                 "robot": {"acceleration_limits": [4.0, 8.0, 8.0, 10.0, 20.0, 20.0, 30.0]},
                                 "paint": {"target_thickness_um": 15.5}})
    assert RunConfig.from_tables(tomllib.loads(defaults_toml(cfg))) == cfg


def test_every_key_is_documented_with_its_bounds():
    for name in TABLES:
        cls = table_class(name)
        hints = typing.get_type_hints(cls)
        assert cls.section == name
        for f in config_fields(cls):
            md = f.metadata
            assert md.get("doc"), f"[{name}] {f.name} has no doc"
            if f.default is None:
                assert md.get("computed"), f"[{name}] {f.name} defaults to None without saying how it is computed"
            tp = hints[f.name]
            base = [a for a in typing.get_args(tp) if a is not type(None)] or [tp]
            if base[0] in (int, float) and "choices" not in md:
                assert {"min", "gt"} & set(md) and {"max", "lt"} & set(md), f"[{name}] {f.name} has no range"


def test_the_docs_reference_is_generated_from_the_configuration():
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"
    assert doc.read_text() == reference_markdown(), "regenerate with: autoseg-sim config --markdown > docs/configuration.md"


def test_layers_overlay_key_by_key_and_name_their_origin():
    cfg = RunConfig.from_layers([("scene a.toml", {"plan": {"spacing_m": 0.08, "overshoot_m": 0.2}}),
                                 ("config b.toml", {"plan": {"spacing_m": 0.06}})])
    assert (cfg.plan.spacing_m, cfg.plan.overshoot_m) == (0.06, 0.2)
    with pytest.raises(InputError, match=r"^config b.toml: \[plan\] overshoot_m = -1.0: out of range"):
        RunConfig.from_layers([("scene a.toml", {}), ("config b.toml", {"plan": {"overshoot_m": -1.0}})])


@pytest.mark.parametrize("tables, message", [
    ({"plna": {}}, r"unknown table \[plna\] \(did you mean \[plan\]\?\)"),
    ({"plan": {"spacing": 0.1}}, r"\[plan\]: unknown key 'spacing' \(did you mean 'spacing_m'\?\)"),
    ({"plan": {"spacing_m": "wide"}}, r"\[plan\] spacing_m = 'wide': wrong type; allowed: a number in \(0, 5\] m"),
    ({"plan": {"spacing_m": math.nan}}, r"spacing_m = nan: not a finite number"),
    ({"plan": {"spacing_m": -0.1}}, r"spacing_m = -0.1: out of range; allowed: a number in \(0, 5\] m"),
    ({"plan": {"planner": "zigzag"}}, r"planner = 'zigzag': not a valid choice; allowed: one of 'hierarchical'"),
    ({"robot": {"check_collisions": 1}}, r"check_collisions = 1: wrong type; allowed: true or false"),
    ({"robot": {"max_reported": 2.5}}, r"max_reported = 2.5: wrong type; allowed: an integer"),
    ({"robot": {"acceleration_limits": [1.0, -2.0]}}, r"acceleration_limits = \[1.0, -2.0\]: out of range"),
    ({"plan": 3}, r"'plan' must be a table"),
])
def test_bad_tables_are_one_line_errors(tables, message):
    with pytest.raises(InputError, match=message) as e:
        RunConfig.from_tables(tables, where="my.toml")
    assert "\n" not in str(e.value) and str(e.value).startswith("my.toml: ")


@pytest.mark.parametrize("old, new", list(MOVED.items()))
def test_moved_keys_name_their_new_place(old, new):
    table, key = old
    with pytest.raises(InputError, match=rf"\[{table}\] {key} has moved to \[{new[0]}\] {new[1]}"):
        check_tables({table: {key: 1.0}}, "x.toml")


def test_one_definition_of_target_tolerance_and_standoff():
    # the target film and the tolerance live in [paint] only, the standoff in [spray] only
    owners = {}
    for name in TABLES:
        for f in config_fields(table_class(name)):
            owners.setdefault(f.name, []).append(name)
    assert owners["target_thickness_um"] == ["paint"]
    assert owners["tolerance_fraction"] == ["paint"]
    assert owners["standoff_m"] == ["spray"]
    assert RunConfig().paint.target_thickness_um == 40.0


def test_objects_built_in_python_are_checked_like_tables():
    from autoseg_sim.planning.plan import PlanConfig

    with pytest.raises(InputError, match=r"config \[plan\] spacing_m = -1"):
        PlanConfig(spacing_m=-1)
    assert PlanConfig(max_cells_per_cell=8.0).max_cells_per_cell == 8  # integral floats become ints
    with pytest.raises(InputError, match="must be a PlanConfig"):
        RunConfig(plan={"spacing_m": 0.1})


def test_replace_overrides_keys_and_fingerprints_follow_values():
    a = RunConfig()
    b = a.replace({"plan": {"spacing_m": 0.07}})
    assert b.plan.spacing_m == 0.07 and b.spray == a.spray
    assert a.fingerprint("spray") == b.fingerprint("spray") and a.fingerprint("plan") != b.fingerprint("plan")
    assert RunConfig.from_tables({"plan": {"overshoot_m": 0.1}}).fingerprint("plan") == a.fingerprint("plan")
    assert dataclasses.is_dataclass(b) and b.table("plan") is b.plan
    with pytest.raises(InputError, match="unknown table"):
        b.table("nope")
