import math

import numpy as np
import pytest
from paint_helpers import centered_plate, raster

import autoseg_sim
from autoseg_sim.atomic_io import dumps_json
from autoseg_sim.errors import InputError
from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.paint.score import (STAT_KEYS, ScoreConfig, film_series, score,
                                     weighted_quantile)

TOP_KEYS = {"mean_um", "std_um", "cv", "min_um", "p05_um", "p95_um", "max_um", "in_spec_fraction",
            "coverage_fraction", "transfer_efficiency", "cycle_time_s", "path_length_m", "passes", "turns",
            "cells", "target", "per_cell", "bands"}


def _hand_mesh():
    # three triangles: areas 0.5, 0.5 (unit square) and 1.0 (a right triangle with base 1, height 2)
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 3, 0]], float)
    F = np.array([[0, 1, 2], [0, 2, 3], [3, 2, 4]])
    return Surface(V, F)


def test_public_entry_point_and_keys():
    assert autoseg_sim.score is score
    s = _hand_mesh()
    r = score(s, np.full(5, 40.0), target_thickness_um=40.0)
    assert set(r) == TOP_KEYS
    dumps_json(r)  # plain JSON data


def test_hand_computed_values():
    s = _hand_mesh()
    t = np.array([30.0, 30.0, 45.0, 60.0, 15.0])
    # face values: (30+30+45)/3 = 35, (30+45+60)/3 = 45, (60+45+15)/3 = 40; areas 0.5, 0.5, 1.0
    r = score(s, t, target_thickness_um=40.0, tolerance_fraction=0.1)
    assert s.face_areas.tolist() == [0.5, 0.5, 1.0]
    assert r["mean_um"] == pytest.approx((0.5 * 35 + 0.5 * 45 + 1.0 * 40) / 2.0)
    var = (0.5 * 25 + 0.5 * 25 + 0) / 2.0
    assert r["std_um"] == pytest.approx(math.sqrt(var))
    assert r["cv"] == pytest.approx(math.sqrt(var) / 40.0)
    assert (r["min_um"], r["max_um"]) == (35.0, 45.0)
    # sorted: 35 (0.25 of the area), 40 (0.5), 45 (0.25): 5 % -> 35, 95 % -> 45
    assert (r["p05_um"], r["p95_um"]) == (35.0, 45.0)
    assert r["in_spec_fraction"] == pytest.approx(0.5)  # only the 40 um face is within +-4 um
    assert r["coverage_fraction"] == 1.0
    wide = score(s, t, target_thickness_um=40.0, tolerance_fraction=0.15)
    assert wide["in_spec_fraction"] == pytest.approx(1.0)  # +-6 um holds all three
    thick = score(s, t, target_thickness_um=80.0)
    assert thick["coverage_fraction"] == pytest.approx(0.75)  # >= 40 um: the 45 and 40 um faces
    assert thick["target"]["coverage_min_um"] == 40.0 and thick["target"]["in_spec_max_um"] == pytest.approx(88.0)
    # a face mask drops the big face
    m = score(s, t, target_thickness_um=40.0, face_mask=np.array([True, True, False]))
    assert m["mean_um"] == pytest.approx(40.0) and m["in_spec_fraction"] == 0.0
    assert m["target"]["target_area_m2"] == pytest.approx(1.0)
    assert r["transfer_efficiency"] is None and r["cycle_time_s"] is None and r["per_cell"] is None


def test_weighted_quantile_inverted_cdf():
    v = np.array([3.0, 1.0, 2.0, 4.0])
    w = np.array([1.0, 1.0, 1.0, 1.0])
    assert weighted_quantile(v, w, 0.25) == 1.0
    assert weighted_quantile(v, w, 0.26) == 2.0
    assert weighted_quantile(v, w, 0.95) == 4.0
    assert weighted_quantile(v, np.array([0.0, 0.0, 0.0, 1.0]), 0.05) == 4.0


