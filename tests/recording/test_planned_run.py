"""A recording of a real (small) planned and painted run: the planner's segmentation (cut stages),
passes and start curves, and the deposition's film snapshots go in as they come out."""
from __future__ import annotations

import numpy as np
import pytest

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.paint.film_target import FilmTarget
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.recording import (PassLines, RecordingConfig, RecordingReader, film_keyframe_times,
                                   write_recording)

plan_mod = pytest.importorskip("autoseg_sim.planning.plan")
dep_mod = pytest.importorskip("autoseg_sim.paint.deposition")


def test_planned_and_painted_plane(tmp_path):
    from autoseg_sim.paint.spray_profiles import SprayConfig
    from autoseg_sim.planning.path_stage import single_cell_segmentation

    s = Surface(*plane(1.0, 0.6, edge_length=0.05))
    seg = single_cell_segmentation(s, height=s.vertices[:, 1])
    r = plan_mod.plan(s, seg, plan_mod.PlanConfig(spacing_m=0.2, speed_m_s=1.0))
    traj = r.trajectory
    cfg = RecordingConfig(film_keyframes=5)
    times = film_keyframe_times(traj.time_s[0], traj.time_s[-1], cfg.film_keyframes)
    spray = SprayConfig()
    film = dep_mod.DepositionSolver(s, spray).deposit(traj, keyframe_time_s=times)
    passes = PassLines.group([p.cell for p in r.passes], [p.points for p in r.passes], "pass",
                             closed=[p.closed for p in r.passes])
    starts = PassLines.group(range(len(r.start_curves)), r.start_curves, "start_curve")
    out = tmp_path / "recording.rrd"
    info = write_recording(out, surface=s, segmentation=r.segmentation, passes=passes + starts, trajectory=traj,
                           film_time_s=film.keyframe_time_s, film_thickness_um=film.keyframe_thickness_um,
                           spray_cone=(spray.pattern_radius_m, 0.2), film_target=FilmTarget(target_thickness_um=45.0), config=cfg)
    assert info["film_keyframes"] == 5
    rd = RecordingReader(out)
    t, th = rd.temporal("/world/surface", "thickness_um")
    np.testing.assert_allclose(t, times, atol=1e-9)
    assert float(np.max(th[-1])) > 0
    np.testing.assert_array_equal(th[-1], np.asarray(film.thickness_um).astype(np.float32))
    for st in r.segmentation.stages:
        ent = f"/world/cells/{st.name}"
        F = rd.static(ent, "Mesh3D:triangle_indices")
        cls = rd.static(ent, "Mesh3D:class_ids")
        np.testing.assert_array_equal(cls[F[:, 0]], st.face_labels)
    n_pass_cells = len({p.cell for p in r.passes})
    assert sum(e.startswith("/world/plan/passes/") for e in rd.entity_paths) == n_pass_cells
