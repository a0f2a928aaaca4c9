import math

import numpy as np
import pytest

from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.surface_report import format_surface_report, surface_report


@pytest.mark.parametrize("mesh,chi,loops", [
    (lambda: P.sphere(1.0, 0.15), 2, 0),
    (lambda: P.cylinder(0.5, 1.0, 0.08), 0, 2),
    (lambda: P.torus(2.0, 0.5, 0.15), 0, 0),
])
def test_report_topology_and_gauss_bonnet(mesh, chi, loops):
    s = Surface(*mesh())
    r = surface_report(s)
    assert r["topology"]["euler_characteristic"] == chi
    assert r["topology"]["boundary_loops"] == loops
    assert r["gauss_bonnet"]["two_pi_chi"] == pytest.approx(2 * math.pi * chi)
    assert abs(r["gauss_bonnet"]["residual"]) < 1e-9
    assert r["surface"]["area_m2"] == pytest.approx(s.area)
    text = format_surface_report(r)
    assert f"Euler characteristic {chi}" in text and "Gauss-Bonnet" in text


def test_boundary_loop_lengths_of_cylinder():
    s = Surface(*P.cylinder(0.5, 1.0, 0.02))
    lengths = surface_report(s)["topology"]["boundary_loop_lengths_m"]
    assert np.allclose(lengths, 2 * math.pi * 0.5, rtol=2e-3)


def test_faces_without_bell_room_are_named_by_panel():
    from types import SimpleNamespace

    from autoseg_sim.paint.paint_target import paint_target

    V, F = P.plane(0.6, 0.6, 0.1)
    s = Surface(np.r_[V, V + [0.0, 0.0, 0.3]], np.r_[F, F + len(V)])  # a plate 0.3 m over another
    labels = np.array(["SILL"] * len(F) + ["LID"] * len(F))
    scene = SimpleNamespace(name="plates", description="", source="test", resolution_m=0.1, repair_report={},
                            panel_labels=labels)
    pt = paint_target(s, "all", standoff_m=0.2, bell_room_m=0.1)
    r = surface_report(s, scene=scene, paint_target=pt)
    assert r["paint_target"]["no_room_panels"] == {"SILL": pytest.approx(0.36)}
    assert r["paint_target"]["no_room_area_m2"] == pytest.approx(0.36)
    assert "no room      0.36 m^2" in format_surface_report(r) and "SILL 0.36" in format_surface_report(r)
    # without the test nothing is named
    plain = surface_report(s, scene=scene, paint_target=paint_target(s, "all"))
    assert "no_room_panels" not in plain["paint_target"] and "no room" not in format_surface_report(plain)