def test_linear_field_on_a_plane_matches_the_continuous_values():
    # t = a + b x on the unit square: x is uniform on [0, 1]
    V, F = plane(1.0, 1.0, 0.01, jitter=0.3, seed=2)
    s = Surface(V, F)
    a, b = 30.0, 20.0
    t = a + b * V[:, 0]
    r = score(s, t, target_thickness_um=40.0, tolerance_fraction=0.1)
    assert r["mean_um"] == pytest.approx(a + b / 2, rel=1e-12)  # exact for a linear field
    assert r["std_um"] == pytest.approx(b / math.sqrt(12), rel=2e-3)
    assert r["p05_um"] == pytest.approx(a + 0.05 * b, abs=0.15)
    assert r["p95_um"] == pytest.approx(a + 0.95 * b, abs=0.15)
    # in spec: 36 <= 30 + 20 x <= 44  ->  x in [0.3, 0.7]
    assert r["in_spec_fraction"] == pytest.approx(0.4, abs=0.01)
    # covered: 30 + 20 x >= 20 everywhere; with a 100 um target: x >= 1 -> nothing
    assert r["coverage_fraction"] == 1.0
    assert score(s, t, target_thickness_um=100.0)["coverage_fraction"] == 0.0


def test_per_cell_and_seam_band():
    V, F = plane(1.0, 1.0, 0.01, jitter=0.3, seed=5)
    s = Surface(V, F)
    a, b = 30.0, 20.0
    t = a + b * V[:, 0]
    labels = (s.face_centroids[:, 0] >= 0.5).astype(np.int64)
    r = score(s, t, target_thickness_um=40.0, cell_labels=labels)
    assert r["cells"] == 2
    c0, c1 = r["per_cell"]["0"], r["per_cell"]["1"]
    assert c0["mean_um"] == pytest.approx(a + b * 0.25, abs=0.05)
    assert c1["mean_um"] == pytest.approx(a + b * 0.75, abs=0.05)
    assert c0["area_m2"] + c1["area_m2"] == pytest.approx(1.0)
    seam = r["bands"]["seam"]
    # the seam band is the strip |x - 0.5| < 0.05 without its two ends within 5 cm of the square's
    # border: 0.1 x 0.9 m^2, mean 40 um, std b * 0.1 / sqrt(12), all within 39..41 um
    assert seam["area_fraction"] == pytest.approx(0.09, abs=0.01)
    assert seam["mean_um"] == pytest.approx(40.0, abs=0.05)
    assert seam["std_um"] == pytest.approx(b * 0.1 / math.sqrt(12), rel=0.05)
    assert seam["in_spec_fraction"] == 1.0
    # the outer edge of the square is no seam
    one = score(s, t, target_thickness_um=40.0, cell_labels=np.zeros(s.n_faces, np.int64))
    assert one["bands"]["seam"]["area_fraction"] == 0.0


def test_vertex_disjoint_cells_meet_at_a_free_edge():
    """Parts that meet without sharing vertices (as in an export) meet at a free edge, not a seam; the
    cell boundary between them is still found."""
    from autoseg_sim.paint.score import band_masks, cell_boundary_segments

    V, F = plane(1.0, 1.0, 0.02, jitter=0.0)
    s = Surface(V, F)
    left = s.face_centroids[:, 0] < 0.5
    A, B = s.submesh(left).surface, s.submesh(~left).surface
    cut = Surface(np.r_[A.vertices, B.vertices], np.r_[A.faces, B.faces + A.n_vertices])
    labels = np.r_[np.zeros(A.n_faces, np.int64), np.ones(B.n_faces, np.int64)]
    segs = cell_boundary_segments(cut, labels)
    assert np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1).sum() == pytest.approx(1.0)
    b = band_masks(cut, None, labels)
    # the square's border strip (2 d (W + H) - 4 d^2 at d = 5 cm) and the cut's strip 0.1 x 0.9
    assert cut.face_areas[b["free_edge"]].sum() == pytest.approx(0.19 + 0.09, abs=0.01)
    assert not b["seam"].any()


