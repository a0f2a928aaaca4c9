import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.sweep.spec import parse_spec, read_spec


def spec(**tables):
    return parse_spec({"sweep": {"bodies": ["sphere_cap"]}, **tables}, base_dir="/tmp/specs")


def test_cases_are_the_product_of_bodies_planners_and_value_lists():
    s = parse_spec({"sweep": {"bodies": ["sphere_cap", "cuboid_corner"], "planners": ["hierarchical", "raster"]},
                    "vary": {"plan.spacing_m": [0.06, 0.08], "spray.flow_rate_cm3_min": [300.0, 350.0, 400.0]}},
                   base_dir=".")
    assert len(s.cases) == 2 * 2 * 2 * 3
    combos = {(c.body, c.planner, c.values["plan.spacing_m"], c.values["spray.flow_rate_cm3_min"]) for c in s.cases}
    assert len(combos) == 24 and s.varied == ("plan.spacing_m", "spray.flow_rate_cm3_min")


def test_zip_keys_change_together():
    s = spec(zip={"spray.standoff_m": [0.18, 0.22], "plan.spacing_m": [0.05, 0.07]})
    assert [(c.values["spray.standoff_m"], c.values["plan.spacing_m"]) for c in s.cases] == [(0.18, 0.05), (0.22, 0.07)]
    with pytest.raises(InputError, match=r"\[zip\] lists must have equal lengths"):
        spec(zip={"spray.standoff_m": [0.18, 0.22], "plan.spacing_m": [0.05]})


def test_adding_a_value_keeps_the_other_case_ids():
    a = {c.values["plan.spacing_m"]: c.id for c in spec(vary={"plan.spacing_m": [0.06, 0.08]}).cases}
    b = {c.values["plan.spacing_m"]: c.id for c in spec(vary={"plan.spacing_m": [0.06, 0.08, 0.1]}).cases}
    assert a[0.06] == b[0.06] and a[0.08] == b[0.08] and len(set(b.values())) == 3


def test_fixed_values_reach_every_case_config():
    s = spec(fixed={"surface.resolution_m": 0.06}, vary={"plan.spacing_m": [0.06]})
    assert s.cases[0].config_tables() == {"surface": {"resolution_m": 0.06}, "plan": {"spacing_m": 0.06}}


def test_relative_body_paths_resolve_from_the_spec_folder(tmp_path):
    f = tmp_path / "sub" / "s.toml"
    f.parent.mkdir()
    f.write_text('[sweep]\nbodies = ["../car.obj", "sphere_cap"]\n')
    s = read_spec(f)
    assert s.cases[0].source == str((tmp_path / "car.obj").resolve()) and s.cases[0].body == "../car.obj"
    assert s.cases[1].source == "sphere_cap"


@pytest.mark.parametrize("tables,words", [
    ({"sweep": {"bodies": []}}, "bodies must be a non-empty list"),
    ({"sweep": {"bodies": ["a"], "planner": ["raster"]}}, "unknown key 'planner' (did you mean 'planners'?)"),
    ({"sweep": {"bodies": ["a"], "planners": ["zigzag"]}}, "planners = ['zigzag']"),
    ({"sweep": {"bodies": ["a"], "robots": "yes"}}, "robots = 'yes': wrong type"),
    ({"sweep": {"bodies": ["a"], "outputs": "some"}}, "outputs = 'some': not a valid choice"),
    ({"sweep": {"bodies": ["a"]}, "vari": {}}, "unknown table [vari] (did you mean [vary]?)"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"plan.spacing": [0.1]}}, "unknown key 'spacing'"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"plam.spacing_m": [0.1]}}, "unknown table 'plam' (did you mean 'plan.spacing_m'?)"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"plan.spacing_m": [-0.1]}}, "spacing_m = -0.1: out of range"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"plan.spacing_m": 0.1}}, "must be a non-empty list"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"spacing_m": [0.1]}}, "a key is 'table.key'"),
    ({"sweep": {"bodies": ["a"]}, "vary": {"plan.spacing_m": [0.1, 0.1]}}, "lists a value twice"),
    ({"sweep": {"bodies": ["a"]}, "fixed": {"plan.spacing_m": 0.1}, "vary": {"plan.spacing_m": [0.2]}},
     "more than one of [fixed], [vary], [zip]"),
    ({"vary": {}}, "needs a [sweep] table"),
])
def test_bad_specs_are_one_line_errors(tables, words):
    with pytest.raises(InputError) as exc:
        parse_spec(tables, base_dir=".", where="sweep file s.toml")
    msg = str(exc.value)
    assert words in msg and "\n" not in msg and msg.startswith("sweep file s.toml"), msg
