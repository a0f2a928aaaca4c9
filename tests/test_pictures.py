"""Headless pictures: ``cells.png`` shows each cell in its own colour in proportion to its area,
``thickness.png`` shows the film over a fixed range with a colour bar and the target marked."""
from __future__ import annotations

import doctest

import matplotlib.image as mpimg
import numpy as np
import pytest

from autoseg_sim import pictures
from autoseg_sim.errors import InputError
from autoseg_sim.geometry import primitives as P
from autoseg_sim.geometry.surface import Surface
from autoseg_sim.pictures import (
    DEFAULT_VIEWS,
    View,
    cell_colors,
    render_cells,
    render_segmentation,
    render_thickness,
    vertex_to_face,
)
from autoseg_sim.segmentation.result import Segmentation, StageResult

TOP = View(90.0, -90.0, "top")


def read_rgb(path) -> np.ndarray:
    img = mpimg.imread(path)
    return (np.round(img[..., :3] * 255)).astype(np.int64)


def count_color(img: np.ndarray, rgba, tol: int = 2) -> int:
    c = np.round(np.asarray(rgba)[:3] * 255).astype(np.int64)
    return int(np.all(np.abs(img - c) <= tol, axis=-1).sum())


@pytest.fixture(scope="module")
def plane():
    return Surface(*P.plane(1.0, 1.0, 0.05))


def quadrant_labels(s: Surface) -> np.ndarray:
    """Cells of area 1/2, 1/4, 1/8, 1/8 of the unit plane (boundaries on grid lines)."""
    c = s.face_centroids - s.vertices.min(axis=0)
    x, y = c[:, 0], c[:, 1]
    return np.where(x < 0.5, 0, np.where(y < 0.5, 1, np.where(x >= 0.75, 2, 3)))


def test_cells_png_colours_in_proportion_to_cell_areas(plane, tmp_path):
    labels = quadrant_labels(plane)
    areas = np.bincount(labels, weights=plane.face_areas) / plane.area
    np.testing.assert_allclose(areas, [0.5, 0.25, 0.125, 0.125])
    out = tmp_path / "cells.png"
    render_cells([("geometric", plane, labels)], out, view=TOP)
    img = read_rgb(out)
    assert img.shape == (520, 560, 3)
    colors = cell_colors(4)
    counts = np.array([count_color(img, c) for c in colors])
    assert np.all(counts > 0)
    shares = counts / counts.sum()
    # seen from straight above, the plane is a scaled copy of itself: pixel shares = area shares
    np.testing.assert_allclose(shares, areas, atol=0.02)
    # the cells cover a good part of the picture (not blank)
    assert counts.sum() > 0.2 * img.shape[0] * img.shape[1]


def test_cells_png_has_one_panel_per_stage(plane, tmp_path):
    labels = quadrant_labels(plane)
    geo = StageResult.from_labels("geometric", plane, labels, np.arange(plane.n_faces))
    topo = StageResult.from_labels("topological", plane, np.zeros(plane.n_faces, np.int64), np.arange(plane.n_faces))
    out = tmp_path / "cells.png"
    render_segmentation(Segmentation(plane, (geo, topo)), out, view=TOP)
    img = read_rgb(out)
    assert img.shape == (520, 1120, 3)
    left, right = img[:, :560], img[:, 560:]
    c = cell_colors(4)
    assert all(count_color(left, ci) > 1000 for ci in c)               # four cells on the left
    assert count_color(right, c[0]) > 4 * sum(count_color(right, ci) for ci in c[1:])   # one on the right
    with pytest.raises(InputError):
        render_segmentation(Segmentation(plane, ()), tmp_path / "none.png")


def test_cell_colours_are_distinct_and_prefix_consistent():
    c = cell_colors(40)
    assert len({tuple(np.round(x, 6)) for x in c}) == 40
    np.testing.assert_array_equal(cell_colors(5), c[:5])
    # neighbouring ids differ in hue (no light/dark pairs of one hue among the first ten)
    import colorsys

    hues = [colorsys.rgb_to_hsv(*x[:3])[0] for x in c[:10]]
    grey = [colorsys.rgb_to_hsv(*x[:3])[1] < 0.1 for x in c[:10]]
    for a in range(9):
        if not (grey[a] or grey[a + 1]):
            assert min(abs(hues[a] - hues[a + 1]), 1 - abs(hues[a] - hues[a + 1])) > 0.04