def test_trajectory_figures():
    cfg_speed = 0.8
    traj = raster([-0.1, 0.0, 0.1], -0.5, 0.5, 0.2, cfg_speed)
    s = centered_plate(1.0, 0.4, 0.05)
    r = score(s, np.full(s.n_vertices, 40.0), target_thickness_um=40.0, trajectory=traj, transfer_efficiency=0.8)
    assert r["passes"] == 3 and r["turns"] == 2 and r["cells"] == 1
    assert r["cycle_time_s"] == pytest.approx(traj.duration_s)
    assert r["path_length_m"] == pytest.approx(traj.path_length_m)
    assert r["transfer_efficiency"] == 0.8
    assert r["cv"] == 0.0 and r["in_spec_fraction"] == 1.0
    per = score(s, np.full(s.n_vertices, 40.0), target_thickness_um=40.0, trajectory=traj,
                cell_labels=np.zeros(s.n_faces, np.int64))["per_cell"]["0"]
    assert per["passes"] == 3 and per["sprayed_length_m"] == pytest.approx(3.0)


def test_zero_film_scores_as_uncovered():
    s = _hand_mesh()
    r = score(s, np.zeros(5), target_thickness_um=15.0)
    assert r["mean_um"] == 0.0 and r["cv"] is None and r["coverage_fraction"] == 0.0


@pytest.mark.parametrize("kwargs, words", [
    ({"thickness_um": np.zeros(4)}, "one value per vertex"),
    ({"thickness_um": np.array([np.nan, 0, 0, 0, 0])}, "NaN"),
    ({"target_thickness_um": 0.0}, "target thickness"),
    ({"tolerance_fraction": 1.5}, "tolerance_fraction"),
    ({"face_mask": np.ones(2, bool)}, "face_mask"),
    ({"face_mask": np.ones(3)}, "face_mask"),
    ({"cell_labels": np.zeros(2, np.int64)}, "cell_labels"),
])
def test_bad_input(kwargs, words):
    s = _hand_mesh()
    args = {"thickness_um": np.ones(5), "target_thickness_um": 40.0, **kwargs}
    t = args.pop("thickness_um")
    with pytest.raises(InputError, match=words):
        score(s, t, **args)


def test_stat_keys_are_in_every_block():
    V, F = plane(1.0, 1.0, 0.1)
    s = Surface(V, F)
    labels = (s.face_centroids[:, 0] > 0.5).astype(np.int64)
    r = score(s, np.ones(s.n_vertices), target_thickness_um=1.0, cell_labels=labels)
    for block in (r["per_cell"]["0"], r["bands"]["free_edge"], r["bands"]["seam"], r["bands"]["interior"]):
        assert set(STAT_KEYS) <= set(block)


def test_score_config_table():
    cfg = ScoreConfig.from_mapping({"coverage_threshold": 0.6})
    assert cfg.coverage_threshold == 0.6
    assert ScoreConfig.from_mapping(None) == ScoreConfig()
    with pytest.raises(InputError, match=r"\[score\] coverage_threshold = 1.5: out of range"):
        ScoreConfig.from_mapping({"coverage_threshold": 1.5})
    with pytest.raises(InputError, match="unknown key 'target_thickness_um'"):  # the target is [paint]'s
        ScoreConfig.from_mapping({"target_thickness_um": 15})


def test_film_series_of_the_last_frame_is_the_score():
    V, F = plane(1.0, 1.0, 0.1, jitter=0.2, seed=3)
    s = Surface(V, F)
    rng = np.random.default_rng(7)
    frames = rng.uniform(20.0, 60.0, (3, s.n_vertices))
    mask = s.face_centroids[:, 0] < 0.7
    st = film_series(s, frames, 40.0, 0.1, face_mask=mask)
    r = score(s, frames[-1], target_thickness_um=40.0, tolerance_fraction=0.1, face_mask=mask)
    for k in STAT_KEYS:
        assert st[k][-1] == pytest.approx(r[k], rel=1e-12), k


