"""Pictures that need no viewer: headless PNG renderings of a surface with a field on it.

Rendered with matplotlib's Agg backend (no GPU, no display): each view is a
3D axis with the faces drawn as a ``Poly3DCollection`` (painter's algorithm),
coloured per face and shaded by a fixed headlight-like Lambert term so the
shape reads.  This is an edge module: it writes files (atomically) and is
called by the commands, never by an algorithm.

Example
-------
>>> import tempfile, pathlib, numpy as np
>>> from autoseg_sim.geometry import primitives as P
>>> from autoseg_sim.geometry.surface import Surface
>>> s = Surface(*P.sphere(1.0, 0.3))
>>> out = pathlib.Path(tempfile.mkdtemp()) / "k.png"
>>> render_scalar_field(s, s.face_centroids[:, 2], out, label="height (m)")
>>> out.stat().st_size > 0
True
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .atomic_io import atomic_path
from .geometry.surface import Surface


@dataclass(frozen=True)
class View:
    """A camera direction: matplotlib elevation and azimuth in degrees, and a title."""

    elevation_deg: float
    azimuth_deg: float
    title: str


#: Three-quarter front, three-quarter rear and top views (the car's x is its length).
DEFAULT_VIEWS: tuple[View, ...] = (
    View(25.0, -55.0, "front left"),
    View(25.0, 125.0, "rear right"),
    View(75.0, -90.0, "top"),
)

#: A qualitative palette for cells (tab20 without its lightest pairs first).
def cell_colors(n: int, seed: int = 7) -> np.ndarray:
    """(n, 4) RGBA colours in [0, 1] for n cells: distinct hues, deterministic."""
    import matplotlib

    tab20 = matplotlib.colormaps["tab20"](np.arange(20))
    # the ten strong hues of tab20 first, then their light partners, then Set3: neighbouring ids differ in hue
    base = np.vstack([tab20[0::2], tab20[1::2], matplotlib.colormaps["Set3"](np.arange(12))])
    if n <= len(base):
        return base[:n].copy()
    rng = np.random.default_rng(seed)
    extra = matplotlib.colormaps["hsv"](rng.uniform(0, 1, n - len(base)))
    return np.vstack([base, extra])


def _shade(rgba: np.ndarray, normals: np.ndarray, view: View) -> np.ndarray:
    el, az = np.radians(view.elevation_deg), np.radians(view.azimuth_deg)
    eye = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    lam = np.abs(normals @ eye)  # two-sided: open surfaces show their inside too
    k = 0.35 + 0.65 * lam
    out = rgba.copy()
    out[:, :3] = np.clip(rgba[:, :3] * k[:, None], 0, 1)
    return out


#: Surfaces with more faces are drawn from a vertex-clustered copy (matplotlib draws every face as
#: a Python object: a million faces take minutes per view; at picture size the copy looks the same).
MAX_DRAWN_FACES = 150_000


def drawing_mesh(V: np.ndarray, F: np.ndarray,
                 max_faces: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A copy of the mesh ``V (n, 3), F (m, 3)`` with at most about ``max_faces`` faces, for drawing.

    Vertex clustering on a grid whose cell is sized from the surface area so that about
    ``max_faces`` faces remain (default ``MAX_DRAWN_FACES``; grown until they do): vertices in one grid cell merge into their
    mean, faces that collapse are dropped, and each remaining face keeps the first input face that
    maps to it.  Returns ``(V2 (n2, 3), F2 (m2, 3), source (m2,))``, ``source`` the input face each
    drawn face stands for (its colour and normal).  A mesh already small enough is returned as is
    (``source = arange(m)``).  Inputs are not modified.

    >>> from autoseg_sim.geometry import primitives as P
    >>> V, F = P.plane(1.0, 1.0, 0.01)
    >>> V2, F2, src = drawing_mesh(V, F, max_faces=5000)
    >>> len(F) > 5000 >= len(F2) > 2000, bool(np.all(src < len(F)))
    (True, True)
    """
    if max_faces is None:
        max_faces = MAX_DRAWN_FACES
    V = np.asarray(V, dtype=np.float64)
    F = np.asarray(F, dtype=np.int64)
    m = len(F)
    if m <= max_faces:
        return V, F, np.arange(m)
    area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
    cell = np.sqrt(2.0 * max(area, 1e-300) / max_faces)
    lo = V.min(axis=0)
    while True:
        cluster = _row_ids(np.floor((V - lo) / cell).astype(np.int64))
        C = cluster[F]
        ok = (C[:, 0] != C[:, 1]) & (C[:, 1] != C[:, 2]) & (C[:, 0] != C[:, 2])
        idx = np.flatnonzero(ok)
        fid = _row_ids(np.sort(C[idx], axis=1))
        first = np.full(int(fid.max()) + 1 if len(fid) else 0, len(idx))
        np.minimum.at(first, fid, np.arange(len(idx)))
        source = idx[np.sort(first)]
        if len(source) <= max_faces:
            break
        cell *= 1.2
    k = int(cluster.max()) + 1
    cnt = np.bincount(cluster, minlength=k).astype(np.float64)
    V2 = np.stack([np.bincount(cluster, weights=V[:, j], minlength=k) for j in range(3)], axis=1) / cnt[:, None]
    return V2, C[source], source


