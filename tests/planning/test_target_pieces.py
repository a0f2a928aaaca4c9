"""A cell cut to its paint target: hidden regions left out, specks inside the target painted, fragments."""
import numpy as np

from autoseg_sim.geometry.primitives import plane
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.planning.target_pieces import paint_target_pieces

S = Surface(*plane(1.0, 1.0, edge_length=0.02))
C = S.face_centroids
ALL = np.ones(S.n_faces, bool)


def _area(mask):
    return float(S.face_areas[mask].sum())


def test_whole_target_is_the_cell_and_no_target_is_nothing():
    parts, rep = paint_target_pieces(S, ALL, ALL, hole_area_m2=0.01, min_area_m2=0.01)
    assert len(parts) == 1 and parts[0].all() and rep["faces_left_out"] == 0
    parts, rep = paint_target_pieces(S, ALL, ~ALL, hole_area_m2=0.01, min_area_m2=0.01)
    assert parts == [] and rep["faces_left_out"] == S.n_faces and abs(rep["area_left_out_m2"] - 1.0) < 1e-9


def test_hidden_band_splits_the_cell_into_two_pieces_and_a_small_island_is_left_out():
    # hidden band 0.4 < x < 0.6 splits the plane into two 0.4 m^2 halves; a visible 0.06 x 0.06 m
    # island in the band is too small for a cell of its own
    band = (C[:, 0] > 0.4) & (C[:, 0] < 0.6)
    island = band & (np.abs(C[:, 0] - 0.5) < 0.03) & (np.abs(C[:, 1] - 0.5) < 0.03)
    target = ~band | island
    parts, rep = paint_target_pieces(S, ALL, target, hole_area_m2=0.001, min_area_m2=0.01)
    assert len(parts) == 2
    assert [round(_area(p), 9) for p in parts] == [0.4, 0.4]
    assert not any((p & band).any() for p in parts)  # no piece holds a face of the band
    assert rep["fragments_left_out"] == 1 and abs(rep["fragment_area_m2"] - _area(island)) < 1e-12
    assert abs(rep["area_left_out_m2"] - 0.2) < 1e-9


def test_specks_hidden_inside_the_target_stay_with_it():
    rng = np.random.default_rng(3)
    specks = np.zeros(S.n_faces, bool)
    specks[rng.choice(S.n_faces, 40, replace=False)] = True  # single faces the viewpoints missed
    parts, rep = paint_target_pieces(S, ALL, ~specks, hole_area_m2=0.01, min_area_m2=0.01)
    assert len(parts) == 1 and parts[0].all()
    assert rep["hidden_faces_painted"] == 40 and rep["faces_left_out"] == 0


def test_only_the_cell_is_cut():
    cell = C[:, 1] < 0.5
    target = C[:, 0] < 0.7
    parts, rep = paint_target_pieces(S, cell, target, hole_area_m2=0.001, min_area_m2=0.01)
    assert len(parts) == 1 and not (parts[0] & ~cell).any()
    assert abs(_area(parts[0]) - 0.35) < 1e-9 and abs(rep["area_left_out_m2"] - 0.15) < 1e-9