# ------------------------------------------------------------------ bands (issue 14)
def test_bands_partition_the_target_with_analytic_areas():
    from autoseg_sim.geometry.primitives import plane
    from autoseg_sim.paint.score import BANDS, band_masks

    s = Surface(*plane(1.2, 0.8, edge_length=0.01))
    labels = (s.face_centroids[:, 0] > 0.6).astype(np.int64)            # a seam at x = 0.6
    b = band_masks(s, None, labels)
    assert set(b) == set(BANDS)
    fine = ["free_edge_0_2cm", "free_edge_2_5cm", "free_edge_5_10cm", "free_edge_10_15cm", "seam_0_3cm",
            "seam_3_15cm", "interior_15cm"]
    for parts in (fine, ["free_edge", "seam", "interior"]):
        count = np.sum([b[k] for k in parts], axis=0)
        assert np.all(count == 1)                                        # each face in exactly one band
    A = lambda k: float(s.face_areas[b[k]].sum())
    # a rectangle's strip within d of its border has area 2 d (W + H) - 4 d^2
    strip = lambda d: 2 * d * (1.2 + 0.8) - 4 * d * d
    assert A("free_edge_0_2cm") == pytest.approx(strip(0.02), rel=0.03)
    assert A("free_edge_2_5cm") == pytest.approx(strip(0.05) - strip(0.02), rel=0.03)
    assert A("seam_0_3cm") == pytest.approx(0.06 * (0.8 - 0.3), rel=0.03)
    assert A("interior_15cm") == pytest.approx(2 * (0.6 - 0.15 - 0.15) * (0.8 - 0.3), rel=0.03)


def test_score_reports_bands_with_the_score_statistics():
    from autoseg_sim.geometry.primitives import plane

    s = Surface(*plane(1.0, 1.0, edge_length=0.02))
    rng = np.random.default_rng(3)
    t = 40.0 + rng.normal(0.0, 2.0, s.n_vertices)
    labels = (s.face_centroids[:, 0] > 0.5).astype(np.int64)
    r = score(s, t, target_thickness_um=40.0, cell_labels=labels)
    b = r["bands"]
    total = sum(b[k]["area_fraction"] for k in ("free_edge", "seam", "interior"))
    assert total == pytest.approx(1.0)
    # the statistics of a band are those of film_statistics over its faces
    from autoseg_sim.paint.score import band_masks, face_values_um, film_statistics

    m = band_masks(s, None, labels)["seam_0_3cm"]
    st = film_statistics(face_values_um(s, t)[m], s.face_areas[m], 40.0, 0.1, 0.5)
    assert b["seam_0_3cm"]["cv"] == pytest.approx(st["cv"]) and b["seam_0_3cm"]["mean_um"] == pytest.approx(st["mean_um"])
    # without cell labels nothing is near a seam
    assert score(s, t, target_thickness_um=40.0)["bands"]["seam_0_3cm"]["area_fraction"] == 0.0


def test_distance_to_segments_matches_brute_force():
    from autoseg_sim.paint.score import distance_to_segments

    rng = np.random.default_rng(5)
    segs = rng.uniform(-1, 1, (20, 2, 3))
    P = rng.uniform(-1, 1, (200, 3))
    d = distance_to_segments(P, segs, max_m=10.0, step_m=0.001)
    a, b = segs[:, 0], segs[:, 1]
    t = np.clip(np.einsum("pkj,kj->pk", P[:, None] - a, b - a) / np.einsum("kj,kj->k", b - a, b - a), 0, 1)
    exact = np.linalg.norm(P[:, None] - (a + t[..., None] * (b - a)), axis=2).min(axis=1)
    assert np.all(d >= exact - 1e-12) and np.all(d <= exact + 0.0005 + 1e-12)
    assert np.all(np.isinf(distance_to_segments(P, segs, max_m=1e-3)[exact > 1.5e-3]))