def _row_ids(rows: np.ndarray) -> np.ndarray:
    """(n,) id of each row of the int array ``rows (n, k)``: equal rows get equal ids (by sorting)."""
    if len(rows) == 0:
        return np.zeros(0, dtype=np.int64)
    order = np.lexsort(rows.T[::-1])
    r = rows[order]
    new = np.r_[True, np.any(r[1:] != r[:-1], axis=1)]
    ids = np.empty(len(rows), dtype=np.int64)
    ids[order] = np.cumsum(new) - 1
    return ids


def _draw_views(fig, surface: Surface, face_rgba: np.ndarray, views: Sequence[View], gridspec):
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    V, F, source = drawing_mesh(surface.vertices, surface.faces)
    tris = V[F]
    face_rgba = np.asarray(face_rgba)[source]
    normals = np.asarray(surface.face_normals)[source]
    lo, hi = surface.bounds
    ext = np.maximum(hi - lo, 1e-3 * max(float((hi - lo).max()), 1e-9))
    centre = 0.5 * (lo + hi)
    for k, view in enumerate(views):
        ax = fig.add_subplot(gridspec[k], projection="3d")
        pc = Poly3DCollection(tris, facecolors=_shade(face_rgba, normals, view),
                              linewidths=0.0, edgecolors="none", antialiased=False)
        ax.add_collection3d(pc)
        ax.set_xlim(centre[0] - ext[0] / 2, centre[0] + ext[0] / 2)
        ax.set_ylim(centre[1] - ext[1] / 2, centre[1] + ext[1] / 2)
        ax.set_zlim(centre[2] - ext[2] / 2, centre[2] + ext[2] / 2)
        ax.set_box_aspect(tuple(ext / ext.max()), zoom=1.0)
        ax.view_init(view.elevation_deg, view.azimuth_deg)
        ax.set_axis_off()
        ax.set_title(view.title, fontsize=9)


def _save(fig, path: str | os.PathLike) -> None:
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)


@dataclass(frozen=True)
class _Row:
    """One row of views: per-face values, colour range and map, colour-bar label and marks."""

    values: np.ndarray
    vmin: float
    vmax: float
    cmap: object
    label: str
    marks: Sequence[tuple[float, str]] = ()
    nan_color: tuple = (0.75, 0.75, 0.75, 1.0)


def _render_rows(surface: Surface, rows: Sequence[_Row], path, views: Sequence[View], title: str,
                 size_px: tuple[int, int]) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import gridspec as mgs

    dpi = 100
    fig = plt.figure(figsize=(size_px[0] / dpi, size_px[1] / dpi), dpi=dpi)
    top = 1.0 - 0.12 * 560.0 / size_px[1]
    gs = mgs.GridSpec(len(rows), len(views) + 1, width_ratios=[1] * len(views) + [0.06], wspace=0.02,
                      hspace=0.12, left=0.01, right=0.93, top=top, bottom=0.04)
    for r, row in enumerate(rows):
        vals = np.asarray(row.values, dtype=np.float64)
        finite = np.isfinite(vals)
        norm = matplotlib.colors.Normalize(vmin=row.vmin, vmax=row.vmax, clip=True)
        cm = matplotlib.colormaps[row.cmap] if isinstance(row.cmap, str) else row.cmap
        rgba = cm(norm(np.where(finite, vals, row.vmin)))
        rgba[~finite] = row.nan_color
        _draw_views(fig, surface, rgba, views, [gs[r, k] for k in range(len(views))])
        cax = fig.add_subplot(gs[r, len(views)])
        cb = fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cm), cax=cax)
        cb.set_label(row.label)
        for value, text in row.marks:
            if row.vmin <= value <= row.vmax:
                cax.axhline(value, color="red", linewidth=2)
                cax.text(-0.4, norm(value), text, transform=cax.transAxes, color="red", fontsize=8,
                         va="center", ha="right")
    if title:
        fig.suptitle(title, fontsize=11)
    _save(fig, path)


