"""STEP input: tests/data/two_bodies.step (made by tests/data/make_two_bodies_step.py): a 400 x 200 x
100 mm box and a cylinder of radius 50 mm, length 300 mm, in a file in millimetres."""
import math
from pathlib import Path

import numpy as np
import pytest

from autoseg_sim.errors import InputError

STEP = Path(__file__).resolve().parents[1] / "data" / "two_bodies.step"
BOX_AREA = 2 * (0.4 * 0.2 + 0.4 * 0.1 + 0.2 * 0.1)
CYL_AREA = 2 * math.pi * 0.05 * 0.3 + 2 * math.pi * 0.05 ** 2


def test_step_bodies_are_part_labels_in_metres():
    pytest.importorskip("cascadio")
    from autoseg_sim.job import load_job

    job = load_job(str(STEP), resolution=0.03)
    s, parts = job.surface, job.scene.panel_labels
    assert np.allclose(s.bounds, [[0, 0, 0], [0.4, 0.2, 0.3]], atol=1e-6)  # the file's mm became metres
    names = sorted(set(parts.tolist()))
    assert len(names) == 2 and len(parts) == s.n_faces
    areas = sorted(float(s.face_areas[parts == n].sum()) for n in names)
    assert areas[0] == pytest.approx(CYL_AREA, rel=2e-3) and areas[1] == pytest.approx(BOX_AREA, rel=1e-7)  # glTF floats
    assert job.config.paint_target.mode == "visible"  # a CAD body's paint target is what is seen


def test_tessellation_tolerance_is_a_chord_error_in_metres():
    pytest.importorskip("cascadio")
    from autoseg_sim.geometry.load import read_step

    fine = read_step(STEP, tolerance_m=1e-4)
    coarse = read_step(STEP, tolerance_m=2e-3)
    for V, F, body, _ in (fine, coarse):
        cyl = F[body == np.bincount(body).argmax()]  # the cylinder has the most faces
        r = np.linalg.norm(V[np.unique(cyl)][:, 1:] - [0.1, 0.25], axis=1)
        assert np.all(r <= 0.05 + 1e-6)  # vertices lie on the cylinder (float32 in the glTF)
    n_fine = np.bincount(fine[2]).max()
    n_coarse = np.bincount(coarse[2]).max()
    # chord error e on radius R: a segment spans 2 acos(1 - e / R); the fine mesh needs many more
    seg = lambda e: math.ceil(2 * math.pi / (2 * math.acos(1 - e / 0.05)))  # noqa: E731
    assert n_coarse < n_fine and n_fine >= 2 * seg(1e-4) and n_coarse >= 2 * seg(2e-3)


def test_units_option_and_missing_extra_are_one_line_errors(monkeypatch):
    import importlib.util

    from autoseg_sim.geometry import load

    with pytest.raises(InputError, match="carries its own unit"):
        load.load_surface_with_report(STEP, units="mm")
    load._read_step_cached.cache_clear()
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "cascadio" else real(name, *a))
    with pytest.raises(InputError, match=r"needs the cad extra: pip install 'autoseg-sim\[cad\]'"):
        load.read_step(STEP)
    load._read_step_cached.cache_clear()


def test_step_length_units(tmp_path):
    from autoseg_sim.geometry.load import step_length_unit_m

    assert step_length_unit_m(STEP) == 1e-3
    f = tmp_path / "in.step"
    f.write_text("#9 = ( CONVERSION_BASED_UNIT('INCH',#10) LENGTH_UNIT() NAMED_UNIT(#11) );\n")
    assert step_length_unit_m(f) == 0.0254
    f.write_text("#9 = ( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT($,.METRE.) );\n")
    assert step_length_unit_m(f) == 1.0