def test_thickness_png_fixed_range_colour_bar_and_target(plane, tmp_path):
    x = plane.vertices[:, 0] - plane.vertices[:, 0].min()
    th = np.where(x < 0.5 - 1e-9, 0.0, 40.0)            # half bare, half at twice the target
    out = tmp_path / "thickness.png"
    rng = render_thickness(plane, th, out, target_thickness_um=20.0, views=[TOP])
    assert rng == (0.0, 40.0)
    full = read_rgb(out)
    assert full.shape == (1060, 1500, 3)                 # the film, then its deviation from the target
    img = full[:530]
    import matplotlib

    cm = matplotlib.colormaps["viridis"]
    view = img[:, : int(0.85 * img.shape[1])]           # the surface, not the colour bar
    lo, hi = count_color(view, cm(0.0)), count_color(view, cm(1.0))
    assert lo > 5000 and hi > 5000
    # the faces fully on one side are 0 um and 40 um: the two halves have (almost) the same share
    assert abs(lo - hi) / (lo + hi) < 0.1
    # the colour bar on the right shows the whole map, with the target marked in red halfway up
    bar = img[:, int(0.9 * img.shape[1]):]
    ramp = [count_color(bar, cm(u), tol=3) > 0 for u in np.linspace(0, 1, 11)]
    assert all(ramp)
    red = np.all(np.abs(bar - [255, 0, 0]) <= 60, axis=-1) & (bar[..., 0] > 200)
    rows = np.flatnonzero(red.sum(axis=1) > 5)
    assert len(rows) > 0
    # the first row of the GridSpec (top = 1 - 0.12 x 560 / 1060, bottom 0.04, hspace 0.12) holds the
    # bar: 20 um of 0..40 is halfway up it
    top = 1 - 0.12 * 560 / 1060
    row_h = (top - 0.04) / (2 + 0.12)
    frac_from_top = rows.mean() / full.shape[0]
    assert abs(frac_from_top - (1 - (top - 0.5 * row_h))) < 0.03
    # the deviation row: bare faces at -100 % (clipped to the darkest blue), 2x target at +100 % (darkest red)
    from autoseg_sim.pictures import deviation_colormap

    dev = deviation_colormap(0.1, 0.3)
    lower = full[530:, : int(0.85 * full.shape[1])]
    blue, red_faces = count_color(lower, dev(0.0)), count_color(lower, dev(1.0))
    assert blue > 5000 and red_faces > 5000 and abs(blue - red_faces) / (blue + red_faces) < 0.1


def test_thickness_png_default_has_three_views(tmp_path):
    s = Surface(*P.sphere(0.5, 0.15))
    th = 20.0 + 10.0 * s.vertices[:, 2] / 0.5
    out = tmp_path / "thickness.png"
    render_thickness(s, th, out, target_thickness_um=20.0)
    assert len(DEFAULT_VIEWS) >= 3
    img = read_rgb(out)
    painted = np.any(np.abs(img - 255) > 30, axis=-1)
    width = int(0.9 * img.shape[1])
    thirds = np.array_split(painted[:, :width], 3, axis=1)
    # a sphere in each third (several hundred thousand pixels of 1500 x 560 together)
    assert all(t.mean() > 0.1 for t in thirds)


def test_vertex_to_face_and_bad_lengths(plane):
    v = plane.vertices[:, 0]
    np.testing.assert_allclose(vertex_to_face(plane, v), plane.face_centroids[:, 0])
    with pytest.raises(InputError):
        vertex_to_face(plane, v[:-1])


def test_docstring_examples():
    result = doctest.testmod(pictures, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0


def test_large_surfaces_are_drawn_from_a_clustered_copy(tmp_path, monkeypatch):
    # a fine plane with more faces than the drawing limit: drawn from a vertex-clustered copy that
    # keeps the cells' area shares in the picture (and the input arrays untouched)
    fine = Surface(*P.plane(1.0, 1.0, 0.01))
    V0, F0 = fine.vertices.copy(), fine.faces.copy()
    V2, F2, src = pictures.drawing_mesh(fine.vertices, fine.faces, max_faces=4000)
    assert len(F2) <= 4000 < len(fine.faces) and len(F2) > 1500
    assert np.array_equal(fine.vertices, V0) and np.array_equal(fine.faces, F0)
    area2 = 0.5 * np.linalg.norm(np.cross(V2[F2[:, 1]] - V2[F2[:, 0]], V2[F2[:, 2]] - V2[F2[:, 0]]), axis=1).sum()
    assert area2 == pytest.approx(fine.area, rel=0.05)  # no holes
    same = pictures.drawing_mesh(fine.vertices, fine.faces, max_faces=len(fine.faces))
    assert same[1] is fine.faces or np.array_equal(same[1], fine.faces)
    monkeypatch.setattr(pictures, "MAX_DRAWN_FACES", 4000)
    labels = quadrant_labels(fine)
    areas = np.bincount(labels, weights=fine.face_areas) / fine.area
    out = tmp_path / "cells.png"
    render_cells([("geometric", fine, labels)], out, view=TOP)
    counts = np.array([count_color(read_rgb(out), c) for c in cell_colors(4)])
    np.testing.assert_allclose(counts / counts.sum(), areas, atol=0.03)