def render_scalar_field(
    surface: Surface,
    face_values: np.ndarray,
    path: str | os.PathLike,
    *,
    label: str,
    vmin: float | None = None,
    vmax: float | None = None,
    cmap: str = "viridis",
    marks: Sequence[tuple[float, str]] = (),
    views: Sequence[View] = DEFAULT_VIEWS,
    title: str = "",
    nan_color=(0.75, 0.75, 0.75, 1.0),
    size_px: tuple[int, int] = (1500, 560),
) -> None:
    """Render a per-face scalar field from several views with a colour bar, to PNG.

    Parameters
    ----------
    face_values : (m,) float; NaN faces are drawn grey (``nan_color``)
    label : colour-bar label, with units (e.g. ``"film thickness (um)"``)
    vmin, vmax : colour range (default: 2nd and 98th percentiles)
    marks : values to mark on the colour bar, e.g. ``[(20.0, "target")]``
    """
    vals = np.asarray(face_values, dtype=np.float64)
    finite = np.isfinite(vals)
    if vmin is None:
        vmin = float(np.percentile(vals[finite], 2)) if finite.any() else 0.0
    if vmax is None:
        vmax = float(np.percentile(vals[finite], 98)) if finite.any() else 1.0
    if not vmax > vmin:
        vmax = vmin + 1.0
    _render_rows(surface, [_Row(vals, float(vmin), float(vmax), cmap, label, tuple(marks), tuple(nan_color))],
                 path, views, title, size_px)


def deviation_colormap(tolerance_fraction: float, range_fraction: float):
    """A diverging colour map over ``-range .. +range`` (relative deviation from the target): blues for
    too thin, reds for too thick, a flat neutral grey within the tolerance band, so out-of-spec areas
    stand out.

    >>> cm = deviation_colormap(0.1, 0.3)
    >>> [tuple(round(float(c), 2) for c in cm(x)[:3]) for x in (0.45, 0.55)]        # both inside +-10 %
    [(0.9, 0.9, 0.9), (0.9, 0.9, 0.9)]
    """
    from matplotlib.colors import LinearSegmentedColormap

    R = float(range_fraction)
    t = min(float(tolerance_fraction), 0.999 * R)
    a, b = 0.5 - 0.5 * t / R, 0.5 + 0.5 * t / R
    eps = 1e-6
    neutral = (0.9, 0.9, 0.9)
    stops = [(0.0, (0.02, 0.19, 0.38)), (max(a - eps, eps), (0.57, 0.77, 0.87)), (a, neutral), (b, neutral),
             (min(b + eps, 1 - eps), (0.96, 0.65, 0.51)), (1.0, (0.4, 0.0, 0.05))]
    return LinearSegmentedColormap.from_list("film_deviation", stops)


