"""The [path] table: checked values, defaults from the spray model, registered in the run configuration."""
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.paint.edge_film import along_offset_m, crossing_distance_m
from autoseg_sim.paint.spray_profiles import SprayConfig
from autoseg_sim.planning.path_config import PathConfig, resolve_path_options
from autoseg_sim.planning.plan import PlanConfig, resolve_parameters
from autoseg_sim.run_config import RunConfig


@pytest.mark.parametrize("table, key", [({"free_edge_cross_m": -0.01}, "free_edge_cross_m"),
                                        ({"free_edge_along_m": 0.9}, "free_edge_along_m"),
                                        ({"free_edges": 1}, "free_edges"),
                                        ({"seam": True}, "seam")])
def test_bad_values_are_one_line_input_errors(table, key):
    with pytest.raises(InputError, match=key) as e:
        PathConfig.from_mapping(table)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("tolerance", [0.05, 0.1, 0.2])
def test_defaults_follow_the_spray_model_and_the_tolerance(tolerance):
    sc = SprayConfig(pattern_radius_m=0.2)
    r = resolve_path_options(PathConfig(), sc, spacing_m=0.09, tolerance_fraction=tolerance)
    prof = sc.make_profile()
    assert r["free_edge_cross_m"] == pytest.approx(crossing_distance_m(prof, 1.0 - tolerance / 2))
    # the pass added along an edge is placed by edge_film.along_placement, within 0.9 x tolerance in 1D
    assert r["free_edge_along_m"] is None and r["free_edge_along_deviation"] == pytest.approx(0.9 * tolerance)
    assert r["path_source"]["free_edge_along_m"] == "edge_film.along_placement"
    assert r["path_source"]["free_edge_cross_m"] == "edge_film.crossing_distance_m"
    given = resolve_path_options(PathConfig(free_edge_cross_m=0.05), sc, spacing_m=0.09, tolerance_fraction=tolerance)
    assert given["free_edge_cross_m"] == 0.05 and given["path_source"]["free_edge_cross_m"] == "config"


def test_the_default_ring_profile_gives_the_1d_figures():
    # 1D with the default ring profile: 8.8 cm across an edge for 95 % at the edge; a raster
    # continued 2.7 cm past an edge leaves 90 % there
    p = resolve_parameters(PlanConfig(), SprayConfig())
    assert p["free_edge_cross_m"] == pytest.approx(0.088, abs=0.001)
    assert along_offset_m(SprayConfig().make_profile(), p["spacing_m"], 0.9) == pytest.approx(0.027, abs=0.001)
    assert p["free_edges"] and p["seams"]


def test_path_is_a_table_of_the_run_configuration():
    cfg = RunConfig.from_layers([("my.toml", {"path": {"free_edges": False}})])
    assert isinstance(cfg.path, PathConfig) and cfg.path.free_edges is False
    with pytest.raises(InputError, match=r"my.toml: \[path\]: unknown key 'free_edge' \(did you mean"):
        RunConfig.from_layers([("my.toml", {"path": {"free_edge": False}})])
