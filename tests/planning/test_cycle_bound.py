"""The cycle-time lower bound A / (s v) and the plan's ratio to it."""
import pytest

from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.cycle_bound import cycle_bound, cycle_time_lower_bound
from autoseg_sim.planning.plan import PlanConfig, plan


def test_bound_is_area_over_spacing_times_speed_halved_for_two_robots():
    assert cycle_time_lower_bound(3.0, 0.1, 0.5) == pytest.approx(60.0)
    assert cycle_time_lower_bound(3.0, 0.1, 0.5, robots=2) == pytest.approx(30.0)
    b = cycle_bound(3.0, 0.1, 0.5, duration_s=90.0)
    assert b["cycle_time_ratio"] == pytest.approx(1.5)
    assert cycle_bound(0.0, 0.1, 0.5, 10.0)["cycle_time_ratio"] is None
    for bad in [(-1.0, 0.1, 0.5), (1.0, 0.0, 0.5), (1.0, 0.1, float("nan"))]:
        with pytest.raises(InputError):
            cycle_time_lower_bound(*bad)


@pytest.mark.parametrize("planner", ["raster", "hierarchical"])
def test_a_plan_of_a_rectangle_is_slower_than_the_bound_and_reports_it(planner):
    """A 1.2 x 0.8 m plate: every plan pays turns and overshoot, so the ratio exceeds 1; the
    bound is the plate's area over spacing x speed."""
    s = Surface(*P.plane(1.2, 0.8, 0.04))
    r = plan(s, None, PlanConfig(planner=planner, spacing_m=0.1, speed_m_s=0.5))
    t = r.stats
    assert t["painted_area_m2"] == pytest.approx(0.96, rel=1e-9)
    assert t["cycle_time_lower_bound_s"] == pytest.approx(0.96 / (0.1 * 0.5), rel=1e-9)
    assert t["cycle_time_lower_bound_two_robots_s"] == pytest.approx(0.5 * t["cycle_time_lower_bound_s"])
    assert t["cycle_time_ratio"] == pytest.approx(r.trajectory.duration_s / t["cycle_time_lower_bound_s"])
    assert 1.0 < t["cycle_time_ratio"] < 10.0
    assert r.to_json()["totals"]["cycle_time_ratio"] == t["cycle_time_ratio"]