def render_cells(
    panels: Sequence[tuple[str, Surface, np.ndarray]],
    path: str | os.PathLike,
    *,
    view: View = DEFAULT_VIEWS[0],
    title: str = "",
    size_px_per_panel: tuple[int, int] = (560, 520),
) -> None:
    """Render the cells of several stages side by side, one panel per stage, to PNG.

    ``panels``: (stage name, surface, per-face cell id) triples; each stage's
    cells get distinct colours from ``cell_colors``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    from matplotlib import gridspec as mgs

    n = len(panels)
    dpi = 100
    fig = plt.figure(figsize=(size_px_per_panel[0] * n / dpi, size_px_per_panel[1] / dpi), dpi=dpi)
    gs = mgs.GridSpec(1, n, wspace=0.02, left=0.01, right=0.99, top=0.88, bottom=0.02)
    for k, (name, surf, labels) in enumerate(panels):
        labels = np.asarray(labels, dtype=np.int64)
        colors = cell_colors(int(labels.max()) + 1 if len(labels) else 1)
        v = View(view.elevation_deg, view.azimuth_deg, f"{name}: {len(np.unique(labels))} cells")
        _draw_views(fig, surf, colors[labels], [v], [gs[0, k]])
    if title:
        fig.suptitle(title, fontsize=11)
    _save(fig, path)


def vertex_to_face(surface: Surface, vertex_values: np.ndarray) -> np.ndarray:
    """(m,) per-face mean of a per-vertex field (n,); a face with a NaN corner is NaN.

    >>> from autoseg_sim.geometry import primitives as P
    >>> s = Surface(*P.plane(1.0, 1.0, 1.0))
    >>> vertex_to_face(s, s.vertices[:, 0]).round(3).tolist()
    [0.667, 0.333]
    """
    v = np.asarray(vertex_values, dtype=np.float64).reshape(-1)
    if v.shape != (surface.n_vertices,):
        from .errors import InputError

        raise InputError(f"vertex values must have one entry per vertex ({surface.n_vertices}), got {v.shape}")
    return v[surface.faces].mean(axis=1)


def render_thickness(
    surface: Surface,
    thickness_um: np.ndarray,
    path: str | os.PathLike,
    *,
    target_thickness_um: float | None,
    vmax_um: float | None = None,
    max_factor: float = 2.0,
    cmap: str = "viridis",
    views: Sequence[View] = DEFAULT_VIEWS,
    title: str = "",
    tolerance_fraction: float = 0.1,
    deviation_range_fraction: float | None = None,
    face_mask: np.ndarray | None = None,
) -> tuple[float, float]:
    """``thickness.png``: the film (per vertex of ``surface``, um) as a heat map from ``views`` (default
    three), with a colour bar in micrometres and the target marked on it; with a target, a second row
    shows the deviation from it in percent on ``deviation_colormap`` (tolerance band neutral grey,
    thin blue, thick red; range +-``deviation_range_fraction``, default three tolerances), faces off
    the paint target ``face_mask`` grey.

    The colour range is fixed, as in the recording: ``0 .. vmax_um``, by default ``max_factor x target``
    (else the largest thickness).  Returns the range ``(0, vmax)`` in um.
    """
    th = np.asarray(thickness_um, dtype=np.float64)
    if vmax_um is None:
        if target_thickness_um is not None and target_thickness_um > 0:
            vmax_um = max_factor * float(target_thickness_um)
        else:
            finite = th[np.isfinite(th)]
            vmax_um = float(finite.max()) if finite.size and finite.max() > 0 else 1.0
    marks = [] if target_thickness_um is None else [(float(target_thickness_um),
                                                     f"target {target_thickness_um:g}")]
    face = vertex_to_face(surface, th)
    rows = [_Row(face, 0.0, float(vmax_um), cmap, "film thickness (um)", tuple(marks))]
    size = (1500, 560)
    if target_thickness_um is not None and target_thickness_um > 0:
        tol = float(tolerance_fraction)
        R = float(deviation_range_fraction) if deviation_range_fraction else 3.0 * tol
        dev = 100.0 * (face / float(target_thickness_um) - 1.0)
        if face_mask is not None:
            dev = np.where(np.asarray(face_mask, dtype=bool), dev, np.nan)
        rows.append(_Row(dev, -100.0 * R, 100.0 * R, deviation_colormap(tol, R),
                         f"deviation from target (%), +-{100 * tol:g} % grey",
                         ((-100.0 * tol, f"-{100 * tol:g}%"), (100.0 * tol, f"+{100 * tol:g}%"))))
        size = (1500, 1060)
    _render_rows(surface, rows, path, views, title, size)
    return 0.0, float(vmax_um)


def render_segmentation(segmentation, path: str | os.PathLike, *, view: View = DEFAULT_VIEWS[0],
                        title: str = "") -> None:
    """``cells.png``: the cells of every stage of a ``Segmentation``, one panel per stage (same colours
    per cell id as the recording's annotation contexts)."""
    panels = [(st.name, st.surface, st.face_labels) for st in segmentation.stages]
    if not panels:
        from .errors import InputError

        raise InputError("segmentation has no stages to draw")
    render_cells(panels, path, view=view, title=title)
